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
    #[command(
        after_help = "Targets: `all` (every paper panel), a figure (fig1 ... fig5), a panel (fig1a, fig4b, ...), \
a drift panel (drift_base, ...) or a study (study-dt, study-margin, ...; never part of `all`). \
`episcale list` prints every target of your paper.toml with its stages and whether it is fresh."
    )]
    Build(BuildArgs),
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
        /// Stages run in parallel (default: one per core).
        #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
        jobs: usize,
        /// Print the table as Markdown (for the README).
        #[arg(long)]
        markdown: bool,
        /// Decide only these claims (comma-separated) and the claims they require; the Holm
        /// family is then that subset. For a numerical control, e.g. `--claims segregation
        /// --set numerics.dt=0.05 --set figures_dir=...`.
        #[arg(long, value_delimiter = ',')]
        claims: Vec<String>,
        /// Compare every claim's estimates (per start and stratified) with those of another
        /// verdicts.json: the difference's 90 % Welch interval against the claim's
        /// `starts_margin` (equivalent when inside it); written to comparison.json.
        #[arg(long, value_name = "VERDICTS_JSON")]
        against: Option<PathBuf>,
    },
    /// Fluid or arrested: two-time MSD, self-overlap Q (a = 0.3 D), tau_alpha and psi_6 of the
    /// cached runs behind some panels (build them first); writes arrest.json and the figure
    /// `arrest` beside the preset's figures
    Arrest {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Panels whose runs to read (one per scenario), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "fig4d,fig5a")]
        panels: Vec<String>,
    },
    /// The decision campaign of paper.toml's [decide]: Stein's two-stage design. Prints the
    /// plan (claims, runs, CPU-hours, what stays open within the budget) before anything runs,
    /// runs stage 1, fixes stage 2 from stage 1's spread (written to decide.json before it
    /// runs), runs it and decides each claim per start; every run is a cached stage (resumable)
    Decide {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Stages run in parallel (default: one per core).
        #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
        jobs: usize,
        /// Wall-clock time on the local machine's cores (4h, 90m, 1800s; a bare number is hours):
        /// claims are served in decide.claims' order while their predicted cost fits.
        #[arg(long, default_value = "4h", value_parser = parse_budget)]
        budget: f64,
        /// Print the plan and run nothing.
        #[arg(long)]
        dry_run: bool,
        /// Where the simulations run.
        #[arg(long, value_enum, default_value_t = Executor::Local)]
        executor: Executor,
    },
    /// The lifetime of the box-scale density modes against the box (paper.toml's
    /// [relaxation]): prints the runs and their price, runs what is missing as cached stages,
    /// fits each run's decay and the exponent of tau ~ L^z; writes relaxation.json and figures
    Relaxation {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Stages run in parallel (default: one per core).
        #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
        jobs: usize,
        /// Print the runs and their price; run nothing.
        #[arg(long)]
        dry_run: bool,
    },
    /// Starts side by side at one box (paper.toml's [bracket]): runs what is missing as cached
    /// stages, then each start's density mode powers S(q, t) against time and when each pair of
    /// bracketing starts agrees; writes bracket.json and one figure per shell
    Bracket {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Stages run in parallel (default: one per core).
        #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
        jobs: usize,
        /// Print the runs and their price; run nothing.
        #[arg(long)]
        dry_run: bool,
        /// Read a built S(q) panel of the preset instead: where in q its two starts agree.
        #[arg(long)]
        panel: Option<String>,
    },
    /// Rewrite the README's generated blocks (`<!-- generated:NAME:PRESET -->` ...
    /// `<!-- /generated -->`: the verdict and calibration tables) from the committed
    /// figures/<preset>/verdicts.json and calibration.json; `--check` only compares, and exits 1
    /// when the README and the JSON disagree.
    Readme {
        /// The Markdown files to rewrite.
        #[arg(long, num_args = 1.., default_values = ["README.md", "docs/METHODS.md", "docs/DATA.md"])]
        path: Vec<PathBuf>,
        /// The folder of the presets' figures.
        #[arg(long, default_value = "figures")]
        figures: PathBuf,
        /// The parameter file (the `presets` block).
        #[arg(long, default_value = "paper.toml")]
        config: PathBuf,
        /// Compare only; change nothing.
        #[arg(long)]
        check: bool,
    },
    /// Write one self-contained HTML page of the reproduction (verdicts first, then every
    /// paper figure with its key numbers, the sweeps, the stage graph and provenance) beside
    /// the preset's figures; builds what it shows.
    Report {
        #[command(flatten)]
        cfg: ConfigArgs,
        /// Stages run in parallel (default: one per core).
        #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
        jobs: usize,
        /// Build nothing: exit 1 when the committed report (its panels' and composites' cache
        /// keys, its screenshot) no longer matches the code and paper.toml.
        #[arg(long)]
        check: bool,
    },
    /// The stage graph of a target (default `all`): `text` (one line per stage with its
    /// inputs), `dot` (Graphviz) or `mermaid`.
    Dag {
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(default_value = "all")]
        target: String,
        #[arg(long, default_value = "text", value_parser = ["text", "dot", "mermaid"])]
        format: String,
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
    Rdf(RdfArgs),
    /// Radially averaged structure factor of a periodic square field (CSV rows or .npy).
    Sq(SqArgs),
    /// Fourier-transform traction cytometry: bead displacements -> tractions (Pa).
    Fttc(FttcArgs),
    /// PIV of one image pair (frames as .tif, .png or .npy): FFT cross-correlation, multi-pass
    /// with window deformation, normalised median test.
    Piv(PivArgs),
    /// Bayesian inversion stress microscopy: stress from one traction frame.
    Bism(BismArgs),
    /// Windowed density-velocity correlation of points (frame, x, y, speed or vx, vy).
    Wincorr(WincorrArgs),
}

