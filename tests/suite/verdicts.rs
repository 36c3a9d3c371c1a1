//! Steady state and verdicts: the lattice start has no box-scale density wave, and the claim
//! rules decide synthetic replicates with a known answer.

use episcale::analysis::sq::lowest_q;
use episcale::analysis::verdict::Verdict;
use episcale::claims::{evaluate_all, PanelView};
use episcale::config::{Claim, ClaimRule, Statistic};
use episcale::model::init::{centres, Placement};
use episcale::stages::panel::{ReplicateSet, RunInfo};
use rand::SeedableRng;
use std::collections::BTreeMap;

fn mean_lowest_q(p: Placement, l: usize, n: usize) -> f64 {
    (1..=10).map(|s| lowest_q(&centres(p, l, n, s, None), l as f64, None)).sum::<f64>() / 10.0
}

#[test]
fn lattice_start_has_no_box_scale_density_wave() {
    // L = 400 at packing 1.4 (1114 cells), 10 seeds. Uncorrelated points give S = 1 (an
    // exponential variable per mode); the random placement's exclusion radius lowers it to
    // about 0.3-0.5. The lattice's S at the lowest q is set by its vacancies (8 of 1122 sites,
    // stratified: a fraction 0.007) and the +-0.1 a jitter ((q a 0.06)^2 ~ 1e-5): the bound 0.03
    // is 4x the vacancy fraction, 10x below the random start.
    let lat = mean_lowest_q(Placement::Lattice, 400, 1114);
    let rnd = mean_lowest_q(Placement::Random, 400, 1114);
    assert!(lat < 0.03, "lattice S(q_min) = {lat}");
    assert!(rnd > 0.2, "random S(q_min) = {rnd}");
    // the paper's largest box too (40 107 cells): still below the bound
    let big = lowest_q(&centres(Placement::Lattice, 2400, 40107, 1, None), 2400.0, None);
    assert!(big < 0.03, "L = 2400: {big}");
    // every centre inside the box, none doubled
    let c = centres(Placement::Lattice, 400, 1114, 3, None);
    assert_eq!(c.len(), 1114);
    assert!(c.iter().all(|p| (0.0..400.0).contains(&p.0) && (0.0..400.0).contains(&p.1)));
}

use episcale::model::init::normal;

/// Replicate sets of a wincorr panel whose r(d) = a - b d + noise, per start.
fn wincorr_sets(a: f64, b: f64, noise: f64, reps: usize, seed: u64) -> Vec<ReplicateSet> {
    let d = vec![0.5, 1.0, 2.0, 3.0, 4.0, 6.0];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    ["lattice", "random"]
        .iter()
        .map(|start| {
            let mut s =
                ReplicateSet { start: start.to_string(), d: d.clone(), trusted: vec![true; 6], ..Default::default() };
            for k in 0..reps {
                let r: Vec<Option<f64>> = d.iter().map(|x| Some(a - b * x + noise * normal(&mut rng))).collect();
                let rr: Vec<f64> = r.iter().map(|v| v.unwrap()).collect();
                s.crossover.push(episcale::analysis::wincorr::crossover(&d, &rr));
                s.r_halves.push([r.clone(), r.clone()]);
                s.r.push(r);
                s.runs.push(RunInfo {
                    role: format!("stationary/seed{k}"),
                    t_start: 100.0,
                    frames_used: 100,
                    frames: 120,
                    t_end: 600.0,
                    stationary: true,
                    reasons: vec![],
                    means: BTreeMap::new(),
                    failed: BTreeMap::new(),
                });
            }
            s
        })
        .collect()
}

fn claim(stat: Statistic, rule: ClaimRule, paper: Option<f64>, tol: Option<f64>, requires: Vec<&str>) -> Claim {
    Claim {
        figure: "4D".into(),
        text: "synthetic".into(),
        source: "test".into(),
        statistic: stat,
        definition: "synthetic".into(),
        rule,
        paper,
        tolerance: tol,
        tolerance_reason: tol.map(|_| "test".into()),
        null: "synthetic".into(),
        level: 0.05,
        starts_margin: Some(0.03),
        starts_margin_reason: Some("test".into()),
        versus: None,
        requires: requires.into_iter().map(String::from).collect(),
        unit: "".into(),
        alternatives: vec![],
        revisions: vec![],
    }
}

