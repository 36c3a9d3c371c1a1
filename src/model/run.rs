//! A whole run: cells placed by `numerics.init`, passive relaxation (zeta = 0) for `relax`, then the active run
//! for `t_end`, sampling cell observables every `sample_every` and pressure fields every
//! `field_every` (and always at the last frame). Pure computation: no I/O. Each frame's per-cell
//! series and each field snapshot are handed to a [`Sink`] as they are recorded ([`run_into`]:
//! the stages stream them to disk, so a big box holds one frame and one snapshot, not all of
//! them), or held in the trajectory ([`run`]).

use super::observe::disk_means_many;
use super::{init, Fresh, Physics, Simulation, Unstable};
use serde::{Deserialize, Serialize};

/// Everything a run needs: the simulate stage's params, nested like paper.toml (`model.zeta`,
/// `numerics.dt`) so that `explain` names the key that changed. `numerics.cells` is derived
/// from the packing fraction by the planner.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub model: Physics,
    pub numerics: RunNumerics,
    pub seed: u64,
}

impl RunSpec {
    /// Cell-node updates of the run (relaxation and active run: the same kernel), planned.
    pub fn cell_node_updates(&self) -> f64 {
        let n = &self.numerics;
        let side = (2 * n.margin + 1) as f64;
        n.cells as f64 * side * side * ((n.relax + n.t_end) / n.dt).round()
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunNumerics {
    #[serde(rename = "box")]
    pub box_size: usize,
    pub cells: usize,
    pub dt: f64,
    pub margin: usize,
    pub relax: f64,
    pub t_end: f64,
    pub sample_every: f64,
    pub field_every: f64,
    /// Initial disk radius as a fraction of R.
    pub init_radius: f64,
    /// Placement of the initial centres.
    pub init: init::Placement,
    /// The long-wave density spectrum a matched start carries (absent for the others, so
    /// their specs and cache keys are what they were).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<init::Spectrum>,
}

/// Per-frame cell observables, each `frames x cells` row-major (a run into a [`Sink`] keeps only
/// the last frame of them: `cells` values each; the times are all kept).
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    pub cells: usize,
    pub time: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub area: Vec<f64>,
    pub sxx: Vec<f64>,
    pub sxy: Vec<f64>,
    /// Per-cell mean of P_osm / P_int / the trace form -tr(sigma)/2 within R of the centre.
    pub p_osm: Vec<f64>,
    pub p_int: Vec<f64>,
    pub p_trace: Vec<f64>,
    /// Times of the field snapshots and the fields (L x L each, f32).
    pub field_time: Vec<f64>,
    pub field_osm: Vec<f32>,
    pub field_int: Vec<f32>,
    /// Index of the cell owning each node (-1: none), for outlines.
    pub field_owner: Vec<f32>,
    /// Max phi over all cells at the last frame.
    pub max_phi: f64,
    pub steps: u64,
}

/// The names of the per-cell series, in the order of [`Trajectory::series`] and of
/// [`Sink::frame`] (each is written as `NAME.npy`).
pub const SERIES: [&str; 10] = ["x", "y", "vx", "vy", "area", "sxx", "sxy", "p_osm", "p_int", "p_trace"];

impl Trajectory {
    pub fn frames(&self) -> usize {
        self.time.len()
    }

    /// The per-cell series, in [`SERIES`] order.
    pub fn series(&self) -> [&[f64]; 10] {
        [
            &self.x,
            &self.y,
            &self.vx,
            &self.vy,
            &self.area,
            &self.sxx,
            &self.sxy,
            &self.p_osm,
            &self.p_int,
            &self.p_trace,
        ]
    }

    fn series_mut(&mut self) -> [&mut Vec<f64>; 10] {
        [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.area,
            &mut self.sxx,
            &mut self.sxy,
            &mut self.p_osm,
            &mut self.p_int,
            &mut self.p_trace,
        ]
    }

    /// The last recorded frame of a per-cell series (`cells` values; held or streamed).
    pub fn last<'a>(&self, series: &'a [f64]) -> &'a [f64] {
        &series[series.len() - self.cells..]
    }
}

/// Where a run's frames go as they are recorded.
pub trait Sink {
    /// One frame of the per-cell series, in [`SERIES`] order, `cells` values each.
    fn frame(&mut self, series: [&[f64]; 10]);
    /// One snapshot: P_osm, P_int and the owner field (cell index, -1 for none), each L x L
    /// row-major.
    fn field(&mut self, osm: &[f32], int: &[f32], owner: &[f32]);
}

