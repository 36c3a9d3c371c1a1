//! The `simulate` stage, and the trajectory format it writes (also used by the standalone
//! `episcale simulate` command).
//!
//! Trajectory folder (all NumPy .npy, little-endian, C order; F frames, N cells, K fields):
//! - `time.npy` (F) f64: time since the end of relaxation (tau)
//! - `x.npy`, `y.npy` (F, N) f64: centres (lattice units, [0, L))
//! - `vx.npy`, `vy.npy` (F, N) f64: velocities F_n / xi (lattice units / tau)
//! - `area.npy` (F, N) f64: A_n = sum phi_n^2
//! - `sxx.npy`, `sxy.npy` (F, N) f64: shape tensor
//! - `p_osm.npy`, `p_int.npy`, `p_trace.npy` (F, N) f64: per-cell mean of P_osm / P_int / the
//!   trace form -tr(sigma)/2 within R of the centre
//! - `field_time.npy` (K) f64, `field_osm.npy`, `field_int.npy`, `field_owner.npy` (K, L, L) f32
//! - `run.json`: the run's parameters, cells, box, steps, `mean_area_ratio`, `max_phi`,
//!   `mean_speed` (last frame). Wall time is not in the cache entry (it would break bitwise
//!   reproducibility); the standalone command adds it to its `summary.json`.

use crate::model::run::{RunSpec, Trajectory, SERIES};
use crate::npy;
use crate::pipeline::{RunCtx, Stage};
use anyhow::{bail, Context, Result};
use ndarray::{Array2, Array3};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub struct Simulate;

/// The simulate stage's params: the run's own spec (nested like paper.toml).
pub type SimParams = RunSpec;

/// Numbers every run reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    pub spec: RunSpec,
    pub cells: usize,
    #[serde(rename = "box")]
    pub box_size: usize,
    pub steps: u64,
    pub dt: f64,
    pub t_end: f64,
    pub frames: usize,
    pub field_frames: usize,
    pub mean_area_ratio: f64,
    pub max_phi: f64,
    pub mean_speed: f64,
}

pub fn summarize(spec: &RunSpec, tr: &Trajectory) -> RunSummary {
    let n = tr.cells;
    let a0 = spec.model.a0();
    let mean_area_ratio = tr.last(&tr.area).iter().sum::<f64>() / n as f64 / a0;
    let mean_speed = tr.last(&tr.vx).iter().zip(tr.last(&tr.vy)).map(|(a, b)| a.hypot(*b)).sum::<f64>() / n as f64;
    RunSummary {
        spec: spec.clone(),
        cells: n,
        box_size: spec.numerics.box_size,
        steps: tr.steps,
        dt: spec.numerics.dt,
        t_end: spec.numerics.t_end,
        frames: tr.frames(),
        field_frames: tr.field_time.len(),
        mean_area_ratio,
        max_phi: tr.max_phi,
        mean_speed,
    }
}

/// Memory the machine has available now (MemAvailable of /proc/meminfo), bytes.
pub fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    kib_field(&s, "MemAvailable:")
}

fn kib_field(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// What this process may still allocate, and what bounds it: the least of the machine's
/// available memory, the room left under the address-space limit (`ulimit -v`), and the room
/// left under the memory limit of its cgroup (a container's or a Slurm job's `mem`).
pub fn memory_room() -> Option<(u64, &'static str)> {
    let mut best: Option<(u64, &'static str)> = available_memory().map(|m| (m, "available memory"));
    let mut take = |v: Option<u64>, what: &'static str| {
        if let Some(v) = v {
            if best.is_none_or(|b| v < b.0) {
                best = Some((v, what));
            }
        }
    };
    take(address_space_room(), "room under the address-space limit");
    take(cgroup_room(), "room under the cgroup memory limit");
    best
}

fn address_space_room() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    let soft: u64 = line.split_whitespace().nth(3)?.parse().ok()?; // "unlimited" -> None
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let used = kib_field(&status, "VmSize:").unwrap_or(0);
    Some(soft.saturating_sub(used))
}

