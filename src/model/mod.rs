//! The multi-phase-field model of the paper (Methods, Appendix), as specified in MODEL.md.
//!
//! Each cell n is a phase field phi_n on a square patch (side P = 2 margin + 1) that follows
//! it through the periodic L x L box. Lattice units: dx = 1, time unit tau.
//!
//! Chemical potential of cell n at a node (p = phi_n, a0 = pi R^2, A_n = sum phi_n^2):
//!
//! ```text
//! mu_n = (8 gamma/lambda) p(1-p)(1-2p) - 2 gamma lambda Lap p        (Cahn-Hilliard)
//!      - (4 mu/a0)(1 - A_n/a0) p                                      (area)
//!      + (2 kappa/lambda) p (S2 - p^2)                                (repulsion)
//!      - 2 omega lambda (Lap S1 - Lap p)                              (adhesion)
//! ```
//!
//! with S1 = sum_j phi_j, S2 = sum_j phi_j^2, the 5-point Laplacian and central gradients.
//! We follow the reference code's factors (2 kappa/lambda, A = sum phi^2), not the paper's
//! printed ones (A = int phi, 4 kappa/lambda): the paper's results come from the code.
//!
//! The interaction pressure P_int = sum_j phi_j mu_int_j (mu_int = the last two lines) is
//! evaluated from global sums only, which lets one scatter pass serve the whole step:
//! `P_int = (2 kappa/lambda)(S2^2 - S4) - 2 omega lambda (S1 Lap S1 - T)`,
//! with S4 = sum phi^4 and T = sum phi Lap phi.
//!
//! Force and velocity: `F_n = sum_x [P_int grad phi_n + zeta Q . grad phi_n]` with the global
//! nematic field Q = sum_j phi_j S_j (S_j the traceless shape tensor,
//! `S_xx = -1/2 sum (dx^2 - dy^2)`, `S_xy = -sum dx dy`), i.e.
//! `Fx += P dx + zeta (Qxx dx + Qxy dy)`, `Fy += P dy + zeta (Qxy dx - Qxx dy)`; v_n = F_n / xi.
//!
//! Dynamics: `d_t phi_n = -mu_n - v_n . grad phi_n`, forward Euler. Nothing lags: A_n and S_n
//! are measured on the current fields at the end of each step, and v_n is computed from the
//! current fields before the update.
//!
//! Layout and speed: phi is f32 on a patch padded by one zero node on each side (stencils need
//! no bounds checks); accumulators are f64. A step is three passes: (1) scatter S1, S2, S4, T,
//! Qxx, Qxy into global fields by row bands (each band adds its cells in index order, so the
//! sums are bitwise the same for any thread count); (2) a row-parallel global pass for Lap S1
//! and P_int; (3) a cell-parallel pass that computes mu_n, the force, the Euler update and the
//! new A_n, S_n, centre and extrema of each cell, all within its patch while it sits in cache.
//! Patch rows crossing the periodic seam are split into at most two contiguous segments.
//!
//! Memory order: pass 3 walks the cells by tiles of about 160 nodes a side (then row,
//! column), so that
//! the global rows a thread reads stay in its cache, and every [`RELAYOUT`] steps the patches
//! are copied into fresh memory in that order ([`Simulation::relayout`]), so that the walk
//! streams through memory. Neither changes a bit (no value depends on where it is stored or on
//! the order cells are updated in); the scatter still adds each band's cells in index order.
//!
//! Every pass covers each cell's whole patch.
//!
//! The element-wise loops run in explicit blocks of 8 nodes, the row tails in a block of 4 and
//! single nodes ([`lanes`]); the row sums of pass 3's measurement run with one lane per row over
//! a transposed copy of the patch, made in 4 x 4 SSE blocks (a row's f32 sum is a chain of
//! dependent adds; eight rows' chains run side by side); the global rows under a patch are
//! prefetched a few rows ahead, pass 3 fetches the next cell's patch in its walk, and the scatter
//! the patch two cells ahead in a band's list. The block kernels (`kernels.rs`: the scatter, the
//! update, the measurement) are compiled twice, with 8-node blocks of two SSE2 registers
//! ([`lanes::F8`]) and of one AVX register (`avx::Y8`, chosen at run time where the CPU has
//! it: [`Kernels`]). None of this changes a bit: every node evaluates the same expression in the
//! same order (no fused multiply-add), which a test pins with the hash of a short run for every
//! kernel the CPU has. (An AVX2 build of the `[f32; 8]` blocks alone measured 0.93-1.05x: built for
//! x86-64-v3 they still compile mostly to 4-wide
//! instructions, 47 of the measurement's 443 vector registers named being ymm. `Y8` is an
//! `__m256`.)

pub mod init;
pub mod lanes;
pub mod observe;
pub mod run;

use lanes::{blocks, Lanes, LANES};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Physical parameters (paper Table 1), lattice units.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Physics {
    /// Target cell radius R; a0 = pi R^2.
    pub radius: f64,
    /// Interface width lambda.
    pub lambda: f64,
    /// Interfacial energy gamma.
    pub gamma: f64,
    /// Area-penalty strength mu.
    pub mu: f64,
    /// Steric repulsion kappa.
    pub kappa: f64,
    /// Adhesion omega.
    pub omega: f64,
    /// Extensile activity zeta.
    pub zeta: f64,
    /// Substrate friction xi.
    pub xi: f64,
}

