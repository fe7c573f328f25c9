//! k-means (Lloyd) with greedy k-means++ seeding and restarts, for the paper's rank estimate
//! (§5.1: "we cluster the column vectors of the pending subspace … using k-means").
//!
//! - Points are the columns of a #dims by #points matrix (the 2n feature columns).
//! - Seeding: k-means++ with 2 + ⌊ln k⌋ D²-sampled candidates per step; the one kept is chosen
//!   by the potential over the first 2 + ⌊ln k⌋ points only (see [`kmeanspp`]: this is not
//!   scikit-learn's greedy rule, which sums over all points; kept for bit-identical ranks).
//! - Lloyd iterations: the first assignment from all squared distances by GEMM
//!   (`‖x‖² + ‖c‖² − 2 xᵀc`, clamped at 0, exact near 0); after it every assignment follows an
//!   exact rule on exact distances (a point moves only to a centre strictly closer by the
//!   relative 1e-12 of the bounds; ties keep the current centre, then the lowest index). Elkan's
//!   bounds (an upper bound per point, a lower bound per point and centre kept relative to each
//!   centre's cumulative drift, half the centre–centre distances) skip every distance that
//!   cannot change a label, which gives exactly the labels of the plain reference
//!   (`exhaustive`, every distance). Hamerly's single lower bound when #points × k exceeds
//!   2^24, with the remaining distances by GEMM. Cluster sums are updated from the points that
//!   move, in position order; the assignment runs in fixed chunks of points. Stop when
//!   no label changes, when the centres move less than `tol` × (mean per-dimension variance of
//!   the data) in squared norm (scikit-learn's rule), or after `max_iter` iterations. An empty
//!   cluster is re-seeded with the point farthest from its centre.
//! - `restarts` independent seedings (ChaCha8 streams 0, 1, … of `seed`); the run with the lowest
//!   inertia wins (ties: the earlier restart).
//! - `sample`: when there are more points than this, the restarts run on a stratified subsample
//!   of that size and the winner is then refined by Lloyd iterations on all points.
//! - Fewer distinct points than k: k is reduced to the number of distinct points.
//!
//! Invariance: the points are first put in a canonical order, and every step (sampling, sums,
//! GEMM blocks) works in that order, so a permutation of the input columns gives exactly the
//! same centres, inertia and per-point labels (permuted). Together with the fixed chunking this
//! also makes the result independent of the thread count. The order is by a fixed generic
//! projection `Σ_i w_i x_i` of each point (ties lexicographically), not lexicographic by
//! coordinates: features of a symmetric shape have many exact ties in single coordinates (the
//! curvature of mirror vertices), which rounding-level differences (a rotated copy of the mesh:
//! 3e-11) break at random, reordering dissimilar points and so changing the subsample and every
//! later random choice — measured: the same seed gave unrelated clusterings of a rotated demo
//! mesh. A generic projection ties only for (near-)duplicate points, whose order does not matter.

use crate::linalg::{Mat, MatRef, Par, col_slice, dense};
use crate::{Error, Result};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cmp::Ordering;

/// Parameters of [`kmeans`].
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansParams {
    /// Number of clusters (≥ 1).
    pub k: usize,
    /// Independent k-means++ seedings; the lowest inertia is kept (≥ 1; default 8).
    pub restarts: usize,
    /// Lloyd iterations per run at most (default 300).
    pub max_iter: usize,
    /// Relative centre-shift tolerance (default 1e-4, as scikit-learn).
    pub tol: f64,
    /// Seed of the seedings.
    pub seed: u64,
    /// Run the restarts on a stratified subsample of this many points when there are more,
    /// then refine on all points (default `None`: every restart on all points).
    pub sample: Option<usize>,
    /// Compute every point–centre distance in every Lloyd iteration instead of skipping those
    /// the bounds exclude (default false). Gives exactly the same result while #points × k ≤
    /// 2^24 (the bounds only skip work); a reference for tests, k times slower.
    pub exhaustive: bool,
}

impl KMeansParams {
    /// k clusters and the defaults above.
    pub fn new(k: usize) -> Self {
        KMeansParams {
            k,
            restarts: 8,
            max_iter: 300,
            tol: 1e-4,
            seed: 0,
            sample: None,
            exhaustive: false,
        }
    }
}

/// Output of [`kmeans`].
#[derive(Clone, Debug)]
pub struct KMeansResult {
    /// Centres, #dims by k_used (k_used = min(k, number of distinct points)).
    pub centers: Mat<f64>,
    /// Cluster of every point (#points), in the input's column order.
    pub labels: Vec<usize>,
    /// Points per cluster (k_used).
    pub counts: Vec<usize>,
    /// Σ ‖x − c(x)‖² over all points.
    pub inertia: f64,
    /// Lloyd iterations of the returned run (including the refinement on all points).
    pub iterations: usize,
    /// Which restart won.
    pub best_restart: usize,
}

/// k-means of the columns of `points` (#dims by #points). See the module documentation.
pub fn kmeans(points: MatRef<'_, f64>, params: &KMeansParams, par: Par) -> Result<KMeansResult> {
    let (d, n) = points.shape();
    if d > 0 && n > 0 && points.row_stride() != 1 {
        // The kernels read points as contiguous slices.
        let owned = points.to_owned();
        return kmeans(owned.as_ref(), params, par);
    }
    if n == 0 || d == 0 {
        return Err(Error::invalid(format!(
            "k-means of an empty {d}x{n} point set"
        )));
    }
    if params.k == 0 {
        return Err(Error::usage("k-means needs k >= 1"));
    }
    if params.restarts == 0 {
        return Err(Error::usage("k-means needs at least one restart"));
    }
    if !(params.tol.is_finite() && params.tol >= 0.0) {
        return Err(Error::usage("k-means tolerance must be finite and >= 0"));
    }
    // Column j as a slice (contiguous: row stride 1, made so above).
    let col = |j: usize| -> &[f64] {
        points
            .col(j)
            .try_as_col_major()
            .expect("k-means points have contiguous columns")
            .as_slice()
    };
    for j in 0..n {
        if !col(j).iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(format!(
                "k-means point {j} has a non-finite coordinate"
            )));
        }
    }
    // Canonical order: by a fixed generic projection of each point (ties, which only exact or
    // near-exact duplicates produce, lexicographically). See the module doc for why not plainly
    // lexicographic.
    let weights: Vec<f64> = (0..d).map(order_weight).collect();
    let keys: Vec<f64> = (0..n)
        .map(|j| col(j).iter().zip(&weights).map(|(v, w)| v * w).sum::<f64>())
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    let cmp = |&a: &usize, &b: &usize| -> Ordering {
        match keys[a].total_cmp(&keys[b]) {
            Ordering::Equal => {}
            o => return o,
        }
        for (x, y) in col(a).iter().zip(col(b)) {
            match x.total_cmp(y) {
                Ordering::Equal => continue,
                o => return o,
            }
        }
        Ordering::Equal
    };
    match par {
        Par::Seq => order.sort_unstable_by(cmp),
        Par::Rayon(_) => {
            use rayon::slice::ParallelSliceMut;
            order.par_sort_unstable_by(cmp)
        }
    }
    // The points copied in canonical order: every pass over them then streams through memory
    // (read through `order`, the columns are scattered, and the Lloyd passes on all points were
    // bound by the latency of those reads). The same values in the same order: the same bits.
    let mut sorted = Mat::<f64>::zeros(d, n);
    for (p, &j) in order.iter().enumerate() {
        sorted.col_mut(p).copy_from(points.col(j));
    }
    let full = Points { x: sorted.as_ref() };
    let tol_abs = params.tol * mean_variance(&full);

    // Restarts, on a stratified subsample if asked.
    let sampled = params.sample.filter(|&s| s >= 1 && s < n);
    let sample_mat = sampled.map(|ns| Mat::from_fn(d, ns, |i, p| sorted[(i, p * n / ns)]));
    let (rp, tol_r) = match &sample_mat {
        Some(sm) => {
            let p = Points { x: sm.as_ref() };
            let t = params.tol * mean_variance(&p);
            (p, t)
        }
        None => (full, tol_abs),
    };
    let rp_norms = point_norms(&rp);
    let runs = dense::par_map(params.restarts, par, |r| {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        rng.set_stream(r as u64);
        let c0 = kmeanspp(&rp, &rp_norms, params.k, &mut rng);
        lloyd(
            &rp,
            &rp_norms,
            c0,
            params.max_iter,
            tol_r,
            Par::Seq,
            params.exhaustive,
        )
    });
    crate::cancel::check()?;
    let mut best = 0;
    for (r, run) in runs.iter().enumerate() {
        if run.inertia < runs[best].inertia {
            best = r;
        }
    }
    let mut run = runs.into_iter().nth(best).expect("at least one restart");
    if sampled.is_some() {
        let iters = run.iterations;
        let full_norms = point_norms(&full);
        run = lloyd(
            &full,
            &full_norms,
            run.centers,
            params.max_iter,
            tol_abs,
            par,
            params.exhaustive,
        );
        run.iterations += iters;
    }
    let mut labels = vec![0usize; n];
    for (p, &j) in order.iter().enumerate() {
        labels[j] = run.labels[p] as usize;
    }
    Ok(KMeansResult {
        centers: run.centers,
        labels,
        counts: run.counts,
        inertia: run.inertia,
        iterations: run.iterations,
        best_restart: best,
    })
}