fn cgroup_room() -> Option<u64> {
    let cg = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let num = |p: std::path::PathBuf| -> Option<u64> { std::fs::read_to_string(p).ok()?.trim().parse().ok() };
    for line in cg.lines() {
        let mut f = line.splitn(3, ':');
        let (_, ctrl, path) = (f.next()?, f.next()?, f.next()?);
        let path = path.trim_start_matches('/');
        if ctrl.is_empty() {
            // cgroup v2: memory.max ("max" when unlimited) minus memory.current
            let dir = std::path::Path::new("/sys/fs/cgroup").join(path);
            if let Some(max) = num(dir.join("memory.max")) {
                return Some(max.saturating_sub(num(dir.join("memory.current")).unwrap_or(0)));
            }
        } else if ctrl.split(',').any(|c| c == "memory") {
            let dir = std::path::Path::new("/sys/fs/cgroup/memory").join(path);
            if let Some(max) = num(dir.join("memory.limit_in_bytes")).filter(|&m| m < 1 << 60) {
                return Some(max.saturating_sub(num(dir.join("memory.usage_in_bytes")).unwrap_or(0)));
            }
        }
    }
    None
}

/// Memory promised to simulations of this process that are running now (bytes): two stages
/// side by side (`-j 2`) each see the other's estimate as taken, before either allocates.
static RESERVED: std::sync::Mutex<u64> = std::sync::Mutex::new(0);

/// A simulation's share of [`RESERVED`], given back on drop.
pub struct MemoryReservation(u64);

impl Drop for MemoryReservation {
    fn drop(&mut self) {
        let mut r = RESERVED.lock().unwrap_or_else(|e| e.into_inner());
        *r = r.saturating_sub(self.0);
    }
}

static IGNORE_MEMORY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether the stages try a run the memory guard refuses: the binary sets it once at start from
/// the `EPISCALE_IGNORE_MEMORY` variable (stages read no environment themselves).
pub fn set_ignore_memory(on: bool) {
    IGNORE_MEMORY.store(on, std::sync::atomic::Ordering::Relaxed);
}

pub(crate) fn ignore_memory() -> bool {
    IGNORE_MEMORY.load(std::sync::atomic::Ordering::Relaxed)
}

/// Refuse a run whose memory estimate exceeds what this process may still allocate (before
/// anything is allocated, net of what simulations running beside it have reserved), naming
/// both and the bound; `ignore` (the `EPISCALE_IGNORE_MEMORY` variable for stages,
/// `--ignore-memory` for the command) tries anyway. Holds the estimate reserved while the
/// returned value lives.
pub fn check_memory(spec: &RunSpec, ignore: bool) -> Result<MemoryReservation> {
    let threads = rayon::current_num_threads();
    let n = &spec.numerics;
    let Some(need) = crate::model::run::memory_estimate(spec, threads) else {
        anyhow::bail!(
            "simulation L = {}, N = {}: its memory does not even fit in 64 bits; refusing to start",
            n.box_size,
            n.cells
        );
    };
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let mut reserved = RESERVED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((room, what)) = memory_room() {
        let have = room.saturating_sub(*reserved);
        if need > have && !ignore {
            anyhow::bail!(
                "simulation L = {}, N = {}, t_end = {} needs about {:.2} GiB (cells and a second copy of their \
                 patches, fields, one frame and one snapshot on their way to disk) but this process has {:.2} GiB \
                 ({what}{}); refusing to start (set EPISCALE_IGNORE_MEMORY=1, or --ignore-memory for \
                 `episcale simulate`, to try anyway)",
                n.box_size,
                n.cells,
                n.t_end,
                gib(need),
                gib(have),
                if *reserved > 0 {
                    format!(", less {:.2} GiB held by simulations running beside it", gib(*reserved))
                } else {
                    String::new()
                }
            );
        }
    }
    *reserved += need;
    Ok(MemoryReservation(need))
}

/// Write a held trajectory's arrays ([`crate::model::run::run`]) into `dir`.
pub fn write_trajectory(dir: &Path, spec: &RunSpec, tr: &Trajectory) -> Result<()> {
    if tr.x.len() != tr.frames() * tr.cells {
        bail!(
            "cannot write the trajectory into {}: it holds {} of its {} frames (a streamed run writes its files as it goes)",
            dir.display(),
            tr.x.len() / tr.cells.max(1),
            tr.frames()
        );
    }
    write_series(dir, tr)?;
    let (k, l) = (tr.field_time.len(), spec.numerics.box_size);
    npy::write_f32(&dir.join("field_osm.npy"), &[k, l, l], &tr.field_osm)?;
    npy::write_f32(&dir.join("field_int.npy"), &[k, l, l], &tr.field_int)?;
    npy::write_f32(&dir.join("field_owner.npy"), &[k, l, l], &tr.field_owner)?;
    Ok(())
}