impl Physics {
    /// The paper's Table 1.
    pub fn paper() -> Self {
        Physics { radius: 8.0, lambda: 3.0, gamma: 0.07, mu: 5.0, kappa: 0.3, omega: 1e-3, zeta: 1.2e-2, xi: 1.0 }
    }
    pub fn a0(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius
    }
}

/// One cell: its padded patch and the scalars measured on it.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Global coordinates of the patch's interior node (0, 0), in [0, L).
    pub ox: usize,
    pub oy: usize,
    /// phi on (P+2) x (P+2), row-major (y rows), border nodes always 0.
    pub phi: Vec<f32>,
    /// A_n = sum phi^2.
    pub area: f64,
    /// Shape tensor S_xx, S_xy.
    pub sxx: f64,
    pub sxy: f64,
    /// Centre of mass (global, in [0, L)).
    pub cx: f64,
    pub cy: f64,
    /// Velocity v_n = F_n / xi of the last step.
    pub vx: f64,
    pub vy: f64,
    /// Extremes of phi on the patch.
    pub phi_min: f32,
    pub phi_max: f32,
}

/// What went wrong when a run becomes unstable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "simulation unstable at step {step} (t = {time:.3}): cell {cell} {what} with dt = {dt}; \
     hint: reduce dt (at the paper's parameters the explicit scheme is stable to about dt = 1/3); \
     a cell that loses its area at a smaller dt too is a collapse the model cannot follow (at \
     zeta = 2.4e-2 a cell collapses at dt = 0.2 and at 0.1 alike), not a time-step problem"
)]
pub struct Unstable {
    pub step: u64,
    pub time: f64,
    pub cell: usize,
    pub what: String,
    pub dt: f64,
}

/// Global fields, L x L each: the six sums and what the global pass derives from them.
struct Fields {
    sums: Sums,
    lap_s1: Vec<f32>,
    p_int: Vec<f32>,
}

impl Fields {
    fn new(n: usize) -> Self {
        Fields { sums: Sums::zeros(n), lap_s1: vec![0f32; n], p_int: vec![0f32; n] }
    }
}

/// Rows of the global fields handled by one band of the scatter pass.
const BAND: usize = 16;

/// How many cells ahead in a band's list the scatter asks for a patch (2 and 4 measured alike
/// at L = 2400; 1 was 7 % slower there).
const SCATTER_AHEAD: usize = 2;

/// Steps between two relayouts of the patches in walk order ([`Simulation::relayout`]; cells
/// move a fraction of a node a step, so the walk order changes slowly).
const RELAYOUT: u64 = 100;

/// Cells per piece of pass 3's spatial walk that a thread takes at once.
const WALK_PIECE: usize = 16;

/// A simulation: cells, global fields, and the workspace of a step.
pub struct Simulation {
    pub phys: Physics,
    pub l: usize,
    pub margin: usize,
    pub dt: f64,
    pub cells: Vec<Cell>,
    pub step: u64,
    pub time: f64,
    fields: Fields,
    /// Cells whose patch touches each band, in cell order (rebuilt every step).
    band_cells: Vec<Vec<u32>>,
    /// Update the cells in spatial order (the tile of the patch origin, then row,
    /// column), so that the global rows each thread reads stay in cache as it walks its share,
    /// with the patches laid out in memory in that order ([`Simulation::relayout`]); `false`: in
    /// cell order (the benchmark's baseline). A cell's update reads only the global fields and
    /// its own patch, and the scatter keeps cell order, so both give the same bits.
    pub spatial_order: bool,
    /// The block kernels ([`Kernels::best`] unless set by [`Simulation::set_kernels`]; all give
    /// the same bits).
    kernels: Kernels,
}

/// The six global sums S1, S2, S4, T, Qxx, Qxy (pass 1 scatters them).
#[derive(Clone)]
struct Sums {
    s1: Vec<f32>,
    s2: Vec<f32>,
    s4: Vec<f32>,
    t: Vec<f32>,
    qxx: Vec<f32>,
    qxy: Vec<f32>,
}

impl Sums {
    fn zeros(n: usize) -> Self {
        let z = || vec![0f32; n];
        Sums { s1: z(), s2: z(), s4: z(), t: z(), qxx: z(), qxy: z() }
    }
}

/// The indices of the cells in the order of `key` (ties by index).
fn sorted_by<K: Ord>(cells: &[Cell], key: impl Fn(&Cell) -> K) -> Vec<usize> {
    let mut order: Vec<(K, usize)> = cells.iter().enumerate().map(|(i, c)| (key(c), i)).collect();
    order.sort_unstable();
    order.into_iter().map(|(_, i)| i).collect()
}

/// The cells in the order of `key` (ties by index), each borrowed once.
fn walk_by<K: Ord>(cells: &mut [Cell], key: impl Fn(&Cell) -> K) -> Vec<&mut Cell> {
    let order = sorted_by(cells, key);
    let mut slots: Vec<Option<&mut Cell>> = cells.iter_mut().map(Some).collect();
    order.iter().map(|&i| slots[i].take().expect("each cell once")).collect()
}

/// Call `f(i, cell)` for the cells of a piece of a walk in order, asking the cache for the next
/// cell's patch while one is worked on (a hint: no value depends on it).
fn walk_piece(piece: &mut [&mut Cell], mut f: impl FnMut(usize, &mut Cell)) {
    for i in 0..piece.len() {
        if let Some(next) = piece.get(i + 1) {
            prefetch(&next.phi);
        }
        f(i, &mut *piece[i]);
    }
}

