//! No-op build of a synthetic 1000-stage DAG (every stage cached), against a baseline in the
//! same process: reading and parsing the 1000 manifests alone (the least any cache check must
//! do). Reference: Snakemake 9 needs about 2 s for a no-op run of 1000 jobs on this machine.

#[path = "common.rs"]
mod common;

use episcale::pipeline::synthetic::Synthetic;
use episcale::pipeline::{BuildOptions, Engine, Graph, Registry, Store, Ui};
use serde_json::json;

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path());
    let mut reg = Registry::new();
    reg.add(Box::new(Synthetic));
    // 1000 stages: 10 layers of 100, each stage reading two of the layer before
    let mut g = Graph::new();
    let mut prev: Vec<usize> = Vec::new();
    for layer in 0..10 {
        let mut cur = Vec::new();
        for i in 0..100 {
            let inputs = if prev.is_empty() {
                vec![]
            } else {
                vec![("a".to_string(), prev[i]), ("b".to_string(), prev[(i + 37) % 100])]
            };
            cur.push(g.add(format!("s{layer}/{i}"), "synthetic", json!({"value": layer * 1000 + i}), inputs).unwrap());
        }
        prev = cur;
    }
    let roots = prev.clone();
    let e = Engine { graph: &g, registry: &reg, store: &store };
    let ui = Ui::new(true);
    let first = e.build(&roots, &BuildOptions { jobs: 2, force: false, only_roots: false }, &ui).unwrap();
    assert_eq!(first.ran.len(), 1000);
    let noop = common::median_secs(21, || {
        let r = e.build(&roots, &BuildOptions { jobs: 2, force: false, only_roots: false }, &ui).unwrap();
        assert!(r.ran.is_empty());
    });
    let keys = store.entry_keys();
    let baseline = common::median_secs(21, || {
        for k in &keys {
            let b = std::fs::read(store.entry_dir(k).join("manifest.json")).unwrap();
            let v: serde_json::Value = serde_json::from_slice(&b).unwrap();
            assert!(v.get("key").is_some());
        }
    });
    println!("no-op build of a 1000-stage DAG: median {:.1} ms", noop * 1e3);
    println!("baseline (read + parse 1000 manifests): median {:.1} ms; ratio {:.2}", baseline * 1e3, noop / baseline);
    println!("vs Snakemake 9 reference (about 2 s): {:.0}x faster", 2.0 / noop);
}