/// Weight of coordinate `i` in the ordering key: 1 + frac(i·φ) ∈ [1, 2), a fixed generic
/// direction (no coordinate dominates, no two coordinates weigh the same).
fn order_weight(i: usize) -> f64 {
    let phi = 0.618_033_988_749_894_9_f64;
    1.0 + (i as f64 * phi).fract()
}

/// Points in canonical order: column p of `x` is point p (`kmeans` copies them so).
#[derive(Clone, Copy)]
struct Points<'a> {
    x: MatRef<'a, f64>,
}

impl Points<'_> {
    fn len(&self) -> usize {
        self.x.ncols()
    }
    fn dim(&self) -> usize {
        self.x.nrows()
    }
    /// Point p (the input has contiguous columns: `kmeans` makes sure of it).
    #[inline]
    fn col(&self, p: usize) -> &[f64] {
        self.x
            .col(p)
            .try_as_col_major()
            .expect("k-means points have contiguous columns")
            .as_slice()
    }
    /// Point p into `out` (#dims).
    fn get(&self, p: usize, out: &mut [f64]) {
        out.copy_from_slice(self.col(p));
    }
}

/// Mean over dimensions of the variance of each coordinate (population variance).
fn mean_variance(p: &Points<'_>) -> f64 {
    let (d, n) = (p.dim(), p.len());
    let mut mean = vec![0.0; d];
    for q in 0..n {
        let x = p.col(q);
        for (m, v) in mean.iter_mut().zip(x) {
            *m += v;
        }
    }
    for m in mean.iter_mut() {
        *m /= n as f64;
    }
    let mut var = 0.0;
    for q in 0..n {
        let x = p.col(q);
        for (m, v) in mean.iter().zip(x) {
            var += (v - m) * (v - m);
        }
    }
    var / (n as f64 * d as f64)
}

/// ‖x‖² of every point.
fn point_norms(p: &Points<'_>) -> Vec<f64> {
    (0..p.len())
        .map(|q| p.col(q).iter().map(|v| v * v).sum())
        .collect()
}

/// A GEMM distance `v = ‖x‖² + ‖c‖² − 2xᵀc` clamped at 0, recomputed exactly when it is at
/// the rounding level of the norms (so that coincident points are exactly 0 apart).
#[inline]
fn fix_dist(v: f64, xn: f64, cn: f64, exact: impl FnOnce() -> f64) -> f64 {
    if v <= 1e-10 * (xn + cn) { exact() } else { v }
}

/// Squared GEMM distances `g[(c, jj)] = ‖x‖² + ‖c‖² − 2 xᵀc` (clamped at 0; exact when at
/// the rounding level) from the points `sel` (a range of positions, or a list) to the columns
/// of `cs` (#dims by t); `g` is t by ≥ w, `buf` #dims by ≥ w scratch for gathered points.
fn gemm_dist(
    p: &Points<'_>,
    xn: &[f64],
    sel: Sel<'_>,
    cs: MatRef<'_, f64>,
    cn: &[f64],
    g: &mut Mat<f64>,
    buf: &mut Mat<f64>,
) {
    let w = sel.len();
    let xb = match sel {
        Sel::Range(q0, _) => p.x.subcols(q0, w),
        _ => {
            for jj in 0..w {
                let col = buf
                    .col_mut(jj)
                    .try_as_col_major_mut()
                    .expect("owned Mat is column-major");
                col.as_slice_mut().copy_from_slice(p.col(sel.get(jj)));
            }
            buf.as_ref().subcols(0, w)
        }
    };
    let t = cs.ncols();
    dense::matmul(
        g.as_mut().subcols_mut(0, w),
        dense::Accum::Replace,
        cs.transpose(),
        xb,
        -2.0,
        Par::Seq,
    );
    for jj in 0..w {
        let q = sel.get(jj);
        let col = g
            .col_mut(jj)
            .try_as_col_major_mut()
            .expect("owned Mat is column-major")
            .as_slice_mut();
        for c in 0..t {
            let v = col[c] + xn[q] + cn[c];
            col[c] = fix_dist(v, xn[q], cn[c], || {
                sqdist(
                    p.col(q),
                    cs.col(c)
                        .try_as_col_major()
                        .expect("contiguous centres")
                        .as_slice(),
                )
            })
            .max(0.0);
        }
    }
}

/// Which points a distance block holds.
#[derive(Clone, Copy)]
enum Sel<'a> {
    /// Positions `[q0, q0 + w)`.
    Range(usize, usize),
    List(&'a [usize]),
}

impl Sel<'_> {
    fn len(&self) -> usize {
        match self {
            Sel::Range(_, w) => *w,
            Sel::List(l) => l.len(),
        }
    }
    #[inline]
    fn get(&self, jj: usize) -> usize {
        match self {
            Sel::Range(q0, _) => q0 + jj,
            Sel::List(l) => l[jj],
        }
    }
}

/// The squared norms of the columns of `cs` (#dims by t), t values, as [`distances`] and
/// [`candidate_distances`] take them.
fn centre_norms(cs: MatRef<'_, f64>) -> Vec<f64> {
    (0..cs.ncols())
        .map(|c| cs.col(c).iter().map(|v| v * v).sum())
        .collect()
}

/// Squared distances (t by #points) from the columns of `cs` (#dims by t) to every point.
fn distances(p: &Points<'_>, xn: &[f64], cs: MatRef<'_, f64>) -> Mat<f64> {
    let (d, n) = (p.dim(), p.len());
    let t = cs.ncols();
    let cn = centre_norms(cs);
    let mut out = Mat::<f64>::zeros(t, n);
    let mut g = Mat::<f64>::zeros(t, KBLOCK);
    let mut buf = Mat::<f64>::zeros(d, KBLOCK);
    let mut q = 0;
    while q < n {
        let w = (n - q).min(KBLOCK);
        gemm_dist(p, xn, Sel::Range(q, w), cs, &cn, &mut g, &mut buf);
        out.as_mut()
            .subcols_mut(q, w)
            .copy_from(g.as_ref().subcols(0, w));
        q += w;
    }
    out
}

