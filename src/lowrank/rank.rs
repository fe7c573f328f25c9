//! The paper's automatic rank estimate (§5.1, Eq. 9), with the numerical-rank guard of
//! DESIGN.md §1.
//!
//! 1. k-means (K = 50) of the columns of the subspace matrix (features scaled as for GoDec);
//!    Q(g) = the share of columns in cluster g.
//! 2. Barycentres scaled so that the largest distance between two of them is 1 (δ = 0.1 is only
//!    meaningful on a known scale; oracle ambiguity 21).
//! 3. Repeat { g_k = argmax Q; Q(g_i) ← max(0, Q(g_i) − Q(g_k)·exp(−‖g_k − g_i‖² / (2δ²))) } (Eq. 9)
//!    until max Q < 1e-3 · (initial max Q); the number of repetitions is the raw estimate.
//! 4. Guard: the estimate is capped at (numerical rank − 1), never below 1. A rank at or above
//!    the numerical rank of the subspace leaves GoDec nothing but rounding noise in S (oracle
//!    ambiguity 17). Numerical rank = #{σ_i > rtol · σ_1}, with σ from a Householder TSQR of the
//!    matrix (accurate far below √ε, unlike the Gram matrix), rtol = 1e-10 by default.
//!
//! Stability: k-means runs 8 restarts and is exactly invariant under a permutation of the
//! columns (see [`super::kmeans`]), so the estimate does not depend on the vertex order; its
//! canonical order is robust to rounding-level changes of the features, so a rotated, scaled
//! copy of a mesh gets the same clustering, hence the same rank (`examples/rank_study.rs`).
//! Different seeds still give different estimates (±1 typically: k-means local optima).

use super::kmeans::{KMeansParams, kmeans};
use crate::linalg::{MatRef, Par, dense};
use crate::{Error, Result};

/// Parameters of [`estimate_rank`] (defaults: the paper's K = 50, δ = 0.1, "≈ 0" = 1e-3).
#[derive(Clone, Debug, PartialEq)]
pub struct RankParams {
    /// K of k-means (clamped to the number of columns).
    pub n_clusters: usize,
    /// δ of Eq. 9, in units of the largest barycentre distance.
    pub delta: f64,
    /// Stop when max Q < stop_ratio · (initial max Q).
    pub stop_ratio: f64,
    /// k-means restarts (lowest inertia kept).
    pub restarts: usize,
    /// Seed of k-means.
    pub seed: u64,
    /// k-means restarts run on a stratified subsample of this many columns, then the winner is
    /// refined on all columns (`None`: restarts on all columns).
    pub kmeans_sample: Option<usize>,
    /// Lloyd iterations at most.
    pub max_iter: usize,
    /// k-means tolerance (relative, scikit-learn's rule).
    pub tol: f64,
    /// Relative singular-value tolerance of the numerical rank.
    pub rank_rtol: f64,
}

impl Default for RankParams {
    fn default() -> Self {
        RankParams {
            n_clusters: 50,
            delta: 0.1,
            stop_ratio: 1e-3,
            restarts: 8,
            seed: 0,
            kmeans_sample: Some(4096),
            max_iter: 300,
            tol: 1e-4,
            rank_rtol: 1e-10,
        }
    }
}

/// What [`estimate_rank`] found, so a caller can say why a rank was chosen.
#[derive(Clone, Debug)]
pub struct RankReport {
    /// The count of Eq. 9 suppressions (the paper's estimate).
    pub raw: usize,
    /// The rank to use: `raw` capped at `numerical_rank − 1`, at least 1.
    pub rank: usize,
    /// Whether the guard lowered `raw`.
    pub guarded: bool,
    /// #{σ_i > rank_rtol · σ_1}.
    pub numerical_rank: usize,
    /// All singular values of the matrix, nonincreasing.
    pub singular_values: Vec<f64>,
    /// Clusters k-means used (K, or fewer distinct columns).
    pub clusters: usize,
    /// Q of every cluster (shares, sum 1).
    pub populations: Vec<f64>,
    /// k-means inertia of the kept run.
    pub inertia: f64,
    /// Lloyd iterations of the kept run.
    pub kmeans_iterations: usize,
}