/// Bytes a streamed run ([`run_into`], what every stage and command runs) holds at its peak:
/// the simulation (cells, with a second copy of the patches that [`super::Simulation::relayout`]
/// leaves with the allocator, global fields, per-thread scratch), the last frame of the per-cell
/// series (10 f64 per cell), the fields a recorded frame computes on the way (three pressures,
/// the owner field and its best-phi work array: 5 L x L arrays) and the 13 files' write buffers
/// ([`crate::npy::STREAM_BUFFER`] each). Nothing grows with the run's length but its times.
/// Checked arithmetic: None when it does not fit in 64 bits.
pub fn memory_estimate(spec: &RunSpec, threads: usize) -> Option<u64> {
    let n = &spec.numerics;
    let l = n.box_size as u64;
    let p = 2 * n.margin as u64 + 1;
    let w = p + 2;
    // each patch twice: the relayout copies them into fresh memory, and the old copy's pages
    // stay with the allocator (freed in one piece mid-heap; the next relayout reuses them)
    let cells = (n.cells as u64).checked_mul(w.checked_mul(w)?.checked_mul(8)? + 160)?;
    // the eight global fields
    let n_fields = 8u64;
    let fields = n_fields.checked_mul(l.checked_mul(l)?.checked_mul(4)?)?;
    // pass 3's workspace: five p^2 arrays, the transposed padded patch and five row sums
    let scratch = (threads as u64).checked_mul((5 * p * p + w * w + 5 * p) * 4)?;
    let (frames, snaps) = recorded_counts(spec);
    let last_frame = (n.cells as u64).checked_mul(10 * 8)?;
    let times = 8 * (frames + snaps) as u64;
    let transient = 5u64.checked_mul(l.checked_mul(l)?.checked_mul(4)?)?;
    let buffers = 13 * crate::npy::STREAM_BUFFER as u64;
    cells
        .checked_add(fields)?
        .checked_add(scratch)?
        .checked_add(last_frame)?
        .checked_add(times)?
        .checked_add(transient)?
        .checked_add(buffers)
}

/// Frames and field snapshots a run of `spec` records, known before it starts.
pub fn recorded_counts(spec: &RunSpec) -> (usize, usize) {
    let n = &spec.numerics;
    recorded(n_steps(n.t_end, n.dt), n_steps(n.sample_every, n.dt).max(1), field_steps(n))
}

fn field_steps(n: &RunNumerics) -> u64 {
    if n.field_every > 0.0 {
        n_steps(n.field_every, n.dt).max(1)
    } else {
        u64::MAX
    }
}

/// Frames and field snapshots the active run records (the loop in [`run`]: every `sample`
/// steps, fields every `field` steps, and always the last step).
fn recorded(active: u64, sample: u64, field: u64) -> (usize, usize) {
    let frames = (0..=active).filter(|s| s % sample == 0 || *s == active).count();
    let snaps = (0..=active).filter(|s| (s % sample == 0 || *s == active) && (s % field == 0 || *s == active)).count();
    (frames, snaps)
}

fn n_steps(t: f64, dt: f64) -> u64 {
    (t / dt).round() as u64
}

/// Run a simulation, holding its per-cell series and field snapshots in the trajectory.
/// `progress(done, total)` is called now and then.
pub fn run(spec: &RunSpec, progress: impl FnMut(u64, u64)) -> Result<Trajectory, Unstable> {
    run_with(spec, progress, None)
}

/// Run a simulation, handing each frame and each field snapshot to `sink` as it is recorded
/// (the trajectory keeps the last frame of its series, and `field_osm`, `field_int` and
/// `field_owner` stay empty; `time` and `field_time` have every frame's time).
pub fn run_into(spec: &RunSpec, progress: impl FnMut(u64, u64), sink: &mut dyn Sink) -> Result<Trajectory, Unstable> {
    run_with(spec, progress, Some(sink))
}