/// k-means++ seeding: #dims by k_used centres. Each step draws `trials` candidates by D²
/// sampling and keeps the one of lowest "potential", then lowers D² with it.
///
/// The potential of candidate t is, as this function has always computed it (kept so that
/// every rank estimate stays bit for bit the same), `Σ_{i < trials} min(D²(i), ‖x_t − c_i‖²)`
/// over the first `trials` points — not scikit-learn's greedy potential `Σ_q min(D²(q),
/// ‖x_q − c_t‖²)`. It needs the candidates' distances to the first `trials` points only.
///
/// D² is then lowered with the kept candidate c. Where the triangle inequality proves that c is
/// no closer to a point q than its current centre o(q), the new D²(q) is the old one and the
/// distance is not computed: q is skipped when `‖c − o(q)‖² ≥ 4 (D²(q) + e_q)`, e_q = 1e-10 ·
/// (‖x_q‖² + the largest centre or candidate norm²), far above the rounding of the GEMM
/// distances (≈ 1e-14 of the same). Every distance used is the entry the full distance matrix
/// would hold, bit for bit ([`candidate_distances`]), so the result is that of computing all.
fn kmeanspp(p: &Points<'_>, xn: &[f64], k: usize, rng: &mut impl Rng) -> Mat<f64> {
    let (d, n) = (p.dim(), p.len());
    let trials = 2 + (k as f64).ln().floor() as usize;
    let mut centers = Mat::<f64>::zeros(d, k);
    let first = ((rng.random::<f64>() * n as f64) as usize).min(n - 1);
    {
        let col = centers
            .col_mut(0)
            .try_as_col_major_mut()
            .expect("owned Mat is column-major");
        p.get(first, col.as_slice_mut());
    }
    let mut dist: Vec<f64> = distances(p, xn, centers.as_ref().subcols(0, 1))
        .row(0)
        .iter()
        .copied()
        .collect();
    // The centre that gave D²(q), and the largest centre or candidate norm².
    let mut owner = vec![0u32; n];
    let mut cmax: f64 = col_slice(centers.as_ref(), 0).iter().map(|v| v * v).sum();
    let mut used = 1;
    let mut cand = Mat::<f64>::zeros(d, trials);
    let mut gap = vec![0.0f64; k];
    let mut need: Vec<usize> = Vec::with_capacity(n);
    let mut scratch = DistScratch::new(d, trials, n);
    let firsts: Vec<usize> = (0..trials.min(n)).collect();
    // The kept candidate's distances (to the points `need`), one chain per point where that
    // gives the GEMM's bits.
    let chain = chain_is_exact(trials, n, d);
    let mut row: Vec<f64> = Vec::with_capacity(n);
    let mut prefix: Vec<f64> = Vec::with_capacity(n);
    while used < k {
        let total: f64 = dist.iter().sum();
        if total <= 0.0 {
            break; // every point coincides with a centre: no more distinct points
        }
        // D² sampling: the first point q where the running sum of D²(0..=q), added one by one
        // from 0, exceeds u and D²(q) > 0. The running sums, computed once here, are those
        // bits; they never decrease (D² ≥ 0), so the first one above u is found by bisection,
        // and from there the first positive D² (all later running sums are above u too).
        prefix.clear();
        let mut acc = 0.0;
        for &dq in &dist {
            acc += dq;
            prefix.push(acc);
        }
        for t in 0..trials {
            let u = rng.random::<f64>() * total;
            let pick = d2_pick(&dist, &prefix, u);
            let col = cand
                .col_mut(t)
                .try_as_col_major_mut()
                .expect("owned Mat is column-major");
            p.get(pick, col.as_slice_mut());
        }
        let cn = centre_norms(cand.as_ref());
        cmax = cn.iter().cloned().fold(cmax, f64::max);
        // The potentials (see above): distances to the first `trials` points.
        let dfirst = candidate_distances(p, xn, cand.as_ref(), &cn, &firsts, &mut scratch);
        let mut best = 0;
        let mut best_pot = f64::INFINITY;
        for t in 0..trials {
            let pot: f64 = dist
                .iter()
                .zip(dfirst.col(t).iter())
                .map(|(a, b)| a.min(*b))
                .sum();
            if pot < best_pot {
                best_pot = pot;
                best = t;
            }
        }
        // The points the kept candidate may bring closer.
        let cb = col_slice(cand.as_ref(), best);
        for (a, g) in gap.iter_mut().enumerate().take(used) {
            *g = sqdist(col_slice(centers.as_ref(), a), cb) * (1.0 - 1e-9);
        }
        need.clear();
        for q in 0..n {
            let e = 1e-10 * (xn[q] + cmax);
            if gap[owner[q] as usize] < 4.0 * (dist[q] + e) * (1.0 + 1e-9) {
                need.push(q);
            }
        }
        if chain {
            chain_distances(p, xn, cand.as_ref(), &cn, best, &need, &mut row);
        } else {
            let dn = candidate_distances(p, xn, cand.as_ref(), &cn, &need, &mut scratch);
            row.clear();
            row.extend(dn.row(best).iter());
        }
        for (&q, &v) in need.iter().zip(&row) {
            if v < dist[q] {
                dist[q] = v;
                owner[q] = used as u32;
            }
        }
        let src = cand.col(best).to_owned();
        centers.col_mut(used).copy_from(&src);
        used += 1;
    }
    centers.as_ref().subcols(0, used).to_owned()
}

/// The D² sample for `u` ∈ [0, Σ D²): the first position q with `prefix[q] > u` and
/// `dist[q] > 0`, `prefix` being the running sums of `dist` (#points each); when rounding
/// leaves u beyond the last running sum, the last position with a positive D² (0 if none).
fn d2_pick(dist: &[f64], prefix: &[f64], u: f64) -> usize {
    let first = prefix.partition_point(|&v| v <= u);
    (first..dist.len())
        .find(|&q| dist[q] > 0.0)
        .unwrap_or_else(|| dist.iter().rposition(|&v| v > 0.0).unwrap_or(0))
}

/// Buffers of [`candidate_distances`]: the output (t by ≤ #points), a GEMM block (t by
/// KBLOCK), gathered points (#dims by KBLOCK), a block's point list.
struct DistScratch {
    out: Mat<f64>,
    g: Mat<f64>,
    buf: Mat<f64>,
    block: Vec<usize>,
}

impl DistScratch {
    fn new(d: usize, t: usize, n: usize) -> Self {
        DistScratch {
            out: Mat::zeros(t, n),
            g: Mat::zeros(t, KBLOCK),
            buf: Mat::zeros(d, KBLOCK),
            block: Vec::with_capacity(KBLOCK),
        }
    }
}

/// Whether every entry that [`distances`] computes for t centres, #points `n` and #dims `d` is
/// `−2 · (a sequential fused multiply-add chain over the d coordinates, from 0)` plus the norms:
/// faer's blocked kernel (every block of `distances` in its shape-independent regime, t ≥ 2)
/// at a depth of one k-block (d ≤ 256). Checked bit for bit by
/// `tests::chain_distances_are_the_entries_of_distances`.
fn chain_is_exact(t: usize, n: usize, d: usize) -> bool {
    let tail = n % KBLOCK;
    t >= 2
        && (2..=256).contains(&d)
        && crate::linalg::matmul_entries_shape_independent(t, n.min(KBLOCK), d)
        && (tail == 0 || crate::linalg::matmul_entries_shape_independent(t, tail, d))
}