// One validation layer for command-line values: clap runs these parsers, so a bad value is
// refused before any work with the flag named ("invalid value 'nan' for '--box <L>': ...").

/// A number for which `ok` holds, else "expected {what}, found {x}".
fn number(s: &str, ok: fn(f64) -> bool, what: &str) -> Result<f64, String> {
    let x: f64 = s.trim().parse().map_err(|_| format!("expected a number, found `{s}`"))?;
    if ok(x) {
        Ok(x)
    } else {
        Err(format!("expected {what}, found {x}"))
    }
}

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    number(s, |x| x.is_finite() && x > 0.0, "a finite number > 0")
}

/// A finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    number(s, |x| x.is_finite() && x >= 0.0, "a finite number >= 0")
}

/// A finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    number(s, f64::is_finite, "a finite number")
}

/// A fraction in (0, 0.5] (a quantile of each tail).
pub fn tail_fraction(s: &str) -> Result<f64, String> {
    number(s, |x| x > 0.0 && x <= 0.5, "a fraction in (0, 0.5]")
}

/// A Poisson ratio in [0, 0.5].
pub fn poisson_ratio(s: &str) -> Result<f64, String> {
    number(s, |x| (0.0..=0.5).contains(&x), "a Poisson ratio in [0, 0.5]")
}

/// Stages run side by side: 1 to 256 (each also uses the thread pool; more would only queue).
pub const MAX_JOBS: usize = 256;

/// The default of `--jobs`: one stage per core. Stages side by side share the threads, so
/// independent simulations run one thread each, which finishes more runs an hour than one
/// run on every thread after another (`make bench`, docs/PERFORMANCE.md); a stage with
/// nothing else to run beside it takes every thread.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, MAX_JOBS)
}
/// A wall-clock budget: `4h`, `90m`, `1800s` or a number of hours.
pub fn parse_budget(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (num, unit) = match t.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => t.split_at(i),
        None => (t, "h"),
    };
    let x: f64 =
        num.trim().parse().map_err(|_| format!("expected a duration such as 4h, 90m or 1800s, found `{s}`"))?;
    let hours = match unit.trim() {
        "h" => x,
        "m" | "min" => x / 60.0,
        "s" => x / 3600.0,
        u => return Err(format!("expected the unit h, m or s, found `{u}` in `{s}`")),
    };
    if !(hours > 0.0) || !hours.is_finite() {
        return Err(format!("expected a positive duration, found `{s}`"));
    }
    Ok(hours)
}

pub fn jobs_count(s: &str) -> Result<usize, String> {
    let n = at_least_one(s)?;
    if n > MAX_JOBS {
        return Err(format!("expected at most {MAX_JOBS} stages side by side, found {n}"));
    }
    Ok(n)
}

/// A whole number >= 1.
pub fn at_least_one(s: &str) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("expected a whole number >= 1, found `{s}`"))?;
    if n >= 1 {
        Ok(n)
    } else {
        Err("expected a whole number >= 1, found 0".into())
    }
}

/// A window size in px: even, >= 8.
pub fn window_px(s: &str) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("expected a window size in px, found `{s}`"))?;
    if n >= 8 && n % 2 == 0 {
        Ok(n)
    } else {
        Err(format!("expected an even window size >= 8 px, found {n}"))
    }
}

