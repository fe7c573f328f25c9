//! GoDec (Zhou & Tao, ICML 2011), the solver of the paper's Eq. 5:
//! `X = L + S + G`, rank(L) ≤ r, card(S) ≤ c.
//!
//! Semantics: those of the authors' `GoDec.m` (DESIGN.md §1, oracle README §7), line by line:
//!
//! ```text
//! L = X, S = 0
//! loop (it = 1, 2, …):
//!     Y2 = randn(n, r); (power+1) × { Y1 = L·Y2; Y2 = Lᵀ·Y1 }; Q = qr(Y2)      (BRP)
//!     L_new = L·Q·Qᵀ
//!     T = L − L_new + S;  L = L_new
//!     S = the `card` entries of T of largest |T| (S is rebuilt every iteration)
//!     T[those] = 0;  rmse = ‖T‖_F  (= ‖X − L − S‖_F)
//!     stop if rmse < error_bound (absolute; `relative`: rmse/‖X‖_F) or it > iter_max
//!     L = L + T
//! ```
//!
//! plus one stop of our own, off by default (`stall_window` 0), for iterates that no longer go
//! anywhere. `GoDec.m`'s absolute bound is never reached on real feature matrices (their
//! residual G is not small), and because the BRP draws a fresh test matrix every iteration the
//! iterates then only fluctuate around a stationary state. Every `w = stall_window` iterations
//! the *profile* of S is taken (Σ|S| per long-side column — Eq. 7/8 before the two columns of a
//! vertex are added) and its Pearson correlation `c` with the profile w iterations earlier. The
//! loop stops at a check (iteration ≥ 3w) when both
//! - the error stalls: the mean rmse of the last w iterations is not `stall_tol` (relative)
//!   below the mean of the w before, and
//! - S stopped settling: `c` is not `stall_corr_tol` above the previous check's `c` (while S
//!   still drifts towards its stationary state, successive profiles grow more alike; once there,
//!   their correlation is that of independent samples and stays flat).
//!
//! A converging run (error falling) is never stopped. `examples/godec_iterations.rs` measures
//! what the stop costs in saliency agreement (README "Defaults").
//!
//! on the tall orientation (the matrix is transposed when #rows < #cols, and transposed
//! consistently — the oracle notes a sizing bug of the MATLAB code there). Here `n` is the short
//! side, so Q is n × r.
//!
//! How it is computed (same mathematics, far less work — the feature matrices are 81 × 2n):
//! - `L = L + T` telescopes: before the projection of iteration k, `L = X − S_{k−1}` exactly, so
//!   L is never stored. With `A = X − S_{k−1}`, `L_new = Q·Qᵀ·A` (in the wide orientation) and the
//!   new residual is `T = X − L_new`.
//! - The BRP only needs `Y2 = (A·Aᵀ)^{power+1}·Y0`, and `A·Aᵀ = X·Xᵀ − X·Sᵀ − S·Xᵀ + S·Sᵀ` with `X·Xᵀ`
//!   computed once: a short-side × short-side Gram matrix updated from the sparse part, so power
//!   steps are free and one pass over X per iteration suffices. `LowRankStep::Svd` takes the top
//!   r eigenvectors of the same Gram matrix (the exact truncated SVD of A).
//! - Identically zero rows of X are dropped (their entries of L and S are exactly 0).
//! - Hard thresholding is a selection, not a sort: a strided sample of the columns estimates a
//!   safe lower bound of the threshold, the pass collects only entries above it, and
//!   `select_nth_unstable` finds the exact `card`-th largest among those (a histogram search is
//!   the fallback when the bound was too high).
//! - Ties in |T| are broken by position: the entry with the smaller column-major index of the
//!   working orientation wins. Exact zeros are never stored in S (fewer than `card` entries then).
//!
//! One iteration, step by step:
//! 1. BRP on the #dc × #dc Gram matrix (no pass over X).
//! 2. The threshold estimate: the residual of ~1% of the columns (strided sample), to get a
//!    safe lower bound of the `card`-th largest |T|.
//! 3. The main pass, the only full pass over X, in fixed column chunks (in parallel): per
//!    column z = Qᵀ(x − s_prev) (straight into the output Z), t = x − Q z, the candidates
//!    |t| ≥ the bound with their contributions t·x to C = X S̃ᵀ, and Σ t² of the rest. Ranks
//!    ≤ 8 use one fused AVX2 kernel per column. Larger ranks work on blocks of 256 columns
//!    with two GEMMs: `Z = Qᵀ X_b` read from X where it lies (no copy), then `T = Q Z` into a
//!    buffer and `t = x − t` fused with the candidate masks; this gives the bits of "copy X_b,
//!    then `T += −1·Q Z`", because faer rounds each entry's product the same whether it replaces
//!    or adds, and `x + (−p) = x − p` (only where faer's blocked kernel runs; the
//!    matrix-vector and small-matrix shapes keep the copy and the accumulating GEMM).
//! 4. The selection of S among the candidates (`select_nth_unstable` on their keys).
//! 5. The next Gram matrix: `S Sᵀ` and the correction of C for the rejected candidates are
//!    independent and run side by side on two threads.
//!
//! Determinism: the random test matrices come from ChaCha8 seeded with `seed`; all parallel
//! work is split into chunks fixed by the shape and reduced in chunk order, so the output is
//! bit-identical for the same input and seed whatever `par` is.

use super::{LowRank, SparsePart};
use crate::linalg::{Mat, MatMut, MatRef, Par, col_slice, col_slice_mut, dense};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// How the rank-r step of each iteration is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LowRankStep {
    /// Bilateral random projection with the power scheme and QR (`GoDec.m`; the default).
    Brp,
    /// The exact truncated SVD (deterministic without an RNG; for cross-checks).
    Svd,
}

/// Parameters of [`godec`]. `GodecParams::new(rank, card)` sets the `GoDec.m` defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct GodecParams {
    /// r: the rank bound of L (≥ 1, ≤ min(#rows, #cols)).
    pub rank: usize,
    /// c: the cardinality bound of S (the paper: 5n per subspace).
    pub card: usize,
    /// Power-scheme steps of the BRP (default 0).
    pub power: usize,
    /// Stop after iteration `iter_max + 1` at the latest (default 100, i.e. 101 iterations).
    pub iter_max: usize,
    /// Stop when ‖X − L − S‖_F < error_bound (default 1e-3, absolute as in `GoDec.m`).
    pub error_bound: f64,
    /// Compare ‖X − L − S‖_F / ‖X‖_F with `error_bound` instead (default false).
    pub relative: bool,
    /// w of the stall stop (module documentation; default 0 = off, as `GoDec.m`).
    pub stall_window: usize,
    /// Relative decrease of the windowed mean rmse below which the error counts as stalled
    /// (default 0.01).
    pub stall_tol: f64,
    /// Increase of the successive-profile correlation below which S counts as settled
    /// (default 1e-3).
    pub stall_corr_tol: f64,
    /// Seed of the BRP's Gaussian test matrices.
    pub seed: u64,
    /// BRP (default) or exact SVD.
    pub lowrank: LowRankStep,
}

impl GodecParams {
    /// rank r, cardinality c, and the `GoDec.m` defaults for everything else.
    pub fn new(rank: usize, card: usize) -> Self {
        GodecParams {
            rank,
            card,
            power: 0,
            iter_max: 100,
            error_bound: 1e-3,
            relative: false,
            stall_window: 0,
            stall_tol: 0.01,
            stall_corr_tol: 1e-3,
            seed: 0,
            lowrank: LowRankStep::Brp,
        }
    }
}

/// Output of [`godec`]: `X ≈ L + S`, both in the orientation of the input.
#[derive(Clone, Debug)]
pub struct GodecResult {
    /// L, #rows by #cols, as factors (`low_rank.to_dense(par)` for the matrix).
    pub low_rank: LowRank,
    /// S, #rows by #cols, at most `card` stored entries.
    pub sparse: SparsePart,
    /// Iterations run (≤ iter_max + 1).
    pub iterations: usize,
    /// ‖X − L − S‖_F after every iteration.
    pub rmse: Vec<f64>,
    /// ‖X‖_F.
    pub x_norm: f64,
    /// Whether the error bound (rather than the iteration cap or the stall stop) stopped the
    /// loop.
    pub converged: bool,
    /// Whether the stall stop ended the loop.
    pub stalled: bool,
    /// The number of factor columns used: min(rank, number of nonzero rows on the short side).
    pub rank_used: usize,
    /// Iterations whose sampled threshold bound was too high, so that the exact histogram
    /// search and a second pass over X were needed (a cost figure; the result is the same).
    pub threshold_fallbacks: usize,
}