/// The margin (nodes) a tile keeps beyond a patch on each side: tiles are at least
/// `p - 1 + 2 TILE_SLACK` wide (part of the walk order, hence of the patches' layout).
const TILE_SLACK: usize = 2;

/// The side the walk's tiles aim at (wider than a patch, so that a tile's rows of the global
/// fields stay in cache).
const TILE_TARGET: usize = 160;

/// The walk's tiles along one axis of the box: their starts (and L at the end) and the
/// tile of every coordinate. An even number of tiles, each at least `p - 1 + 2 TILE_SLACK`
/// wide, so that tiles two apart (the same phase) write disjoint rows (or columns): tile k
/// writes patch rows from `start_k - TILE_SLACK` to `start_{k+1} - 1 + TILE_SLACK + p - 1`,
/// tile k + 2 from `start_{k+2} - TILE_SLACK`. One tile where the box is too small for two.
fn tiling(l: usize, p: usize) -> (Vec<usize>, Vec<u32>) {
    let min = p - 1 + 2 * TILE_SLACK;
    // about TILE_TARGET a side, but at least four a side where they fit (four tiles a phase)
    let mut n = (l / TILE_TARGET).max(4).min(l / min);
    n -= n % 2;
    let n = n.max(1);
    let starts: Vec<usize> = (0..=n).map(|k| k * l / n).collect();
    let mut of = vec![0u32; l];
    for k in 0..n {
        of[starts[k]..starts[k + 1]].fill(k as u32);
    }
    (starts, of)
}

/// The tile of a cell's patch origin, numbered phase-major (phase = tile row
/// parity x 2 + tile column parity), then by tile row and column; `of` and `nt` from [`tiling`].
fn tile_of(of: &[u32], nt: usize, c: &Cell) -> usize {
    let (ti, tj) = (of[c.oy] as usize, of[c.ox] as usize);
    ((ti % 2) * 2 + tj % 2) * nt * nt + ti * nt + tj
}

/// The key of pass 3's walk and of the patches' layout: (tile, row, column of
/// the patch origin); ties go by cell index.
fn walk_key(of: &[u32], nt: usize, c: &Cell) -> (usize, usize, usize) {
    (tile_of(of, nt, c), c.oy, c.ox)
}

/// The kernels that run in blocks of 8 nodes, compiled for SSE2 (any x86-64; plain arrays
/// elsewhere) and for AVX (chosen at run time where the CPU has it). Both evaluate the same
/// expressions in the same order, so they give the same bits (the pinned-bits test runs both).
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Kernels {
    /// [`lanes::F8`]: two SSE2 registers a block.
    Portable,
    /// One AVX register a block, with the proof that this CPU has AVX.
    #[cfg(target_arch = "x86_64")]
    Avx(avx::Avx),
}

impl std::fmt::Debug for Kernels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kernels::Portable => "Portable",
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx(_) => "Avx",
        })
    }
}

impl Kernels {
    /// The kernels this CPU can run, the portable ones first.
    pub fn available() -> Vec<Kernels> {
        let mut v = vec![Kernels::Portable];
        #[cfg(target_arch = "x86_64")]
        if let Some(proof) = avx::Avx::detect() {
            v.push(Kernels::Avx(proof));
        }
        v
    }

    /// The fastest kernels this CPU can run.
    pub fn best() -> Kernels {
        *Kernels::available().last().expect("the portable kernels run anywhere")
    }
}

/// The block kernels with `W8` = [`lanes::F8`].
mod portable {
    use super::lanes::F8 as W8;
    use super::*;
    include!("kernels.rs");
}

/// The block kernels with `W8` = one AVX register, entered with a proof that the CPU has AVX.
#[cfg(target_arch = "x86_64")]
pub mod avx;

/// The column segments of a patch row: (local start, global start, length), at most two.
#[inline(always)]
fn segments(o: usize, p: usize, l: usize) -> [(usize, usize, usize); 2] {
    let first = (l - o).min(p);
    [(0, o, first), (first, 0, p - first)]
}

/// One band of the global sums: rows row0 .. row0 + rows of S1, S2, S4, T, Qxx, Qxy.
struct Band<'a> {
    row0: usize,
    s1: &'a mut [f32],
    s2: &'a mut [f32],
    s4: &'a mut [f32],
    t: &'a mut [f32],
    qxx: &'a mut [f32],
    qxy: &'a mut [f32],
}

impl Simulation {
    pub fn patch(&self) -> usize {
        2 * self.margin + 1
    }

    /// A simulation from cells already placed (see [`init`]); measures each cell.
    pub fn new(phys: Physics, l: usize, margin: usize, dt: f64, cells: Vec<Cell>) -> Self {
        let nb = l.div_ceil(BAND);
        let mut s = Simulation {
            phys,
            l,
            margin,
            dt,
            cells,
            step: 0,
            time: 0.0,
            fields: Fields::new(l * l),
            band_cells: vec![Vec::new(); nb],
            spatial_order: true,
            kernels: Kernels::best(),
        };
        let (p, l) = (s.patch(), s.l);
        let mut ms = MeasureScratch::new(p);
        for c in &mut s.cells {
            // the same bits whatever the kernels
            portable::measure(c, &mut ms, p, l);
        }
        s
    }