/// The squared distances from column `c` of `cs` (#dims by t, norms² `cn`) to the points `sel`
/// into `out` (#sel values), bit for bit the entries of [`distances`] where [`chain_is_exact`]
/// holds: `(−2 · chain + ‖x‖²) + ‖c‖²`, exact when at the rounding level, clamped at 0, with the
/// chains of eight points interleaved.
fn chain_distances(
    p: &Points<'_>,
    xn: &[f64],
    cs: MatRef<'_, f64>,
    cn: &[f64],
    c: usize,
    sel: &[usize],
    out: &mut Vec<f64>,
) {
    let d = p.dim();
    let cc = cs
        .col(c)
        .try_as_col_major()
        .expect("contiguous centres")
        .as_slice();
    out.clear();
    for group in sel.chunks(8) {
        let mut xs: [&[f64]; 8] = [&cc[..d]; 8];
        for (x, &q) in xs.iter_mut().zip(group) {
            *x = &p.col(q)[..d];
        }
        #[cfg(target_arch = "x86_64")]
        let dots = if crate::linalg::has_avx2_fma() {
            // SAFETY: the CPU supports FMA (checked just above).
            unsafe { dots_fma(&cc[..d], &xs) }
        } else {
            dots_chain(&cc[..d], &xs)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let dots = dots_chain(&cc[..d], &xs);
        for (&q, &dot) in group.iter().zip(&dots) {
            let v = -2.0 * dot + xn[q] + cn[c];
            out.push(fix_dist(v, xn[q], cn[c], || sqdist(p.col(q), cc)).max(0.0));
        }
    }
}

/// `Σ_i c[i]·x_l[i]` for the eight vectors `xs` (each #c long), each as a chain of fused
/// multiply-adds over i in order from 0 (`f64::mul_add`: correctly rounded everywhere).
#[inline(always)]
fn dots_chain(c: &[f64], xs: &[&[f64]; 8]) -> [f64; 8] {
    let d = c.len();
    let xs: [&[f64]; 8] = std::array::from_fn(|l| &xs[l][..d]);
    let mut acc = [0.0f64; 8];
    for (i, &ci) in c.iter().enumerate() {
        for l in 0..8 {
            acc[l] = ci.mul_add(xs[l][i], acc[l]);
        }
    }
    acc
}

/// [`dots_chain`] compiled with hardware FMA (the same bits).
///
/// # Safety
/// The CPU must support FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dots_fma(c: &[f64], xs: &[&[f64]; 8]) -> [f64; 8] {
    dots_chain(c, xs)
}

/// The squared distances from the columns of `cs` (#dims by t, norms² `cn`) to the points
/// `sel` (increasing positions): t by #sel (column i for `sel[i]`, in `scratch.out`), each
/// bit for bit the entry that [`distances`] gives for the same point. `distances` computes
/// blocks of KBLOCK consecutive points; where faer's entries do not depend on the columns
/// beside them ([`crate::linalg::matmul_entries_shape_independent`] for that block), the
/// points are gathered into blocks of their own (padded by repeating the last point to the
/// size where that holds); a block of `distances` where it does not hold (a short last one)
/// is computed whole, as there.
fn candidate_distances<'s>(
    p: &Points<'_>,
    xn: &[f64],
    cs: MatRef<'_, f64>,
    cn: &[f64],
    sel: &[usize],
    scratch: &'s mut DistScratch,
) -> MatRef<'s, f64> {
    let (d, n, t) = (p.dim(), p.len(), cs.ncols());
    let DistScratch { out, g, buf, block } = scratch;
    let independent = |q: usize| {
        let b0 = q / KBLOCK * KBLOCK;
        crate::linalg::matmul_entries_shape_independent(t, (n - b0).min(KBLOCK), d)
    };
    let mut i = 0;
    while i < sel.len() {
        if !independent(sel[i]) {
            // The points of this block of `distances`, computed as there.
            let b0 = sel[i] / KBLOCK * KBLOCK;
            let w = (n - b0).min(KBLOCK);
            gemm_dist(p, xn, Sel::Range(b0, w), cs, cn, g, buf);
            while i < sel.len() && sel[i] < b0 + w {
                out.col_mut(i).copy_from(g.col(sel[i] - b0));
                i += 1;
            }
            continue;
        }
        block.clear();
        let start = i;
        while i < sel.len() && block.len() < KBLOCK && independent(sel[i]) {
            block.push(sel[i]);
            i += 1;
        }
        let m = block.len();
        let last = block[m - 1];
        while block.len() < KBLOCK
            && !crate::linalg::matmul_entries_shape_independent(t, block.len(), d)
        {
            block.push(last);
        }
        gemm_dist(p, xn, Sel::List(block), cs, cn, g, buf);
        out.as_mut()
            .subcols_mut(start, m)
            .copy_from(g.as_ref().subcols(0, m));
    }
    out.as_ref().subcols(0, sel.len())
}

struct Run {
    centers: Mat<f64>,
    labels: Vec<u32>,
    counts: Vec<usize>,
    inertia: f64,
    iterations: usize,
}

const KBLOCK: usize = 256;

/// The lanes of Elkan's per-centre arrays for k centres: k rounded up to a multiple of 4, so
/// that the candidate masks are whole AVX registers. A pad lane's centre–centre entry is ∞,
/// so it never passes the test `ub > cc` and is never a candidate.
fn padded(k: usize) -> usize {
    k.next_multiple_of(4)
}

/// Elkan's per-centre lower bounds are kept while #points × k stays below this (128 MB);
/// beyond, Hamerly's single bound.
const ELKAN_MAX: usize = 1 << 24;

/// Squared distance with four lanes in a fixed order (deterministic).
#[inline]
fn sqdist(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let mut acc = [0.0f64; 4];
    let (a4, b4) = (&a[..n / 4 * 4], &b[..n / 4 * 4]);
    for (x, y) in a4.chunks_exact(4).zip(b4.chunks_exact(4)) {
        for l in 0..4 {
            let t = x[l] - y[l];
            acc[l] += t * t;
        }
    }
    for (l, (x, y)) in a[n / 4 * 4..n].iter().zip(&b[n / 4 * 4..n]).enumerate() {
        let t = x - y;
        acc[l] += t * t;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Whether the CPU has AVX (false off x86_64).
#[inline]
fn has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`sqdist`] (the same bits), by [`sqdist_avx`] when `avx` (the CPU has AVX: [`has_avx`]).
#[inline]
fn sqdist_any(avx: bool, a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if avx {
        // SAFETY: the caller checked that the CPU has AVX.
        return unsafe { sqdist_avx(a, b) };
    }
    let _ = avx;
    sqdist(a, b)
}

/// [`sqdist`], compiled with AVX when `AVX` (the caller then runs with AVX enabled): the same
/// four lanes, each summed in the same order, so the same bits.
#[inline(always)]
fn sqdist1<const AVX: bool>(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: AVX is only true in code compiled for and dispatched on AVX.
        return unsafe { sqdist_avx(a, b) };
    }
    sqdist(a, b)
}

/// `(sqdist(x, b), sqdist(x, c))`, bit for bit, as two interleaved chains (AVX when `AVX`).
#[inline(always)]
fn sqdist2<const AVX: bool>(x: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: as in `sqdist1`.
        return unsafe { sqdist2_avx(x, b, c) };
    }
    (sqdist(x, b), sqdist(x, c))
}

/// [`sqdist`] with one AVX register for its four lanes: lane l sums the terms of the
/// coordinates ≡ l (mod 4) in order, as there (no fused multiply-add), then the same final sum.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn sqdist_avx(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len());
    let n4 = n / 4 * 4;
    let mut acc = _mm256_setzero_pd();
    let mut j = 0;
    while j < n4 {
        // SAFETY: j + 4 <= n4 <= both lengths.
        let t = unsafe {
            _mm256_sub_pd(
                _mm256_loadu_pd(a.as_ptr().add(j)),
                _mm256_loadu_pd(b.as_ptr().add(j)),
            )
        };
        acc = _mm256_add_pd(acc, _mm256_mul_pd(t, t));
        j += 4;
    }
    let mut l = [0.0f64; 4];
    // SAFETY: l has four lanes.
    unsafe { _mm256_storeu_pd(l.as_mut_ptr(), acc) };
    for (s, (x, y)) in l.iter_mut().zip(a[n4..n].iter().zip(&b[n4..n])) {
        let t = x - y;
        *s += t * t;
    }
    (l[0] + l[1]) + (l[2] + l[3])
}