/// The per-cell series (held: every frame) and the times.
fn write_series(dir: &Path, tr: &Trajectory) -> Result<()> {
    for (name, v) in SERIES.iter().zip(tr.series()) {
        npy::write_f64(&dir.join(format!("{name}.npy")), &[tr.frames(), tr.cells], v)?;
    }
    write_times(dir, tr)
}

/// `time.npy` and `field_time.npy`.
fn write_times(dir: &Path, tr: &Trajectory) -> Result<()> {
    npy::write_f64(&dir.join("time.npy"), &[tr.frames()], &tr.time)?;
    npy::write_f64(&dir.join("field_time.npy"), &[tr.field_time.len()], &tr.field_time)
}

/// A run's series and snapshot files, streamed: each frame and snapshot is written as it is
/// recorded (the header for F x N or K x L x L first; F and K are known before the run), so a
/// run holds one frame and one snapshot, not all of them. The bytes equal
/// [`write_trajectory`]'s. A write error is kept and reported after the run.
struct Streams {
    series: Vec<npy::StreamF64>,
    fields: Vec<npy::StreamF32>,
    error: Option<anyhow::Error>,
}

impl crate::model::run::Sink for Streams {
    fn frame(&mut self, series: [&[f64]; 10]) {
        if self.error.is_none() {
            self.error = self.series.iter_mut().zip(series).try_for_each(|(f, data)| f.append(data)).err();
        }
    }

    fn field(&mut self, osm: &[f32], int: &[f32], owner: &[f32]) {
        if self.error.is_none() {
            self.error = self.fields.iter_mut().zip([osm, int, owner]).try_for_each(|(f, data)| f.append(data)).err();
        }
    }
}

const SNAPSHOT_FILES: [&str; 3] = ["field_osm.npy", "field_int.npy", "field_owner.npy"];

/// Run `spec` and write its trajectory into `dir`, streaming the series and the field
/// snapshots; an unstable run leaves no file behind and is returned as the inner error.
pub fn simulate_into(
    dir: &Path,
    spec: &RunSpec,
    progress: impl FnMut(u64, u64),
) -> Result<std::result::Result<Trajectory, crate::model::Unstable>> {
    let l = spec.numerics.box_size;
    let (frames, snaps) = crate::model::run::recorded_counts(spec);
    let series_files: Vec<String> = SERIES.iter().map(|n| format!("{n}.npy")).collect();
    // every file this run may have created, removed again where it fails or is unstable
    let remove_all = || {
        for f in series_files.iter().map(String::as_str).chain(SNAPSHOT_FILES) {
            match std::fs::remove_file(dir.join(f)) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(anyhow::Error::new(e).context(format!("removing {f} of a failed run")));
                }
                _ => {}
            }
        }
        Ok(())
    };
    let run = || -> Result<std::result::Result<Trajectory, crate::model::Unstable>> {
        let series = series_files
            .iter()
            .map(|f| npy::StreamF64::create(&dir.join(f), &[frames, spec.numerics.cells]))
            .collect::<Result<_>>()?;
        let fields = SNAPSHOT_FILES
            .iter()
            .map(|f| npy::StreamF32::create(&dir.join(f), &[snaps, l, l]))
            .collect::<Result<_>>()?;
        let mut sink = Streams { series, fields, error: None };
        let out = crate::model::run::run_into(spec, progress, &mut sink);
        if let Ok(tr) = out {
            if let Some(e) = sink.error {
                return Err(e);
            }
            sink.series.into_iter().try_for_each(npy::Stream::finish)?;
            sink.fields.into_iter().try_for_each(npy::Stream::finish)?;
            write_times(dir, &tr)?;
            return Ok(Ok(tr));
        }
        Ok(out)
    };
    match run() {
        Ok(Ok(tr)) => Ok(Ok(tr)),
        Ok(Err(u)) => {
            remove_all()?;
            Ok(Err(u))
        }
        Err(e) => {
            remove_all()?;
            Err(e)
        }
    }
}

/// A trajectory read back (the arrays the analyses need).
pub struct TrajView {
    pub frames: usize,
    pub cells: usize,
    pub l: usize,
    pub time: Vec<f64>,
    /// Per-cell series, frames x cells each (a frame is a contiguous row: [`frame`]).
    pub x: Array2<f64>,
    pub y: Array2<f64>,
    pub vx: Array2<f64>,
    pub vy: Array2<f64>,
    pub p_osm: Array2<f64>,
    pub p_int: Array2<f64>,
    pub p_trace: Array2<f64>,
    /// Cell areas; None for trajectories written without them.
    pub area: Option<Array2<f64>>,
    pub summary: RunSummary,
}

