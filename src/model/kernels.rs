// The kernels that run in blocks of 8 nodes (`W8`): included twice by mod.rs, in `portable`
// (W8 = F8) and `avx` (W8 = Y8). Every function here, and every one it calls that uses `W8`,
// is `#[inline(always)]`, so that the AVX copies compile inside their `#[target_feature]` entry
// points.

/// Pass 1 for one band: zero it, then add every listed cell's rows in list (cell) order.
#[inline(always)]
pub(super) fn scatter_band(band: Band, list: &[u32], cells: &[Cell], p: usize, l: usize) {
    let Band { row0, s1, s2, s4, t, qxx, qxy } = band;
    let w = p + 2;
    s1.fill(0.0);
    s2.fill(0.0);
    s4.fill(0.0);
    t.fill(0.0);
    qxx.fill(0.0);
    qxy.fill(0.0);
    let rows = s1.len() / l;
    // the global row of patch row r of cell c, if it lies in this band
    let in_band = |c: &Cell, r: usize| {
        let gr = (c.oy + r) % l;
        (row0..row0 + rows).contains(&gr).then_some(gr)
    };
    // the padded patch rows of a cell that this band reads (its rows and the stencil's neighbours)
    let span = |c: &Cell| {
        let first = (0..p).find(|&r| in_band(c, r).is_some()).unwrap_or(0);
        let last = (0..p).rev().find(|&r| in_band(c, r).is_some()).unwrap_or(0);
        first * w..(last + 3) * w
    };
    for (i, &n) in list.iter().enumerate() {
        let c = &cells[n as usize];
        // patches live far apart in memory (cells are in index order): fetch the rows of the
        // one SCATTER_AHEAD on while this one is added
        if let Some(&next) = list.get(i + SCATTER_AHEAD) {
            let nc = &cells[next as usize];
            prefetch(&nc.phi[span(nc)]);
        }
        let (sxx, sxy) = (c.sxx as f32, c.sxy as f32);
        let segs = segments(c.ox, p, l);
        for r in 0..p {
            let Some(gr) = in_band(c, r) else { continue };
            let base = (gr - row0) * l;
            let row = (r + 1) * w + 1;
            for &(c0, g0, len) in &segs {
                if len == 0 {
                    continue;
                }
                let g = base + g0;
                add_row(
                    &c.phi,
                    row + c0,
                    w,
                    [
                        &mut s1[g..g + len],
                        &mut s2[g..g + len],
                        &mut s4[g..g + len],
                        &mut t[g..g + len],
                        &mut qxx[g..g + len],
                        &mut qxy[g..g + len],
                    ],
                    sxx,
                    sxy,
                );
            }
        }
    }
}

/// Add one patch row segment (padded index `i0 ..`, `len` = the slices' length) to the global
/// sums S1, S2, S4, T, Qxx, Qxy under it.
#[inline(always)]
fn add_row(phi: &[f32], i0: usize, w: usize, out: [&mut [f32]; 6], sxx: f32, sxy: f32) {
    let [s1r, s2r, s4r, tr, qxr, qyr] = out;
    let len = s1r.len();
    let ph = &phi[i0..i0 + len];
    let left = &phi[i0 - 1..i0 - 1 + len];
    let right = &phi[i0 + 1..i0 + 1 + len];
    let up = &phi[i0 - w..i0 - w + len];
    let down = &phi[i0 + w..i0 + w + len];
    blocks!(len, |k: T| {
        let x = T::load(ph, k);
        let x2 = x * x;
        let lap = T::load(left, k) + T::load(right, k) + T::load(up, k) + T::load(down, k) - T::splat(4.0) * x;
        (T::load(s1r, k) + x).store(s1r, k);
        (T::load(s2r, k) + x2).store(s2r, k);
        (T::load(s4r, k) + x2 * x2).store(s4r, k);
        (T::load(tr, k) + x * lap).store(tr, k);
        (T::load(qxr, k) + x * T::splat(sxx)).store(qxr, k);
        (T::load(qyr, k) + x * T::splat(sxy)).store(qyr, k);
    });
}