fn claims() -> BTreeMap<String, Claim> {
    let p = || "w".to_string();
    BTreeMap::from([
        ("small".to_string(), claim(Statistic::RAt { panel: p(), d: 1.0 }, ClaimRule::Positive, None, None, vec![])),
        ("large".to_string(), claim(Statistic::RLargest { panel: p() }, ClaimRule::Negative, None, None, vec![])),
        (
            "cross".to_string(),
            claim(
                Statistic::CrossoverBand { panel: p(), lo: 2.0, hi: 5.0 },
                ClaimRule::SignChangeWithin,
                Some(3.5),
                Some(1.5),
                vec![],
            ),
        ),
        (
            "cross_mean".to_string(),
            claim(Statistic::Crossover { panel: p() }, ClaimRule::Near, Some(3.5), Some(1.5), vec!["cross"]),
        ),
    ])
}

fn verdicts(sets: Vec<ReplicateSet>) -> BTreeMap<String, Verdict> {
    let view = PanelView::of_sets(sets);
    evaluate_all(&claims(), &|p: &str| (p == "w").then(|| view.clone()))
        .into_iter()
        .map(|r| (r.claim, r.verdict))
        .collect()
}

#[test]
fn a_known_sign_change_is_reproduced() {
    // r(d) = 0.1 - 0.03 d: + at 1 D, - at 6 D, crossing at 3.33 D; noise 0.01 per replicate,
    // 3 replicates per start: every interval is far from its edge
    let v = verdicts(wincorr_sets(0.1, 0.03, 0.01, 3, 1));
    assert_eq!(v["small"], Verdict::Reproduced);
    assert_eq!(v["large"], Verdict::Reproduced);
    assert_eq!(v["cross"], Verdict::Reproduced);
    assert_eq!(v["cross_mean"], Verdict::Reproduced);
}

#[test]
fn pure_noise_is_unresolved_not_reproduced() {
    // r(d) = noise (0.05) around 0, 3 replicates per start: no sign is significant, so the
    // crossover (which exists in most replicates, by chance) is unresolved, never reproduced
    for seed in 1..=5 {
        let v = verdicts(wincorr_sets(0.0, 0.0, 0.05, 3, 10 + seed));
        assert_ne!(v["cross"], Verdict::Reproduced, "seed {seed}: {v:?}");
        assert_ne!(v["cross_mean"], Verdict::Reproduced, "seed {seed}: {v:?}");
        assert_ne!(v["small"], Verdict::Reproduced, "seed {seed}: {v:?}");
    }
}

#[test]
fn a_sign_change_at_the_wrong_place_is_contradicted() {
    // r(d) = 0.35 - 0.05 d stays positive up to the largest window (6 D)
    let v = verdicts(wincorr_sets(0.35, 0.05, 0.005, 3, 3));
    assert_eq!(v["small"], Verdict::Reproduced);
    // r(6 D) = 0.05 > 0: the large window is significantly positive, so no sign change
    assert_eq!(v["large"], Verdict::Contradicted);
    // r > 0 at and above the band's upper edge: the sign change lies beyond it
    assert_eq!(v["cross"], Verdict::Contradicted);
    // the dependent claim decides nothing while what it presupposes is not reproduced
    assert_eq!(v["cross_mean"], Verdict::Unresolved);
}

#[test]
fn disagreeing_starts_only_bracket() {
    // the lattice set crosses at 2 D, the random one at 5 D: each significant, but the two
    // starts are not shown to agree, so the crossover's value is only bracketed
    let mut a = wincorr_sets(0.1, 0.05, 0.005, 3, 5);
    let b = wincorr_sets(0.1, 0.02, 0.005, 3, 6);
    a[1] = b[1].clone();
    let view = PanelView::of_sets(a);
    let rows = evaluate_all(&claims(), &|p: &str| (p == "w").then(|| view.clone()));
    let cross = rows.iter().find(|r| r.claim == "cross").unwrap();
    assert_eq!(cross.starts_agree, Some(false));
    assert_ne!(cross.verdict, Verdict::Reproduced, "{}", cross.reason);
    assert!(cross.reason.contains("not shown to agree"), "{}", cross.reason);
}

#[test]
fn a_prerequisite_not_reproduced_leaves_its_dependents_unresolved_transitively() {
    // three claims in a chain: c requires b requires a; a is unresolved (noise), so b and c
    // decide nothing even where their own statistic would
    let p = || "w".to_string();
    let claims = BTreeMap::from([
        ("a".to_string(), claim(Statistic::RAt { panel: p(), d: 6.0 }, ClaimRule::Positive, None, None, vec![])),
        ("b".to_string(), claim(Statistic::RAt { panel: p(), d: 1.0 }, ClaimRule::Positive, None, None, vec!["a"])),
        ("c".to_string(), claim(Statistic::RAt { panel: p(), d: 0.5 }, ClaimRule::Positive, None, None, vec!["b"])),
    ]);
    // r = 0.3 - 0.05 d: r(6 D) = 0, r(1 D) = 0.25, r(0.5 D) = 0.275
    let view = PanelView::of_sets(wincorr_sets(0.3, 0.05, 0.01, 3, 7));
    let rows = evaluate_all(&claims, &|x: &str| (x == "w").then(|| view.clone()));
    let v = |n: &str| rows.iter().find(|r| r.claim == n).unwrap().verdict;
    assert_eq!(v("a"), Verdict::Unresolved);
    assert_eq!(v("b"), Verdict::Unresolved);
    assert_eq!(v("c"), Verdict::Unresolved);
    let c = rows.iter().find(|r| r.claim == "c").unwrap();
    assert!(c.reason.contains("`b` is unresolved") && c.reason.contains("on its own: reproduced"), "{}", c.reason);
}