/// [`sqdist_avx`] of `x` to `b` and to `c` in one loop (two independent chains).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn sqdist2_avx(x: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    use std::arch::x86_64::*;
    let n = x.len().min(b.len()).min(c.len());
    let n4 = n / 4 * 4;
    let (mut ab, mut ac) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    let mut j = 0;
    while j < n4 {
        // SAFETY: j + 4 <= n4 <= all three lengths.
        let (vx, vb, vc) = unsafe {
            (
                _mm256_loadu_pd(x.as_ptr().add(j)),
                _mm256_loadu_pd(b.as_ptr().add(j)),
                _mm256_loadu_pd(c.as_ptr().add(j)),
            )
        };
        let (tb, tc) = (_mm256_sub_pd(vx, vb), _mm256_sub_pd(vx, vc));
        ab = _mm256_add_pd(ab, _mm256_mul_pd(tb, tb));
        ac = _mm256_add_pd(ac, _mm256_mul_pd(tc, tc));
        j += 4;
    }
    let (mut lb, mut lc) = ([0.0f64; 4], [0.0f64; 4]);
    // SAFETY: four lanes each.
    unsafe {
        _mm256_storeu_pd(lb.as_mut_ptr(), ab);
        _mm256_storeu_pd(lc.as_mut_ptr(), ac);
    }
    for l in 0..n - n4 {
        let (tb, tc) = (x[n4 + l] - b[n4 + l], x[n4 + l] - c[n4 + l]);
        lb[l] += tb * tb;
        lc[l] += tc * tc;
    }
    (
        (lb[0] + lb[1]) + (lb[2] + lb[3]),
        (lc[0] + lc[1]) + (lc[2] + lc[3]),
    )
}

/// Relative slack of the bounds for the rounding of the GEMM distances.
const SLACK: f64 = 1e-13;

/// The index of the smallest of `ds`, that value and the second smallest (the first index
/// wins ties; ∞ when there are fewer values).
#[inline]
fn best_two(ds: impl Iterator<Item = f64>) -> (usize, f64, f64) {
    let (mut b1, mut d1, mut d2) = (0usize, f64::INFINITY, f64::INFINITY);
    for (c, v) in ds.enumerate() {
        if v < d1 {
            d2 = d1;
            d1 = v;
            b1 = c;
        } else if v < d2 {
            d2 = v;
        }
    }
    (b1, d1, d2)
}

/// Nearest and second-nearest centre of the points `ps` (positions into `p`), by GEMM in
/// blocks: `(label, d², second d²)` per point (second = ∞ when k = 1). The nearest distance
/// is exact when it is at the rounding level (coincident points are exactly 0 apart).
fn nearest_two(
    p: &Points<'_>,
    xn: &[f64],
    ps: &[usize],
    centers: &Mat<f64>,
    cnorm: &[f64],
) -> Vec<(u32, f64, f64)> {
    let d = p.dim();
    let k = centers.ncols();
    let mut out = Vec::with_capacity(ps.len());
    let mut buf = Mat::<f64>::zeros(d, KBLOCK);
    let mut g = Mat::<f64>::zeros(k, KBLOCK);
    for block in ps.chunks(KBLOCK) {
        gemm_dist(
            p,
            xn,
            Sel::List(block),
            centers.as_ref(),
            cnorm,
            &mut g,
            &mut buf,
        );
        for jj in 0..block.len() {
            let (b1, d1, d2) = best_two(g.col(jj).iter().copied());
            out.push((b1 as u32, d1, d2));
        }
    }
    out
}

/// Σ x per cluster and the counts, over positions in order, in fixed chunks reduced in order.
fn cluster_sums(p: &Points<'_>, labels: &[u32], k: usize, par: Par) -> (Mat<f64>, Vec<usize>) {
    let d = p.dim();
    let chunks = dense::column_chunks(p.len(), 4096, 64);
    let parts = dense::par_map(chunks.len(), par, |ci| {
        let (a, b) = chunks[ci];
        let mut sums = Mat::<f64>::zeros(d, k);
        let mut counts = vec![0usize; k];
        for (q, &lab) in labels.iter().enumerate().take(b).skip(a) {
            let x = p.col(q);
            let c = lab as usize;
            counts[c] += 1;
            for (s, v) in sums.col_mut(c).iter_mut().zip(x) {
                *s += v;
            }
        }
        (sums, counts)
    });
    let mut sums = Mat::<f64>::zeros(d, k);
    let mut counts = vec![0usize; k];
    for (s, c) in &parts {
        sums += s;
        for (a, b) in counts.iter_mut().zip(c) {
            *a += b;
        }
    }
    (sums, counts)
}

/// Points per chunk of the assignment passes (a multiple of KBLOCK, so the GEMM blocks of the
/// first assignment are the same whatever the chunking).
const POINT_CHUNK: usize = 8 * KBLOCK;

/// The relative margin of the exact rule and of the bounds (see [`lloyd`]).
const REL: f64 = 1e-12;