/// Pass 3 for one cell: mu_n, force and the Euler update (the caller then re-measures and
/// re-centres the patch).
#[inline(always)]
fn update_cell(c: &mut Cell, sc: &mut Scratch, step: &Pass3, area_coef: f64) {
    let Pass3 { f, k, xi, dt, p, l, .. } = *step;
    let w = p + 2;
    let area = area_coef as f32;
    let segs = segments(c.ox, p, l);
    // whether the rows lie in one piece of the box (the patch does not cross the seam there)
    let one_segment = segs.iter().any(|&(c0, _, len)| c0 == 0 && len == p);
    let (mut fx, mut fy) = (0.0f64, 0.0f64);
    // the global rows under a patch are 29 nodes at a stride of L: too short for the hardware
    // prefetcher, so ask for the rows PREFETCH ahead (a hint: no value depends on it)
    for r in 0..PREFETCH.min(p) {
        prefetch_rows(f, (c.oy + r) % l, &segs, l);
    }
    for r in 0..p {
        let gr = (c.oy + r) % l;
        if r + PREFETCH < p {
            prefetch_rows(f, (gr + PREFETCH) % l, &segs, l);
        }
        let row = (r + 1) * w + 1;
        let (mut lanes_x, mut lanes_y) = ([0f32; LANES], [0f32; LANES]);
        for &(c0, g0, len) in &segs {
            if len == 0 {
                continue;
            }
            let i0 = row + c0;
            let g = gr * l + g0;
            let ph = &c.phi[i0..i0 + len];
            let left = &c.phi[i0 - 1..i0 - 1 + len];
            let right = &c.phi[i0 + 1..i0 + 1 + len];
            let up = &c.phi[i0 - w..i0 - w + len];
            let down = &c.phi[i0 + w..i0 + w + len];
            let s2 = &f.sums.s2[g..g + len];
            let ls1 = &f.lap_s1[g..g + len];
            let pi = &f.p_int[g..g + len];
            let qx = &f.sums.qxx[g..g + len];
            let qy = &f.sums.qxy[g..g + len];
            let j0 = r * p + c0;
            let dphi = &mut sc.dphi[j0..j0 + len];
            let gxs = &mut sc.gx[j0..j0 + len];
            let gys = &mut sc.gy[j0..j0 + len];
            let inp = NodeIn { ph, left, right, up, down, s2, ls1, pi, qx, qy };
            if one_segment {
                // the row in one piece from column 0: its force goes straight into the 8 lanes
                // lane_sum would sum it in (the same adds in the same order)
                blocks!(len, |q: T| {
                    let [d, gx, gy, fx, fy] = node_update::<T>(&inp, q, k, area);
                    d.store(dphi, q);
                    gx.store(gxs, q);
                    gy.store(gys, q);
                    fx.add_lanes(&mut lanes_x, q);
                    fy.add_lanes(&mut lanes_y, q);
                });
            } else {
                let fxs = &mut sc.fx[j0..j0 + len];
                let fys = &mut sc.fy[j0..j0 + len];
                // element-wise (no reduction in this loop): vector blocks, then single nodes
                blocks!(len, |q: T| {
                    let [d, gx, gy, fx, fy] = node_update::<T>(&inp, q, k, area);
                    d.store(dphi, q);
                    gx.store(gxs, q);
                    gy.store(gys, q);
                    fx.store(fxs, q);
                    fy.store(fys, q);
                });
            }
        }
        // the row's force, summed in local column order whatever the seam split (so a shifted
        // lattice gives bitwise the same force), in 8 fixed lanes (so it vectorises)
        if one_segment {
            fx += combine_lanes(lanes_x) as f64;
            fy += combine_lanes(lanes_y) as f64;
        } else {
            fx += lane_sum(&sc.fx[r * p..r * p + p]) as f64;
            fy += lane_sum(&sc.fy[r * p..r * p + p]) as f64;
        }
    }
    c.vx = fx / xi;
    c.vy = fy / xi;
    let (vx, vy, dtf) = (c.vx as f32, c.vy as f32, dt as f32);
    let width = p;
    for r in 0..p {
        let row = &mut c.phi[(r + 1) * w + 1..(r + 1) * w + 1 + p];
        let j = r * p;
        let (d, gx, gy) = (&sc.dphi[j..j + width], &sc.gx[j..j + width], &sc.gy[j..j + width]);
        blocks!(width, |q: T| {
            let s = T::splat;
            let v = T::load(row, q) + s(dtf) * (T::load(d, q) - s(vx) * T::load(gx, q) - s(vy) * T::load(gy, q));
            v.store(row, q);
        });
    }
}

