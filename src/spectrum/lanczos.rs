//! Block Krylov–Schur (block Lanczos with full reorthogonalization and thick restart) for the
//! largest eigenvalues of a symmetric positive definite operator `A` — here the shift-invert
//! operator `(M^{-1/2} L M^{-1/2} − σI)^{-1}` (DESIGN.md §3).
//!
//! The Krylov decomposition kept throughout is `A V_m = V_m T_m + V_{m+1} B Eᵀ` with `V`
//! orthonormal (#n by m+b), `T_m = V_mᵀ A V_m` symmetric (block tridiagonal, an "arrow" after
//! a restart), `B` the b by b coupling to the residual block and `E` the last b columns of
//! the identity.
//!
//! A block step (`Krylov::step`, the default) costs one multi-right-hand-side solve and two
//! passes over the basis:
//!
//! 1. `W = A q` for the current block q;
//! 2. local three-term step against the two most recent blocks;
//! 3. one blocked classical Gram–Schmidt pass against the whole basis — the projection
//!    `g = Vᵀ W`, then the update `W −= V g`, both by the hand-written kernels of
//!    [`super::kernels`] (4·j·n·b flops for a basis of j columns) — and a second pass only
//!    when a column norm dropped by more than 1/√2 (none on the shared meshes);
//! 4. block orthonormalization by CholQR2, with a column-by-column Gram–Schmidt fallback
//!    (rank-revealing: a deficient column is replaced by a random vector) when the block is
//!    ill-conditioned.
//!
//! The lagged step (`Krylov::step_lagged`, [`KrylovSchurParams::lagged`]) is the option:
//! it streams the basis once per step instead of twice, with one fused pass
//! ([`super::kernels::fused_correct_project`]) that applies the previous step's
//! Gram–Schmidt correction to the current block (and, through the Krylov relation, to W)
//! and measures the projections of W — the full reorthogonalization of classical
//! Gram–Schmidt lagged by one step, at 6·j·n·b flops; a block that the lagged correction
//! would move too much is re-orthogonalized explicitly (two passes) and its step redone
//! (`rescue_block`). On this project's machine (Zen 1, one core's vector units for two
//! threads) the unlagged step is faster: its two passes are bound by memory bandwidth at
//! one thread (~10.5 GFLOP/s against the fused pass's ~14.5) and by the FMA units at two
//! (~20 GFLOP/s, the same as the fused pass), so its 2/3 of the flops win at both (dinosaur,
//! 14k vertices: orthogonalization 0.98 → 0.85 s at one thread).
//!
//! When the basis is full — and at 1/2 and 3/4 of a cycle that may be the last — a
//! Rayleigh–Ritz on `T_m` gives Ritz pairs; a pair has converged when its cheap residual
//! estimate `‖B Eᵀ s_i‖ ≤ tol·θ_i` and, if asked, its exact residual (computed from the
//! residual block with b products by `A⁻¹`) is small. Otherwise the iteration restarts,
//! keeping the best Ritz vectors (thick restart, Stewart's Krylov–Schur).