impl GodecResult {
    /// ‖X − L − S‖_F / ‖X‖_F at the end (0 for X = 0).
    pub fn relative_error(&self) -> f64 {
        let e = self.rmse.last().copied().unwrap_or(0.0);
        if self.x_norm > 0.0 {
            e / self.x_norm
        } else {
            0.0
        }
    }
}

/// Columns per block of the GEMM path (rank > `SMALL_RANK`): two #dc × BLOCK buffers in L2.
const BLOCK: usize = 256;

/// Ranks up to this use the fused per-column kernel; larger ones blocked GEMMs.
const SMALL_RANK: usize = 8;

/// GoDec of `x` (#rows by #cols): see the module documentation for the exact semantics.
///
/// Errors: an empty matrix, non-finite entries, `rank` 0 or above min(#rows, #cols), a negative
/// or non-finite `error_bound`, or a numerical failure of the small dense factorizations.
pub fn godec(x: MatRef<'_, f64>, params: &GodecParams, par: Par) -> Result<GodecResult> {
    let (m, n) = x.shape();
    if m == 0 || n == 0 {
        return Err(Error::invalid(format!("GoDec of an empty {m}x{n} matrix")));
    }
    if params.rank == 0 || params.rank > m.min(n) {
        return Err(Error::usage(format!(
            "GoDec rank {} must be between 1 and min(rows, cols) = {}",
            params.rank,
            m.min(n)
        )));
    }
    if !(params.stall_tol.is_finite() && params.stall_tol >= 0.0 && params.stall_tol < 1.0) {
        return Err(Error::usage(format!(
            "GoDec stall tolerance {} must lie in [0, 1)",
            params.stall_tol
        )));
    }
    if !(params.stall_corr_tol.is_finite() && params.stall_corr_tol >= 0.0) {
        return Err(Error::usage(format!(
            "GoDec stall correlation tolerance {} must be finite and >= 0",
            params.stall_corr_tol
        )));
    }
    if !(params.error_bound.is_finite() && params.error_bound >= 0.0) {
        return Err(Error::usage(format!(
            "GoDec error bound {} must be finite and >= 0",
            params.error_bound
        )));
    }
    // Working orientation: d (short side, the BRP's n) rows, nc (long side) columns.
    let transposed = m >= n;
    let w = if transposed { x.transpose() } else { x };
    if w.ncols() > u32::MAX as usize {
        return Err(Error::resource(
            "GoDec: more than 2^32 columns on the long side",
        ));
    }
    let prob = Problem::new(w)?;
    let out = run(&prob, params, par)?;
    Ok(out.into_result(&prob, transposed, m, n, par))
}

/// Position `(column, compact row)` packed as `column << 32 | row`: the order of the packed
/// keys is the column-major order, and unpacking needs no division.
#[inline]
fn pack(j: usize, k: usize) -> u64 {
    ((j as u64) << 32) | k as u64
}

#[inline]
fn unpack(i: u64) -> (usize, usize) {
    ((i >> 32) as usize, (i & 0xffff_ffff) as usize)
}

/// The working matrix restricted to its nonzero rows.
struct Problem<'a> {
    w: MatRef<'a, f64>,
    /// Rows of `w` that are not identically zero; compact row k is `w` row `rows[k]`.
    rows: Vec<usize>,
    /// #rows, and #rows rounded up to a multiple of 4 (the kernels' vector length).
    dc: usize,
    dcp: usize,
    data: Data<'a>,
    /// ‖X‖_F.
    norm: f64,
}

/// Where the compact columns live.
enum Data<'a> {
    /// `w` itself: contiguous columns and no zero row.
    Direct(MatRef<'a, f64>),
    /// A copy of the nonzero rows, `dcp` values per column (zero padded).
    Compact(Vec<f64>),
}

impl<'a> Problem<'a> {
    fn new(w: MatRef<'a, f64>) -> Result<Self> {
        let d = w.nrows();
        let nc = w.ncols();
        let mut nonzero = vec![false; d];
        let mut sumsq = 0.0f64;
        for j in 0..nc {
            for (i, nz) in nonzero.iter_mut().enumerate() {
                let v = w[(i, j)];
                if !v.is_finite() {
                    return Err(Error::invalid(format!(
                        "GoDec input has a non-finite entry ({v}) in column {j}"
                    )));
                }
                if v != 0.0 {
                    *nz = true;
                    sumsq += v * v;
                }
            }
        }
        if !sumsq.is_finite() {
            return Err(Error::numerical(
                "GoDec input too large: its squared Frobenius norm overflows",
            ));
        }
        let rows: Vec<usize> = (0..d).filter(|&i| nonzero[i]).collect();
        let dc = rows.len();
        let dcp = dc.div_ceil(4) * 4;
        let direct = dc == d && w.row_stride() == 1;
        let data = if direct {
            Data::Direct(w)
        } else {
            let mut buf = vec![0.0f64; dcp * nc];
            for (j, col) in buf.chunks_exact_mut(dcp.max(1)).enumerate().take(nc) {
                for (o, &r) in col.iter_mut().zip(&rows) {
                    *o = w[(r, j)];
                }
            }
            Data::Compact(buf)
        };
        Ok(Problem {
            w,
            rows,
            dc,
            dcp,
            data,
            norm: sumsq.sqrt(),
        })
    }

    fn nc(&self) -> usize {
        self.w.ncols()
    }

    /// Compact column j: at least #dc values (exactly #dcp, zero padded, when compact).
    #[inline]
    fn col(&self, j: usize) -> &[f64] {
        match &self.data {
            Data::Direct(w) => w
                .col(j)
                .try_as_col_major()
                .expect("direct data has contiguous columns")
                .as_slice(),
            Data::Compact(buf) => &buf[j * self.dcp..(j + 1) * self.dcp],
        }
    }

    /// Compact column j as #dcp values (copied into `buf` when padding is needed).
    #[inline]
    fn col_padded<'b>(&'b self, j: usize, buf: &'b mut [f64]) -> &'b [f64] {
        let c = self.col(j);
        if c.len() == self.dcp {
            c
        } else {
            buf[..self.dc].copy_from_slice(&c[..self.dc]);
            buf[self.dc..self.dcp].fill(0.0);
            &buf[..self.dcp]
        }
    }

    /// Columns `[j0, j0 + w)`: #dc (direct) or #dcp (compact) rows.
    fn block(&self, j0: usize, w: usize) -> MatRef<'_, f64> {
        match &self.data {
            Data::Direct(m) => m.subcols(j0, w),
            Data::Compact(buf) => MatRef::from_column_major_slice(
                &buf[j0 * self.dcp..(j0 + w) * self.dcp],
                self.dcp,
                w,
            ),
        }
    }

    /// The compact Gram matrix `Xc Xcᵀ` (#dc by #dc).
    fn gram(&self, par: Par) -> Mat<f64> {
        let all = self.block(0, self.nc());
        let g = dense::gram(all, par);
        g.as_ref().submatrix(0, 0, self.dc, self.dc).to_owned()
    }
}

/// The sparse part in compact coordinates: entry p is at `unpack(idx[p])`, sorted by `idx`.
#[derive(Clone, Default)]
struct Sparse {
    idx: Vec<u64>,
    val: Vec<f64>,
}

impl Sparse {
    /// Position of the first entry of column j (or later).
    #[inline]
    fn start_of(&self, j: usize) -> usize {
        self.idx.partition_point(|&i| i < pack(j, 0))
    }
}

/// Internal result in working coordinates.
struct RunOut {
    q: Mat<f64>,
    z: Vec<f64>,
    r: usize,
    s: Sparse,
    rmse: Vec<f64>,
    converged: bool,
    stalled: bool,
    fallbacks: usize,
}