#[test]
fn a_run_shorter_than_one_block_builds_and_says_so() {
    // t_end = 60 tau < the 100-tau block: the block segregation length has nothing to average.
    // Its mean must be absent (not a NaN that the next stage cannot read back) and a warning
    // must say why.
    let d = tempfile::tempdir().unwrap();
    let mut args: Vec<String> = vec!["build".into(), "fig4d".into(), "--preset".into(), "ci".into(), "--quiet".into()];
    for s in crate::common::temp_sets(d.path())
        .into_iter()
        .chain(["numerics.t_end=60.0".to_string(), "numerics.sample_every=5.0".to_string()])
    {
        args.push("--set".into());
        args.push(s);
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_episcale")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut seen = 0;
    for e in std::fs::read_dir(d.path().join("cache/entries")).unwrap().flatten() {
        let p = e.path().join("out/stationary.json");
        if let Ok(text) = std::fs::read_to_string(&p) {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            let seg = v["observables"].as_array().unwrap().iter().find(|o| o["name"] == "segregation_length_blocks");
            assert!(seg.unwrap()["mean"].is_null(), "{text}");
            assert!(v["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("too short")));
            seen += 1;
        }
    }
    assert_eq!(seen, 2, "one stationarity entry per seed");
}

/// A claim on windows beyond the box is said to be untestable before any run, from the box and
/// `analysis.wincorr.min_windows`, and only then: fig. 5A's "from 16 D" needs 16 windows of
/// 16 D a frame, a 64 D box; the verdict preset's L = 400 is 25 D, L = 1200 is 75 D.
#[test]
fn a_claim_beyond_the_box_is_untestable_before_any_run() {
    let small = episcale::config::load(std::path::Path::new("paper.toml"), Some("verdict"), &[]).unwrap();
    let c = &small.config;
    let claim = &c.claims["low_activity_crossover"];
    let why = c.box_cannot_test(claim).expect("25 D box: untestable");
    assert!(why.contains("64 D box") && why.contains("this one 25 D"), "{why}");
    // the other claims of the panel say nothing
    assert!(c.box_cannot_test(&c.claims["low_activity_small_scale"]).is_none());
    for set in ["numerics.box=1200", "analysis.wincorr.min_windows=2"] {
        // a 75 D box; or two windows a frame, which 16 D x sqrt(2) = 23 D holds
        let l =
            episcale::config::load(std::path::Path::new("paper.toml"), Some("verdict"), &[set.to_string()]).unwrap();
        assert_eq!(l.config.box_cannot_test(&l.config.claims["low_activity_crossover"]), None, "{set}");
    }
}

/// A composite decides the claims read across its panels, with their prerequisites, and only
/// those whose every panel (theirs and their prerequisites') it holds: fig. 4's two (b-d and
/// b-c), and none for fig. 5, whose claims also read fig. 4's panels.
#[test]
fn a_composite_decides_only_the_claims_inside_it() {
    use episcale::stages::panel::CompositeParams;
    let l = episcale::config::load(std::path::Path::new("paper.toml"), Some("verdict"), &[]).unwrap();
    let claims = &l.config.claims;
    let names = |fig: &str| -> Vec<String> { l.config.panels.keys().filter(|p| p.starts_with(fig)).cloned().collect() };
    let fig4 = CompositeParams::across_of(claims, &names("fig4"));
    let across: Vec<&String> = fig4.iter().filter(|(_, c)| c.panels().len() > 1).map(|(k, _)| k).collect();
    assert_eq!(across, ["coincidence", "sq_twice_segregation"], "{:?}", fig4.keys());
    // every prerequisite comes along, and nothing reads a panel outside fig. 4
    for c in fig4.values() {
        assert!(c.requires.iter().all(|r| fig4.contains_key(r)));
        assert!(c.panels().iter().all(|p| p.starts_with("fig4")));
    }
    let fig5 = CompositeParams::across_of(claims, &names("fig5"));
    assert!(fig5.values().all(|c| c.panels().len() == 1), "{:?}", fig5.keys());
}