    fn build_bands(&mut self) {
        let p = self.patch();
        let nb = self.band_cells.len();
        for b in &mut self.band_cells {
            b.clear();
        }
        for (n, c) in self.cells.iter().enumerate() {
            // the bands that the patch rows oy .. oy + p (mod L) touch, each once
            let mut last = usize::MAX;
            let mut first = usize::MAX;
            for r in 0..p {
                let b = ((c.oy + r) % self.l) / BAND;
                if b != last && b != first {
                    self.band_cells[b].push(n as u32);
                    if first == usize::MAX {
                        first = b;
                    }
                    last = b;
                }
            }
        }
        debug_assert!(self.band_cells.len() == nb);
    }

    /// Run the block kernels `k` (every choice gives the same bits).
    ///
    /// # Panics
    /// If this CPU cannot run `k` (it is not in [`Kernels::available`]).
    pub fn set_kernels(&mut self, k: Kernels) {
        assert!(Kernels::available().contains(&k), "this CPU cannot run the {k:?} kernels");
        self.kernels = k;
    }

    /// Pass 1: global sums S1, S2, S4, T = sum phi Lap phi, Qxx, Qxy.
    fn scatter(&mut self) {
        self.build_bands();
        let (l, p) = (self.l, self.patch());
        let cells = &self.cells;
        let kernels = self.kernels;
        let f = &mut self.fields;
        let chunk = BAND * l;
        f.sums
            .s1
            .par_chunks_mut(chunk)
            .zip(f.sums.s2.par_chunks_mut(chunk))
            .zip(f.sums.s4.par_chunks_mut(chunk))
            .zip(f.sums.t.par_chunks_mut(chunk))
            .zip(f.sums.qxx.par_chunks_mut(chunk))
            .zip(f.sums.qxy.par_chunks_mut(chunk))
            .zip(self.band_cells.par_iter())
            .enumerate()
            .for_each(|(b, ((((((s1, s2), s4), t), qxx), qxy), list))| {
                let band = Band { row0: b * BAND, s1, s2, s4, t, qxx, qxy };
                match kernels {
                    Kernels::Portable => portable::scatter_band(band, list, cells, p, l),
                    #[cfg(target_arch = "x86_64")]
                    Kernels::Avx(proof) => avx::scatter_band(proof, band, list, cells, p, l),
                }
            });
    }

    /// Pass 2: Lap S1 and P_int on every node.
    fn global_pass(&mut self) {
        let l = self.l;
        let ph = &self.phys;
        let (c_rep, c_adh) = ((2.0 * ph.kappa / ph.lambda) as f32, (2.0 * ph.omega * ph.lambda) as f32);
        let f = &mut self.fields;
        let (s1, s2, s4, t) = (&f.sums.s1, &f.sums.s2, &f.sums.s4, &f.sums.t);
        f.lap_s1.par_chunks_mut(l).zip(f.p_int.par_chunks_mut(l)).enumerate().for_each(|(y, (lap, pint))| {
            let up = ((y + l - 1) % l) * l;
            let dn = ((y + 1) % l) * l;
            let me = y * l;
            for x in 0..l {
                let xl = if x == 0 { l - 1 } else { x - 1 };
                let xr = if x + 1 == l { 0 } else { x + 1 };
                let c = s1[me + x];
                let lp = s1[me + xl] + s1[me + xr] + s1[up + x] + s1[dn + x] - 4.0 * c;
                lap[x] = lp;
                let q2 = s2[me + x];
                pint[x] = c_rep * (q2 * q2 - s4[me + x]) - c_adh * (c * lp - t[me + x]);
            }
        });
    }

    /// Advance one forward-Euler step with activity `zeta`.
    pub fn step_with(&mut self, zeta: f64) -> Result<(), Unstable> {
        self.step_timed(zeta).map(|_| ())
    }

    /// One step, returning the wall seconds of its passes: [scatter, global, cell update,
    /// stability check] (the profile the benchmark prints).
    pub fn step_timed(&mut self, zeta: f64) -> Result<[f64; 4], Unstable> {
        self.step_inner(zeta, |_| ()).map(|(t, _)| t)
    }

