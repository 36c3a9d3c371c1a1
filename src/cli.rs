//! Command-line interface (clap derive): the pipeline commands and the standalone analyses.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "episcale",
    version,
    about = "Rebuilds every figure of 'Density-velocity relation is scale-dependent in epithelial monolayers', and runs the same analyses on your data"
)]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Args, Debug, Clone)]
pub struct ConfigArgs {
    /// The parameter file.
    #[arg(long, default_value = "paper.toml")]
    pub config: PathBuf,
    /// Preset (ci, quick, paper, or any [presets.X] of the file); default: the file's default_preset.
    #[arg(long)]
    pub preset: Option<String>,
    /// Override one paper.toml key after the preset, e.g. --set numerics.dt=0.01
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// No progress bars or per-stage lines.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Build targets: panels (fig4b), figures (fig4) or `all`.
    Build {
        #[arg(required = true)]
        targets: Vec<String>,
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Dry run: say what would run and why, run nothing.
        #[arg(short = 'n', long)]
        dry_run: bool,
        /// Rerun every stage the targets need, even if cached.
        #[arg(long)]
        force: bool,
        /// Stages run in parallel (each stage also uses the rayon pool).
        #[arg(long, short, default_value_t = 1)]
        jobs: usize,
        /// Where stages run: `local` (this machine) or `slurm` (job arrays; the cache folder
        /// must be on a file system the compute nodes share).
        #[arg(long, default_value = "local")]
        executor: Executor,
        /// With `--executor slurm`: return after submitting; `episcale status` reports.
        #[arg(long)]
        detach: bool,
    },
    /// Where the last Slurm submission stands.
    Status {
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Run the nodes of one Slurm array task (used by `--executor slurm`).
    ExecNode {
        #[arg(long)]
        cache: PathBuf,
        #[arg(long)]
        plan: String,
        #[arg(long)]
        tasks: PathBuf,
        #[arg(long)]
        index: usize,
    },
    /// Every target, its stages, and whether it is fresh.
    List {
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Per stage of a target: fresh, or why not, field by field.
    Explain {
        target: String,
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Remove cache entries that no target of paper.toml (any preset: panels and studies)
    /// reaches, and work folders of stages no process runs.
    Gc {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Only say what would be removed.
        #[arg(short = 'n', long)]
        dry_run: bool,
        /// Spare entries and work folders younger than this many seconds (a running build
        /// with other --set values may need them); locked ones are always spared.
        #[arg(long, default_value_t = 3600)]
        min_age: u64,
    },
    /// Build the panels behind the paper's claims and print a verdict per claim (reproduced,
    /// contradicted, unresolved, from 95 % intervals over independent stationary runs); writes
    /// verdicts.json beside the figures; exit code 1 on a contradicted claim or an estimator
    /// failure.
    Check {
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(long, short, default_value_t = 1)]
        jobs: usize,
        /// Print the table as Markdown (for the README).
        #[arg(long)]
        markdown: bool,
    },
    /// Run one planned stage from its cache key (for cluster executors).
    ExecStage {
        key: String,
        /// The cache folder.
        #[arg(long, default_value = "data/cache")]
        cache: PathBuf,
    },
    /// Run the simulator alone and write a trajectory folder.
    Simulate(SimulateArgs),
    /// g(r) of points (x, y, optional label or scalar, optional frame) from a CSV.
    Rdf {
        #[arg(long)]
        points: PathBuf,
        #[arg(long = "box")]
        box_size: f64,
        #[arg(long)]
        r_max: f64,
        #[arg(long)]
        dr: f64,
        /// Exclusion radius for the segregation length (same unit as the points).
        #[arg(long, default_value_t = 0.0)]
        r_excl: f64,
        /// Label the top / bottom fraction of `scalar` as high / low.
        #[arg(long, default_value_t = 0.25)]
        quantile: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Radially averaged structure factor of a periodic square field (CSV rows or .npy).
    Sq {
        #[arg(long)]
        field: PathBuf,
        /// Box side in your length unit (default: the grid size, i.e. unit = grid spacing).
        #[arg(long = "box")]
        box_size: Option<f64>,
        /// Wavelengths above this (your unit) count as low q.
        #[arg(long)]
        split: Option<f64>,
        #[arg(long, default_value_t = 2)]
        unresolved_bins: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Fourier-transform traction cytometry: bead displacements -> tractions (Pa).
    Fttc {
        /// x displacements: a 2-D grid (.npy, or CSV with one grid row per line).
        #[arg(long, required_unless_present = "piv")]
        ux: Option<PathBuf>,
        #[arg(long, required_unless_present = "piv")]
        uy: Option<PathBuf>,
        /// Or both from a PIVlab text export ("x y u v" rows, x fastest; px).
        #[arg(long, conflicts_with_all = ["ux", "uy"])]
        piv: Option<PathBuf>,
        /// Grid spacing: in px when --pixel-size is given (displacements in px too), else in m.
        #[arg(long)]
        spacing: f64,
        /// Metres per pixel.
        #[arg(long)]
        pixel_size: Option<f64>,
        /// Young's modulus of the substrate (Pa).
        #[arg(long)]
        young: f64,
        #[arg(long)]
        poisson: f64,
        /// Regularisation as the Fiji FTTC plugin takes it (L = lambda^2, SI units).
        #[arg(long, conflicts_with = "tikhonov")]
        lambda_fiji: Option<f64>,
        /// Tikhonov parameter L directly (SI units).
        #[arg(long)]
        tikhonov: Option<f64>,
        #[arg(long)]
        out: PathBuf,
    },
    /// PIV of one image pair (frames as .tif, .png or .npy): FFT cross-correlation, multi-pass
    /// with window deformation, normalised median test.
    Piv {
        #[arg(long)]
        frame_a: PathBuf,
        #[arg(long)]
        frame_b: PathBuf,
        /// Final interrogation window (px); ignored when --passes is given.
        #[arg(long, default_value_t = 32)]
        window: usize,
        /// Overlap of neighbouring windows (px, at the final window size; the same fraction in
        /// earlier passes).
        #[arg(long, default_value_t = 16)]
        overlap: usize,
        /// Window sizes of the passes, comma-separated (default: 64,32 for --window 32, i.e.
        /// twice the window then the window).
        #[arg(long, value_delimiter = ',')]
        passes: Vec<usize>,
        /// Repeats of the final window size (deformation iterations).
        #[arg(long, default_value_t = 1)]
        final_iterations: usize,
        /// Normalised median test threshold.
        #[arg(long, default_value_t = 3.0)]
        median_threshold: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Bayesian inversion stress microscopy: stress from one traction frame.
    Bism {
        /// x traction: .npy (`file.npy:k` for frame k of a 3-D array), CSV, or `file.mat:var.path{k}`.
        #[arg(long)]
        tx: PathBuf,
        #[arg(long)]
        ty: PathBuf,
        /// Node spacing l (um; the stress comes out in traction unit x um).
        #[arg(long)]
        spacing: f64,
        /// A positive number, `map` (MAP fixed point) or `lcurve`.
        #[arg(long, default_value = "1e-5")]
        lambda: String,
        /// Stress-free edges (sigma . n = 0 on the boundary) in the prior.
        #[arg(long)]
        free_edges: bool,
        #[arg(long)]
        out: PathBuf,
    },
    /// Windowed density-velocity correlation of points (frame, x, y, speed or vx, vy).
    Wincorr {
        #[arg(long)]
        points: PathBuf,
        #[arg(long = "box")]
        box_size: f64,
        /// Window sides, comma-separated; each must divide the box.
        #[arg(long, value_delimiter = ',')]
        d: Vec<f64>,
        #[arg(long, default_value_t = 16)]
        min_windows: usize,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Executor {
    Local,
    Slurm,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// Box side L.
    #[arg(long = "box")]
    pub box_size: Option<usize>,
    /// Number of cells (default: from the packing fraction).
    #[arg(long)]
    pub cells: Option<usize>,
    #[arg(long)]
    pub zeta: Option<f64>,
    #[arg(long)]
    pub dt: Option<f64>,
    /// Passive (zeta = 0) relaxation time before t = 0.
    #[arg(long)]
    pub relax: Option<f64>,
    /// Active run time after t = 0.
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Start even when the memory estimate exceeds the memory this machine has available.
    #[arg(long)]
    pub ignore_memory: bool,
    /// Worker threads (results are identical for any count).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}
