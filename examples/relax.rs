use episcale::model::run::{run, RunSpec};
use episcale::model::Physics;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let l: usize = a[1].parse().unwrap();
    let dt: f64 = a[2].parse().unwrap();
    let relax: f64 = a[3].parse().unwrap();
    let t_end: f64 = a[4].parse().unwrap();
    let init: f64 = a.get(5).map(|s| s.parse().unwrap()).unwrap_or(0.5);
    let phys = Physics::paper();
    let n = (1.4 * (l * l) as f64 / phys.a0()).round() as usize;
    let spec = RunSpec {
        physics: phys,
        box_size: l,
        cells: n,
        dt,
        margin: 18,
        relax,
        t_end,
        sample_every: t_end.max(1.0) / 4.0,
        field_every: 0.0,
        init_radius: init,
        seed: 1,
    };
    let t0 = std::time::Instant::now();
    let tr = run(&spec, |_, _| {}).unwrap();
    let el = t0.elapsed().as_secs_f64();
    let f = tr.frames() - 1;
    let a0 = phys.a0();
    let mean_a: f64 = tr.area[f * n..].iter().sum::<f64>() / n as f64 / a0;
    let sp: f64 = (0..n).map(|i| (tr.vx[f * n + i].powi(2) + tr.vy[f * n + i].powi(2)).sqrt()).sum::<f64>() / n as f64;
    let upd = tr.steps as f64 * n as f64 * 37.0 * 37.0 / el;
    println!(
        "L={l} N={n} steps={} wall={el:.2}s mean_A/a0={mean_a:.4} max_phi={:.4} speed={sp:.5} Mupd/s={:.1}",
        tr.steps,
        tr.max_phi,
        upd / 1e6
    );
}