/// Frame `f` of a per-cell series (one row of frames x cells).
pub fn frame(a: &Array2<f64>, f: usize) -> &[f64] {
    a.row(f).to_slice().expect("a per-cell series is in standard layout")
}

impl TrajView {
    /// Per-cell pressure (frames x cells) of the chosen field.
    pub fn pressure(&self, field: crate::config::PressureField) -> &Array2<f64> {
        match field {
            crate::config::PressureField::Osm => &self.p_osm,
            crate::config::PressureField::Int => &self.p_int,
            crate::config::PressureField::Trace => &self.p_trace,
        }
    }

    /// Cell speeds |v|, frames x cells.
    pub fn speed(&self) -> Array2<f64> {
        ndarray::Zip::from(&self.vx).and(&self.vy).map_collect(|a, b| a.hypot(*b))
    }

    /// Cell positions of frame `f`.
    pub fn points(&self, f: usize) -> Vec<(f64, f64)> {
        frame(&self.x, f).iter().zip(frame(&self.y, f)).map(|(a, b)| (*a, *b)).collect()
    }
}

pub fn read_trajectory(dir: &Path) -> Result<TrajView> {
    let summary: RunSummary = super::read_json(&dir.join("run.json"))?;
    let time = npy::read(&dir.join("time.npy"))?.data;
    let (frames, cells) = (time.len(), summary.cells);
    let get = |n: &str| -> Result<Array2<f64>> {
        let path = dir.join(format!("{n}.npy"));
        let a = npy::read(&path)?;
        if a.shape != [frames, cells] {
            bail!(
                "error in {}: expected frames x cells = {frames} x {cells}, found shape {:?}",
                path.display(),
                a.shape
            );
        }
        Ok(Array2::from_shape_vec((frames, cells), a.data)?)
    };
    Ok(TrajView {
        frames,
        cells,
        l: summary.box_size,
        time,
        x: get("x")?,
        y: get("y")?,
        vx: get("vx")?,
        vy: get("vy")?,
        p_osm: get("p_osm")?,
        p_int: get("p_int")?,
        p_trace: get("p_trace")?,
        area: Some(get("area")?),
        summary,
    })
}

/// Times of a trajectory's field snapshots.
pub fn read_field_times(dir: &Path) -> Result<Vec<f64>> {
    Ok(npy::read(&dir.join("field_time.npy"))?.data)
}

/// Field snapshots of a trajectory: (times, fields as f64: snapshots x L x L).
pub fn read_fields(dir: &Path, which: &str) -> Result<(Vec<f64>, Array3<f64>)> {
    let t = read_field_times(dir)?;
    let path = dir.join(format!("field_{which}.npy"));
    let a = npy::read(&path).context("reading a field snapshot")?;
    let shape = a.shape.clone();
    let fields = a.into_ndarray().into_dimensionality::<ndarray::Ix3>().ok().filter(|f| f.dim().0 == t.len());
    let fields = fields.ok_or_else(|| {
        anyhow::anyhow!(
            "error in {}: expected {} x L x L field snapshots, found shape {shape:?}",
            path.display(),
            t.len()
        )
    })?;
    Ok((t, fields))
}

impl Stage for Simulate {
    fn id(&self) -> &'static str {
        crate::stages::StageId::Simulate.as_str()
    }
    fn version(&self) -> u32 {
        // 2: the per-row force sum runs in 8 fixed lanes (different rounding)
        // 3: run.json records the spec nested like paper.toml
        // 4: numerics.init (placement) and the per-cell trace-form pressure p_trace
        4
    }
    fn describe(&self) -> &'static str {
        "multi-phase-field simulation: relaxation, then the active run; trajectory + pressure fields"
    }
    fn run(&self, ctx: &RunCtx) -> Result<()> {
        let spec: RunSpec = ctx.params()?;
        let _reserved = check_memory(&spec, ignore_memory())?;
        ctx.progress.message(format!("L={} N={}", spec.numerics.box_size, spec.numerics.cells));
        let tr = simulate_into(ctx.out, &spec, |done, total| {
            ctx.progress.set_length(total);
            ctx.progress.set_position(done);
        })??;
        super::write_json(&ctx.out_file("run.json"), &summarize(&spec, &tr))
    }
}