impl RunOut {
    fn into_result(
        self,
        prob: &Problem<'_>,
        transposed: bool,
        m: usize,
        n: usize,
        par: Par,
    ) -> GodecResult {
        let d = prob.w.nrows();
        let nc = prob.nc();
        let r = self.r;
        // Lift Q to all d rows.
        let mut qfull = Mat::<f64>::zeros(d, r);
        for (k, &row) in prob.rows.iter().enumerate() {
            for c in 0..r {
                qfull[(row, c)] = self.q[(k, c)];
            }
        }
        let zmat = Mat::from_fn(r, nc, |c, j| self.z[j * r + c]);
        let low_rank = if transposed {
            LowRank {
                left: zmat.transpose().to_owned(),
                right: qfull.transpose().to_owned(),
            }
        } else {
            LowRank {
                left: qfull,
                right: zmat,
            }
        };
        let entries = self.s.idx.iter().zip(&self.s.val).map(|(&i, &v)| {
            let (j, k) = unpack(i);
            (prob.rows[k], j, v)
        });
        let sparse = if transposed {
            // working (row, col) = (input col, input row): re-sort into input column-major order.
            let mut t: Vec<(usize, usize, f64)> = entries.map(|(a, b, v)| (b, a, v)).collect();
            if let Par::Rayon(_) = par {
                use rayon::slice::ParallelSliceMut;
                t.par_sort_unstable_by_key(|e| (e.1, e.0));
            } else {
                t.sort_unstable_by_key(|e| (e.1, e.0));
            }
            SparsePart::from_sorted_triplets(m, n, t)
        } else {
            SparsePart::from_sorted_triplets(m, n, entries)
        }
        .expect("GoDec builds its sparse part in order");
        GodecResult {
            low_rank,
            sparse,
            iterations: self.rmse.len(),
            x_norm: prob.norm,
            rmse: self.rmse,
            converged: self.converged,
            stalled: self.stalled,
            rank_used: r,
            threshold_fallbacks: self.fallbacks,
        }
    }
}

fn run(prob: &Problem<'_>, params: &GodecParams, par: Par) -> Result<RunOut> {
    let d = prob.w.nrows();
    let nc = prob.nc();
    let dc = prob.dc;
    let r = params.rank.min(dc.max(1));
    if dc == 0 {
        // X = 0: L = 0, S = 0 after one iteration.
        return Ok(RunOut {
            q: Mat::zeros(0, r),
            z: vec![0.0; r * nc],
            r,
            s: Sparse::default(),
            rmse: vec![0.0],
            converged: params.error_bound > 0.0,
            stalled: false,
            fallbacks: 0,
        });
    }
    let g0 = prob.gram(par);
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let chunks = dense::column_chunks(nc, 2048, 64);
    let mut s = Sparse::default();
    let mut g = g0.clone();
    let mut z = vec![0.0f64; r * nc];
    let mut rmse = Vec::new();
    let converged;
    let mut stalled = false;
    let mut watch = StallWatch::default();
    let mut q;
    let mut it = 1usize;
    let mut prev_key: Option<u64> = None;
    let mut fallbacks = 0usize;
    loop {
        crate::cancel::check()?;
        // Rank-r step from the Gram matrix of A = X − S.
        q = match params.lowrank {
            LowRankStep::Brp => {
                // Y0 = randn(d, r) over all d rows (zero rows of X do not contribute).
                let y0full = Mat::<f64>::from_fn(d, r, |_, _| StandardNormal.sample(&mut rng));
                let mut y = Mat::from_fn(dc, r, |k, c| y0full[(prob.rows[k], c)]);
                for _ in 0..=params.power {
                    y = dense::mul(g.as_ref(), y.as_ref(), Par::Seq);
                }
                if y.norm_max().is_nan() {
                    return Err(Error::numerical(
                        "GoDec: the random projection is not finite",
                    ));
                }
                dense::thin_q(y.as_ref())
            }
            LowRankStep::Svd => {
                let (_, v) = dense::sym_eigen_desc(g.as_ref())?;
                v.as_ref().subcols(0, r).to_owned()
            }
        };
        let ctx = Ctx::new(prob, q.as_ref(), &s);
        let card = params.card;
        let key_lo = if card == 0 {
            u64::MAX
        } else {
            ctx.estimate_key_lo(card, prev_key, par)
        };
        let mut pass = ctx.main_pass(&chunks, key_lo, card, &mut z, par);
        let total: usize = pass.iter().map(|p| p.cand_idx.len()).sum();
        if total < card && key_lo > 1 {
            // The sampled bound was too high: find the exact threshold and pass again.
            fallbacks += 1;
            let exact = ctx.exact_key_lo(&chunks, card, par);
            pass = ctx.main_pass(&chunks, exact, card, &mut z, par);
        }
        let sel = select(&pass, card);
        let mut sumsq: f64 = pass.iter().map(|p| p.sumsq).sum();
        sumsq += sel.rejected_sumsq;
        let e = sumsq.sqrt();
        if !e.is_finite() {
            return Err(Error::numerical("GoDec: the residual is not finite"));
        }
        rmse.push(e);
        let stop_err = if params.relative {
            prob.norm > 0.0 && e / prob.norm < params.error_bound || e == 0.0
        } else {
            e < params.error_bound
        };
        s = sel.s;
        if stop_err || it > params.iter_max {
            converged = stop_err;
            break;
        }
        if watch.check(&rmse, &s, nc, params) {
            converged = false;
            stalled = true;
            break;
        }
        // Gram matrix of the next A = X − S: G0 − C − Cᵀ + S Sᵀ, with C = X Sᵀ accumulated in the
        // pass over the candidates and corrected for the rejected ones.
        let dcp = prob.dcp;
        let mut c = vec![0.0f64; dcp * dcp];
        for p in &pass {
            for (a, b) in c.iter_mut().zip(&p.c) {
                *a += b;
            }
        }
        // S Sᵀ and the correction of C are independent: side by side on two threads.
        let ((), ss) = crate::linalg::join(
            par,
            || correct_rejected(prob, &sel.rejected, &mut c),
            || sparse_gram(&s, dc),
        );
        g = next_gram(&g0, &c, dcp, &ss, dc);
        prev_key = sel.threshold;
        it += 1;
    }
    Ok(RunOut {
        q,
        z,
        r,
        s,
        rmse,
        converged,
        stalled,
        fallbacks,
    })
}

/// The state of the stall stop (module documentation): the previous profile of S and the
/// previous correlation of successive profiles.
#[derive(Default)]
struct StallWatch {
    profile: Option<Vec<f64>>,
    corr: Option<f64>,
}

impl StallWatch {
    /// After `rmse.len()` iterations with sparse part `s` (`nc` long-side columns): whether the
    /// stall stop ends the loop now. Does work only at multiples of the window.
    fn check(&mut self, rmse: &[f64], s: &Sparse, nc: usize, params: &GodecParams) -> bool {
        let (it, w) = (rmse.len(), params.stall_window);
        if w == 0 || it % w != 0 {
            return false;
        }
        let mut profile = vec![0.0f64; nc];
        for (&i, &v) in s.idx.iter().zip(&s.val) {
            profile[unpack(i).0] += v.abs();
        }
        let corr = self
            .profile
            .as_ref()
            .map(|p| crate::stats::pearson(&profile, p));
        let settled = match (corr, self.corr) {
            (Some(c), Some(prev)) => c <= prev + params.stall_corr_tol,
            _ => false,
        };
        let error_stalled = it >= 2 * w && {
            let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
            mean(&rmse[it - w..]) > (1.0 - params.stall_tol) * mean(&rmse[it - 2 * w..it - w])
        };
        self.profile = Some(profile);
        self.corr = corr;
        settled && error_stalled
    }
}

/// The lower triangle of `S Sᵀ = Σ_j s_j s_jᵀ` (#dc by #dc, column-major; each entry summed
/// over the columns j in order).
fn sparse_gram(s: &Sparse, dc: usize) -> Vec<f64> {
    let mut ss = vec![0.0f64; dc * dc];
    let n = s.idx.len();
    let mut p = 0;
    while p < n {
        let j = s.idx[p] >> 32;
        let mut q = p + 1;
        while q < n && s.idx[q] >> 32 == j {
            q += 1;
        }
        let (idx, vals) = (&s.idx[p..q], &s.val[p..q]);
        for (b, (&ib, &vb)) in idx.iter().zip(vals).enumerate() {
            let col = &mut ss[unpack(ib).1 * dc..][..dc];
            // rows ka ≥ kb (the entries of a column are sorted by row)
            for (&ia, &va) in idx[b..].iter().zip(&vals[b..]) {
                col[unpack(ia).1] += va * vb;
            }
        }
        p = q;
    }
    ss
}

/// `G0 − C − Cᵀ + S Sᵀ`, exactly symmetric. `c` is column-major with leading dimension `ldc`,
/// `ss` the lower triangle of `S Sᵀ` ([`sparse_gram`]).
fn next_gram(g0: &Mat<f64>, c: &[f64], ldc: usize, ss: &[f64], dc: usize) -> Mat<f64> {
    let mut g = Mat::<f64>::zeros(dc, dc);
    for b in 0..dc {
        for a in b..dc {
            let v = g0[(a, b)] - c[b * ldc + a] - c[a * ldc + b] + ss[b * dc + a];
            g[(a, b)] = v;
            g[(b, a)] = v;
        }
    }
    g
}