use crate::linalg::rows::{matmul_rows, matmul_tn};
use crate::linalg::{
    Accum, Mat, MatMut, MatRef, Par, Reborrow, ReborrowMut, Side, matmul_accum as matmul,
};
use crate::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// A symmetric linear operator applied in place to a block of vectors.
pub trait BlockOperator {
    /// Dimension n.
    fn n(&self) -> usize;
    /// `X ← A X` for an n by b block.
    fn apply(&self, x: MatMut<'_, f64>);
    /// `A⁻¹ X` when the operator's inverse is cheap (for shift-invert: the sparse matrix
    /// itself); enables the exact residual test of [`KrylovSchurParams::residual_tol`].
    fn apply_inverse(&self, _x: MatRef<'_, f64>) -> Option<Mat<f64>> {
        None
    }
    /// Projects a block onto the space the iteration works in (e.g. the complement of known,
    /// deflated eigenvectors); applied to the start block and to replacement vectors, and
    /// expected to be part of [`BlockOperator::apply`]. Default: nothing.
    fn project(&self, _x: MatMut<'_, f64>) {}
}

/// Parameters of the block Krylov–Schur iteration.
#[derive(Clone, Copy, Debug)]
pub struct KrylovSchurParams {
    /// Block size b.
    pub block: usize,
    /// Largest basis size (columns, the residual block excluded).
    pub max_basis: usize,
    /// Ritz vectors kept at a restart.
    pub keep: usize,
    /// Convergence: cheap residual estimate ≤ `tol · θ`.
    pub tol: f64,
    /// And, if set and the operator has [`BlockOperator::apply_inverse`], the exact residual
    /// of the inverse problem relative to its eigenvalue, `‖(A⁻¹ − 1/θ) y‖ θ ≤ residual_tol`,
    /// from `(A⁻¹ − 1/θ) y = −A⁻¹ V_res B Eᵀ s / θ` (b products with A⁻¹ per check). For
    /// shift-invert this is the relative residual of the eigenproblem itself, which the cheap
    /// estimate understates by up to 10⁴ on interior pairs.
    pub residual_tol: Option<f64>,
    /// Restarts before giving up.
    pub max_restarts: usize,
    /// Seed of the deterministic start block.
    pub seed: u64,
    /// Lagged (one-pass) reorthogonalization: each block's Gram–Schmidt correction is applied
    /// in the next step's single fused pass over the basis (module docs); `false` = the
    /// two-pass classical Gram–Schmidt step.
    pub lagged: bool,
    /// Parallelism of the dense kernels.
    pub par: Par,
}

/// What the iteration did.
#[derive(Clone, Debug, Default)]
pub struct KrylovSchurStats {
    pub restarts: usize,
    /// Vectors the operator was applied to.
    pub n_matvec: usize,
    /// Block steps taken.
    pub n_blocks: usize,
    /// Blocks that needed the second Gram–Schmidt pass.
    pub n_second_pass: usize,
    /// Blocks orthonormalized by the fallback instead of CholQR2.
    pub n_fallback: usize,
    /// Rayleigh–Ritz steps (convergence checks).
    pub n_rayleigh_ritz: usize,
    /// Columns replaced by random vectors (rank-deficient blocks).
    pub n_replaced: usize,
    /// Largest cheap residual estimate / θ among the returned pairs.
    pub max_estimate: f64,
    pub seconds_apply: f64,
    pub seconds_orth: f64,
    pub seconds_rayleigh_ritz: f64,
    pub seconds_restart: f64,
    pub seconds_extract: f64,
}

/// Result: the `want` largest eigenvalues θ (descending) and orthonormal Ritz vectors (#n by
/// want), plus the next Ritz values (unconverged estimates, descending) for gap reports.
pub struct KrylovSchurResult {
    pub theta: Vec<f64>,
    pub theta_next: Vec<f64>,
    pub vectors: Mat<f64>,
    pub stats: KrylovSchurStats,
}

/// Column Euclidean norms of `w`.
fn col_norms(w: MatRef<'_, f64>) -> Vec<f64> {
    (0..w.ncols()).map(|c| w.col(c).norm_l2()).collect()
}

/// Upper-triangular Cholesky `G = RᵀR` of a small symmetric positive definite matrix;
/// `None` if a pivot is not positive.
fn small_cholesky(g: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let b = g.nrows();
    let mut r = Mat::<f64>::zeros(b, b);
    for j in 0..b {
        let mut d = g[(j, j)];
        for k in 0..j {
            d -= r[(k, j)] * r[(k, j)];
        }
        if !(d > 0.0) || !d.is_finite() {
            return None;
        }
        let djj = d.sqrt();
        r[(j, j)] = djj;
        for i in j + 1..b {
            let mut s = g[(j, i)];
            for k in 0..j {
                s -= r[(k, j)] * r[(k, i)];
            }
            r[(j, i)] = s / djj;
        }
    }
    Some(r)
}

/// Inverse of a small upper-triangular matrix with a positive diagonal.
fn upper_inverse(r: MatRef<'_, f64>) -> Mat<f64> {
    let b = r.nrows();
    let mut x = Mat::<f64>::zeros(b, b);
    for j in 0..b {
        x[(j, j)] = 1.0 / r[(j, j)];
        for i in (0..j).rev() {
            let mut s = 0.0;
            for k in i + 1..=j {
                s += r[(i, k)] * x[(k, j)];
            }
            x[(i, j)] = -s / r[(i, i)];
        }
    }
    x
}

/// Workspace and state of one run.
struct Krylov<'a, Op: BlockOperator> {
    op: &'a Op,
    p: KrylovSchurParams,
    n: usize,
    b: usize,
    /// Basis, #n by max_basis + b.
    v: Mat<f64>,
    /// Projected matrix, (max_basis + b)².
    t: Mat<f64>,
    rng: ChaCha8Rng,
    stats: KrylovSchurStats,
    /// Lagged reorthogonalization: the current block `q̃ = V[:, j0..j0+b]` still carries
    /// components `V[:, 0..a] c` (c = this, a by b) that the next fused pass removes.
    pending: Option<Mat<f64>>,
}

/// `w ← w − basis·(basisᵀ w)`, returning the coefficients (basis cols by b).
fn cgs_pass(basis: MatRef<'_, f64>, mut w: MatMut<'_, f64>, par: Par) -> Mat<f64> {
    let mut h = Mat::<f64>::zeros(basis.ncols(), w.ncols());
    if basis.ncols() == 0 {
        return h;
    }
    if cgs_kernels(basis, w.rb()) {
        super::kernels::project(basis, w.rb(), h.as_mut(), par);
        super::kernels::update(basis, h.as_ref(), w, par);
    } else {
        matmul_tn(h.as_mut(), Accum::Replace, basis, w.rb(), 1.0, par);
        matmul_rows(w.rb_mut(), Accum::Add, basis, h.as_ref(), -1.0, par);
    }
    h
}

/// Whether the hand-written Gram–Schmidt passes of [`super::kernels`] apply: a supported
/// block width and contiguous columns.
fn cgs_kernels(basis: MatRef<'_, f64>, w: MatRef<'_, f64>) -> bool {
    super::kernels::cgs_supported(w.ncols()) && basis.row_stride() == 1 && w.row_stride() == 1
}

/// Fills `x` (one column) with a random unit vector orthogonal to `basis`.
fn random_orthogonal<Op: BlockOperator>(
    op: &Op,
    rng: &mut ChaCha8Rng,
    basis: MatRef<'_, f64>,
    mut x: MatMut<'_, f64>,
    par: Par,
) -> bool {
    let n = x.nrows();
    for _attempt in 0..5 {
        for i in 0..n {
            x[(i, 0)] = rng.random::<f64>() - 0.5;
        }
        op.project(x.rb_mut());
        let n0 = x.rb().col(0).norm_l2();
        for _ in 0..2 {
            let _ = cgs_pass(basis, x.rb_mut(), par);
        }
        let n1 = x.rb().col(0).norm_l2();
        if n1 > 1e-3 * n0 {
            let s = 1.0 / n1;
            for i in 0..n {
                x[(i, 0)] *= s;
            }
            return true;
        }
    }
    false
}

impl<'a, Op: BlockOperator> Krylov<'a, Op> {
    /// Orthonormalizes the block at columns `[c0, c0+b)` against `V[:, 0..c0]` (assumed already
    /// projected once) and within itself. Returns `(R, G)` with
    /// `W_in = Q R + V[:, 0..c0] G` (G: the basis coefficients removed here, c0 by b).
    fn orthonormalize_block(
        &mut self,
        c0: usize,
        ref_norms: &[f64],
    ) -> Result<(Mat<f64>, Mat<f64>)> {
        let b = self.b;
        let par = self.p.par;
        if let Some(r) = self.cholqr2(c0) {
            return Ok((r, Mat::zeros(c0, b)));
        }
        // Fallback: column-by-column classical Gram–Schmidt, twice, against the basis and the
        // block's earlier columns; a column that vanishes is replaced by a random vector.
        self.stats.n_fallback += 1;
        let mut r = Mat::<f64>::zeros(b, b);
        let mut gcoef = Mat::<f64>::zeros(c0, b);
        for c in 0..b {
            let col = c0 + c;
            let (left, right) = self.v.as_mut().split_at_col_mut(col);
            let mut x = right.subcols_mut(0, 1);
            let mut acc = Mat::<f64>::zeros(col, 1);
            for _ in 0..2 {
                let h = cgs_pass(left.rb(), x.rb_mut(), par);
                acc += &h;
            }
            for i in 0..c0 {
                gcoef[(i, c)] = acc[(i, 0)];
            }
            for i in 0..c {
                r[(i, c)] = acc[(c0 + i, 0)];
            }
            let nx = x.rb().col(0).norm_l2();
            if nx > 1e-13 * ref_norms[c].max(f64::MIN_POSITIVE) && nx > 0.0 {
                let s = 1.0 / nx;
                for i in 0..self.n {
                    x[(i, 0)] *= s;
                }
                self.op.project(x.rb_mut());
                r[(c, c)] = nx;
            } else {
                self.stats.n_replaced += 1;
                if !random_orthogonal(self.op, &mut self.rng, left.rb(), x.rb_mut(), par) {
                    return Err(Error::numerical(
                        "spectrum: Krylov basis exhausted (cannot extend the basis)",
                    ));
                }
                r[(c, c)] = 0.0;
            }
        }
        Ok((r, gcoef))
    }