    /// One step, `observe` handed the state it starts from between the global pass and the
    /// cell update (its time counted in neither).
    fn step_inner<T>(&mut self, zeta: f64, observe: impl FnOnce(Fresh<'_>) -> T) -> Result<([f64; 4], T), Unstable> {
        let t0 = std::time::Instant::now();
        self.scatter();
        let t1 = std::time::Instant::now();
        self.global_pass();
        let t2 = std::time::Instant::now();
        let seen = observe(Fresh(self));
        let t2u = std::time::Instant::now();
        // counted in the cell update's time, which it serves
        if self.step % RELAYOUT == 0 {
            self.relayout();
        }
        let (l, p) = (self.l, self.patch());
        let ph = self.phys;
        let dt = self.dt;
        let f = &self.fields;
        let a0 = ph.a0();
        let k = Coeffs {
            ch: (8.0 * ph.gamma / ph.lambda) as f32,
            lap: (2.0 * ph.gamma * ph.lambda) as f32,
            rep: (2.0 * ph.kappa / ph.lambda) as f32,
            adh: (2.0 * ph.omega * ph.lambda) as f32,
            zeta: zeta as f32,
        };
        let kernels = self.kernels;
        let step = Pass3 { f, k: &k, xi: ph.xi, dt, p, l };
        let update = |c: &mut Cell| {
            SCRATCH.with(|cell| {
                let mut sc = cell.borrow_mut();
                if sc.as_ref().is_none_or(|x| x.dphi.len() != p * p) {
                    *sc = Some(Scratch::new(p));
                }
                let sc = sc.as_mut().unwrap();
                let area = (4.0 * ph.mu / a0) * (1.0 - c.area / a0);
                match kernels {
                    Kernels::Portable => portable::cell_step(c, sc, &step, area),
                    #[cfg(target_arch = "x86_64")]
                    Kernels::Avx(proof) => avx::cell_step(proof, c, sc, &step, area),
                }
            })
        };
        if self.spatial_order {
            // cells by (tile of the patch origin, row, column, index): rayon hands each thread
            // contiguous pieces of this order, i.e. neighbouring patches (a tile's rows of the
            // global fields, 160 nodes wide, stay in cache; a band of rows 2400 wide would not)
            let (starts, of) = tiling(l, p);
            let nt = starts.len() - 1;
            let mut walk = walk_by(&mut self.cells, |c| walk_key(&of, nt, c));
            walk.par_chunks_mut(WALK_PIECE).for_each(|piece| walk_piece(piece, |_, c| update(c)));
        } else {
            self.cells.par_iter_mut().for_each(update);
        }
        let t3 = std::time::Instant::now();
        self.step += 1;
        self.time += dt;
        self.check_stability()?;
        let t4 = std::time::Instant::now();
        Ok((
            [(t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), (t3 - t2u).as_secs_f64(), (t4 - t3).as_secs_f64()],
            seen,
        ))
    }

    /// Lay the cells' patches out in memory in the order pass 3 walks them (fresh allocations,
    /// one after another, made before the old ones are freed: the system allocator then hands
    /// them out consecutively), so that the walk streams through memory instead of jumping
    /// across it. At L = 2400 the patches take 150 MB, far beyond the caches, and a jump costs a
    /// miss on every line of a patch. Only where the numbers live changes, not one bit of them;
    /// it copies every patch once every [`RELAYOUT`] steps.
    ///
    /// The step calls it every [`RELAYOUT`] steps; the benchmark also calls it when it switches
    /// the walk. A walk in cell order (`spatial_order` off) keeps the layout it has.
    pub fn relayout(&mut self) {
        if !self.spatial_order {
            return;
        }
        let (starts, of) = tiling(self.l, self.patch());
        let nt = starts.len() - 1;
        let order = sorted_by(&self.cells, |c| walk_key(&of, nt, c));
        let fresh: Vec<Vec<f32>> = order.iter().map(|&i| self.cells[i].phi.clone()).collect();
        for (i, phi) in order.into_iter().zip(fresh) {
            self.cells[i].phi = phi;
        }
    }

    fn check_stability(&self) -> Result<(), Unstable> {
        let a0 = self.phys.a0();
        for (n, c) in self.cells.iter().enumerate() {
            let bad = if !(c.phi_min.is_finite() && c.phi_max.is_finite() && c.area.is_finite()) {
                Some("has a non-finite phi (NaN or inf)".to_string())
            } else if c.phi_max > 1.5 || c.phi_min < -0.5 {
                Some(format!("has phi in [{:.3}, {:.3}], outside [-0.5, 1.5]", c.phi_min, c.phi_max))
            } else if c.area < 0.1 * a0 {
                Some(format!("lost most of its area (A/a0 = {:.3})", c.area / a0))
            } else {
                None
            };
            if let Some(what) = bad {
                return Err(Unstable { step: self.step, time: self.time, cell: n, what, dt: self.dt });
            }
        }
        Ok(())
    }

    /// The interaction pressure field P_int of the current state (recomputed).
    pub fn interaction_pressure(&mut self) -> Vec<f32> {
        self.scatter();
        self.global_pass();
        self.fields.p_int.clone()
    }

    /// Global S1 = sum_j phi_j of the current state.
    pub fn s1_field(&mut self) -> Vec<f32> {
        self.scatter();
        self.fields.sums.s1.clone()
    }

    /// The total free energy (forward-difference gradients, so that its variation is exactly
    /// the 5-point Laplacian of the chemical potential).
    pub fn free_energy(&mut self) -> f64 {
        self.scatter();
        let (l, p) = (self.l, self.patch());
        let w = p + 2;
        let ph = self.phys;
        let a0 = ph.a0();
        let mut e = 0.0f64;
        for c in &self.cells {
            // the padded patch holds the whole cell; its last row and column are zero, so
            // forward differences from nodes 0..w-1 cover every non-zero difference
            let mut ec = 0.0f64;
            for r in 0..w - 1 {
                for q in 0..w - 1 {
                    let i = r * w + q;
                    let x = c.phi[i] as f64;
                    let gx = c.phi[i + 1] as f64 - x;
                    let gy = c.phi[i + w] as f64 - x;
                    let g2 = gx * gx + gy * gy;
                    ec += ph.gamma * (4.0 * x * x * (1.0 - x) * (1.0 - x) / ph.lambda + ph.lambda * g2)
                        - ph.omega * ph.lambda * g2;
                }
            }
            e += ec + ph.mu * (1.0 - c.area / a0).powi(2);
        }
        let f = &self.fields;
        for y in 0..l {
            for x in 0..l {
                let g = y * l + x;
                let s = f.sums.s1[g] as f64;
                let gx = f.sums.s1[y * l + (x + 1) % l] as f64 - s;
                let gy = f.sums.s1[((y + 1) % l) * l + x] as f64 - s;
                let s2 = f.sums.s2[g] as f64;
                e += ph.kappa / (2.0 * ph.lambda) * (s2 * s2 - f.sums.s4[g] as f64)
                    + ph.omega * ph.lambda * (gx * gx + gy * gy);
            }
        }
        e
    }

    /// Add `K` per-node contributions of every cell into `K` global fields, by row bands (each
    /// band adds its cells in index order: bitwise the same for any thread count). The band
    /// lists must be those of the current cells (a [`Fresh`] state's). `row(cell, i0, g0, out)`
    /// adds term `k` of the node `j` places right of padded patch index `i0` and global index
    /// `g0` to `out[k][j]`: one patch row's segment, contiguous in both, so that `row` can be a
    /// plain loop over slices.
    fn scatter_rows<const K: usize>(&self, row: impl Fn(&Cell, usize, usize, [&mut [f32]; K]) + Sync) -> [Vec<f32>; K] {
        let (l, p) = (self.l, self.patch());
        let w = p + 2;
        // band by band, the band's rows of each field one after another, so that one chunk
        // holds all K fields of a band
        let mut out = vec![0f32; K * l * l];
        let cells = &self.cells;
        out.par_chunks_mut(K * BAND * l).zip(self.band_cells.par_iter()).enumerate().for_each(|(b, (band, list))| {
            let row0 = b * BAND;
            let size = band.len() / K;
            let mut parts = band.chunks_exact_mut(size);
            let mut fields: [&mut [f32]; K] = std::array::from_fn(|_| parts.next().expect("K parts"));
            for &n in list {
                let c = &cells[n as usize];
                for r in 0..p {
                    let gr = (c.oy + r) % l;
                    if gr < row0 || gr >= row0 + size / l {
                        continue;
                    }
                    for (c0, g0, len) in segments(c.ox, p, l) {
                        let at = gr * l + g0 - row0 * l;
                        let g = gr * l + g0;
                        row(c, (r + 1) * w + 1 + c0, g, fields.each_mut().map(|f| &mut f[at..at + len]));
                    }
                }
            }
        });
        std::array::from_fn(|k| {
            out.chunks(K * BAND * l)
                .flat_map(|band| band.chunks_exact(band.len() / K).nth(k).expect("K parts"))
                .copied()
                .collect()
        })
    }

    /// The current state with its global fields (S1, S2, Lap S1, P_int) and band lists
    /// scattered afresh.
    pub fn fresh(&mut self) -> Fresh<'_> {
        self.scatter();
        self.global_pass();
        Fresh(self)
    }