/// Remove the contributions `t · x_j` of rejected candidates from C (column k of C). The
/// rejected entries come in column order; the columns they need are prefetched a few
/// entries ahead (they are no longer in cache after the pass).
fn correct_rejected(prob: &Problem<'_>, rejected: &[(u64, f64)], c: &mut [f64]) {
    let dc = prob.dc;
    let ldc = prob.dcp;
    const AHEAD: usize = 8;
    for (p, &(idx, t)) in rejected.iter().enumerate() {
        if let Some(&(ahead, _)) = rejected.get(p + AHEAD) {
            prefetch(&prob.col(unpack(ahead).0)[..dc]);
        }
        let (j, k) = unpack(idx);
        let x = &prob.col(j)[..dc];
        for (cv, xv) in c[k * ldc..k * ldc + dc].iter_mut().zip(x) {
            *cv -= t * xv;
        }
    }
}

/// Hint the CPU to load `s` into cache (no effect where unsupported).
#[inline]
fn prefetch(s: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let mut i = 0;
        while i < s.len() {
            // SAFETY: prefetching is a hint and never faults; the address is inside `s`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(s.as_ptr().add(i).cast::<i8>()) };
            i += 8;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = s;
}

/// Result of the main pass over one chunk of columns.
struct ChunkPass {
    /// Candidates (|t| ≥ the lower bound, t ≠ 0) in index order.
    cand_idx: Vec<u64>,
    cand_val: Vec<f64>,
    /// Σ t² over the entries that are not candidates.
    sumsq: f64,
    /// X S̃ᵀ for the candidate set S̃ (#dcp by #dcp, column-major, zero beyond #dc): Σ over
    /// candidates (k, j, t) of t · x_j added to column k.
    c: Vec<f64>,
}

/// The columns of a block: `j0 + jj`, or `list[jj]`.
#[derive(Clone, Copy)]
enum Cols<'c> {
    Range(usize),
    List(&'c [usize]),
}

impl Cols<'_> {
    #[inline]
    fn get(&self, jj: usize) -> usize {
        match self {
            Cols::Range(j0) => j0 + jj,
            Cols::List(l) => l[jj],
        }
    }
}

/// One iteration's fixed data: the basis Q (#dc by r) and the previous sparse part.
struct Ctx<'a, 'p> {
    prob: &'a Problem<'p>,
    q: MatRef<'a, f64>,
    /// Q column-major with #dcp rows (zero padded), and row-major (#dc × r).
    qc: Vec<f64>,
    qr: Vec<f64>,
    r: usize,
    s_prev: &'a Sparse,
    avx2: bool,
}

/// Per-task scratch.
struct Scratch {
    xpad: Vec<f64>,
    t: Vec<f64>,
    z: Vec<f64>,
    /// Candidate bitset (bit k set iff entry k is a candidate), 64 entries per word.
    hits: Vec<u64>,
    /// GEMM path: gathered block (allocated on first use), residual block (#dcp rows, zero
    /// padded), Z block.
    xb: Mat<f64>,
    tb: Mat<f64>,
    zb: Mat<f64>,
}

impl<'a, 'p> Ctx<'a, 'p> {
    fn new(prob: &'a Problem<'p>, q: MatRef<'a, f64>, s_prev: &'a Sparse) -> Self {
        let (dc, dcp, r) = (prob.dc, prob.dcp, q.ncols());
        let mut qc = vec![0.0; dcp * r];
        let mut qr = vec![0.0; dc * r];
        for c in 0..r {
            for k in 0..dc {
                qc[c * dcp + k] = q[(k, c)];
                qr[k * r + c] = q[(k, c)];
            }
        }
        Ctx {
            prob,
            q,
            qc,
            qr,
            r,
            s_prev,
            avx2: crate::linalg::has_avx2_fma(),
        }
    }

    fn scratch(&self) -> Scratch {
        let (dcp, r) = (self.prob.dcp, self.r);
        let big = r > SMALL_RANK;
        Scratch {
            xpad: vec![0.0; dcp],
            t: vec![0.0; dcp],
            z: vec![0.0; r],
            hits: vec![0; dcp.div_ceil(64)],
            xb: Mat::zeros(0, 0),
            tb: Mat::zeros(if big { dcp } else { 0 }, if big { BLOCK } else { 0 }),
            zb: Mat::zeros(if big { r } else { 0 }, if big { BLOCK } else { 0 }),
        }
    }

