use episcale::model::{init, Physics, Simulation};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let l: usize = a[1].parse().unwrap();
    let dt: f64 = a[2].parse().unwrap();
    let tmax: f64 = a[3].parse().unwrap();
    let phys = Physics::paper();
    let n = (1.4 * (l * l) as f64 / phys.a0()).round() as usize;
    let cells = init::random_cells(&phys, l, n, 18, 4.0, 1);
    let mut sim = Simulation::new(phys, l, 18, dt, cells);
    let steps = (tmax / dt) as u64;
    let every = (5.0 / dt) as u64;
    for s in 0..steps {
        if let Err(e) = sim.step_with(0.0) {
            println!("{e}");
            break;
        }
        if s % every == 0 {
            let e = sim.free_energy();
            let (i, c) =
                sim.cells.iter().enumerate().max_by(|a, b| a.1.phi_max.partial_cmp(&b.1.phi_max).unwrap()).unwrap();
            let amin = sim.cells.iter().map(|c| c.area).fold(1e9, f64::min) / phys.a0();
            println!(
                "t={:.1} maxphi cell {i}: {:.3} A/a0={:.3}  min A/a0={amin:.3} E={:.4}",
                sim.time,
                c.phi_max,
                c.area / phys.a0(),
                e
            );
        }
    }
}