fn run_with(
    spec: &RunSpec,
    mut progress: impl FnMut(u64, u64),
    mut sink: Option<&mut dyn Sink>,
) -> Result<Trajectory, Unstable> {
    let phys = spec.model;
    let cells = init::placed_cells(
        spec.numerics.init,
        &phys,
        spec.numerics.box_size,
        spec.numerics.cells,
        spec.numerics.margin,
        spec.numerics.init_radius * phys.radius,
        spec.seed,
        spec.numerics.spectrum.as_ref(),
    );
    let mut sim = Simulation::new(phys, spec.numerics.box_size, spec.numerics.margin, spec.numerics.dt, cells);
    let relax_steps = n_steps(spec.numerics.relax, spec.numerics.dt);
    let active_steps = n_steps(spec.numerics.t_end, spec.numerics.dt);
    let sample = n_steps(spec.numerics.sample_every, spec.numerics.dt).max(1);
    let field = field_steps(&spec.numerics);
    let total = relax_steps + active_steps;
    let tick = (total / 200).max(1);
    for s in 0..relax_steps {
        sim.step_with(0.0)?;
        if s % tick == 0 {
            progress(s, total);
        }
    }
    sim.step = 0;
    sim.time = 0.0;
    // every array at its final size from the start: growing by doubling would copy it (old and
    // new buffer alive at once: a peak of twice its bytes) at every reallocation
    let (frames, snaps) = recorded(active_steps, sample, field);
    let nc = spec.numerics.cells;
    let ll = spec.numerics.box_size * spec.numerics.box_size;
    let mut tr = Trajectory { cells: nc, ..Default::default() };
    tr.time.reserve_exact(frames);
    let held = if sink.is_none() { frames } else { 1 };
    for v in tr.series_mut() {
        v.reserve_exact(held * nc);
    }
    tr.field_time.reserve_exact(snaps);
    if sink.is_none() {
        for v in [&mut tr.field_osm, &mut tr.field_int, &mut tr.field_owner] {
            v.reserve_exact(snaps * ll);
        }
    }
    // the frame of state s is taken at the start of step s + 1, from the fields that step
    // scatters anyway (the last one from a scatter of its own)
    for s in 0..=active_steps {
        let with_field = s % field == 0 || s == active_steps;
        if s == active_steps {
            record(sim.fresh(), &mut tr, with_field, &mut sink);
        } else if s % sample == 0 {
            sim.step_observed(phys.zeta, |state| record(state, &mut tr, with_field, &mut sink))?;
        } else {
            sim.step_with(phys.zeta)?;
        }
        if s % tick == 0 {
            progress(relax_steps + s, total);
        }
    }
    tr.max_phi = sim.cells.iter().map(|c| c.phi_max as f64).fold(f64::NEG_INFINITY, f64::max);
    tr.steps = total;
    progress(total, total);
    Ok(tr)
}

fn record(state: Fresh<'_>, tr: &mut Trajectory, with_field: bool, sink: &mut Option<&mut dyn Sink>) {
    let sim = state.sim();
    // one record a step (`recorded` counts the frames so, and the streams' headers hold that count)
    assert!(tr.time.last() != Some(&sim.time), "a frame recorded twice at t = {}", sim.time);
    tr.time.push(sim.time);
    if sink.is_some() {
        // streamed: the series hold this frame only
        tr.series_mut().into_iter().for_each(Vec::clear);
    }
    let centres: Vec<(f64, f64)> = sim.cells.iter().map(|c| (c.cx, c.cy)).collect();
    for c in &sim.cells {
        tr.x.push(c.cx);
        tr.y.push(c.cy);
        tr.vx.push(c.vx);
        tr.vy.push(c.vy);
        tr.area.push(c.area);
        tr.sxx.push(c.sxx);
        tr.sxy.push(c.sxy);
    }
    let r = sim.phys.radius;
    let super::observe::Pressures { osm, int, trace } = state.pressures();
    let ([p_osm, p_int, p_trace], _) = disk_means_many([&osm, &int, &trace], sim.l, &centres, r);
    tr.p_osm.extend(p_osm);
    tr.p_int.extend(p_int);
    tr.p_trace.extend(p_trace);
    if let Some(sink) = sink.as_mut() {
        sink.frame(tr.series());
    }
    if with_field {
        tr.field_time.push(sim.time);
        match sink.as_mut() {
            Some(sink) => sink.field(&osm, &int, &sim.owner_field()),
            None => {
                tr.field_osm.extend_from_slice(&osm);
                tr.field_int.extend_from_slice(&int);
                tr.field_owner.extend(sim.owner_field());
            }
        }
    }
}