    /// Calls `f(j, x, t, hits, sumsq)` for each of the `w` columns `cols`, with x the compact
    /// column (#dc values or more; zero beyond #dc), t = x − Q z its residual (#dcp values, zero
    /// beyond #dc), `hits` the bitset of the entries with |t| ≥ `lo`, and `sumsq` the sum of t²
    /// over the other entries (four lanes, in a fixed order). z = Qᵀ (x − s_prev) (r values per
    /// column) goes to `zout` (r by w, column-major) when given. For `Cols::Range`, `sp` is the
    /// position of the first previous sparse entry of the first column and is advanced past the
    /// block.
    #[allow(clippy::too_many_arguments)]
    fn for_each_residual(
        &self,
        cols: Cols<'_>,
        w: usize,
        lo: f64,
        sp: &mut usize,
        sc: &mut Scratch,
        zout: Option<&mut [f64]>,
        mut f: impl FnMut(usize, &[f64], &[f64], &[u64], f64),
    ) {
        let prob = self.prob;
        let (dc, dcp, r) = (prob.dc, prob.dcp, self.r);
        let s = self.s_prev;
        let entries_of = |j: usize, sp: &mut usize| -> (usize, usize) {
            let a = match cols {
                Cols::Range(_) => *sp,
                Cols::List(_) => s.start_of(j),
            };
            let end = pack(j + 1, 0);
            let mut b = a;
            while b < s.idx.len() && s.idx[b] < end {
                b += 1;
            }
            if let Cols::Range(_) = cols {
                *sp = b;
            }
            (a, b)
        };
        if r <= SMALL_RANK {
            let mut zout = zout;
            for jj in 0..w {
                let j = cols.get(jj);
                let (a, b) = entries_of(j, sp);
                let Scratch {
                    xpad, t, z, hits, ..
                } = sc;
                let z = match zout.as_deref_mut() {
                    Some(zo) => &mut zo[jj * r..(jj + 1) * r],
                    None => &mut z[..],
                };
                let x = prob.col_padded(j, xpad);
                let sumsq = residual_col(
                    self.avx2,
                    &self.qc,
                    &self.qr,
                    dcp,
                    r,
                    x,
                    &s.idx[a..b],
                    &s.val[a..b],
                    lo,
                    z,
                    t,
                    hits,
                );
                f(j, x, t, hits, sumsq);
            }
            return;
        }
        // Blocked GEMMs for larger ranks: Z = Qᵀ X_b, corrected for the previous sparse part,
        // then T = X_b − Q Z. A range of columns is read where X lies (no copy); a list of
        // columns is gathered into `xb`.
        let q = self.q;
        let Scratch {
            xb, tb, zb, hits, ..
        } = sc;
        let xblk: MatRef<'_, f64> = match cols {
            Cols::Range(j0) => prob.block(j0, w),
            Cols::List(list) => {
                if xb.ncols() < w {
                    *xb = Mat::zeros(dcp, BLOCK);
                }
                for (jj, &j) in list[..w].iter().enumerate() {
                    col_slice_mut(xb.as_mut(), jj)[..dc].copy_from_slice(&prob.col(j)[..dc]);
                }
                xb.as_ref().subcols(0, w)
            }
        };
        let mut zm = match zout {
            Some(zo) => MatMut::from_column_major_slice_mut(&mut zo[..r * w], r, w),
            None => zb.as_mut().subcols_mut(0, w),
        };
        dense::matmul(
            zm.as_mut(),
            dense::Accum::Replace,
            q.transpose(),
            xblk.subrows(0, dc),
            1.0,
            Par::Seq,
        );
        for jj in 0..w {
            let (a, b) = entries_of(cols.get(jj), sp);
            let zc = col_slice_mut(zm.as_mut(), jj);
            for p in a..b {
                let k = unpack(s.idx[p]).1;
                let v = s.val[p];
                for (zv, qv) in zc.iter_mut().zip(&self.qr[k * r..(k + 1) * r]) {
                    *zv -= v * qv;
                }
            }
        }
        let tm = tb.as_mut().subrows_mut(0, dc).subcols_mut(0, w);
        if gemm_replace_is_exact(dc, w, r) {
            // T_b = Q Z into the buffer, then t = x − t fused with the masks: the same bits as
            // the copy of X_b followed by T_b += −1 · Q Z (the GEMM rounds its product the same
            // in both modes, and x + (−p) = x − p; `tests::replace_gemm_then_subtract_is_exact`).
            dense::matmul(tm, dense::Accum::Replace, q, zm.as_ref(), 1.0, Par::Seq);
            for jj in 0..w {
                let x = col_slice(xblk, jj);
                let t = col_slice_mut(tb.as_mut(), jj);
                let sumsq = sub_masks(self.avx2, &x[..dc], t, lo, hits);
                f(cols.get(jj), x, t, hits, sumsq);
            }
        } else {
            // Shapes where faer takes its matrix-vector or small-matrix kernels: the copy and
            // the accumulating GEMM, as always.
            let mut tm = tm;
            tm.copy_from(xblk.subrows(0, dc));
            dense::matmul(tm, dense::Accum::Add, q, zm.as_ref(), -1.0, Par::Seq);
            for jj in 0..w {
                let x = col_slice(xblk, jj);
                let t = col_slice(tb.as_ref(), jj);
                let sumsq = masks(self.avx2, t, lo, hits);
                f(cols.get(jj), x, t, hits, sumsq);
            }
        }
    }

    /// Runs `f` over all columns of chunk `(j0, j1)` in blocks; z of the chunk's columns goes
    /// to `zs` (r by j1 − j0, column-major) when given.
    fn for_chunk(
        &self,
        (j0, j1): (usize, usize),
        lo: f64,
        sc: &mut Scratch,
        mut zs: Option<&mut [f64]>,
        mut f: impl FnMut(usize, &[f64], &[f64], &[u64], f64),
    ) {
        let r = self.r;
        let mut sp = self.s_prev.start_of(j0);
        let mut j = j0;
        while j < j1 {
            let w = (j1 - j).min(BLOCK);
            let zout = zs
                .as_deref_mut()
                .map(|z| &mut z[(j - j0) * r..(j - j0 + w) * r]);
            self.for_each_residual(Cols::Range(j), w, lo, &mut sp, sc, zout, &mut f);
            j += w;
        }
    }

    /// The pass over all columns: writes z into `zall` (r × nc, column-major), collects the
    /// candidates with key ≥ `key_lo`, sums the squares of the rest and accumulates X S̃ᵀ.
    fn main_pass(
        &self,
        chunks: &[(usize, usize)],
        key_lo: u64,
        card: usize,
        zall: &mut [f64],
        par: Par,
    ) -> Vec<ChunkPass> {
        let expected_per_col = (card / self.prob.nc().max(1)) * 5 / 4 + 1;
        let dcp = self.prob.dcp;
        let r = self.r;
        let lo = f64::from_bits(key_lo.max(1));
        let width = chunks.first().map(|c| c.1 - c.0).unwrap_or(1);
        let work = |ci: usize, zs: &mut [f64]| -> ChunkPass {
            let (a, b) = chunks[ci];
            let expect = (b - a) * expected_per_col + 64;
            let mut out = ChunkPass {
                cand_idx: Vec::with_capacity(expect),
                cand_val: Vec::with_capacity(expect),
                sumsq: 0.0,
                c: vec![0.0; dcp * dcp],
            };
            let mut sc = self.scratch();
            self.for_chunk(chunks[ci], lo, &mut sc, Some(zs), |j, x, t, hits, sumsq| {
                out.sumsq += sumsq;
                emit_candidates(self.avx2, t, x, dcp, hits, pack(j, 0), &mut out);
            });
            out
        };
        let zchunks: Vec<&mut [f64]> = zall.chunks_mut(width * r).collect();
        debug_assert_eq!(zchunks.len(), chunks.len());
        match par {
            Par::Seq => zchunks
                .into_iter()
                .enumerate()
                .map(|(ci, zs)| work(ci, zs))
                .collect(),
            Par::Rayon(_) => {
                use rayon::prelude::*;
                zchunks
                    .into_par_iter()
                    .enumerate()
                    .map(|(ci, zs)| work(ci, zs))
                    .collect()
            }
        }
    }

    /// Keys (`|t|.to_bits()`) ≥ `floor` (≥ 1) of the residual in the columns `cols`.
    fn keys_of_columns(&self, cols: &[usize], floor: u64, par: Par) -> Vec<u64> {
        let floor = floor.max(1);
        let pieces = dense::column_chunks(cols.len(), BLOCK, 64);
        let parts = dense::par_map(pieces.len(), par, |pi| {
            let (a, b) = pieces[pi];
            let mut keys = Vec::new();
            let mut sc = self.scratch();
            let mut p = a;
            while p < b {
                let w = (b - p).min(BLOCK);
                let mut sp = 0;
                self.for_each_residual(
                    Cols::List(&cols[p..p + w]),
                    w,
                    f64::INFINITY,
                    &mut sp,
                    &mut sc,
                    None,
                    |_, _, t, _, _| {
                        keys.extend(t.iter().map(|v| v.abs().to_bits()).filter(|&k| k >= floor));
                    },
                );
                p += w;
            }
            keys
        });
        parts.concat()
    }

    /// A lower bound of the `card`-th largest key, estimated on a strided sample of columns so
    /// that the pass collects all of S plus a few percent: the sample's k-th largest key where
    /// k exceeds the expected count above the threshold by 3 standard deviations (the spread
    /// of per-column counts taken from the previous S, or its upper bound #dc·count at first).
    /// `prev` (the previous threshold key) only narrows which sample keys are kept.
    fn estimate_key_lo(&self, card: usize, prev: Option<u64>, par: Par) -> u64 {
        let nc = self.prob.nc();
        let dc = self.prob.dc;
        let s_prev = self.s_prev;
        let ns = nc.min(1024.max(nc / 128));
        let cols: Vec<usize> = (0..ns).map(|i| i * nc / ns).collect();
        let mu = card as f64 * ns as f64 / nc as f64;
        // Variance of the number of S entries per column.
        let var_c = if s_prev.idx.is_empty() {
            dc as f64 * card as f64 / nc as f64
        } else {
            let mean = s_prev.idx.len() as f64 / nc as f64;
            // Σ (entries per column)², in integers: the same value as the f64 sum, whose
            // partial sums are integers below 2^53 and so exact.
            let mut sq = 0u64;
            let mut run = 0u64;
            let mut prev = u64::MAX;
            for &i in &s_prev.idx {
                let j = i >> 32;
                if j != prev {
                    sq += run * run;
                    run = 0;
                    prev = j;
                }
                run += 1;
            }
            sq += run * run;
            (sq as f64 / nc as f64 - mean * mean).max(mean)
        };
        let sd = (ns as f64 * var_c).sqrt();
        let k = (mu + 3.0 * sd + 8.0).ceil() as usize;
        // Keep only sample keys above a quarter of the previous threshold (far below any
        // plausible new one); if that leaves too few, keep all.
        let floor = prev.map_or(1, |p| (f64::from_bits(p) * 0.25).to_bits().max(1));
        let mut keys = self.keys_of_columns(&cols, floor, par);
        if keys.len() < k && floor > 1 {
            keys = self.keys_of_columns(&cols, 1, par);
        }
        if k >= keys.len() {
            return 1;
        }
        let pos = keys.len() - k;
        let (_, v, _) = keys.select_nth_unstable(pos);
        *v
    }

    /// The exact lower bound: the largest key prefix p such that at least `card` keys are
    /// ≥ p, found by a histogram search over 16-bit digits of the keys (one pass per digit,
    /// stopping as soon as the bound collects at most ~1.25·card entries).
    fn exact_key_lo(&self, chunks: &[(usize, usize)], card: usize, par: Par) -> u64 {
        let cap = card + card / 4 + 1024;
        let mut prefix: u64 = 0; // fixed high bits
        let mut above: usize = 0; // keys above the current prefix range
        for level in 0..4u32 {
            let shift = 48 - 16 * level;
            let hi_shift = shift + 16;
            let hists = dense::par_map(chunks.len(), par, |ci| {
                let mut h = vec![0u64; 1 << 16];
                let mut sc = self.scratch();
                self.for_chunk(chunks[ci], f64::INFINITY, &mut sc, None, |_, _, t, _, _| {
                    for &v in t {
                        let key = v.abs().to_bits();
                        if key == 0 {
                            continue;
                        }
                        if level == 0 || key >> hi_shift == prefix >> hi_shift {
                            h[((key >> shift) & 0xffff) as usize] += 1;
                        }
                    }
                });
                h
            });
            let mut hist = vec![0u64; 1 << 16];
            for h in &hists {
                for (a, b) in hist.iter_mut().zip(h) {
                    *a += b;
                }
            }
            // Walk down from the top digit.
            let mut acc = above;
            let mut digit = None;
            for dgt in (0..1usize << 16).rev() {
                let c = hist[dgt] as usize;
                if acc + c >= card {
                    digit = Some(dgt);
                    break;
                }
                acc += c;
            }
            let Some(dgt) = digit else {
                // Fewer than `card` nonzero entries in all: take all of them.
                return if level == 0 { 1 } else { prefix.max(1) };
            };
            prefix |= (dgt as u64) << shift;
            let collected = acc + hist[dgt] as usize;
            if collected <= cap || level == 3 {
                return prefix.max(1);
            }
            above = acc;
        }
        prefix.max(1)
    }
}