/// Lloyd iterations from `centers` (#dims by k).
///
/// - First assignment: every squared distance by GEMM, the nearest centre (ties: the lower
///   index), and the bounds from those distances.
/// - Every later assignment follows the *exact rule*: with `f(c) = fl(‖x − c‖ · (1 + 1e-12))`
///   from the exact distance ([`sqdist`]), a point scans c = 0, 1, … and moves to every centre
///   whose f is strictly below that of its best centre so far, starting from its current one.
///   A tie keeps the current centre. `exhaustive` evaluates every f: the plain Lloyd reference.
/// - Otherwise, while #points × k ≤ ELKAN_MAX, bounds skip the centres that cannot be strictly
///   better — the labels are exactly those of the rule, since a skipped centre is farther than
///   the best one by a relative 1e-12 at least, far above the rounding of the bounds. Elkan's
///   tests: an upper bound u ≥ d(x, own centre) skips the point when it is at most half the
///   distance from its centre to the nearest other; then a lower bound per (point, centre)
///   and half the centre–centre distance skip centres. The lower bounds are kept lazily,
///   stored as `lb + D_c` with D_c the centre's cumulative drift, so that `stored − D_c(now)`
///   is the current bound (no O(#points × k) update per iteration).
/// - Beyond ELKAN_MAX: Hamerly's bound alone, the distances of the points it cannot exclude by
///   GEMM (their new label is the GEMM argmin, which can differ from the exact rule in
///   rounding-level near-ties).
///
/// Cluster sums are updated from the points that move, in position order. The passes over the
/// points run in fixed chunks (in parallel under `par`) and their moves are applied afterwards
/// in position order, so the result does not depend on `par`. Stops when no label changes,
/// when the squared centre shift is at most `tol_abs`, or after `max_iter` iterations. An
/// empty cluster is re-seeded with the point farthest from its centre.
fn lloyd(
    p: &Points<'_>,
    xn: &[f64],
    mut centers: Mat<f64>,
    max_iter: usize,
    tol_abs: f64,
    par: Par,
    exhaustive: bool,
) -> Run {
    let (d, n) = (p.dim(), p.len());
    let k = centers.ncols();
    let norms = |c: &Mat<f64>| -> Vec<f64> {
        (0..k)
            .map(|j| c.col(j).iter().map(|v| v * v).sum())
            .collect()
    };
    let mut cnorm = norms(&centers);
    let cmax = |cn: &[f64]| cn.iter().cloned().fold(0.0, f64::max);
    let elkan = !exhaustive && n * k <= ELKAN_MAX;
    let hamerly = !exhaustive && !elkan;
    let mut labels = vec![0u32; n];
    let mut u = vec![0.0f64; n];
    let mut l = vec![0.0f64; n];
    // Elkan's per-centre arrays have `kp` lanes (k padded to a multiple of 4, see `padded`).
    let kp = padded(k);
    let mut lower = vec![0.0f64; if elkan { n * kp } else { 0 }];
    let chunks = point_chunks(
        &mut labels,
        &mut u,
        &mut l,
        &mut lower,
        if elkan { kp } else { 0 },
    );
    run_chunks(chunks, par, |ch| {
        first_assignment(p, xn, &centers, &cnorm, ch)
    });
    let (mut sums, mut counts) = cluster_sums(p, &labels, k, par);
    let mut iterations = 0;
    let mut active: Vec<usize> = Vec::new();
    // Cumulative drift of every centre (the lazy Elkan bounds are stored relative to it).
    let mut dsum = vec![0.0f64; kp];
    let mut drift = vec![0.0f64; k];
    let mut half = vec![f64::INFINITY; k];
    // Row a: half the distance from centre a to every centre (0 to itself, ∞ in the pad lanes).
    let mut cc = vec![0.0f64; if elkan { k * kp } else { 0 }];
    for row in cc.chunks_exact_mut(kp) {
        row[k..].fill(f64::INFINITY);
    }
    while iterations < max_iter {
        iterations += 1;
        // Re-seed empty clusters with the farthest points (exact distances, each point once).
        if counts.contains(&0) {
            let dist: Vec<f64> = (0..n)
                .map(|q| {
                    let c = labels[q] as usize;
                    sqdist(p.col(q), col_slice(centers.as_ref(), c))
                })
                .collect();
            let mut by_dist: Vec<usize> = (0..n).collect();
            by_dist.sort_by(|&a, &b| dist[b].total_cmp(&dist[a]).then(a.cmp(&b)));
            let mut next = 0;
            for c in 0..k {
                if counts[c] > 0 {
                    continue;
                }
                while next < n && counts[labels[by_dist[next]] as usize] <= 1 {
                    next += 1;
                }
                if next >= n {
                    break;
                }
                let q = by_dist[next];
                next += 1;
                let old = labels[q] as usize;
                let x = p.col(q);
                for i in 0..d {
                    sums[(i, old)] -= x[i];
                    sums[(i, c)] = x[i];
                }
                counts[old] -= 1;
                counts[c] = 1;
                labels[q] = c as u32;
                u[q] = 0.0;
                l[q] = 0.0;
                if elkan {
                    // lower bounds 0 (stored relative to the cumulative drift)
                    lower[q * kp..(q + 1) * kp].copy_from_slice(&dsum);
                }
            }
        }
        // New centres and their drift.
        drift.fill(0.0);
        let mut shift = 0.0;
        for c in 0..k {
            if counts[c] == 0 {
                continue; // no point left to re-seed with: keep the centre
            }
            let inv = 1.0 / counts[c] as f64;
            let mut d2 = 0.0;
            for i in 0..d {
                let v = sums[(i, c)] * inv;
                let dv = v - centers[(i, c)];
                d2 += dv * dv;
                centers[(i, c)] = v;
            }
            shift += d2;
            drift[c] = d2.sqrt() * (1.0 + REL);
        }
        for (s, v) in dsum.iter_mut().zip(&drift) {
            *s += v;
        }
        // Half the distance between centres, and from every centre to its nearest other one.
        let moves: Vec<(usize, u32)> = if exhaustive {
            let cols: Vec<&[f64]> = (0..k).map(|c| col_slice(centers.as_ref(), c)).collect();
            let chunks = point_chunks(&mut labels, &mut u, &mut l, &mut lower, 0);
            run_chunks(chunks, par, |ch| plain_chunk(p, ch, &cols))
                .into_iter()
                .flatten()
                .collect()
        } else {
            half.fill(f64::INFINITY);
            let avx = has_avx();
            for a in 0..k {
                let ca = col_slice(centers.as_ref(), a);
                for b in a + 1..k {
                    let h = 0.5
                        * sqdist_any(avx, ca, col_slice(centers.as_ref(), b)).sqrt()
                        * (1.0 - REL);
                    if elkan {
                        cc[a * kp + b] = h;
                        cc[b * kp + a] = h;
                    }
                    half[a] = half[a].min(h);
                    half[b] = half[b].min(h);
                }
            }
            if elkan {
                let st = IterState {
                    cols: (0..k).map(|c| col_slice(centers.as_ref(), c)).collect(),
                    drift: &drift,
                    dsum: &dsum,
                    half: &half,
                    cc: &cc,
                };
                let chunks = point_chunks(&mut labels, &mut u, &mut l, &mut lower, kp);
                run_chunks(chunks, par, |ch| elkan_chunk(p, ch, &st))
                    .into_iter()
                    .flatten()
                    .collect()
            } else {
                debug_assert!(hamerly);
                // The largest and second-largest drift (a point's other centres moved at most
                // this).
                let (mut m1, mut m1c, mut m2) = (0.0f64, usize::MAX, 0.0f64);
                for (c, &v) in drift.iter().enumerate() {
                    if v > m1 {
                        m2 = m1;
                        m1 = v;
                        m1c = c;
                    } else if v > m2 {
                        m2 = v;
                    }
                }
                cnorm = norms(&centers);
                let cm = cmax(&cnorm);
                active.clear();
                for q in 0..n {
                    let a = labels[q] as usize;
                    u[q] += drift[a];
                    l[q] -= if a == m1c { m2 } else { m1 };
                    let m = l[q].max(half[a]);
                    if u[q] <= m {
                        continue;
                    }
                    let x = p.col(q);
                    let e = SLACK * (xn[q] + cm);
                    u[q] = (sqdist(x, col_slice(centers.as_ref(), a)) + e).sqrt();
                    if u[q] > m {
                        active.push(q);
                    }
                }
                let mut moves = Vec::new();
                for (&q, (lab, d1, d2)) in active
                    .iter()
                    .zip(nearest_two(p, xn, &active, &centers, &cnorm))
                {
                    let e = SLACK * (xn[q] + cm);
                    u[q] = (d1 + e).sqrt();
                    l[q] = (d2 - e).max(0.0).sqrt();
                    if lab != labels[q] {
                        moves.push((q, lab));
                    }
                }
                moves
            }
        };
        for &(q, new) in &moves {
            let (old, new) = (labels[q] as usize, new as usize);
            let x = p.col(q);
            for i in 0..d {
                sums[(i, old)] -= x[i];
                sums[(i, new)] += x[i];
            }
            counts[old] -= 1;
            counts[new] += 1;
            labels[q] = new as u32;
        }
        if moves.is_empty() || shift <= tol_abs {
            break;
        }
    }
    // Exact inertia, over positions in fixed chunks reduced in order.
    let chunks = dense::column_chunks(n, 4096, 64);
    let parts = dense::par_map(chunks.len(), par, |ci| {
        let (a, b) = chunks[ci];
        let mut s = 0.0;
        for (q, &lab) in labels.iter().enumerate().take(b).skip(a) {
            s += sqdist(p.col(q), col_slice(centers.as_ref(), lab as usize));
        }
        s
    });
    let inertia = parts.iter().sum();
    Run {
        centers,
        labels,
        counts,
        inertia,
        iterations,
    }
}

/// The per-point state of positions `[q0, q0 + len)`: labels, u, l and (Elkan) the lower
/// bounds, `len × kl` of them.
struct Chunk<'a> {
    q0: usize,
    labels: &'a mut [u32],
    u: &'a mut [f64],
    l: &'a mut [f64],
    lower: &'a mut [f64],
}

/// The state split into chunks of POINT_CHUNK points (`kl` lower bounds per point, 0 when
/// there are none).
fn point_chunks<'a>(
    mut labels: &'a mut [u32],
    mut u: &'a mut [f64],
    mut l: &'a mut [f64],
    mut lower: &'a mut [f64],
    kl: usize,
) -> Vec<Chunk<'a>> {
    let mut out = Vec::new();
    let mut q0 = 0;
    while !labels.is_empty() {
        let m = labels.len().min(POINT_CHUNK);
        let (la, lr) = std::mem::take(&mut labels).split_at_mut(m);
        let (ua, ur) = std::mem::take(&mut u).split_at_mut(m);
        let (pa, pr) = std::mem::take(&mut l).split_at_mut(m);
        let (wa, wr) = std::mem::take(&mut lower).split_at_mut(m * kl);
        out.push(Chunk {
            q0,
            labels: la,
            u: ua,
            l: pa,
            lower: wa,
        });
        (labels, u, l, lower) = (lr, ur, pr, wr);
        q0 += m;
    }
    out
}