    /// One step that first hands `observe` the state it starts from, with the global fields
    /// the step scatters anyway: a frame taken so costs no scatter of its own, and is the
    /// frame [`Simulation::fresh`] would give after the previous step, to the bit.
    pub fn step_observed<T>(&mut self, zeta: f64, observe: impl FnOnce(Fresh<'_>) -> T) -> Result<T, Unstable> {
        self.step_inner(zeta, observe).map(|(_, t)| t)
    }
}

/// A state whose global fields and band lists are those of its cells: made only by
/// [`Simulation::fresh`] and inside [`Simulation::step_observed`], and it borrows the
/// simulation, so no cell can change while it lives.
#[derive(Clone, Copy)]
pub struct Fresh<'a>(&'a Simulation);

impl<'a> Fresh<'a> {
    pub fn sim(&self) -> &'a Simulation {
        self.0
    }

    /// (S1, S2, Lap S1, P_int).
    pub(crate) fn fields(&self) -> (&'a [f32], &'a [f32], &'a [f32], &'a [f32]) {
        let f = &self.0.fields;
        (&f.sums.s1, &f.sums.s2, &f.lap_s1, &f.p_int)
    }
}

/// What the pressure row kernel (`kernels.rs`, `pressure_row`) needs of one cell: the
/// physics, a0 and the cell's area term 1 - A/a0.
pub(crate) struct RowCoefs {
    pub(crate) phys: Physics,
    pub(crate) a0: f64,
    pub(crate) area: f64,
}

/// What pass 3 needs besides the cell: the global fields, the coefficients, the friction, the
/// step, the patch side and the box side.
#[derive(Clone, Copy)]
struct Pass3<'a> {
    f: &'a Fields,
    k: &'a Coeffs,
    xi: f64,
    dt: f64,
    p: usize,
    l: usize,
}

struct Coeffs {
    ch: f32,
    lap: f32,
    rep: f32,
    adh: f32,
    zeta: f32,
}

/// Sum in 8 fixed lanes, combined in order: deterministic, and vectorisable.
#[inline(always)]
fn lane_sum(v: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let mut ch = v.chunks_exact(8);
    for c in &mut ch {
        for i in 0..8 {
            acc[i] += c[i];
        }
    }
    for (i, x) in ch.remainder().iter().enumerate() {
        acc[i] += x;
    }
    combine_lanes(acc)
}

/// The 8 lanes' sums of [`lane_sum`] combined, in its order.
#[inline(always)]
fn combine_lanes(acc: [f32; 8]) -> f32 {
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
}

thread_local! {
    /// Each worker thread's pass-3 workspace, allocated on its first step (or when the patch
    /// size changes) and reused by every later step.
    static SCRATCH: std::cell::RefCell<Option<Scratch>> = const { std::cell::RefCell::new(None) };
}

/// Per-thread workspace of pass 3 (allocated once per thread, never in a step).
struct Scratch {
    measure: MeasureScratch,
    dphi: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    fx: Vec<f32>,
    fy: Vec<f32>,
}

impl Scratch {
    fn new(p: usize) -> Self {
        let z = || vec![0.0; p * p];
        Scratch { measure: MeasureScratch::new(p), dphi: z(), gx: z(), gy: z(), fx: z(), fy: z() }
    }
}