/// Whether faer's m by k times k by n product is computed by its blocked kernel
/// ([`crate::linalg::matmul_entries_shape_independent`] with m ≥ 2, so not its dot-product
/// path), which rounds each entry's sum the same whether it replaces or adds to the destination.
#[inline]
fn gemm_replace_is_exact(m: usize, n: usize, k: usize) -> bool {
    m >= 2 && crate::linalg::matmul_entries_shape_independent(m, n, k)
}

/// The fused residual of one column for small ranks: `z = Qᵀx − Σ_(k,v) v·Q[k,:]` over the
/// previous sparse entries of the column, then `t = x − Q z`, the candidate masks and the
/// sum of squares of the non-candidates (see [`Ctx::for_each_residual`]). `qc` is Q
/// column-major with `dcp` rows (zero padded), `qr` Q row-major; `x` and `t` have `dcp`
/// values.
#[allow(clippy::too_many_arguments)]
#[inline]
fn residual_col(
    avx2: bool,
    qc: &[f64],
    qr: &[f64],
    dcp: usize,
    r: usize,
    x: &[f64],
    s_idx: &[u64],
    s_val: &[f64],
    lo: f64,
    z: &mut [f64],
    t: &mut [f64],
    hits: &mut [u64],
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        macro_rules! go {
            ($r:literal) => {
                // SAFETY: the CPU supports AVX2 and FMA (`has_avx2_fma`); sizes are checked
                // inside.
                unsafe {
                    kernels::residual_avx2::<$r>(qc, qr, dcp, x, s_idx, s_val, lo, z, t, hits)
                }
            };
        }
        return match r {
            1 => go!(1),
            2 => go!(2),
            3 => go!(3),
            4 => go!(4),
            5 => go!(5),
            6 => go!(6),
            7 => go!(7),
            8 => go!(8),
            _ => unreachable!("small-rank kernel called with rank {r}"),
        };
    }
    let _ = avx2;
    kernels::residual_generic(qc, qr, dcp, r, x, s_idx, s_val, z, t);
    kernels::masks_generic(t, lo, hits)
}

/// Candidate masks and the non-candidates' sum of squares of a residual column `t`.
#[inline]
fn masks(avx2: bool, t: &[f64], lo: f64, hits: &mut [u64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the CPU supports AVX2 and FMA (`has_avx2_fma`).
        return unsafe { kernels::masks_avx2(t, lo, hits) };
    }
    let _ = avx2;
    kernels::masks_generic(t, lo, hits)
}

/// `t = x − t` over the #dc values of `x` (the rest of `t` is zero and stays so), with the
/// candidate masks and the non-candidates' sum of squares as [`masks`] (bit-identical to
/// subtracting first and calling [`masks`]).
#[inline]
fn sub_masks(avx2: bool, x: &[f64], t: &mut [f64], lo: f64, hits: &mut [u64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: the CPU supports AVX2 and FMA (`has_avx2_fma`).
        return unsafe { kernels::sub_masks_avx2(x, t, lo, hits) };
    }
    let _ = avx2;
    kernels::sub_masks_generic(x, t, lo, hits)
}

/// Appends the candidates of a column (in row order) and adds `t_k · x` to column k of C
/// (leading dimension `ldc`; the entries of `x`, #dc or more, give the rows updated).
#[inline]
fn emit_candidates(
    avx2: bool,
    t: &[f64],
    x: &[f64],
    ldc: usize,
    hits: &[u64],
    base: u64,
    out: &mut ChunkPass,
) {
    let n = x.len();
    for (w, &word) in hits.iter().enumerate() {
        let mut bits = word;
        while bits != 0 {
            let k = 64 * w + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let v = t[k];
            out.cand_idx.push(base | k as u64);
            out.cand_val.push(v);
            let col = &mut out.c[k * ldc..k * ldc + n];
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU supports AVX2 and FMA (`has_avx2_fma`).
                unsafe { kernels::axpy_avx2(col, v, x) };
                continue;
            }
            kernels::axpy_generic(col, v, x);
        }
    }
}

/// The hot loops, in a generic version and an AVX2 + FMA version chosen at run time. The
/// mask/sum and axpy versions give bit-identical results (same lanes, plain multiplies and
/// adds); the fused residual uses FMA and so differs from the generic one in rounding.
mod kernels {
    /// `y += v · x` (multiply, then add; over the common length).
    pub(super) fn axpy_generic(y: &mut [f64], v: f64, x: &[f64]) {
        for (yv, xv) in y.iter_mut().zip(x) {
            *yv += v * xv;
        }
    }