/// A simulation box side: 16 to 2^20 lattice units.
pub fn box_side(s: &str) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("expected a whole number of lattice units, found `{s}`"))?;
    if (16..=1 << 20).contains(&n) {
        Ok(n)
    } else {
        Err(format!("expected a box side between 16 and 1048576 lattice units, found {n}"))
    }
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct RdfArgs {
    /// CSV or Parquet (.parquet) with columns x, y and optionally frame, label (+1 high, -1
    /// low, 0 neither) or scalar (labelled by --quantile); positions in [0, box).
    #[arg(long)]
    pub points: PathBuf,
    /// Side of the periodic square box, in the points' unit.
    #[arg(long = "box", value_name = "L", value_parser = positive)]
    pub box_size: f64,
    /// Largest distance (points' unit; less than half the box).
    #[arg(long, value_parser = positive)]
    pub r_max: f64,
    /// Bin width (points' unit).
    #[arg(long, value_parser = positive)]
    pub dr: f64,
    /// Exclusion radius for the segregation length (same unit as the points).
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub r_excl: f64,
    /// Label the top / bottom fraction of `scalar` as high / low.
    #[arg(long, default_value_t = 0.25, value_parser = tail_fraction)]
    pub quantile: f64,
    /// Output CSV: r_lo, r_hi, r_center, counts and g of all / hh / ll / hl pairs.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct SqArgs {
    /// A square periodic field: .npy (2-D) or CSV (one grid row per line, no header).
    #[arg(long)]
    pub field: PathBuf,
    /// Box side in your length unit (default: the grid size, i.e. unit = grid spacing).
    #[arg(long = "box", value_name = "L", value_parser = positive)]
    pub box_size: Option<f64>,
    /// Wavelengths above this (your unit) count as low q (default: box / 8).
    #[arg(long, value_parser = positive)]
    pub split: Option<f64>,
    /// A low-q maximum in the lowest this many q bins is reported as unresolved.
    #[arg(long, default_value_t = 2)]
    pub unresolved_bins: usize,
    /// Output CSV: n (bin), q (rad per unit), S, n_modes.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct FttcArgs {
    /// x displacements: a 2-D grid (.npy, or CSV with one grid row per line).
    #[arg(long, required_unless_present = "piv")]
    pub ux: Option<PathBuf>,
    /// y displacements, the same grid as --ux.
    #[arg(long, required_unless_present = "piv")]
    pub uy: Option<PathBuf>,
    /// Or both from a PIVlab text export ("x y u v" rows, x fastest; px).
    #[arg(long, conflicts_with_all = ["ux", "uy"])]
    pub piv: Option<PathBuf>,
    /// Grid spacing: in px when --pixel-size is given (displacements in px too), else in m.
    #[arg(long, value_parser = positive)]
    pub spacing: f64,
    /// Metres per pixel.
    #[arg(long, value_parser = positive)]
    pub pixel_size: Option<f64>,
    /// Young's modulus of the substrate (Pa).
    #[arg(long, value_parser = positive)]
    pub young: f64,
    /// Poisson ratio of the substrate, in [0, 0.5].
    #[arg(long, value_parser = poisson_ratio)]
    pub poisson: f64,
    /// Regularisation as the Fiji FTTC plugin takes it (L = lambda^2, SI units).
    #[arg(long, conflicts_with = "tikhonov", value_parser = non_negative)]
    pub lambda_fiji: Option<f64>,
    /// Tikhonov parameter L directly (SI units; default 0, no regularisation).
    #[arg(long, value_parser = non_negative)]
    pub tikhonov: Option<f64>,
    /// Output folder: tx.npy, ty.npy (Pa, the input grid).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct PivArgs {
    /// First frame (.tif, .png or .npy; grey levels).
    #[arg(long)]
    pub frame_a: PathBuf,
    /// Second frame, the same size.
    #[arg(long)]
    pub frame_b: PathBuf,
    /// Final interrogation window (px, even, >= 8); ignored when --passes is given.
    #[arg(long, default_value_t = 32, value_parser = window_px)]
    pub window: usize,
    /// Overlap of neighbouring windows (px, at the final window size; the same fraction in
    /// earlier passes).
    #[arg(long, default_value_t = 16)]
    pub overlap: usize,
    /// Window sizes of the passes, comma-separated (default: 64,32 for --window 32, i.e.
    /// twice the window then the window).
    #[arg(long, value_delimiter = ',', value_parser = window_px)]
    pub passes: Vec<usize>,
    /// Repeats of the final window size (deformation iterations).
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    pub final_iterations: usize,
    /// Normalised median test threshold.
    #[arg(long, default_value_t = 3.0, value_parser = positive)]
    pub median_threshold: f64,
    /// Output folder: x, y, u, v, replaced (.npy, rows x cols of window centres).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct BismArgs {
    /// x traction: .npy (`file.npy:k` for frame k of a 3-D array), CSV, or `file.mat:var.path{k}`.
    #[arg(long)]
    pub tx: PathBuf,
    /// y traction, the same grid as --tx.
    #[arg(long)]
    pub ty: PathBuf,
    /// Node spacing l (um; the stress comes out in traction unit x um).
    #[arg(long, value_parser = positive)]
    pub spacing: f64,
    /// A positive number, `map` (MAP fixed point) or `lcurve`.
    #[arg(long, default_value = "1e-5")]
    pub lambda: String,
    /// Stress-free edges (sigma . n = 0 on the boundary) in the prior.
    #[arg(long)]
    pub free_edges: bool,
    /// Output folder: sxx, syy, sxy (.npy, the input grid).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct WincorrArgs {
    /// CSV or Parquet (.parquet) with columns x, y, and speed (or vx and vy), optionally frame;
    /// positions in [0, box).
    #[arg(long)]
    pub points: PathBuf,
    /// Side of the periodic square box, in the points' unit.
    #[arg(long = "box", value_name = "L", value_parser = positive)]
    pub box_size: f64,
    /// Window sides, comma-separated; each must divide the box.
    #[arg(long, value_delimiter = ',', value_parser = positive, required = true)]
    pub d: Vec<f64>,
    /// Fewer (non-empty) windows than this: r(d) is reported as too few windows.
    #[arg(long, default_value_t = 16, value_parser = at_least_one)]
    pub min_windows: usize,
    /// Output CSV: d, r, n_windows.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Executor {
    Local,
    Slurm,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// Box side L (lattice units; default: numerics.box of the preset).
    #[arg(long = "box", value_name = "L", value_parser = box_side)]
    pub box_size: Option<usize>,
    /// Number of cells (default: from the packing fraction).
    #[arg(long, value_parser = at_least_one)]
    pub cells: Option<usize>,
    /// Activity zeta (default: model.zeta; > 0 extensile).
    #[arg(long, value_parser = finite)]
    pub zeta: Option<f64>,
    /// Time step (tau; default: numerics.dt).
    #[arg(long, value_parser = positive)]
    pub dt: Option<f64>,
    /// Passive (zeta = 0) relaxation time before t = 0 (tau).
    #[arg(long, value_parser = non_negative)]
    pub relax: Option<f64>,
    /// Active run time after t = 0 (tau).
    #[arg(long, value_parser = non_negative)]
    pub t_end: Option<f64>,
    /// Start even when the memory estimate exceeds the memory the machine has available.
    #[arg(long)]
    pub ignore_memory: bool,
    /// Worker threads (results are identical for any count).
    #[arg(long, value_parser = at_least_one)]
    pub threads: Option<usize>,
    /// Seed of the placement and the noise.
    #[arg(long)]
    pub seed: u64,
    /// Output folder: per-frame cell arrays (x, y, vx, vy, area, pressures: frames x cells .npy),
    /// time.npy, pressure and owner fields (f32 .npy), run.json, summary.json (written last).
    #[arg(long)]
    pub out: PathBuf,
}