/// The rank estimate of §5.1 for the subspace matrix `x` (#features by #columns, the points
/// being its columns). See the module documentation for the rule and the guard.
pub fn estimate_rank(x: MatRef<'_, f64>, params: &RankParams, par: Par) -> Result<RankReport> {
    if x.nrows() == 0 || x.ncols() == 0 {
        return Err(Error::invalid(format!(
            "rank estimate of an empty {}x{} matrix",
            x.nrows(),
            x.ncols()
        )));
    }
    if !(params.delta.is_finite() && params.delta > 0.0) {
        return Err(Error::usage("rank estimate: delta must be > 0"));
    }
    if !(params.stop_ratio.is_finite() && params.stop_ratio > 0.0 && params.stop_ratio < 1.0) {
        return Err(Error::usage("rank estimate: stop ratio must lie in (0, 1)"));
    }
    // k-means and the guard's TSQR are independent: side by side under `par` (each reduces
    // over fixed chunks, so neither result depends on it).
    let km_params = KMeansParams {
        k: params.n_clusters.clamp(1, x.ncols()),
        restarts: params.restarts.max(1),
        max_iter: params.max_iter,
        tol: params.tol,
        seed: params.seed,
        sample: params.kmeans_sample,
        exhaustive: false,
    };
    let (km, nr) = crate::linalg::join(
        par,
        || kmeans(x, &km_params, par),
        || numerical_rank(x, params.rank_rtol, par),
    );
    let km = km?;
    let (numerical_rank, singular_values) = nr?;
    let total = x.ncols() as f64;
    let populations: Vec<f64> = km.counts.iter().map(|&c| c as f64 / total).collect();
    let raw = suppression_count(
        km.centers.as_ref(),
        &populations,
        params.delta,
        params.stop_ratio,
    );
    let cap = numerical_rank.saturating_sub(1).max(1);
    let rank = raw.clamp(1, cap);
    Ok(RankReport {
        raw,
        rank,
        guarded: rank != raw,
        numerical_rank,
        singular_values,
        clusters: km.centers.ncols(),
        populations,
        inertia: km.inertia,
        kmeans_iterations: km.iterations,
    })
}

/// Eq. 9 on given barycentres `centers` (#dims by K) with populations `q` (K): the number of
/// suppression steps until max Q < stop_ratio · (initial max Q). Distances are scaled so that
/// the largest barycentre distance is 1 (no scaling if all barycentres coincide). Ties of max Q
/// go to the lower cluster index. At most K steps (each step zeroes the chosen cluster).
pub fn suppression_count(
    centers: MatRef<'_, f64>,
    q: &[f64],
    delta: f64,
    stop_ratio: f64,
) -> usize {
    let k = centers.ncols();
    assert_eq!(k, q.len(), "one population per centre");
    if k == 0 {
        return 0;
    }
    let mut d2 = vec![0.0f64; k * k];
    let mut maxd2 = 0.0f64;
    for a in 0..k {
        for b in 0..k {
            let v: f64 = centers
                .col(a)
                .iter()
                .zip(centers.col(b).iter())
                .map(|(x, y)| (x - y) * (x - y))
                .sum();
            d2[a * k + b] = v;
            maxd2 = maxd2.max(v);
        }
    }
    let scale = if maxd2 > 0.0 { 1.0 / maxd2 } else { 1.0 };
    let mut q = q.to_vec();
    let q0 = q.iter().cloned().fold(0.0, f64::max);
    let mut count = 0;
    let two_d2 = 2.0 * delta * delta;
    loop {
        let (kmax, qmax) =
            q.iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |(bi, bv), (i, &v)| {
                    if v > bv { (i, v) } else { (bi, bv) }
                });
        if qmax < stop_ratio * q0 || qmax.is_nan() || qmax <= 0.0 || count >= k {
            break;
        }
        for i in 0..k {
            let w = (-d2[kmax * k + i] * scale / two_d2).exp();
            q[i] = (q[i] - qmax * w).max(0.0);
        }
        count += 1;
    }
    count
}

/// The numerical rank of `x` (any shape): #{σ_i > rtol · σ_1} (0 for x = 0), with all singular
/// values (nonincreasing), from a Householder TSQR (see [`dense::singular_values`]).
pub fn numerical_rank(x: MatRef<'_, f64>, rtol: f64, par: Par) -> Result<(usize, Vec<f64>)> {
    if !(rtol.is_finite() && rtol >= 0.0) {
        return Err(Error::usage(
            "numerical rank tolerance must be finite and >= 0",
        ));
    }
    for j in 0..x.ncols() {
        for i in 0..x.nrows() {
            if !x[(i, j)].is_finite() {
                return Err(Error::invalid(format!(
                    "numerical rank: non-finite entry in column {j}"
                )));
            }
        }
    }
    let s = dense::singular_values(x, par)?;
    let s1 = s.first().copied().unwrap_or(0.0);
    let r = if s1 > 0.0 {
        s.iter().filter(|&&v| v > rtol * s1).count()
    } else {
        0
    };
    Ok((r, s))
}