/// Measure A_n, S_n, the centre of mass and the extremes of phi on the patch.
///
/// Each row's sums run in f32 in column order, then the rows add up in f64 in row order (the
/// rounding every cached run has). A row's sum is a chain of dependent adds, so the lanes run
/// over rows instead: the patch is transposed into the workspace ([`transpose`]; the rows
/// r .. r + 8 of one column then lie side by side) and each lane adds its own row's terms in
/// column order, exactly as a loop along the row does. Blocks of rows overlap at the end (a row
/// computed twice gives the same sums twice); patches narrower than a block go row by row.
#[inline(always)]
pub(super) fn measure(c: &mut Cell, ms: &mut MeasureScratch, p: usize, l: usize) {
    let w = p + 2;
    let t = &mut ms.t;
    // the patch's interior, `rows` x `cols` in padded coordinates
    let (rows, cols) = (1..p + 1, 1..p + 1);
    transpose(&c.phi, t, w, rows.clone(), cols.clone());
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    if p >= LANES {
        let mut r0 = rows.start;
        loop {
            let start = r0.min(p + 1 - LANES);
            let (a, b) = row_sums::<W8>(t, &mut ms.rows, w, cols.clone(), start);
            (lo, hi) = (lo.min(a), hi.max(b));
            if start + LANES >= rows.end {
                break;
            }
            r0 += LANES;
        }
    } else {
        for r in rows.clone() {
            let (a, b) = row_sums::<f32>(t, &mut ms.rows, w, cols.clone(), r);
            (lo, hi) = (lo.min(a), hi.max(b));
        }
    }
    let (mut a, mut sxx, mut sxy, mut m, mut mx, mut my) = (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    let [ra, rsxx, rsxy, rm, rmx] = &ms.rows;
    for r in rows.start - 1..rows.end - 1 {
        a += ra[r] as f64;
        sxx += rsxx[r] as f64;
        sxy += rsxy[r] as f64;
        m += rm[r] as f64;
        mx += rmx[r] as f64;
        my += rm[r] as f64 * r as f64;
    }
    c.area = a;
    c.sxx = sxx;
    c.sxy = sxy;
    c.phi_min = lo;
    c.phi_max = hi;
    let (lx, ly) = if m > 0.0 { (mx / m, my / m) } else { (p as f64 / 2.0, p as f64 / 2.0) };
    let lf = l as f64;
    c.cx = (c.ox as f64 + lx).rem_euclid(lf);
    c.cy = (c.oy as f64 + ly).rem_euclid(lf);
}

/// Pass 3 for one cell: the update (`area_coef`: the area term's factor for this cell), the
/// measurement and the re-centring.
#[inline(always)]
pub(super) fn cell_step(c: &mut Cell, sc: &mut Scratch, step: &Pass3, area_coef: f64) {
    update_cell(c, sc, step, area_coef);
    measure(c, &mut sc.measure, step.p, step.l);
    recentre(c, step.p, step.l);
}

/// Add P_osm's and the trace form's extra term at the `n` nodes of one patch row segment (in
/// double precision, each rounded to single) to `o_osm` and `o_extra`: `stencil` is phi at the
/// nodes and left, right, up and down of them; `fields` the central differences of S1 (x, y),
/// S2 and Lap S1 there. A plain loop over slices, so
/// that it compiles to vector instructions (lane by lane the same IEEE operations, so the
/// same bits whatever the width: plain in `portable`, four doubles a register in `avx`).
#[inline(always)]
pub(super) fn pressure_row(
    k: &RowCoefs,
    stencil: [&[f32]; 5],
    fields: [&[f32]; 4],
    o_osm: &mut [f32],
    o_extra: &mut [f32],
) {
    let n = o_osm.len();
    let [pc, pl, pr, pu, pd] = stencil.map(|v| &v[..n]);
    let [dx, dy, s2, lap_s1] = fields.map(|v| &v[..n]);
    let o_extra = &mut o_extra[..n];
    let (g, la, ka, mu, om) = (k.phys.gamma, k.phys.lambda, k.phys.kappa, k.phys.mu, k.phys.omega);
    let (a0, area) = (k.a0, k.area);
    for j in 0..n {
        let x = pc[j] as f64;
        let lap = (pl[j] + pr[j] + pu[j] + pd[j]) as f64 - 4.0 * x;
        let gx = 0.5 * (pr[j] - pl[j]) as f64;
        let gy = 0.5 * (pd[j] - pu[j]) as f64;
        let (sx, sy) = (0.5 * dx[j] as f64, 0.5 * dy[j] as f64);
        let q2 = s2[j] as f64;
        let mu_n = (8.0 * g / la) * x * (1.0 - x) * (1.0 - 2.0 * x) - 2.0 * g * la * lap - (4.0 * mu / a0) * area * x
            + (2.0 * ka / la) * x * (q2 - x * x)
            - 2.0 * om * la * (lap_s1[j] as f64 - lap);
        let f_n = g * (4.0 * x * x * (1.0 - x) * (1.0 - x) / la + la * (gx * gx + gy * gy))
            + (ka / la) * (q2 - x * x) * x * x
            + (2.0 * mu / a0) * area * x * x
            - om * la * (gx * (sx - gx) + gy * (sy - gy));
        o_osm[j] += (mu_n * x - f_n) as f32;
        o_extra[j] += (g * la * (gx * gx + gy * gy)) as f32;
    }
}