/// `f` on every chunk, in parallel under `par`; the results in chunk order.
fn run_chunks<T: Send>(
    chunks: Vec<Chunk<'_>>,
    par: Par,
    f: impl Fn(Chunk<'_>) -> T + Sync + Send,
) -> Vec<T> {
    match par {
        Par::Seq => chunks.into_iter().map(f).collect(),
        Par::Rayon(_) => {
            use rayon::iter::{IntoParallelIterator, ParallelIterator};
            chunks.into_par_iter().map(f).collect()
        }
    }
}

/// The first assignment of [`lloyd`] on one chunk: the nearest centre by GEMM distances, with
/// u = d(x, own centre), l = d(x, second nearest) and (Elkan) the lower bound of every
/// (point, centre), all with the GEMM rounding slack. Blocks of KBLOCK points from the chunk
/// start (a multiple of KBLOCK), so every block's GEMM is the same for any chunking.
fn first_assignment(p: &Points<'_>, xn: &[f64], centers: &Mat<f64>, cnorm: &[f64], ch: Chunk<'_>) {
    let (d, k) = (p.dim(), centers.ncols());
    let cm = cnorm.iter().cloned().fold(0.0, f64::max);
    let has_lower = !ch.lower.is_empty();
    let kp = padded(k);
    let mut buf = Mat::<f64>::zeros(d, KBLOCK);
    let mut g = Mat::<f64>::zeros(k, KBLOCK);
    let len = ch.labels.len();
    let mut b0 = 0;
    while b0 < len {
        let w = (len - b0).min(KBLOCK);
        gemm_dist(
            p,
            xn,
            Sel::Range(ch.q0 + b0, w),
            centers.as_ref(),
            cnorm,
            &mut g,
            &mut buf,
        );
        for jj in 0..w {
            let (i, q) = (b0 + jj, ch.q0 + b0 + jj);
            let e = SLACK * (xn[q] + cm);
            let (b1, d1, d2) = best_two(g.col(jj).iter().copied());
            ch.labels[i] = b1 as u32;
            ch.u[i] = (d1 + e).sqrt();
            ch.l[i] = (d2 - e).max(0.0).sqrt();
            if has_lower {
                for (lb, &v) in ch.lower[i * kp..i * kp + k]
                    .iter_mut()
                    .zip(g.col(jj).iter())
                {
                    *lb = (v - e).max(0.0).sqrt();
                }
            }
        }
        b0 += w;
    }
}

/// What one iteration's Elkan pass reads: the centres, their drift (this iteration) and
/// cumulative drift, half the distance to the nearest other centre, half the distance
/// between every two centres (k rows of `padded(k)` lanes).
struct IterState<'a> {
    cols: Vec<&'a [f64]>,
    drift: &'a [f64],
    dsum: &'a [f64],
    half: &'a [f64],
    cc: &'a [f64],
}

/// One chunk of the bounded assignment (see [`lloyd`]): updates u and the lazy lower bounds,
/// returns the moves `(position, new label)` in position order (labels unchanged). The
/// centres a point's bounds cannot exclude are found branch-free, 64 at a time, then
/// evaluated in index order.
fn elkan_chunk(p: &Points<'_>, ch: Chunk<'_>, st: &IterState<'_>) -> Vec<(usize, u32)> {
    #[cfg(target_arch = "x86_64")]
    if has_avx() {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { elkan_chunk_avx(p, ch, st) };
    }
    elkan_chunk_impl::<false>(p, ch, st)
}

/// [`elkan_chunk`] compiled for AVX (the same arithmetic: Rust never fuses a multiply and an
/// add, so the distances are bit-identical).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn elkan_chunk_avx(p: &Points<'_>, ch: Chunk<'_>, st: &IterState<'_>) -> Vec<(usize, u32)> {
    elkan_chunk_impl::<true>(p, ch, st)
}

#[inline(always)]
fn elkan_chunk_impl<const AVX: bool>(
    p: &Points<'_>,
    ch: Chunk<'_>,
    st: &IterState<'_>,
) -> Vec<(usize, u32)> {
    let k = st.cols.len();
    let kp = padded(k);
    let mut moves = Vec::new();
    for (i, (uq, lbq)) in
        ch.u.iter_mut()
            .zip(ch.lower.chunks_exact_mut(kp))
            .enumerate()
    {
        let a0 = ch.labels[i] as usize;
        *uq += st.drift[a0];
        if *uq <= st.half[a0] {
            continue;
        }
        let mut x: &[f64] = &[];
        let mut tight = false;
        let mut a = a0;
        for w0 in (0..kp).step_by(64) {
            let w1 = (w0 + 64).min(kp);
            let (cc, ds, lb) = (
                &st.cc[a0 * kp + w0..a0 * kp + w1],
                &st.dsum[w0..w1],
                &lbq[w0..w1],
            );
            #[cfg(target_arch = "x86_64")]
            let mut mask = if AVX {
                // SAFETY: AVX is only true in `elkan_chunk_avx`, called when the CPU has AVX.
                unsafe { candidates_avx(*uq, cc, ds, lb) }
            } else {
                candidates(*uq, cc, ds, lb)
            };
            #[cfg(not(target_arch = "x86_64"))]
            let mut mask = candidates(*uq, cc, ds, lb);
            while mask != 0 {
                let c = w0 + mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if c == a {
                    continue;
                }
                let dc = if !tight {
                    // The own centre's distance (tightening u) and c's side by side: two
                    // independent chains hide each other's latency. c's distance is computed
                    // even where the tightened u would skip it: that only tightens its bound.
                    x = p.col(ch.q0 + i);
                    let (da2, dc2) = sqdist2::<AVX>(x, st.cols[a], st.cols[c]);
                    let da = da2.sqrt();
                    *uq = da * (1.0 + REL);
                    lbq[a] = da * (1.0 - REL) + st.dsum[a];
                    tight = true;
                    dc2.sqrt()
                } else {
                    let ub = *uq;
                    if ub <= st.cc[a * kp + c] || (ub + st.dsum[c]) * (1.0 + REL) <= lbq[c] {
                        continue;
                    }
                    sqdist1::<AVX>(x, st.cols[c]).sqrt()
                };
                let ub = *uq;
                lbq[c] = dc * (1.0 - REL) + st.dsum[c];
                let f = dc * (1.0 + REL);
                if f < ub {
                    a = c;
                    *uq = f;
                }
            }
        }
        if a != a0 {
            moves.push((ch.q0 + i, a as u32));
        }
    }
    moves
}

/// Bit j set when centre `w0 + j` passes both of a point's Elkan tests at upper bound `ub`:
/// `ub > cc[j]` (half the distance from the point's centre) and `(ub + dsum[j])·(1 + 1e-12) >
/// lb[j]` (the lazy lower bound). At most 64 centres.
#[inline]
fn candidates(ub: f64, cc: &[f64], dsum: &[f64], lb: &[f64]) -> u64 {
    let mut mask = 0u64;
    for (j, ((&h, &s), &b)) in cc.iter().zip(dsum).zip(lb).enumerate() {
        let pass = (ub > h) & ((ub + s) * (1.0 + REL) > b);
        mask |= (pass as u64) << j;
    }
    mask
}