/// The options of `episcale build`, validated by clap (targets given, jobs >= 1, a known
/// executor), handed whole to the build command.
#[derive(clap::Args, Debug, Clone)]
pub struct BuildArgs {
    #[arg(required = true)]
    pub targets: Vec<String>,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    /// Dry run: say what would run and why, run nothing.
    #[arg(short = 'n', long)]
    pub dry_run: bool,
    /// Rerun every stage the targets need, even if cached.
    #[arg(long)]
    pub force: bool,
    /// Stages run in parallel, sharing the threads (default: one per core).
    #[arg(long, short, default_value_t = default_jobs(), value_parser = jobs_count)]
    pub jobs: usize,
    /// Where stages run: `local` (the machine it runs on) or `slurm` (job arrays; the cache folder
    /// must be on a file system the compute nodes share).
    #[arg(long, default_value = "local")]
    pub executor: Executor,
    /// With `--executor slurm`: return after submitting; `episcale status` reports.
    #[arg(long)]
    pub detach: bool,
}

impl BuildArgs {
    /// A local build of `targets` with one job (the command line's defaults).
    pub fn of(targets: &[&str], cfg: &ConfigArgs) -> BuildArgs {
        BuildArgs {
            targets: targets.iter().map(|t| t.to_string()).collect(),
            cfg: cfg.clone(),
            dry_run: false,
            force: false,
            jobs: 1,
            executor: Executor::Local,
            detach: false,
        }
    }
    pub fn jobs(mut self, jobs: usize) -> BuildArgs {
        self.jobs = jobs;
        self
    }
}