/// Rows of a patch whose global fields pass 3 asks the cache for ahead of use.
const PREFETCH: usize = 3;

/// Hint the cache to fetch the five global fields pass 3 reads under a patch row (global row
/// `gr`, column segments `segs`).
#[inline(always)]
fn prefetch_rows(f: &Fields, gr: usize, segs: &[(usize, usize, usize); 2], l: usize) {
    for &(_, g0, len) in segs {
        for a in [&f.sums.s2, &f.lap_s1, &f.p_int, &f.sums.qxx, &f.sums.qxy] {
            prefetch(&a[gr * l + g0..gr * l + g0 + len]);
        }
    }
}

/// Hint the cache to fetch `s` (one hint per 64-byte line; a hint never faults and changes no
/// value). A no-op off x86-64.
#[inline(always)]
fn prefetch(s: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let at = s.as_ptr();
        let mut k = 0;
        while k < s.len() {
            // SAFETY: the address lies inside `s`, and a prefetch reads nothing into the program
            unsafe { _mm_prefetch::<_MM_HINT_T0>(at.add(k).cast()) };
            k += 16;
        }
        if let Some(last) = s.last() {
            // the last line, where the slice does not start on a line boundary
            // SAFETY: as above
            unsafe { _mm_prefetch::<_MM_HINT_T0>((last as *const f32).cast()) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = s;
}

/// The inputs of one patch row segment in pass 3: phi and its four neighbours, then the global
/// S2, Lap S1, P_int, Qxx, Qxy under it.
struct NodeIn<'a> {
    ph: &'a [f32],
    left: &'a [f32],
    right: &'a [f32],
    up: &'a [f32],
    down: &'a [f32],
    s2: &'a [f32],
    ls1: &'a [f32],
    pi: &'a [f32],
    qx: &'a [f32],
    qy: &'a [f32],
}

/// Pass 3 at the node(s) `q ..` of a segment: [-mu, grad_x phi, grad_y phi, force density x,
/// y].
#[inline(always)]
fn node_update<T: Lanes>(n: &NodeIn, q: usize, k: &Coeffs, area: f32) -> [T; 5] {
    let s = T::splat;
    let x = T::load(n.ph, q);
    let (left, right, up, down) = (T::load(n.left, q), T::load(n.right, q), T::load(n.up, q), T::load(n.down, q));
    let lap = left + right + up + down - s(4.0) * x;
    let gx = s(0.5) * (right - left);
    let gy = s(0.5) * (down - up);
    let mu = s(k.ch) * x * (s(1.0) - x) * (s(1.0) - s(2.0) * x) - s(k.lap) * lap - s(area) * x
        + s(k.rep) * x * (T::load(n.s2, q) - x * x)
        - s(k.adh) * (T::load(n.ls1, q) - lap);
    let (pi, qx, qy) = (T::load(n.pi, q), T::load(n.qx, q), T::load(n.qy, q));
    let zeta = s(k.zeta);
    [-mu, gx, gy, pi * gx + zeta * (qx * gx + qy * gy), pi * gy + zeta * (qy * gx - qx * gy)]
}

/// `t[q w + r] = src[r w + q]` for `r` in `rows`, `q` in `cols` (both within `0 .. w`): a copy,
/// so no bit changes. Blocks of 4 x 4 go through SSE registers (four loads, eight shuffles,
/// four stores); the remaining rows and columns node by node.
#[inline]
fn transpose(src: &[f32], t: &mut [f32], w: usize, rows: std::ops::Range<usize>, cols: std::ops::Range<usize>) {
    assert!(rows.end <= w && cols.end <= w && src.len() >= w * w && t.len() >= w * w);
    // the rows and columns the 4 x 4 blocks cover (none off x86-64)
    #[cfg(target_arch = "x86_64")]
    let (r4, q4) = (rows.start + (rows.len() / 4) * 4, cols.start + (cols.len() / 4) * 4);
    #[cfg(not(target_arch = "x86_64"))]
    let (r4, q4) = (rows.start, cols.start);
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            _mm_loadu_ps, _mm_movehl_ps, _mm_movelh_ps, _mm_storeu_ps, _mm_unpackhi_ps, _mm_unpacklo_ps,
        };
        let (s, d) = (src.as_ptr(), t.as_mut_ptr());
        for r in (rows.start..r4).step_by(4) {
            for q in (cols.start..q4).step_by(4) {
                // SAFETY: r + 3 < w and q + 3 < w (asserted ranges), so every address lies in the
                // w x w arrays; SSE is part of x86-64
                unsafe {
                    let a = _mm_loadu_ps(s.add(r * w + q));
                    let b = _mm_loadu_ps(s.add((r + 1) * w + q));
                    let c = _mm_loadu_ps(s.add((r + 2) * w + q));
                    let e = _mm_loadu_ps(s.add((r + 3) * w + q));
                    let (ab_lo, ab_hi) = (_mm_unpacklo_ps(a, b), _mm_unpackhi_ps(a, b));
                    let (ce_lo, ce_hi) = (_mm_unpacklo_ps(c, e), _mm_unpackhi_ps(c, e));
                    _mm_storeu_ps(d.add(q * w + r), _mm_movelh_ps(ab_lo, ce_lo));
                    _mm_storeu_ps(d.add((q + 1) * w + r), _mm_movehl_ps(ce_lo, ab_lo));
                    _mm_storeu_ps(d.add((q + 2) * w + r), _mm_movelh_ps(ab_hi, ce_hi));
                    _mm_storeu_ps(d.add((q + 3) * w + r), _mm_movehl_ps(ce_hi, ab_hi));
                }
            }
        }
    }
    // node by node what the blocks leave: the columns right of them, then the rows below
    let mut nodes = |rr: std::ops::Range<usize>, qq: std::ops::Range<usize>| {
        for r in rr {
            for q in qq.clone() {
                t[q * w + r] = src[r * w + q];
            }
        }
    };
    nodes(rows.start..r4, q4..cols.end);
    nodes(r4..rows.end, cols);
}