/// [`candidates`] with AVX compares, four centres at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn candidates_avx(ub: f64, cc: &[f64], dsum: &[f64], lb: &[f64]) -> u64 {
    use std::arch::x86_64::*;
    let n = cc.len().min(dsum.len()).min(lb.len());
    let n4 = n / 4 * 4;
    let vub = _mm256_set1_pd(ub);
    let vf = _mm256_set1_pd(1.0 + REL);
    let mut mask = 0u64;
    let mut j = 0;
    while j < n4 {
        // SAFETY: j + 4 <= n, within all three slices.
        let (h, s, b) = unsafe {
            (
                _mm256_loadu_pd(cc.as_ptr().add(j)),
                _mm256_loadu_pd(dsum.as_ptr().add(j)),
                _mm256_loadu_pd(lb.as_ptr().add(j)),
            )
        };
        let t = _mm256_mul_pd(_mm256_add_pd(vub, s), vf);
        let m = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GT_OQ>(vub, h),
            _mm256_cmp_pd::<_CMP_GT_OQ>(t, b),
        );
        mask |= (_mm256_movemask_pd(m) as u64) << j;
        j += 4;
    }
    mask | (candidates(ub, &cc[n4..n], &dsum[n4..n], &lb[n4..n]) << n4)
}

/// One chunk of the exhaustive assignment: the exact rule with every distance (the plain
/// Lloyd reference of the bounded passes). Returns the moves in position order.
fn plain_chunk(p: &Points<'_>, ch: Chunk<'_>, cols: &[&[f64]]) -> Vec<(usize, u32)> {
    let mut moves = Vec::new();
    for (i, &lab) in ch.labels.iter().enumerate() {
        let x = p.col(ch.q0 + i);
        let a0 = lab as usize;
        let mut a = a0;
        let mut best = sqdist(x, cols[a0]).sqrt() * (1.0 + REL);
        for (c, col) in cols.iter().enumerate() {
            if c == a {
                continue;
            }
            let f = sqdist(x, col).sqrt() * (1.0 + REL);
            if f < best {
                a = c;
                best = f;
            }
        }
        if a != a0 {
            moves.push((ch.q0 + i, a as u32));
        }
    }
    moves
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points with varied magnitudes, #dims by n.
    fn points(d: usize, n: usize, seed: u64) -> Mat<f64> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        Mat::from_fn(d, n, |i, _| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * (1.0 + (i % 5) as f64)
        })
    }

    /// `sqdist_avx` and `sqdist2_avx` give the bits of `sqdist` for every length (whole
    /// registers and every tail), on values of mixed magnitudes.
    #[test]
    fn avx_distances_are_sqdist() {
        if !has_avx() {
            return;
        }
        for n in 0..=90usize {
            let x = points(n.max(1), 3, n as u64 + 1);
            let (a, b, c) = (
                col_slice(x.as_ref(), 0),
                col_slice(x.as_ref(), 1),
                col_slice(x.as_ref(), 2),
            );
            let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
            let want = (sqdist(a, b).to_bits(), sqdist(a, c).to_bits());
            // SAFETY: the CPU has AVX (checked above).
            let (one, (two_b, two_c)) = unsafe { (sqdist_avx(a, b), sqdist2_avx(a, b, c)) };
            assert_eq!(one.to_bits(), want.0, "n {n}");
            assert_eq!((two_b.to_bits(), two_c.to_bits()), want, "n {n}");
            assert_eq!(sqdist_any(true, a, c).to_bits(), want.1, "n {n}");
        }
    }

    /// `d2_pick` is the linear scan it replaced (`acc += D²(q)` until `acc > u` at a positive
    /// D², else the last positive D²), on D² with zeros, runs of zeros and ties, for values of
    /// u across [0, Σ D²] and beyond.
    #[test]
    fn d2_pick_is_the_scan() {
        let scan = |dist: &[f64], u: f64| -> usize {
            let mut acc = 0.0;
            for (q, &dq) in dist.iter().enumerate() {
                acc += dq;
                if acc > u && dq > 0.0 {
                    return q;
                }
            }
            dist.iter().rposition(|&v| v > 0.0).unwrap_or(0)
        };
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut checked = 0;
        for n in [1usize, 2, 3, 7, 64, 500] {
            for _ in 0..20 {
                let dist: Vec<f64> = (0..n)
                    .map(|_| {
                        let r = next();
                        if r < 0.3 {
                            0.0
                        } else if r < 0.4 {
                            0.25
                        } else {
                            r * 1e3
                        }
                    })
                    .collect();
                let mut prefix = Vec::new();
                let mut acc = 0.0;
                for &v in &dist {
                    acc += v;
                    prefix.push(acc);
                }
                let total: f64 = dist.iter().sum();
                let mut us: Vec<f64> = (0..50).map(|_| next() * total).collect();
                us.extend([0.0, total, total * 1.5]);
                us.extend(prefix.iter().copied());
                for &u in &us {
                    assert_eq!(d2_pick(&dist, &prefix, u), scan(&dist, u), "n {n} u {u}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 5000, "{checked}");
    }

    /// `chain_distances` gives the bits of `distances` wherever `chain_is_exact` holds (which
    /// the real shapes, t = 2 + ⌊ln 50⌋ = 5 and 80 or 81 dims, are in).
    #[test]
    fn chain_distances_are_the_entries_of_distances() {
        assert!(chain_is_exact(5, 4096, 81) && chain_is_exact(5, 4096, 80));
        let mut checked = 0;
        for &d in &[2usize, 3, 7, 13, 31, 64, 80, 81, 100, 161, 256] {
            for &t in &[2usize, 3, 4, 5, 6, 7] {
                for &n in &[40usize, 256, 300, 523] {
                    if !chain_is_exact(t, n, d) {
                        continue;
                    }
                    let x = points(d, n, (d * 31 + n) as u64);
                    let cs = points(d, t, (t * 17 + d) as u64);
                    let p = Points { x: x.as_ref() };
                    let xn = point_norms(&p);
                    let cn = centre_norms(cs.as_ref());
                    let all = distances(&p, &xn, cs.as_ref());
                    let sel: Vec<usize> = (0..n).filter(|q| q % 3 != 1).collect();
                    let mut out = Vec::new();
                    for c in 0..t {
                        chain_distances(&p, &xn, cs.as_ref(), &cn, c, &sel, &mut out);
                        for (&q, v) in sel.iter().zip(&out) {
                            assert_eq!(v.to_bits(), all[(c, q)].to_bits(), "d {d} t {t} n {n}");
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 150, "{checked}");
    }

    /// `candidate_distances` of any increasing selection gives the bits of the same entries of
    /// `distances`, on the points and on them in reverse column order, for point counts whose
    /// last block of `distances` is short (faer's small-matrix kernel there) or long.
    #[test]
    fn candidate_distances_are_the_entries_of_distances() {
        for &(d, n, t) in &[
            (81usize, 523usize, 5usize),
            (80, 260, 3),
            (7, 9, 2),
            (13, 700, 6),
        ] {
            let x = points(d, n, (d * n) as u64);
            let cs = points(d, t, 7 + t as u64);
            let reversed = Mat::from_fn(d, n, |i, q| x[(i, n - 1 - q)]);
            for xs in [&x, &reversed] {
                let p = Points { x: xs.as_ref() };
                let xn = point_norms(&p);
                let cn = centre_norms(cs.as_ref());
                let all = distances(&p, &xn, cs.as_ref());
                let mut scratch = DistScratch::new(d, t, n);
                let sels: Vec<Vec<usize>> = vec![
                    (0..n).collect(),
                    (0..n).step_by(3).collect(),
                    (0..n).filter(|q| q % 7 == 1 || *q + 4 >= n).collect(),
                    vec![0],
                    vec![n - 1],
                    (0..t.min(n)).collect(),
                ];
                for sel in &sels {
                    let got = candidate_distances(&p, &xn, cs.as_ref(), &cn, sel, &mut scratch);
                    for (i, &q) in sel.iter().enumerate() {
                        for c in 0..t {
                            assert_eq!(
                                got[(c, i)].to_bits(),
                                all[(c, q)].to_bits(),
                                "d {d} n {n} t {t} point {q} centre {c}"
                            );
                        }
                    }
                }
            }
        }
    }
}