    /// Applies the pending correction to the block at `j0` with no A-image to fix (the
    /// residual block before a Rayleigh–Ritz): `q ← (q̃ − V c) S⁻¹`, `R_prev ← S R_prev`.
    fn flush_pending(&mut self, j0: usize) -> Result<()> {
        let Some(c) = self.pending.take() else {
            return Ok(());
        };
        let b = self.b;
        let par = self.p.par;
        let t0 = Instant::now();
        let a = c.nrows();
        {
            let (left, right) = self.v.as_mut().split_at_col_mut(j0);
            let q = right.subcols_mut(0, b);
            matmul_rows(
                q,
                Accum::Add,
                left.rb().subcols(0, a),
                c.as_ref(),
                -1.0,
                par,
            );
        }
        self.renormalize_block(j0)?;
        self.stats.seconds_orth += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// After a correction `q ← q̃ − V c` the block at `j0` is orthonormal only to first
    /// order: re-orthonormalize it within itself, `q ← q S⁻¹` with `qᵀq = SᵀS`, and carry `S`
    /// into the coupling `R_prev = T[j0.., j0−b..j0]` (and its mirror). Returns `S⁻¹`.
    /// Fails (→ the caller rescues) when the correction removed a large part of the block.
    fn renormalize_block(&mut self, j0: usize) -> Result<Mat<f64>> {
        let b = self.b;
        let par = self.p.par;
        let mut g = Mat::<f64>::zeros(b, b);
        {
            let q = self.v.as_ref().subcols(j0, b);
            matmul_tn(g.as_mut(), Accum::Replace, q, q, 1.0, par);
        }
        let Some(sm) = small_cholesky(g.as_ref()) else {
            return Err(Error::numerical(
                "lagged reorthogonalization lost the block",
            ));
        };
        let dmin = (0..b).map(|i| sm[(i, i)]).fold(f64::INFINITY, f64::min);
        if dmin < 0.9 {
            return Err(Error::numerical(
                "lagged reorthogonalization: large correction",
            ));
        }
        let si = upper_inverse(sm.as_ref());
        let mut tmp = Mat::<f64>::zeros(self.n, b);
        matmul_rows(
            tmp.as_mut(),
            Accum::Replace,
            self.v.as_ref().subcols(j0, b),
            si.as_ref(),
            1.0,
            par,
        );
        self.v.as_mut().subcols_mut(j0, b).copy_from(tmp.as_ref());
        if j0 >= b {
            let rp = self.t.as_ref().submatrix(j0, j0 - b, b, b).to_owned();
            let mut rn = Mat::<f64>::zeros(b, b);
            matmul(
                rn.as_mut(),
                Accum::Replace,
                sm.as_ref(),
                rp.as_ref(),
                1.0,
                Par::Seq,
            );
            for c in 0..b {
                for i in 0..b {
                    self.t[(j0 + i, j0 - b + c)] = rn[(i, c)];
                    self.t[(j0 - b + c, j0 + i)] = rn[(i, c)];
                }
            }
        }
        Ok(si)
    }

    /// Lagged block step (one pass over the basis). The block `q̃` at `j0` still carries the
    /// previous step's Gram–Schmidt components `V[:, 0..a] c`. With `W = A q̃`:
    ///
    /// 1. local step with the two most recent blocks, `W_loc = W − [q_prev, q̃] h`;
    /// 2. one fused pass over row chunks of `V[:, 0..j0]` ([`super::kernels`]): `q = q̃ − V c`,
    ///    `W_loc ← W_loc − V (T c − c A')` — the same local residual for the corrected q, by
    ///    the Krylov relation `A V[:, 0..a] = V[:, 0..a+b] T[0..a+b, 0..a]` — and the
    ///    projection `g = V[:, 0..j0]ᵀ W_loc`, measured after the local step (so, as in
    ///    classical Gram–Schmidt, it sees the rounding errors that step amplified);
    /// 3. the components on the recent blocks are removed at once, those on the older blocks
    ///    become the next block's pending correction.
    fn step_lagged(&mut self, j0: usize) -> Result<()> {
        let b = self.b;
        let par = self.p.par;
        let n = self.n;
        let nb = j0 + b;
        let t0 = Instant::now();
        {
            let (left, right) = self.v.as_mut().split_at_col_mut(nb);
            let mut w = right.subcols_mut(0, b);
            w.copy_from(left.rb().subcols(j0, b));
            self.op.apply(w.rb_mut());
        }
        self.stats.n_matvec += b;
        self.stats.n_blocks += 1;
        let t1 = Instant::now();
        self.stats.seconds_apply += (t1 - t0).as_secs_f64();

        // 1. local step with the uncorrected block
        let mut h1 = {
            let (left, right) = self.v.as_mut().split_at_col_mut(nb);
            let w = right.subcols_mut(0, b);
            cgs_pass(left.rb().subcols(j0 - b, 2 * b), w, par)
        };
        // 2. fused correction + projection
        let pending = self.pending.take();
        let a = pending.as_ref().map_or(0, |c| c.nrows());
        let mut cq = Mat::<f64>::zeros(a, b);
        let mut dw = Mat::<f64>::zeros(a + b, b);
        if let Some(c) = pending.as_ref() {
            cq.copy_from(c.as_ref());
            // dw = T[0..a+b, 0..a] c − [c; 0] A'
            matmul(
                dw.as_mut(),
                Accum::Replace,
                self.t.as_ref().submatrix(0, 0, a + b, a),
                c.as_ref(),
                1.0,
                Par::Seq,
            );
            let ap = h1.as_ref().subrows(b, b).to_owned();
            matmul(
                dw.as_mut().subrows_mut(0, a),
                Accum::Add,
                c.as_ref(),
                ap.as_ref(),
                -1.0,
                Par::Seq,
            );
        }
        let mut g = Mat::<f64>::zeros(j0, b);
        {
            let (left, rest) = self.v.as_mut().split_at_col_mut(j0);
            let (q, rest2) = rest.split_at_col_mut(b);
            let w = rest2.subcols_mut(0, b);
            if super::kernels::supported(b) {
                super::kernels::fused_correct_project(
                    left.rb(),
                    j0,
                    cq.as_ref(),
                    dw.as_ref(),
                    q,
                    w,
                    g.as_mut(),
                    par,
                );
            } else {
                let (mut q, mut w) = (q, w);
                if a > 0 {
                    matmul_rows(
                        q.rb_mut(),
                        Accum::Add,
                        left.rb().subcols(0, a),
                        cq.as_ref(),
                        -1.0,
                        par,
                    );
                }
                matmul_rows(
                    w.rb_mut(),
                    Accum::Add,
                    left.rb().subcols(0, a + b),
                    dw.as_ref(),
                    -1.0,
                    par,
                );
                matmul_tn(g.as_mut(), Accum::Replace, left.rb(), w.rb(), 1.0, par);
            }
        }
        if pending.is_some() {
            match self.renormalize_block(j0) {
                Ok(si) => {
                    // q ← q S⁻¹: W_loc ← W_loc S⁻¹, g ← g S⁻¹, A' ← S A' S⁻¹, g' ← g' S⁻¹
                    let mut tmp = Mat::<f64>::zeros(n, b);
                    matmul_rows(
                        tmp.as_mut(),
                        Accum::Replace,
                        self.v.as_ref().subcols(nb, b),
                        si.as_ref(),
                        1.0,
                        par,
                    );
                    self.v.as_mut().subcols_mut(nb, b).copy_from(tmp.as_ref());
                    g = &g * &si;
                    let h1s = &h1 * &si;
                    let sm = upper_inverse(si.as_ref());
                    let ap = h1s.as_ref().subrows(b, b).to_owned();
                    let ap2 = &sm * &ap;
                    h1 = h1s;
                    h1.as_mut().subrows_mut(b, b).copy_from(ap2.as_ref());
                }
                Err(_) => {
                    // the lag let the block drift too far: orthogonalize it explicitly,
                    // recompute its image and take a full step
                    self.stats.seconds_orth += t1.elapsed().as_secs_f64();
                    self.rescue_block(j0)?;
                    return self.step(j0, j0 - b);
                }
            }
        }
        // 3. recent components: W −= q_prev g_prev + q h_q
        let mut hq = Mat::<f64>::zeros(b, b);
        {
            let (left, right) = self.v.as_mut().split_at_col_mut(nb);
            let mut w = right.subcols_mut(0, b);
            let q = left.rb().subcols(j0, b);
            matmul_tn(hq.as_mut(), Accum::Replace, q, w.rb(), 1.0, par);
            let mut hr = Mat::<f64>::zeros(2 * b, b);
            hr.as_mut()
                .subrows_mut(0, b)
                .copy_from(g.as_ref().subrows(j0 - b, b));
            hr.as_mut().subrows_mut(b, b).copy_from(hq.as_ref());
            matmul_rows(
                w.rb_mut(),
                Accum::Add,
                left.rb().subcols(j0 - b, 2 * b),
                hr.as_ref(),
                -1.0,
                par,
            );
        }
        let rest = j0 - b;
        // T column block j0 (and mirror): older rows = g_rest, recent = local + correction
        let mut aj = Mat::<f64>::zeros(b, b);
        for c in 0..b {
            for i in 0..b {
                aj[(i, c)] = h1[(b + i, c)] + hq[(i, c)];
            }
        }
        for c in 0..b {
            for i in 0..c {
                let s = 0.5 * (aj[(i, c)] + aj[(c, i)]);
                aj[(i, c)] = s;
                aj[(c, i)] = s;
            }
        }
        for c in 0..b {
            for i in 0..rest {
                self.t[(i, j0 + c)] = g[(i, c)];
            }
            for i in 0..b {
                self.t[(rest + i, j0 + c)] = h1[(i, c)] + g[(rest + i, c)];
                self.t[(j0 + i, j0 + c)] = aj[(i, c)];
            }
            for i in 0..j0 {
                self.t[(j0 + c, i)] = self.t[(i, j0 + c)];
            }
        }
        // block QR of W, which still carries V[:, 0..rest] g_rest
        let w_norms = col_norms(self.v.as_ref().subcols(nb, b));
        let r = match self.cholqr2(nb) {
            Some(r) if rest > 0 => {
                let ri = upper_inverse(r.as_ref());
                let mut c = Mat::<f64>::zeros(rest, b);
                matmul(
                    c.as_mut(),
                    Accum::Replace,
                    g.as_ref().subrows(0, rest),
                    ri.as_ref(),
                    1.0,
                    Par::Seq,
                );
                self.pending = Some(c);
                r
            }
            Some(r) => r,
            None => {
                // ill-conditioned block: remove the remainder now and use the robust path
                self.stats.n_second_pass += 1;
                if rest > 0 {
                    let gr = g.as_ref().subrows(0, rest).to_owned();
                    let (left, right) = self.v.as_mut().split_at_col_mut(nb);
                    let w = right.subcols_mut(0, b);
                    matmul_rows(
                        w,
                        Accum::Add,
                        left.rb().subcols(0, rest),
                        gr.as_ref(),
                        -1.0,
                        par,
                    );
                }
                let (r, gc) = self.orthonormalize_block(nb, &w_norms)?;
                for c in 0..b {
                    for i in 0..gc.nrows() {
                        self.t[(i, j0 + c)] += gc[(i, c)];
                        self.t[(j0 + c, i)] = self.t[(i, j0 + c)];
                    }
                }
                r
            }
        };
        for c in 0..b {
            for i in 0..b {
                self.t[(nb + i, j0 + c)] = r[(i, c)];
                self.t[(j0 + c, nb + i)] = r[(i, c)];
            }
        }
        self.stats.seconds_orth += t1.elapsed().as_secs_f64();
        Ok(())
    }

    /// CholQR2 of the block at `c0` when it is well conditioned: `W = Q R`, Q written in place.
    /// `None` (block untouched) when CholQR is unsafe.
    fn cholqr2(&mut self, c0: usize) -> Option<Mat<f64>> {
        let b = self.b;
        let par = self.p.par;
        let mut w = self.v.as_mut().subcols_mut(c0, b);
        let mut g = Mat::<f64>::zeros(b, b);
        matmul_tn(g.as_mut(), Accum::Replace, w.rb(), w.rb(), 1.0, par);
        let r1 = small_cholesky(g.as_ref())?;
        let dmax = (0..b).map(|i| r1[(i, i)]).fold(0.0, f64::max);
        let dmin = (0..b).map(|i| r1[(i, i)]).fold(f64::INFINITY, f64::min);
        // CholQR is safe when the block is well conditioned: the basis components it
        // amplifies grow like ε·cond(W).
        if dmin <= 1e-4 * dmax {
            return None;
        }
        let mut tmp = Mat::<f64>::zeros(self.n, b);
        let r1i = upper_inverse(r1.as_ref());
        matmul_rows(tmp.as_mut(), Accum::Replace, w.rb(), r1i.as_ref(), 1.0, par);
        matmul_tn(
            g.as_mut(),
            Accum::Replace,
            tmp.as_ref(),
            tmp.as_ref(),
            1.0,
            par,
        );
        let r2 = small_cholesky(g.as_ref())?;
        let r2i = upper_inverse(r2.as_ref());
        matmul_rows(
            w.rb_mut(),
            Accum::Replace,
            tmp.as_ref(),
            r2i.as_ref(),
            1.0,
            par,
        );
        let mut r = Mat::<f64>::zeros(b, b);
        matmul(
            r.as_mut(),
            Accum::Replace,
            r2.as_ref(),
            r1.as_ref(),
            1.0,
            Par::Seq,
        );
        // R⁻¹ amplifies the rounding-level components along deflated directions (which no
        // later Gram–Schmidt pass sees): remove them
        self.op.project(w);
        Some(r)
    }

    /// Explicit two-pass orthogonalization of the block at `j0` against `V[:, 0..j0]` (after a
    /// failed lagged correction), carrying the change into the coupling column `j0 − b` of T.
    fn rescue_block(&mut self, j0: usize) -> Result<()> {
        let b = self.b;
        let par = self.p.par;
        let t0 = Instant::now();
        self.stats.n_second_pass += 1;
        let ref_norms = col_norms(self.v.as_ref().subcols(j0, b));
        let mut gsum = Mat::<f64>::zeros(j0, b);
        {
            let (left, right) = self.v.as_mut().split_at_col_mut(j0);
            let mut q = right.subcols_mut(0, b);
            for _ in 0..2 {
                let h = cgs_pass(left.rb(), q.rb_mut(), par);
                gsum += &h;
            }
        }
        // q_old = q_new R' + V (gsum + G')
        let (rr, gc) = self.orthonormalize_block(j0, &ref_norms)?;
        let gt = &gsum + &gc;
        // A q_prev = … + q_old R_prev  ⇒  T[0..j0, prev] += (gt) R_prev, T[j0.., prev] = R' R_prev
        let rp = self.t.as_ref().submatrix(j0, j0 - b, b, b).to_owned();
        let add = &gt * &rp;
        let rn = &rr * &rp;
        for c in 0..b {
            for i in 0..j0 {
                self.t[(i, j0 - b + c)] += add[(i, c)];
            }
            for i in 0..b {
                self.t[(j0 + i, j0 - b + c)] = rn[(i, c)];
            }
        }
        // mirror column block j0−b
        for c in 0..b {
            for i in 0..j0 + b {
                self.t[(j0 - b + c, i)] = self.t[(i, j0 - b + c)];
            }
        }
        self.stats.seconds_orth += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// One block step from the block at `j0` whose coupling to earlier columns lives in
    /// `T[lo..j0, j0..j0+b]`. Fills column block j0 of T and the next block `V[:, j0+b..]`.
    fn step(&mut self, j0: usize, lo: usize) -> Result<()> {
        let b = self.b;
        let par = self.p.par;
        let nb = j0 + b; // basis size including the current block
        let t0 = Instant::now();
        {
            let (left, right) = self.v.as_mut().split_at_col_mut(nb);
            let mut w = right.subcols_mut(0, b);
            w.copy_from(left.rb().subcols(j0, b));
            self.op.apply(w.rb_mut());
        }
        self.stats.n_matvec += b;
        self.stats.n_blocks += 1;
        let t1 = Instant::now();
        self.stats.seconds_apply += (t1 - t0).as_secs_f64();

        let (ref_norms, h_total) = {
            let (left, right) = self.v.as_mut().split_at_col_mut(nb);
            let mut w = right.subcols_mut(0, b);
            let ref_norms = col_norms(w.rb());
            // local three-term step
            if lo < j0 {
                let tc = self.t.as_ref().submatrix(lo, j0, j0 - lo, b).to_owned();
                let vl = left.rb().subcols(lo, j0 - lo);
                if cgs_kernels(vl, w.rb()) {
                    super::kernels::update(vl, tc.as_ref(), w.rb_mut(), par);
                } else {
                    matmul_rows(w.rb_mut(), Accum::Add, vl, tc.as_ref(), -1.0, par);
                }
            }
            let aj = cgs_pass(left.rb().subcols(j0, b), w.rb_mut(), par);
            let norms0 = col_norms(w.rb());
            // full classical Gram–Schmidt pass
            let mut h = cgs_pass(left.rb(), w.rb_mut(), par);
            let norms1 = col_norms(w.rb());
            let eta = std::f64::consts::FRAC_1_SQRT_2;
            if norms1.iter().zip(&norms0).any(|(a, b0)| *a < eta * b0) {
                self.stats.n_second_pass += 1;
                let h2 = cgs_pass(left.rb(), w.rb_mut(), par);
                h += &h2;
            }
            // T column block: the local coefficients plus the corrections
            for c in 0..b {
                for i in 0..b {
                    h[(j0 + i, c)] += aj[(i, c)];
                }
            }
            if lo < j0 {
                for c in 0..b {
                    for i in lo..j0 {
                        h[(i, c)] += self.t[(i, j0 + c)];
                    }
                }
            }
            (ref_norms, h)
        };
        let (r, g) = self.orthonormalize_block(nb, &ref_norms)?;
        // write T: column block j0 (rows 0..nb) = h (+ fallback corrections), then R below,
        // and the mirror images
        for c in 0..b {
            for i in 0..nb {
                let mut x = h_total[(i, c)];
                if i < g.nrows() {
                    x += g[(i, c)];
                }
                self.t[(i, j0 + c)] = x;
            }
        }
        // symmetrize the diagonal block
        for c in 0..b {
            for i in 0..c {
                let s = 0.5 * (self.t[(j0 + i, j0 + c)] + self.t[(j0 + c, j0 + i)]);
                self.t[(j0 + i, j0 + c)] = s;
                self.t[(j0 + c, j0 + i)] = s;
            }
        }
        for c in 0..b {
            for i in 0..j0 {
                self.t[(j0 + c, i)] = self.t[(i, j0 + c)];
            }
        }
        for c in 0..b {
            for i in 0..b {
                self.t[(nb + i, j0 + c)] = r[(i, c)];
                self.t[(j0 + c, nb + i)] = r[(i, c)];
            }
        }
        self.stats.seconds_orth += t1.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The `want` largest eigenpairs of the symmetric positive definite operator `op`.
///
/// - returns θ descending (want values) and orthonormal vectors (#n by want)
/// - `on_restart(c)` is called after each Rayleigh–Ritz with the number of leading pairs
///   converged
///
/// Errors: `Error::numerical` if the iteration does not converge within `max_restarts`.
pub fn largest_eigenpairs<Op: BlockOperator>(
    op: &Op,
    want: usize,
    params: KrylovSchurParams,
    mut on_restart: impl FnMut(usize),
) -> Result<KrylovSchurResult> {
    let n = op.n();
    let b = params.block.max(1);
    let m = params.max_basis;
    let nev = want;
    if nev == 0 || m + b > n || m < nev + b || params.keep < nev || params.keep + b > m {
        return Err(Error::other(format!(
            "Krylov–Schur: inconsistent sizes (n {n}, want {nev}, block {b}, basis {m}, keep {})",
            params.keep
        )));
    }
    let mut k = Krylov {
        op,
        p: params,
        n,
        b,
        v: Mat::zeros(n, m + b),
        t: Mat::zeros(m + b, m + b),
        rng: ChaCha8Rng::seed_from_u64(params.seed),
        stats: KrylovSchurStats::default(),
        pending: None,
    };
    // deterministic start block
    for c in 0..b {
        for i in 0..n {
            k.v[(i, c)] = k.rng.random::<f64>() - 0.5;
        }
    }
    op.project(k.v.as_mut().subcols_mut(0, b));
    let start_norms = col_norms(k.v.as_ref().subcols(0, b));
    let _ = k.orthonormalize_block(0, &start_norms)?;

    let mut cur = 0usize; // start of the next block to expand
    let mut lo = 0usize; // start of the columns coupled to it
    let mut last_conv = 0usize;
    loop {
        let cycle_start = cur;
        while cur + b <= m {
            // one block step is a few milliseconds: an interrupt stops here (crate::cancel)
            crate::cancel::check()?;
            if params.lagged && cur >= b && lo + b == cur {
                k.step_lagged(cur)?;
            } else {
                k.step(cur, lo)?;
            }
            lo = cur;
            cur += b;
            // Intermediate convergence checks in a cycle that may be the last one (half the
            // pairs converged at the previous check): at 1/2 and 3/4 of the cycle.
            let span = m - cycle_start;
            let done = cur - cycle_start;
            if cur < m
                && last_conv * 2 >= want
                && (done == (span / 2) / b * b || done == (3 * span / 4) / b * b)
            {
                k.flush_pending(cur)?;
                let rr = k.rayleigh_ritz(cur, want)?;
                on_restart(rr.prefix);
                last_conv = rr.nconv;
                if rr.nconv == want {
                    return Ok(k.extract(cur, want, &rr));
                }
            }
        }
        k.flush_pending(cur)?;
        let rr = k.rayleigh_ritz(cur, want)?;
        on_restart(rr.prefix);
        last_conv = rr.nconv;
        if rr.nconv == want {
            return Ok(k.extract(cur, want, &rr));
        }
        if k.stats.restarts >= params.max_restarts {
            return Err(Error::numerical(format!(
                "spectrum: no convergence after {} restarts ({} of {want} pairs converged, \
                 worst estimate {:.1e})",
                k.stats.restarts, rr.nconv, rr.worst
            )));
        }
        let p = params.keep.max(rr.nconv.min(m - 2 * b)).min(m - b);
        k.restart(cur, p, &rr);
        cur = p;
        lo = 0;
    }
}

/// A Rayleigh–Ritz on `T_m`: Ritz values, vectors of T, and the convergence count.
struct RitzState {
    /// Eigenvectors of T_m (m by m), columns in `order`.
    s: Mat<f64>,
    /// Eigenvalues of T_m.
    theta: Vec<f64>,
    /// Indices of `theta`, descending.
    order: Vec<usize>,
    /// The b by b coupling to the residual block.
    bmat: Mat<f64>,
    nconv: usize,
    prefix: usize,
    worst: f64,
}

impl<'a, Op: BlockOperator> Krylov<'a, Op> {
    fn rayleigh_ritz(&mut self, cur: usize, want: usize) -> Result<RitzState> {
        let t0 = Instant::now();
        self.stats.n_rayleigh_ritz += 1;
        let b = self.b;
        let tm = self.t.as_ref().submatrix(0, 0, cur, cur).to_owned();
        let eig = tm
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::numerical(format!("Krylov–Schur: Rayleigh–Ritz failed: {e:?}")))?;
        let s = eig.U().to_owned();
        let theta: Vec<f64> = (0..cur).map(|i| eig.S()[i]).collect();
        let mut order: Vec<usize> = (0..cur).collect();
        order.sort_by(|&i, &j| theta[j].total_cmp(&theta[i]));
        let bmat = self.t.as_ref().submatrix(cur, cur - b, b, b).to_owned();
        // cheap residual estimate ‖B Eᵀ s_i‖ / θ_i
        let rel = |idx: usize| -> f64 {
            let mut s2 = 0.0;
            for i in 0..b {
                let x: f64 = (0..b).map(|l| bmat[(i, l)] * s[(cur - b + l, idx)]).sum();
                s2 += x * x;
            }
            s2.sqrt() / theta[idx].abs().max(f64::MIN_POSITIVE)
        };
        // exact residual of the inverse problem: ‖(A⁻¹ − 1/θ) y‖ = ‖A⁻¹ V_res z‖ / θ
        let gram = self
            .op
            .apply_inverse(self.v.as_ref().subcols(cur, b))
            .map(|z| {
                let mut g = Mat::<f64>::zeros(b, b);
                matmul(
                    g.as_mut(),
                    Accum::Replace,
                    z.transpose(),
                    z.as_ref(),
                    1.0,
                    Par::Seq,
                );
                g
            });
        let exact = |idx: usize| -> Option<f64> {
            let g = gram.as_ref()?;
            let z: Vec<f64> = (0..b)
                .map(|i| (0..b).map(|l| bmat[(i, l)] * s[(cur - b + l, idx)]).sum())
                .collect();
            let mut q = 0.0;
            for i in 0..b {
                for l in 0..b {
                    q += z[i] * g[(i, l)] * z[l];
                }
            }
            // relative to the eigenvalue 1/θ of A⁻¹
            Some(q.max(0.0).sqrt())
        };
        let (mut nconv, mut prefix, mut worst, mut in_prefix) = (0, 0, 0.0f64, true);
        for &idx in order.iter().take(want) {
            let r = rel(idx);
            worst = worst.max(r);
            let exact_ok = match (self.p.residual_tol, exact(idx)) {
                (Some(rt), Some(e)) => e <= rt,
                _ => true,
            };
            if r <= self.p.tol && exact_ok {
                nconv += 1;
                if in_prefix {
                    prefix += 1;
                }
            } else {
                in_prefix = false;
            }
        }
        self.stats.seconds_rayleigh_ritz += t0.elapsed().as_secs_f64();
        Ok(RitzState {
            s,
            theta,
            order,
            bmat,
            nconv,
            prefix,
            worst,
        })
    }

    /// The converged Ritz vectors `V S_want` and values.
    fn extract(mut self, cur: usize, want: usize, rr: &RitzState) -> KrylovSchurResult {
        let t1 = Instant::now();
        let b = self.b;
        let mut sk = Mat::<f64>::zeros(cur, want);
        for (c, &idx) in rr.order.iter().take(want).enumerate() {
            sk.col_mut(c).copy_from(rr.s.col(idx));
        }
        let mut u = Mat::<f64>::zeros(self.n, want);
        matmul_rows(
            u.as_mut(),
            Accum::Replace,
            self.v.as_ref().subcols(0, cur),
            sk.as_ref(),
            1.0,
            self.p.par,
        );
        let theta: Vec<f64> = rr.order.iter().take(want).map(|&i| rr.theta[i]).collect();
        let theta_next: Vec<f64> = rr
            .order
            .iter()
            .skip(want)
            .take(b)
            .map(|&i| rr.theta[i])
            .collect();
        self.stats.max_estimate = rr.worst;
        self.stats.seconds_extract += t1.elapsed().as_secs_f64();
        KrylovSchurResult {
            theta,
            theta_next,
            vectors: u,
            stats: self.stats,
        }
    }

    /// Thick restart keeping the `p` best Ritz vectors: `V[:, 0..p] = V S_p` (in place by row
    /// chunks, no #n by p temporary), the residual block moved next to them, `T` = diag(θ)
    /// with the coupling row `B Eᵀ S_p`.
    fn restart(&mut self, cur: usize, p: usize, rr: &RitzState) {
        let t2 = Instant::now();
        let b = self.b;
        self.stats.restarts += 1;
        let mut sp = Mat::<f64>::zeros(cur, p);
        for (c, &idx) in rr.order.iter().take(p).enumerate() {
            sp.col_mut(c).copy_from(rr.s.col(idx));
        }
        // row chunks fixed by n (crate::linalg::rows), each in sub-chunks of 512 rows through
        // a small temporary, every product sequential: identical for any thread count
        crate::linalg::rows::for_row_chunks(self.v.as_mut(), self.p.par, |_, _, mut vc| {
            let sub = 512;
            let rows_all = vc.nrows();
            let mut tmp = Mat::<f64>::zeros(sub.min(rows_all), p);
            let mut r0 = 0;
            while r0 < rows_all {
                let rows = sub.min(rows_all - r0);
                let mut tv = tmp.as_mut().subrows_mut(0, rows);
                matmul(
                    tv.rb_mut(),
                    Accum::Replace,
                    vc.rb().submatrix(r0, 0, rows, cur),
                    sp.as_ref(),
                    1.0,
                    Par::Seq,
                );
                vc.rb_mut().submatrix_mut(r0, 0, rows, p).copy_from(tv.rb());
                r0 += rows;
            }
        });
        let res = self.v.as_ref().subcols(cur, b).to_owned();
        self.v.as_mut().subcols_mut(p, b).copy_from(res.as_ref());
        let mut coup = Mat::<f64>::zeros(b, p);
        let s_last = sp.as_ref().subrows(cur - b, b).to_owned();
        matmul(
            coup.as_mut(),
            Accum::Replace,
            rr.bmat.as_ref(),
            s_last.as_ref(),
            1.0,
            Par::Seq,
        );
        self.t.fill(0.0);
        for (c, &idx) in rr.order.iter().take(p).enumerate() {
            self.t[(c, c)] = rr.theta[idx];
        }
        for c in 0..p {
            for i in 0..b {
                self.t[(p + i, c)] = coup[(i, c)];
                self.t[(c, p + i)] = coup[(i, c)];
            }
        }
        self.stats.seconds_restart += t2.elapsed().as_secs_f64();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonal operator with known eigenvalues.
    struct Diag(Vec<f64>);
    impl BlockOperator for Diag {
        fn n(&self) -> usize {
            self.0.len()
        }
        fn apply(&self, mut x: MatMut<'_, f64>) {
            for j in 0..x.ncols() {
                for i in 0..x.nrows() {
                    x[(i, j)] *= self.0[i];
                }
            }
        }
    }

    #[test]
    fn finds_largest_of_a_diagonal_operator_with_clusters() {
        for lagged in [false, true] {
            diagonal_case(lagged);
        }
    }

    fn diagonal_case(lagged: bool) {
        // eigenvalues 1/(i+1) with a few exact multiplicities
        let n = 600;
        let mut d: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + (i / 3) as f64)).collect();
        d.reverse();
        let op = Diag(d.clone());
        let nev = 30;
        let params = KrylovSchurParams {
            block: 4,
            max_basis: 80,
            keep: 44,
            tol: 1e-12,
            max_restarts: 100,
            seed: 7,
            residual_tol: None,
            lagged,
            par: Par::Seq,
        };
        let res = largest_eigenpairs(&op, nev, params, |_| {}).unwrap();
        let mut want = d.clone();
        want.sort_by(|a, b| b.partial_cmp(a).unwrap());
        for i in 0..nev {
            assert!(
                (res.theta[i] - want[i]).abs() < 1e-10,
                "{i}: {} vs {}",
                res.theta[i],
                want[i]
            );
        }
        let g = res.vectors.transpose() * &res.vectors;
        let e = (g - Mat::<f64>::identity(nev, nev)).norm_max();
        assert!(e < 1e-12, "orthonormality {e}");
        assert!(res.stats.restarts >= 1);
    }
}