/// The f32 sums of the patch rows `r0 ..` (one row per lane) over the transposed patch `t`:
/// sum phi^2, sum -(gx^2 - gy^2)/2, sum -gx gy, sum phi, sum phi (q - 1), written to `rows` at
/// the rows' (0-based) places; returns the extremes of phi on those rows.
#[inline(always)]
fn row_sums<T: Lanes>(
    t: &[f32],
    rows: &mut [Vec<f32>; 5],
    w: usize,
    cols: std::ops::Range<usize>,
    r0: usize,
) -> (f32, f32) {
    let s = T::splat;
    let z = s(0.0);
    let (mut ra, mut rsxx, mut rsxy, mut rm, mut rmx) = (z, z, z, z, z);
    let (mut lo, mut hi) = (s(f32::INFINITY), s(f32::NEG_INFINITY));
    for q in cols {
        let col = q * w + r0;
        let x = T::load(t, col);
        let gx = s(0.5) * (T::load(t, col + w) - T::load(t, col - w));
        let gy = s(0.5) * (T::load(t, col + 1) - T::load(t, col - 1));
        ra = ra + x * x;
        rsxx = rsxx + s(-0.5) * (gx * gx - gy * gy);
        rsxy = rsxy + -gx * gy;
        rm = rm + x;
        rmx = rmx + x * s((q - 1) as f32);
        lo = lo.min(x);
        hi = hi.max(x);
    }
    for (out, v) in rows.iter_mut().zip([ra, rsxx, rsxy, rm, rmx]) {
        v.store(out, r0 - 1);
    }
    (lo.min_lane(), hi.max_lane())
}

/// The workspace of [`measure`]: the transposed padded patch (its border stays zero) and the
/// five row sums.
struct MeasureScratch {
    t: Vec<f32>,
    rows: [Vec<f32>; 5],
}

impl MeasureScratch {
    fn new(p: usize) -> Self {
        MeasureScratch { t: vec![0.0; (p + 2) * (p + 2)], rows: std::array::from_fn(|_| vec![0.0; p]) }
    }
}

/// Move the patch by whole nodes when the centre has drifted one node or more from its middle.
fn recentre(c: &mut Cell, p: usize, l: usize) {
    let m = (p / 2) as f64;
    let lf = l as f64;
    // local centre, undoing the periodic wrap of (cx - ox)
    let lx = (c.cx - c.ox as f64).rem_euclid(lf);
    let ly = (c.cy - c.oy as f64).rem_euclid(lf);
    let sx = (lx - m).round() as i64;
    let sy = (ly - m).round() as i64;
    if sx == 0 && sy == 0 {
        return;
    }
    let w = p + 2;
    let (pi, sx_, sy_) = (p as i64, sx, sy);
    // in place: walk rows and columns in the direction that never reads an overwritten node
    let r_iter = |k: i64| if sy_ > 0 { 1 + k } else { pi - k };
    let q_iter = |k: i64| if sx_ > 0 { 1 + k } else { pi - k };
    for kr in 0..pi {
        let r = r_iter(kr);
        let sr = r + sy_;
        for kq in 0..pi {
            let q = q_iter(kq);
            let sq = q + sx_;
            let v = if (1..=pi).contains(&sr) && (1..=pi).contains(&sq) {
                c.phi[sr as usize * w + sq as usize]
            } else {
                0.0
            };
            c.phi[r as usize * w + q as usize] = v;
        }
    }
    c.ox = (c.ox as i64 + sx).rem_euclid(l as i64) as usize;
    c.oy = (c.oy as i64 + sy).rem_euclid(l as i64) as usize;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_transpose_is_the_nodewise_one() {
        let w = 31;
        let src: Vec<f32> = (0..w * w).map(|i| i as f32 * 0.5 - 7.0).collect();
        for (rows, cols) in [(1..30, 1..30), (0..31, 0..31), (3..10, 5..22), (2..5, 1..30), (4..4, 2..9)] {
            let (mut t, mut e) = (vec![-1.0f32; w * w], vec![-1.0f32; w * w]);
            transpose(&src, &mut t, w, rows.clone(), cols.clone());
            for r in rows.clone() {
                for q in cols.clone() {
                    e[q * w + r] = src[r * w + q];
                }
            }
            assert_eq!(t, e, "rows {rows:?}, cols {cols:?}");
        }
    }

    #[test]
    fn tiles_are_even_and_wide_enough_or_one() {
        for (l, p) in [(96, 25), (160, 25), (400, 29), (2400, 29), (50, 37), (64, 29)] {
            let (starts, of) = tiling(l, p);
            let n = starts.len() - 1;
            assert!(n == 1 || n % 2 == 0, "L {l}: {n} tiles");
            assert_eq!((starts[0], starts[n], of.len()), (0, l, l));
            for k in 0..n {
                assert!(n == 1 || starts[k + 1] - starts[k] >= p - 1 + 2 * TILE_SLACK, "L {l} tile {k}");
            }
        }
    }
}