    /// As [`axpy_generic`] (multiply, then add: bit-identical).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn axpy_avx2(y: &mut [f64], v: f64, x: &[f64]) {
        use std::arch::x86_64::*;
        let len = y.len().min(x.len());
        let n = len / 4 * 4;
        let vv = _mm256_set1_pd(v);
        let (yp, xp) = (y.as_mut_ptr(), x.as_ptr());
        let mut e = 0;
        while e < n {
            // SAFETY: e + 4 <= n <= both lengths.
            unsafe {
                let prod = _mm256_mul_pd(vv, _mm256_loadu_pd(xp.add(e)));
                _mm256_storeu_pd(yp.add(e), _mm256_add_pd(_mm256_loadu_pd(yp.add(e)), prod));
            }
            e += 4;
        }
        axpy_generic(&mut y[n..len], v, &x[n..len]);
    }

    /// `t[i] = x[i] − t[i]` for i < #x, then [`masks_generic`] of `t` (whose entries beyond #x
    /// are zero: they are never candidates and add +0.0 to their lanes, so they are skipped).
    pub(super) fn sub_masks_generic(x: &[f64], t: &mut [f64], lo: f64, hits: &mut [u64]) -> f64 {
        hits.fill(0);
        let mut acc = [0.0f64; 4];
        for (k, (tv, &xv)) in t.iter_mut().zip(x).enumerate() {
            let v = xv - *tv;
            *tv = v;
            if v.abs() >= lo {
                hits[k / 64] |= 1 << (k % 64);
            } else {
                acc[k % 4] += v * v;
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// As [`sub_masks_generic`], bit-identical.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn sub_masks_avx2(
        x: &[f64],
        t: &mut [f64],
        lo: f64,
        hits: &mut [u64],
    ) -> f64 {
        use std::arch::x86_64::*;
        let len = x.len().min(t.len()).min(hits.len() * 64);
        let n4 = len / 4;
        hits.fill(0);
        let lov = _mm256_set1_pd(lo);
        let absmask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fff_ffff_ffff_ffff));
        let mut acc = _mm256_setzero_pd();
        let (xp, tp) = (x.as_ptr(), t.as_mut_ptr());
        for i4 in 0..n4 {
            // SAFETY: 4·i4 + 4 <= len <= both lengths.
            unsafe {
                let tv = _mm256_sub_pd(
                    _mm256_loadu_pd(xp.add(4 * i4)),
                    _mm256_loadu_pd(tp.add(4 * i4)),
                );
                _mm256_storeu_pd(tp.add(4 * i4), tv);
                let m = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_and_pd(tv, absmask), lov);
                hits[i4 / 16] |= (_mm256_movemask_pd(m) as u64) << (4 * (i4 % 16));
                acc = _mm256_add_pd(acc, _mm256_andnot_pd(m, _mm256_mul_pd(tv, tv)));
            }
        }
        let mut lanes = [0.0f64; 4];
        // SAFETY: `lanes` holds 4 f64.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), acc) };
        for k in 4 * n4..len {
            let v = x[k] - t[k];
            t[k] = v;
            if v.abs() >= lo {
                hits[k / 64] |= 1 << (k % 64);
            } else {
                lanes[k % 4] += v * v;
            }
        }
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
    }

    /// The bitset of |t| ≥ lo and Σ t² over the other entries, in four lanes.
    pub(super) fn masks_generic(t: &[f64], lo: f64, hits: &mut [u64]) -> f64 {
        hits.fill(0);
        let mut acc = [0.0f64; 4];
        for (i4, tv) in t.chunks_exact(4).enumerate() {
            for l in 0..4 {
                if tv[l].abs() >= lo {
                    let k = 4 * i4 + l;
                    hits[k / 64] |= 1 << (k % 64);
                } else {
                    acc[l] += tv[l] * tv[l];
                }
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// As [`masks_generic`] (a candidate's lane adds +0.0, which leaves the non-negative sum
    /// unchanged): bit-identical.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn masks_avx2(t: &[f64], lo: f64, hits: &mut [u64]) -> f64 {
        use std::arch::x86_64::*;
        let n4 = (t.len() / 4).min(hits.len() * 16);
        hits.fill(0);
        let lov = _mm256_set1_pd(lo);
        let absmask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fff_ffff_ffff_ffff));
        let mut acc = _mm256_setzero_pd();
        let tp = t.as_ptr();
        for i4 in 0..n4 {
            // SAFETY: 4·i4 + 4 <= t.len().
            let tv = unsafe { _mm256_loadu_pd(tp.add(4 * i4)) };
            let m = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_and_pd(tv, absmask), lov);
            hits[i4 / 16] |= (_mm256_movemask_pd(m) as u64) << (4 * (i4 % 16));
            acc = _mm256_add_pd(acc, _mm256_andnot_pd(m, _mm256_mul_pd(tv, tv)));
        }
        // SAFETY: AVX2 is available.
        unsafe { hsum(acc) }
    }

    /// z = Qᵀx − Σ v·Q[k,:], t = x − Q z (generic).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn residual_generic(
        qc: &[f64],
        qr: &[f64],
        dcp: usize,
        r: usize,
        x: &[f64],
        s_idx: &[u64],
        s_val: &[f64],
        z: &mut [f64],
        t: &mut [f64],
    ) {
        for (c, zc) in z.iter_mut().enumerate().take(r) {
            let q = &qc[c * dcp..(c + 1) * dcp];
            let mut acc = [0.0f64; 4];
            for (qv, xv) in q.chunks_exact(4).zip(x.chunks_exact(4)) {
                for l in 0..4 {
                    acc[l] += qv[l] * xv[l];
                }
            }
            *zc = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        }
        for (&i, &v) in s_idx.iter().zip(s_val) {
            let k = (i & 0xffff_ffff) as usize;
            for (zc, qv) in z.iter_mut().zip(&qr[k * r..(k + 1) * r]) {
                *zc -= v * qv;
            }
        }
        t[..dcp].copy_from_slice(&x[..dcp]);
        for (c, &zc) in z.iter().enumerate().take(r) {
            let q = &qc[c * dcp..(c + 1) * dcp];
            for (tv, qv) in t.iter_mut().zip(q) {
                *tv -= qv * zc;
            }
        }
    }

    /// (l0 + l1) + (l2 + l3) of a vector.
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn hsum(v: std::arch::x86_64::__m256d) -> f64 {
        use std::arch::x86_64::*;
        let mut l = [0.0f64; 4];
        // SAFETY: `l` holds 4 f64.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), v) };
        (l[0] + l[1]) + (l[2] + l[3])
    }

    /// The fused residual for rank R ≤ 8: z = Qᵀx, the sparse correction, t = x − Q z, and
    /// in the same sweep the candidate masks and the non-candidates' sum of squares (four
    /// lanes, as [`masks_generic`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[allow(clippy::too_many_arguments)]
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn residual_avx2<const R: usize>(
        qc: &[f64],
        qr: &[f64],
        dcp: usize,
        x: &[f64],
        s_idx: &[u64],
        s_val: &[f64],
        lo: f64,
        z: &mut [f64],
        t: &mut [f64],
        hits: &mut [u64],
    ) -> f64 {
        use std::arch::x86_64::*;
        assert!(
            R <= 8
                && qc.len() >= R * dcp
                && qr.len() >= R
                && x.len() >= dcp
                && t.len() >= dcp
                && hits.len() * 64 >= dcp
                && z.len() >= R
                && dcp % 4 == 0
        );
        let xp = x.as_ptr();
        let qp = qc.as_ptr();
        let mut acc = [_mm256_setzero_pd(); R];
        let mut i = 0;
        while i < dcp {
            // SAFETY: i + 4 <= dcp and c < R (asserted sizes).
            unsafe {
                let xv = _mm256_loadu_pd(xp.add(i));
                for (c, a) in acc.iter_mut().enumerate() {
                    *a = _mm256_fmadd_pd(_mm256_loadu_pd(qp.add(c * dcp + i)), xv, *a);
                }
            }
            i += 4;
        }
        let mut zz = [0.0f64; R];
        for (c, a) in acc.iter().enumerate() {
            // SAFETY: AVX2 is available.
            zz[c] = unsafe { hsum(*a) };
        }
        for (&idx, &v) in s_idx.iter().zip(s_val) {
            let k = (idx & 0xffff_ffff) as usize;
            let qk = &qr[k * R..k * R + R];
            for (zc, qv) in zz.iter_mut().zip(qk) {
                *zc -= v * qv;
            }
        }
        z[..R].copy_from_slice(&zz);
        let mut zb = [_mm256_setzero_pd(); R];
        for (c, b) in zb.iter_mut().enumerate() {
            *b = _mm256_set1_pd(zz[c]);
        }
        let lov = _mm256_set1_pd(lo);
        let absmask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fff_ffff_ffff_ffff));
        let mut sq = _mm256_setzero_pd();
        let tp = t.as_mut_ptr();
        // Every word below ⌈dcp/64⌉ is stored by the loop.
        hits[dcp.div_ceil(64)..].fill(0);
        let mut word = 0u64;
        let mut i = 0;
        while i < dcp {
            // SAFETY: i + 4 <= dcp, c < R (asserted sizes).
            unsafe {
                let mut l = _mm256_setzero_pd();
                for (c, b) in zb.iter().enumerate() {
                    l = _mm256_fmadd_pd(_mm256_loadu_pd(qp.add(c * dcp + i)), *b, l);
                }
                let tv = _mm256_sub_pd(_mm256_loadu_pd(xp.add(i)), l);
                _mm256_storeu_pd(tp.add(i), tv);
                let m = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_and_pd(tv, absmask), lov);
                word |= (_mm256_movemask_pd(m) as u64) << (i % 64);
                sq = _mm256_add_pd(sq, _mm256_andnot_pd(m, _mm256_mul_pd(tv, tv)));
            }
            i += 4;
            if i % 64 == 0 || i >= dcp {
                hits[(i - 1) / 64] = word;
                word = 0;
            }
        }
        // SAFETY: AVX2 is available.
        unsafe { hsum(sq) }
    }
}

/// The selection: the `card` largest candidates by (|t| desc, index asc).
struct Selection {
    s: Sparse,
    rejected: Vec<(u64, f64)>,
    rejected_sumsq: f64,
    /// The key of the `card`-th largest entry (None when every candidate was taken).
    threshold: Option<u64>,
}

fn select(pass: &[ChunkPass], card: usize) -> Selection {
    let total: usize = pass.iter().map(|p| p.cand_idx.len()).sum();
    let mut out = Selection {
        s: Sparse::default(),
        rejected: Vec::new(),
        rejected_sumsq: 0.0,
        threshold: None,
    };
    if total <= card {
        out.s.idx.reserve(total);
        out.s.val.reserve(total);
        for p in pass {
            out.s.idx.extend_from_slice(&p.cand_idx);
            out.s.val.extend_from_slice(&p.cand_val);
        }
        return out;
    }
    let mut keys: Vec<u64> = Vec::with_capacity(total);
    for p in pass {
        keys.extend(p.cand_val.iter().map(|v| v.abs().to_bits()));
    }
    let pos = total - card;
    let vstar = *keys.select_nth_unstable(pos).1;
    out.threshold = Some(vstar);
    let gt = keys[pos..].iter().filter(|&&k| k > vstar).count();
    let mut quota = card - gt;
    out.s.idx.reserve(card);
    out.s.val.reserve(card);
    out.rejected.reserve(total - card);
    for p in pass {
        for (&i, &v) in p.cand_idx.iter().zip(&p.cand_val) {
            let k = v.abs().to_bits();
            let take = if k > vstar {
                true
            } else if k == vstar && quota > 0 {
                quota -= 1;
                true
            } else {
                false
            };
            if take {
                out.s.idx.push(i);
                out.s.val.push(v);
            } else {
                out.rejected.push((i, v));
                out.rejected_sumsq += v * v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg_mat(m: usize, n: usize, seed: u64) -> Mat<f64> {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        Mat::from_fn(m, n, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    /// All residual keys of the working matrix for a given Q and empty S.
    fn brute_keys(prob: &Problem<'_>, q: &Mat<f64>) -> Vec<(u64, u64)> {
        let mut out = Vec::new();
        for j in 0..prob.nc() {
            let x = &prob.col(j)[..prob.dc];
            for k in 0..prob.dc {
                let l: f64 = (0..q.ncols())
                    .map(|c| q[(k, c)] * (0..prob.dc).map(|i| q[(i, c)] * x[i]).sum::<f64>())
                    .sum();
                let key = (x[k] - l).abs().to_bits();
                if key > 0 {
                    out.push((key, pack(j, k)));
                }
            }
        }
        out
    }

    #[test]
    fn exact_threshold_and_fallback_select_the_true_top_card() {
        for rank in [2usize, 10] {
            let x = lcg_mat(13, 3000, 7);
            let prob = Problem::new(x.as_ref()).unwrap();
            let q = dense::thin_q(lcg_mat(13, rank, 8).as_ref());
            let s = Sparse::default();
            let ctx = Ctx::new(&prob, q.as_ref(), &s);
            let chunks = dense::column_chunks(prob.nc(), 2048, 64);
            let card = 1234;
            let mut keys = brute_keys(&prob, &q);
            keys.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            let kth = keys[card - 1].0;
            let lo = ctx.exact_key_lo(&chunks, card, Par::Seq);
            assert!(lo <= kth, "bound collects all of the top card");
            let collected = keys.iter().filter(|k| k.0 >= lo).count();
            assert!(collected <= card + card / 4 + 1024);
            // A bound that is far too high collects too little; the exact one fixes it.
            let mut z = vec![0.0; rank * prob.nc()];
            let too_high = ctx.main_pass(&chunks, kth + (1 << 40), card, &mut z, Par::Seq);
            assert!(too_high.iter().map(|p| p.cand_idx.len()).sum::<usize>() < card);
            let pass = ctx.main_pass(&chunks, lo, card, &mut z, Par::Seq);
            let sel = select(&pass, card);
            let mut want: Vec<u64> = keys[..card].iter().map(|k| k.1).collect();
            want.sort_unstable();
            assert_eq!(sel.s.idx, want);
            // The estimate is a valid lower bound here as well.
            let est = ctx.estimate_key_lo(card, None, Par::Seq);
            let pass = ctx.main_pass(&chunks, est, card, &mut z, Par::Seq);
            let total: usize = pass.iter().map(|p| p.cand_idx.len()).sum();
            if total >= card {
                assert_eq!(select(&pass, card).s.idx, want);
            }
        }
    }

    /// The GEMM path's shortcut: `T = Q·Z` (replace) followed by `x − t` gives the bits of the
    /// copy `T = X` followed by `T += −1·Q·Z`, wherever `gemm_replace_is_exact` holds; and the
    /// fused subtraction with masks equals the subtraction followed by the plain masks.
    #[test]
    fn replace_gemm_then_subtract_is_exact() {
        let mut checked = 0;
        for &m in &[9usize, 13, 72, 76, 79, 80, 81] {
            for &k in &[9usize, 13, 25, 34, 60] {
                for &n in &[2usize, 3, 17, 64, 214, 256] {
                    if k > m || !gemm_replace_is_exact(m, n, k) {
                        continue;
                    }
                    let q = lcg_mat(m, k, (m * 1000 + k) as u64);
                    let z = lcg_mat(k, n, (k * 1000 + n) as u64);
                    let x = lcg_mat(m, n, (m * 7 + n) as u64);
                    let mut old = x.clone();
                    dense::matmul(
                        old.as_mut(),
                        dense::Accum::Add,
                        q.as_ref(),
                        z.as_ref(),
                        -1.0,
                        Par::Seq,
                    );
                    let mut new = Mat::<f64>::zeros(m, n);
                    dense::matmul(
                        new.as_mut(),
                        dense::Accum::Replace,
                        q.as_ref(),
                        z.as_ref(),
                        1.0,
                        Par::Seq,
                    );
                    let mp = m.div_ceil(4) * 4;
                    for j in 0..n {
                        let xc: Vec<f64> = (0..m).map(|i| x[(i, j)]).collect();
                        let mut t: Vec<f64> = (0..mp)
                            .map(|i| if i < m { new[(i, j)] } else { 0.0 })
                            .collect();
                        let mut want: Vec<f64> = (0..mp)
                            .map(|i| if i < m { old[(i, j)] } else { 0.0 })
                            .collect();
                        let lo = 0.3;
                        let mut h1 = vec![0u64; mp.div_ceil(64)];
                        let mut h2 = h1.clone();
                        let a = kernels::masks_generic(&want, lo, &mut h1);
                        let b = sub_masks(crate::linalg::has_avx2_fma(), &xc, &mut t, lo, &mut h2);
                        let c = kernels::sub_masks_generic(
                            &xc,
                            &mut (0..mp)
                                .map(|i| if i < m { new[(i, j)] } else { 0.0 })
                                .collect::<Vec<_>>(),
                            lo,
                            &mut h1.clone(),
                        );
                        for (u, v) in want.iter_mut().zip(&t) {
                            assert_eq!(u.to_bits(), v.to_bits(), "m {m} k {k} n {n}");
                        }
                        assert_eq!(a.to_bits(), b.to_bits());
                        assert_eq!(a.to_bits(), c.to_bits());
                        assert_eq!(h1, h2);
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 50);
    }

    #[test]
    fn select_breaks_ties_by_position() {
        let pass = vec![ChunkPass {
            cand_idx: vec![pack(0, 1), pack(0, 3), pack(1, 0), pack(2, 2)],
            cand_val: vec![2.0, -1.0, 1.0, 1.0],
            sumsq: 0.0,
            c: Vec::new(),
        }];
        let sel = select(&pass, 2);
        assert_eq!(sel.s.idx, vec![pack(0, 1), pack(0, 3)]);
        assert_eq!(sel.rejected.len(), 2);
        assert_eq!(sel.rejected_sumsq, 2.0);
        let sel = select(&pass, 3);
        assert_eq!(sel.s.idx, vec![pack(0, 1), pack(0, 3), pack(1, 0)]);
    }

    #[test]
    fn generic_and_avx2_scans_agree_bitwise() {
        let t: Vec<f64> = (0..68)
            .map(|i| ((i * 37 % 17) as f64 - 8.0) * 0.13)
            .collect();
        let mut h1 = vec![0u64; 2];
        let a = kernels::masks_generic(&t, 0.5, &mut h1);
        if crate::linalg::has_avx2_fma() {
            let mut h2 = vec![0u64; 2];
            // SAFETY: checked just above.
            let b = unsafe { kernels::masks_avx2(&t, 0.5, &mut h2) };
            assert_eq!(a.to_bits(), b.to_bits());
            assert_eq!(h1, h2);
        }
        for (k, v) in t.iter().enumerate() {
            assert_eq!(h1[k / 64] >> (k % 64) & 1 == 1, v.abs() >= 0.5);
        }
    }

    #[test]
    fn fused_residual_matches_generic() {
        if !crate::linalg::has_avx2_fma() {
            return;
        }
        let (dcp, r) = (68usize, 3usize);
        let q = dense::thin_q(lcg_mat(dcp, r, 3).as_ref());
        let qc: Vec<f64> = (0..r)
            .flat_map(|c| (0..dcp).map(move |k| (c, k)))
            .map(|(c, k)| q[(k, c)])
            .collect();
        let qr: Vec<f64> = (0..dcp)
            .flat_map(|k| (0..r).map(move |c| (k, c)))
            .map(|(k, c)| q[(k, c)])
            .collect();
        let x: Vec<f64> = lcg_mat(dcp, 1, 4).col(0).iter().copied().collect();
        let s_idx = vec![pack(0, 5), pack(0, 40)];
        let s_val = vec![0.7, -0.2];
        let (mut z1, mut t1, mut h1) = (vec![0.0; r], vec![0.0; dcp], vec![0u64; 2]);
        kernels::residual_generic(&qc, &qr, dcp, r, &x, &s_idx, &s_val, &mut z1, &mut t1);
        let a = kernels::masks_generic(&t1, 0.3, &mut h1);
        let (mut z2, mut t2, mut h2) = (vec![0.0; r], vec![0.0; dcp], vec![0u64; 2]);
        // SAFETY: checked above.
        let b = unsafe {
            kernels::residual_avx2::<3>(
                &qc, &qr, dcp, &x, &s_idx, &s_val, 0.3, &mut z2, &mut t2, &mut h2,
            )
        };
        for (u, v) in z1.iter().zip(&z2).chain(t1.iter().zip(&t2)) {
            assert!((u - v).abs() < 1e-14);
        }
        assert!((a - b).abs() < 1e-13);
        assert_eq!(h1, h2);
    }
}
