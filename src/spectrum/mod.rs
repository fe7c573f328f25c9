//! The m smallest eigenpairs of `L φ = λ M φ` (Eq. 1–2) and the low-frequency model
//! `V^m = Φ Φᵀ M V` (Eq. 1).
//!
//! [`eigs`] is the one-off function, [`EigenSolver`] the reusable solver object (options +
//! parallelism). The method is DESIGN.md §3's: shift-invert block Krylov–Schur
//! ([`lanczos`]) on faer's supernodal Cholesky of the symmetric form
//! `M^{-1/2} L M^{-1/2} − σI`, σ = −1e-6·tr(L)/tr(M); the Ritz vectors `u` are Euclidean
//! orthonormal, so `φ = M^{-1/2} u` is M-orthonormal. The null space (one vector
//! `M^{1/2} 1_c` per connected component c) is known in closed form and deflated: left in,
//! its eigenvalue 1/|σ| of the shift-inverted operator (≈ 10⁵–10⁶ times the others) amplifies
//! every rounding error and put a floor of ~1e-9 under the residuals; deflated, they come out
//! at ~1e-11. The iteration tracks k + 8 pairs (guards), all of which must converge: cheap Ritz
//! estimate ≤ 1e-10·θ and exact relative residual of the scaled problem ≤ 2.5e-10 (40×
//! inside the acceptance below). Small problems (n ≤ 3·(k + guard)) use a dense symmetric
//! eigensolver instead.
//!
//! **Every returned pair is checked** ([`SpectrumReport`]); a failed check is an
//! `Error::numerical`, never a silent result:
//! - relative residual `‖Lφ − λMφ‖ / ‖Lφ‖ ≤ 1e-8` (the oracle's measure) for every pair with
//!   `λ > 1e-10·λ_k`; for the null pairs (λ ≈ 0, the constant mode of each connected
//!   component), whose `‖Lφ‖` is pure rounding, `‖Lφ − λMφ‖ ≤ 1e-8·λ_k·‖Mφ‖` instead;
//! - M-orthonormality `max |ΦᵀMΦ − I| ≤ 1e-10` (which also rules out a duplicated pair);
//! - ascending, finite eigenvalues;
//! - no missed eigenvalue: the Sylvester inertia of `M^{-1/2} L M^{-1/2} − τI` (an unpivoted
//!   supernodal LDLᵀ reusing the Cholesky's analysis) at τ just above λ_k must count exactly
//!   k eigenvalues below τ; a count above k is accepted only when a second count just below
//!   λ_k shows a cluster straddling the truncation (`truncation_in_cluster` in the report).
//!
//! Eigenvalues are the Rayleigh quotients `φᵀLφ` of the returned vectors (λ₁ then comes out
//! ≈ 1e-17·λ_k instead of the 1e-12 that `σ + 1/θ` gives by cancellation). Sign convention
//! (the oracle's): in every column the entry of largest |φ| (first one on ties) is positive.
//!
//! Components: [`eigs`] treats the matrix as a whole; on a mesh with several connected
//! components it returns one null pair per component. [`eigs_per_component`] splits the mesh
//! and computes one spectrum per component (DESIGN.md §1), each with its own operators and
//! its own clamp `k ≤ n_c − 1`.

#[doc(hidden)]
pub mod kernels;
pub mod lanczos;
pub mod lowfreq;

pub use lowfreq::{lowfreq, lowfreq_components, spectral_coefficients};

use crate::TriMesh;
use crate::linalg::dense::par_map;
use crate::linalg::sparse::{self, Cholesky, SparseMatrix};
use crate::linalg::{Accum, Mat, MatMut, Par, Reborrow, ReborrowMut, Side, matmul_accum as matmul};
use crate::mesh::topology::components;
use crate::operators::{cotan_laplacian, mass_voronoi};
use crate::{Error, Progress, Result};
use lanczos::{BlockOperator, KrylovSchurParams};
use serde::Serialize;
use std::time::Instant;

/// The k smallest eigenpairs of `L φ = λ M φ`.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// k eigenvalues, ascending; the first ≈ 0 (the constant mode) on a connected mesh.
    pub values: Vec<f64>,
    /// #V by k eigenvectors, M-orthonormal (`ΦᵀMΦ = I`), largest-|φ| entry positive.
    pub vectors: Mat<f64>,
    /// What was computed and how well it checked.
    pub report: SpectrumReport,
}

/// Seconds per phase of [`eigs`].
#[derive(Clone, Debug, Default, Serialize)]
pub struct SpectrumTimings {
    /// Building `M^{-1/2} L M^{-1/2} − σI`.
    pub build: f64,
    /// Sparse Cholesky (symbolic + numeric).
    pub factor: f64,
    /// Shift-invert solves inside the iteration.
    pub solve: f64,
    /// Gram–Schmidt and block QR.
    pub orthogonalize: f64,
    /// Rayleigh–Ritz on the projected matrix.
    pub rayleigh_ritz: f64,
    /// Thick restarts.
    pub restart: f64,
    /// Ritz vectors of the converged pairs.
    pub extract: f64,
    /// Rayleigh quotients, residuals, orthonormality, inertia count.
    pub check: f64,
    /// Everything.
    pub total: f64,
}

/// Diagnostics of a computed [`Spectrum`] (also written to `timings.json` by the CLI).
#[derive(Clone, Debug, Default, Serialize)]
pub struct SpectrumReport {
    /// Number of vertices n.
    pub n: usize,
    /// Number of pairs returned k.
    pub k: usize,
    /// `Some(requested)` when the request was clamped to n − 1.
    pub clamped_from: Option<usize>,
    /// `"krylov-schur"` or `"dense"`.
    pub method: String,
    /// Largest relative residual over the returned pairs (see the module docs).
    pub max_rel_residual: f64,
    /// Largest residual of the non-null pairs in the oracle's measure `‖Lφ−λMφ‖/‖Lφ‖`.
    pub max_rel_residual_nonnull: f64,
    /// `max |ΦᵀMΦ − I|`.
    pub orth_err: f64,
    /// Number of null pairs (λ ≤ 1e-10·λ_k): the number of connected components.
    pub n_null: usize,
    /// The shift σ.
    pub sigma: f64,
    /// Estimate of λ_{k+1} (Ritz value of the first guard vector), if known.
    pub next_value: Option<f64>,
    /// Eigenvalues below τ ∈ (λ_k, λ_{k+1}) by Sylvester inertia, and τ; `None` if the gap
    /// was too small to place τ safely or the count could not be trusted.
    pub inertia_count: Option<(usize, f64)>,
    /// A cluster of (nearly) equal eigenvalues straddles λ_k / λ_{k+1}: the k returned pairs
    /// are one valid choice, and quantities that depend on the split (V^m) are not unique.
    pub truncation_in_cluster: bool,
    /// Block size, largest basis, vectors kept at restart.
    pub block: usize,
    pub max_basis: usize,
    pub keep: usize,
    /// Thick restarts performed.
    pub restarts: usize,
    /// Vectors the shift-invert operator was applied to (one sparse solve each).
    pub n_matvec: usize,
    /// Block steps (one multi-right-hand-side solve and one pass over the basis each) and
    /// Rayleigh–Ritz steps (convergence checks; each a dense eigensolve of the projected
    /// matrix).
    pub n_blocks: usize,
    pub n_rayleigh_ritz: usize,
    /// Blocks that needed a second Gram–Schmidt pass / the QR fallback.
    pub n_second_pass: usize,
    pub n_qr_fallback: usize,
    /// Nonzeros of the Cholesky factor.
    pub factor_nnz: usize,
    /// Null vectors (one per connected component) deflated from the iteration.
    pub n_deflated: usize,
    pub seconds: SpectrumTimings,
}

/// Tunables of the eigensolver (defaults: the measured recipe of DESIGN.md §3).
#[derive(Clone, Copy, Debug)]
pub struct EigsOptions {
    /// Block size b (4; 8 is close).
    pub block: usize,
    /// Guard vectors tracked beyond k.
    pub guard: usize,
    /// How many of the guard vectors must converge too: all 8 by default, which keeps the
    /// wanted pairs off the edge of the converged set (on max-planck the worst true residual
    /// is 6e-10 with 8, 5e-9 with none, against the 1e-8 acceptance).
    pub converge_guards: usize,
    /// Largest basis ≈ `basis_factor · (k + guard)`.
    pub basis_factor: f64,
    /// Kept at restart ≈ `keep_factor · (k + guard)`.
    pub keep_factor: f64,
    /// Convergence on the cheap Ritz estimate: `‖r‖ ≤ tol·θ` (a safety net; the exact
    /// residual below is the real test).
    pub tol: f64,
    /// And on the exact relative residual of the scaled problem, `‖(Ls − λ)u‖ ≤
    /// converge_residual·(λ − σ)` ([`lanczos::KrylovSchurParams::residual_tol`]); `None` =
    /// the cheap estimate alone.
    pub converge_residual: Option<f64>,
    /// Acceptance of the true residual (module docs).
    pub residual_tol: f64,
    /// Acceptance of `max |ΦᵀMΦ − I|`.
    pub orth_tol: f64,
    /// Shift σ; `None` = −1e-6·tr(L)/tr(M).
    pub sigma: Option<f64>,
    /// Deterministic seed of the start block.
    pub seed: u64,
    /// Restarts before giving up.
    pub max_restarts: usize,
    /// Run the Sylvester-inertia check for missed eigenvalues.
    pub inertia_check: bool,
    /// Use the dense solver when n ≤ `dense_factor · (k + guard)`.
    pub dense_factor: usize,
    /// One fused pass over the basis per block step (lagged reorthogonalization) instead of
    /// two (classical Gram–Schmidt): half the memory traffic of the dominant cost but 3/2 of
    /// its flops, which made it slower here ([`lanczos`] module docs); off by default.
    pub lagged: bool,
}

impl Default for EigsOptions {
    fn default() -> Self {
        EigsOptions {
            block: 4,
            guard: 8,
            converge_guards: 8,
            basis_factor: 2.0,
            keep_factor: 1.25,
            tol: 1e-10,
            converge_residual: Some(2.5e-10),
            residual_tol: 1e-8,
            orth_tol: 1e-10,
            sigma: None,
            seed: 0x6d65_7368_7361_6c00, // "meshsal"
            max_restarts: 60,
            inertia_check: true,
            dense_factor: 3,
            lagged: false,
        }
    }
}

/// A reusable eigensolver: options and parallelism, applied to any `(L, M)`.
#[derive(Clone, Debug)]
pub struct EigenSolver {
    pub options: EigsOptions,
    pub par: Par,
}

/// The k smallest eigenpairs of `L φ = λ M φ` with the default options (Eq. 1–2).
///
/// - `l`     #V by #V symmetric positive semi-definite (the cotan Laplacian)
/// - `mass`  #V positive lumped masses (the diagonal of M)
/// - `k`     number of pairs, counting the constant mode; clamped to #V − 1 (reported)
/// - returns a checked [`Spectrum`]
pub fn eigs(
    l: &SparseMatrix,
    mass: &[f64],
    k: usize,
    par: Par,
    progress: &Progress,
) -> Result<Spectrum> {
    EigenSolver::new(par).eigs(l, mass, k, progress)
}

/// The spectrum of one connected component of a mesh.
#[derive(Clone, Debug)]
pub struct ComponentSpectrum {
    /// #V_c: component vertex → mesh vertex (ascending).
    pub vertices: Vec<usize>,
    /// #V_c lumped masses of the component.
    pub mass: Vec<f64>,
    /// Its spectrum; `None` for a component too small to have one (fewer than 3 vertices).
    pub spectrum: Option<Spectrum>,
}

/// One spectrum per connected component of `mesh` (DESIGN.md §1), with the default options:
/// per component the cotan Laplacian, the Voronoi mass and the `min(k, n_c − 1)` smallest
/// eigenpairs (Eq. 1–2).
///
/// - `mesh`  #V vertices, #F faces (clean: no unreferenced vertex, no degenerate face)
/// - returns the components in order of their smallest vertex
pub fn eigs_per_component(
    mesh: &TriMesh,
    k: usize,
    par: Par,
    progress: &Progress,
) -> Result<Vec<ComponentSpectrum>> {
    let solver = EigenSolver::new(par);
    let mut out = Vec::new();
    for c in components(mesh) {
        let mass = mass_voronoi(&c.mesh);
        let spectrum = if c.vertices.len() < 3 {
            None
        } else {
            let l = cotan_laplacian(&c.mesh);
            Some(solver.eigs(&l, &mass, k, progress)?)
        };
        out.push(ComponentSpectrum {
            vertices: c.vertices,
            mass,
            spectrum,
        });
    }
    Ok(out)
}

/// The shift-invert operator `(Ls − σI)^{-1}` as one multi-right-hand-side solve.
struct ShiftInvert<'a> {
    chol: &'a Cholesky,
    /// `M^{-1/2} L M^{-1/2} − σI`, the matrix the factor is of.
    a: &'a SparseMatrix,
    /// Known null vectors of `M^{-1/2} L M^{-1/2}` (orthonormal columns), deflated.
    null: &'a Mat<f64>,
    /// Parallelism of the solves (the same bits for every value).
    par: Par,
}

impl BlockOperator for ShiftInvert<'_> {
    fn n(&self) -> usize {
        self.chol.n()
    }
    fn apply(&self, mut x: MatMut<'_, f64>) {
        // two threads over the halves of the elimination tree (linalg::supernodal); splitting
        // the block's 4 columns between 2 threads instead (2 + 2) measured slower — 3.0 → 3.9
        // ms per solve on dinosaur — each half streams the whole factor at half the width
        self.chol.solve_in_place_with(x.rb_mut(), self.par);
        self.project(x);
    }
    fn project(&self, mut x: MatMut<'_, f64>) {
        // twice: the null directions are the operator's largest (1/|σ|), so what is left of
        // them after one pass is still amplified by every later solve
        for _ in 0..2 {
            let mut h = Mat::<f64>::zeros(self.null.ncols(), x.ncols());
            matmul(
                h.as_mut(),
                Accum::Replace,
                self.null.transpose(),
                x.rb(),
                1.0,
                Par::Seq,
            );
            matmul(
                x.rb_mut(),
                Accum::Add,
                self.null.as_ref(),
                h.as_ref(),
                -1.0,
                Par::Seq,
            );
        }
    }
    fn apply_inverse(&self, x: crate::linalg::MatRef<'_, f64>) -> Option<Mat<f64>> {
        Some(sparse::mul_mat(self.a, x, Par::Seq))
    }
}

/// `M^{-1/2} L M^{-1/2} − shift·I` (same pattern as L; L must store its diagonal).
fn scaled_shifted(l: &SparseMatrix, dinv: &[f64], shift: f64) -> SparseMatrix {
    let mut a = l.clone();
    let n = a.ncols();
    let cp = a.col_ptr().to_vec();
    let ri = a.row_idx().to_vec();
    let val = a.val_mut();
    for j in 0..n {
        for p in cp[j]..cp[j + 1] {
            let i = ri[p];
            val[p] *= dinv[i] * dinv[j];
            if i == j {
                val[p] -= shift;
            }
        }
    }
    a
}

impl EigenSolver {
    /// Default options with parallelism `par`.
    pub fn new(par: Par) -> Self {
        EigenSolver {
            options: EigsOptions::default(),
            par,
        }
    }

    /// With explicit options.
    pub fn with_options(options: EigsOptions, par: Par) -> Self {
        EigenSolver { options, par }
    }

    /// The k smallest eigenpairs of `L φ = λ M φ` ([`eigs`]).
    pub fn eigs(
        &self,
        l: &SparseMatrix,
        mass: &[f64],
        k: usize,
        progress: &Progress,
    ) -> Result<Spectrum> {
        let t_all = Instant::now();
        let o = self.options;
        let n = l.nrows();
        if l.ncols() != n || mass.len() != n {
            return Err(Error::invalid(format!(
                "spectrum: L is {} by {} but the mass has {} entries",
                l.nrows(),
                l.ncols(),
                mass.len()
            )));
        }
        if n < 2 {
            return Err(Error::invalid(format!(
                "spectrum: a mesh with {n} vertex cannot have a spectrum"
            )));
        }
        if k == 0 {
            return Err(Error::usage("spectrum: k must be at least 1"));
        }
        if let Some(i) = mass.iter().position(|m| !(*m > 0.0) || !m.is_finite()) {
            return Err(Error::invalid(format!(
                "spectrum: vertex {i} has mass {} (unreferenced vertex or degenerate faces?)",
                mass[i]
            )));
        }
        if l.val().iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "spectrum: the Laplacian has non-finite entries",
            ));
        }
        let (k, clamped_from) = if k > n - 1 {
            (n - 1, Some(k))
        } else {
            (k, None)
        };
        // faer's high-level decompositions used here (the Rayleigh–Ritz eigensolve of the
        // small projected matrix, the dense path) read the global setting; sequential keeps
        // them independent of the thread count. The threads go to the row-chunked products
        // (crate::linalg::rows), which are bit-identical for every count.
        crate::linalg::set_global_par(Par::Seq);
        let diag = sparse::diagonal(l);
        let trace_l: f64 = diag.iter().sum();
        let trace_m: f64 = mass.iter().sum();
        let sigma = o.sigma.unwrap_or(-1e-6 * trace_l / trace_m);
        let dinv: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
        let mut rep = SpectrumReport {
            n,
            k,
            clamped_from,
            sigma,
            ..Default::default()
        };
        let b = o.block.max(1);
        let nev = k + o.guard;
        let spinner = progress.bar("spectrum", k as u64);

        // u: #n by k orthonormal (Euclidean) eigenvectors of Ls, ascending λ
        let t0 = Instant::now();
        let (u, next_value, chol) = if n <= o.dense_factor * nev || n <= 64 {
            rep.method = "dense".into();
            let ls = scaled_shifted(l, &dinv, 0.0);
            rep.seconds.build = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let dense = ls.to_dense();
            let eig = dense.self_adjoint_eigen(Side::Lower).map_err(|e| {
                Error::numerical(format!("spectrum: dense eigensolver failed: {e:?}"))
            })?;
            let s = eig.S().column_vector();
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&i, &j| s[i].partial_cmp(&s[j]).unwrap_or(std::cmp::Ordering::Equal));
            let mut u = Mat::<f64>::zeros(n, k);
            for (c, &idx) in order.iter().take(k).enumerate() {
                u.col_mut(c).copy_from(eig.U().col(idx));
            }
            let next = order.get(k).map(|&i| s[i]);
            rep.seconds.rayleigh_ritz = t1.elapsed().as_secs_f64();
            (u, next, None)
        } else {
            rep.method = "krylov-schur".into();
            let a = scaled_shifted(l, &dinv, sigma);
            rep.seconds.build = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            // sequential: the factorization is ~1% of the time, and faer's threaded one need
            // not round the same way
            let chol = Cholesky::factor(&a, Par::Seq).map_err(|e| {
                Error::numerical(format!("spectrum: shift-invert factorization failed: {e}"))
            })?;
            rep.factor_nnz = chol.factor_nnz();
            rep.seconds.factor = t1.elapsed().as_secs_f64();
            let round = |x: usize| x.div_ceil(b) * b;
            // n > 3·nev here, so the basis (+ the residual block) fits
            let max_basis = round(((o.basis_factor * nev as f64).ceil() as usize).max(nev + 2 * b))
                .min((n - b) / b * b);
            let keep = ((o.keep_factor * nev as f64).ceil() as usize)
                .max(nev)
                .min(max_basis - 2 * b);
            rep.block = b;
            rep.max_basis = max_basis;
            rep.keep = keep;
            let params = KrylovSchurParams {
                block: b,
                max_basis,
                keep,
                tol: o.tol,
                max_restarts: o.max_restarts,
                seed: o.seed,
                residual_tol: o.converge_residual,
                lagged: o.lagged,
                par: self.par,
            };
            // The null space is known in closed form: per connected component c of the graph
            // of L, `M^{1/2} 1_c / ‖M^{1/2} 1_c‖`. Deflating it keeps the huge 1/|σ| out of the
            // iteration, whose rounding errors it would otherwise amplify (a floor of ~1e-9
            // on the residuals).
            let null = null_vectors(l, mass);
            let d = null.ncols();
            rep.n_deflated = d;
            if d >= k {
                let u = null.as_ref().subcols(0, k).to_owned();
                (u, None, Some((chol, a)))
            } else {
                let op = ShiftInvert {
                    chol: &chol,
                    a: &a,
                    null: &null,
                    par: self.par,
                };
                let want = (k - d + o.converge_guards).min(nev);
                let res = lanczos::largest_eigenpairs(&op, want, params, |c| {
                    spinner.set_position(c.min(k) as u64)
                })?;
                let st = &res.stats;
                rep.restarts = st.restarts;
                rep.n_matvec = st.n_matvec;
                rep.n_second_pass = st.n_second_pass;
                rep.n_qr_fallback = st.n_fallback;
                rep.n_blocks = st.n_blocks;
                rep.n_rayleigh_ritz = st.n_rayleigh_ritz;
                rep.seconds.solve = st.seconds_apply;
                rep.seconds.orthogonalize = st.seconds_orth;
                rep.seconds.rayleigh_ritz = st.seconds_rayleigh_ritz;
                rep.seconds.restart = st.seconds_restart;
                rep.seconds.extract = st.seconds_extract;
                // θ descending ⇔ λ ascending; the first guard's Ritz value estimates λ_{k+1}
                // (from above: Ritz values of the inverse approach from below)
                let next = res.theta_next.first().map(|&t| sigma + 1.0 / t);
                let next = if want > k - d {
                    res.theta.get(k - d).map(|&t| sigma + 1.0 / t)
                } else {
                    next
                };
                let mut u = Mat::<f64>::zeros(n, k);
                u.as_mut().subcols_mut(0, d).copy_from(null.as_ref());
                u.as_mut()
                    .subcols_mut(d, k - d)
                    .copy_from(res.vectors.as_ref().subcols(0, k - d));
                (u, next, Some((chol, a)))
            }
        };
        spinner.finish_and_clear();

        let t2 = Instant::now();
        let (phi, lphi, values) = eigenvalues_of(l, mass, &dinv, u, self.par)?;
        rep.next_value = next_value;
        // The missed-eigenvalue check by Sylvester inertia (a sequential sparse LDLᵀ) needs
        // only λ_k: under `Par::Rayon` it runs beside the residual and orthonormality checks.
        let inertia = || -> Result<Inertia> {
            match chol.as_ref() {
                Some((chol, a)) if o.inertia_check => {
                    inertia_check(chol, a, sigma, &values, next_value)
                }
                _ => Ok(Inertia::default()),
            }
        };
        let check = || check_pairs(mass, phi, lphi, &values, &o, self.par);
        let (checked, inertia) = crate::linalg::join(self.par, check, inertia);
        let (mut spec, acc) = checked?;
        let inertia = inertia?;
        rep.max_rel_residual = acc.max_rel_residual;
        rep.max_rel_residual_nonnull = acc.max_rel_residual_nonnull;
        rep.orth_err = acc.orth_err;
        rep.n_null = acc.n_null;
        rep.inertia_count = inertia.count;
        rep.truncation_in_cluster = inertia.truncation_in_cluster;
        rep.seconds.check = t2.elapsed().as_secs_f64();
        rep.seconds.total = t_all.elapsed().as_secs_f64();
        spec.report = rep;
        Ok(spec)
    }
}

/// The outcome of [`inertia_check`] (the fields of the same names in [`SpectrumReport`]).
#[derive(Default)]
struct Inertia {
    count: Option<(usize, f64)>,
    truncation_in_cluster: bool,
}

/// The accuracy figures of [`check_pairs`] (the fields of the same names in
/// [`SpectrumReport`]).
struct Accuracy {
    max_rel_residual: f64,
    max_rel_residual_nonnull: f64,
    orth_err: f64,
    n_null: usize,
}

/// No missed eigenvalue (Sylvester's law of inertia): the number of eigenvalues of `Ls` below
/// `τ = λ_k + δ` must be k, with `δ = ½ min(λ̃_{k+1} − λ_k, 2e-4·λ_k)` (λ̃_{k+1} the Ritz value
/// of the first guard vector, an overestimate). A count above k is then either a missed pair or
/// a cluster straddling the truncation; a second count at `λ_k − δ` tells them apart: fewer
/// than k there means the cluster (recorded in the report, not an error), otherwise a pair
/// below λ_k is missing.
///
/// - `values`  the k eigenvalues, ascending; `next` the estimate of λ_{k+1}
/// - returns the count (into [`SpectrumReport::inertia_count`]) and whether a cluster
///   straddles the truncation; an error for a missed or spurious pair
fn inertia_check(
    chol: &Cholesky,
    a: &SparseMatrix,
    sigma: f64,
    values: &[f64],
    next: Option<f64>,
) -> Result<Inertia> {
    let k = values.len();
    let lk = values[k - 1];
    let gap = next.map_or(f64::INFINITY, |x| x - lk);
    let delta = 0.5 * gap.min(2e-4 * lk.abs());
    let mut out = Inertia::default();
    if !(delta > 1e-9 * lk.abs()) {
        return Ok(out); // too close to tell
    }
    let tau = lk + delta;
    let Some(count) = chol.count_negative_eigenvalues(&scaled_shifted_from(a, sigma, tau))? else {
        return Ok(out);
    };
    out.count = Some((count, tau));
    if count == k {
        return Ok(out);
    }
    let below = if count > k {
        chol.count_negative_eigenvalues(&scaled_shifted_from(a, sigma, lk - delta))?
    } else {
        None
    };
    match below {
        Some(c2) if count > k && c2 < k => {
            out.truncation_in_cluster = true;
            Ok(out)
        }
        _ => Err(Error::numerical(format!(
            "spectrum: {count} eigenvalues lie below {tau:.6e} but {k} were found (a missed or \
             spurious eigenpair)"
        ))),
    }
}

/// Orthonormal null vectors of `M^{-1/2} L M^{-1/2}` for a Laplacian with zero row sums: one
/// per connected component of the graph of L's nonzero off-diagonal entries,
/// `M^{1/2} 1_c / ‖M^{1/2} 1_c‖` (#n by #components, disjoint supports).
fn null_vectors(l: &SparseMatrix, mass: &[f64]) -> Mat<f64> {
    let n = l.nrows();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let (cp, ri, val) = (l.col_ptr(), l.row_idx(), l.val());
    for j in 0..n {
        for q in cp[j]..cp[j + 1] {
            if ri[q] != j && val[q] != 0.0 {
                let (a, b) = (find(&mut parent, ri[q]), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut label = vec![usize::MAX; n];
    let mut roots = Vec::new();
    for i in 0..n {
        let r = find(&mut parent, i);
        if label[r] == usize::MAX {
            label[r] = roots.len();
            roots.push(r);
        }
        label[i] = label[r];
    }
    let d = roots.len();
    let mut area = vec![0.0; d];
    for i in 0..n {
        area[label[i]] += mass[i];
    }
    let mut y = Mat::<f64>::zeros(n, d);
    for i in 0..n {
        y[(i, label[i])] = (mass[i] / area[label[i]]).sqrt();
    }
    y
}

/// `a` (= Ls − σI) shifted to Ls − τI.
fn scaled_shifted_from(a: &SparseMatrix, sigma: f64, tau: f64) -> SparseMatrix {
    let mut s = a.clone();
    let n = s.ncols();
    let cp = s.col_ptr().to_vec();
    let ri = s.row_idx().to_vec();
    let val = s.val_mut();
    for j in 0..n {
        for p in cp[j]..cp[j + 1] {
            if ri[p] == j {
                val[p] += sigma - tau;
            }
        }
    }
    s
}

/// From orthonormal eigenvectors `u` of `M^{-1/2} L M^{-1/2}` (ascending) to M-orthonormal
/// eigenvectors and their Rayleigh quotients, sorted ascending.
///
/// - `l` #n by #n, `mass` and `dinv` (= `mass^{-1/2}`) #n, `u` #n by k
/// - returns `(Φ, L Φ, λ)`: #n by k, #n by k, k
fn eigenvalues_of(
    l: &SparseMatrix,
    mass: &[f64],
    dinv: &[f64],
    u: Mat<f64>,
    par: Par,
) -> Result<(Mat<f64>, Mat<f64>, Vec<f64>)> {
    let n = l.nrows();
    let k = u.ncols();
    // φ = M^{-1/2} u, normalised so that φᵀMφ = 1
    let mut phi = u;
    for c in 0..k {
        let col = phi
            .col_mut(c)
            .try_as_col_major_mut()
            .unwrap()
            .as_slice_mut();
        let mut s = 0.0;
        for i in 0..n {
            col[i] *= dinv[i];
            s += col[i] * col[i] * mass[i];
        }
        let s = 1.0 / s.sqrt();
        col.iter_mut().for_each(|x| *x *= s);
    }
    let lphi = laplacian_times(l, phi.as_ref(), par);
    // Rayleigh quotients (one column per task: identical for every `par`)
    let mut values: Vec<f64> = par_map(k, par, |c| {
        let p = phi.col(c).try_as_col_major().unwrap().as_slice();
        let lp = lphi.col(c).try_as_col_major().unwrap().as_slice();
        p.iter().zip(lp).map(|(a, b)| a * b).sum::<f64>()
    });
    if values.iter().any(|v| !v.is_finite()) {
        return Err(Error::numerical("spectrum: non-finite eigenvalue"));
    }
    // ascending order (Rayleigh quotients of a near-degenerate cluster may swap)
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&i, &j| values[i].partial_cmp(&values[j]).unwrap());
    let (phi, lphi) = if order.iter().enumerate().all(|(i, &j)| i == j) {
        (phi, lphi)
    } else {
        let p2 = Mat::from_fn(n, k, |i, c| phi[(i, order[c])]);
        let l2 = Mat::from_fn(n, k, |i, c| lphi[(i, order[c])]);
        values = order.iter().map(|&j| values[j]).collect();
        (p2, l2)
    };
    Ok((phi, lphi, values))
}

/// The checks of every pair (module docs: relative residual, M-orthonormality) and the sign
/// convention; an error when a check fails.
///
/// - `mass` #n, `phi` and `lphi` (= L Φ) #n by k, `values` the k Rayleigh quotients
/// - returns the sign-fixed spectrum (its report left default) and the accuracy figures
fn check_pairs(
    mass: &[f64],
    phi: Mat<f64>,
    lphi: Mat<f64>,
    values: &[f64],
    o: &EigsOptions,
    par: Par,
) -> Result<(Spectrum, Accuracy)> {
    let (n, k) = (phi.nrows(), phi.ncols());
    let mut phi = phi;
    let lk = values[k - 1].abs();
    let null_tol = 1e-10 * lk;
    let mut max_rel = 0.0f64;
    let mut max_nonnull = 0.0f64;
    let mut n_null = 0;
    let sums = par_map(k, par, |c| {
        let p = phi.col(c).try_as_col_major().unwrap().as_slice();
        let lp = lphi.col(c).try_as_col_major().unwrap().as_slice();
        let lam = values[c];
        let (mut r2, mut l2, mut m2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let mp = mass[i] * p[i];
            let r = lp[i] - lam * mp;
            r2 += r * r;
            l2 += lp[i] * lp[i];
            m2 += mp * mp;
        }
        (r2, l2, m2)
    });
    for (c, &(r2, l2, m2)) in sums.iter().enumerate() {
        let lam = values[c];
        let rel = if lam.abs() <= null_tol {
            n_null += 1;
            r2.sqrt() / (lk * m2.sqrt()).max(f64::MIN_POSITIVE)
        } else {
            let r = r2.sqrt() / l2.sqrt().max(f64::MIN_POSITIVE);
            max_nonnull = max_nonnull.max(r);
            r
        };
        if !rel.is_finite() {
            return Err(Error::numerical(format!(
                "spectrum: pair {c} has a non-finite residual"
            )));
        }
        max_rel = max_rel.max(rel);
    }
    // M-orthonormality: ΦᵀMΦ = (M^{1/2}Φ)ᵀ(M^{1/2}Φ), symmetric, so its lower triangle
    let sqrt_mass: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let mut sphi = phi.clone();
    for c in 0..k {
        let col = sphi
            .col_mut(c)
            .try_as_col_major_mut()
            .unwrap()
            .as_slice_mut();
        col.iter_mut().zip(&sqrt_mass).for_each(|(x, m)| *x *= m);
    }
    let mut g = Mat::<f64>::zeros(k, k);
    crate::linalg::rows::gram_lower_rows(g.as_mut(), sphi.as_ref(), par);
    drop(sphi);
    let mut orth = 0.0f64;
    for j in 0..k {
        for i in j..k {
            let want = if i == j { 1.0 } else { 0.0 };
            orth = orth.max((g[(i, j)] - want).abs());
        }
    }
    if max_rel > o.residual_tol {
        return Err(Error::numerical(format!(
            "spectrum: eigenpair check failed: relative residual {max_rel:.2e} > {:.0e}",
            o.residual_tol
        )));
    }
    if !(orth <= o.orth_tol) {
        return Err(Error::numerical(format!(
            "spectrum: eigenvectors not M-orthonormal: max |ΦᵀMΦ − I| = {orth:.2e} (a \
             duplicated pair?)"
        )));
    }
    fix_signs(&mut phi);
    Ok((
        Spectrum {
            values: values.to_vec(),
            vectors: phi,
            report: SpectrumReport::default(),
        },
        Accuracy {
            max_rel_residual: max_rel,
            max_rel_residual_nonnull: max_nonnull,
            orth_err: orth,
            n_null,
        },
    ))
}

/// `L Φ` by column chunks fixed by the shape, each sequential: identical for every `par`.
///
/// - `l`    #n by #n sparse
/// - `phi`  #n by k
fn laplacian_times(l: &SparseMatrix, phi: crate::linalg::MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let (n, k) = (l.nrows(), phi.ncols());
    let mut out = Mat::<f64>::zeros(n, k);
    let chunks = crate::linalg::dense::column_chunks(k, 8, 64);
    let mut views = Vec::with_capacity(chunks.len());
    let mut rest = out.as_mut();
    for &(a, b) in &chunks {
        let (head, tail) = rest.split_at_col_mut(b - a);
        views.push((a, head));
        rest = tail;
    }
    let run = |(a, dst): (usize, MatMut<'_, f64>)| {
        let w = dst.ncols();
        sparse::mul_mat_rowmajor_into(l, phi.subcols(a, w), dst);
    };
    match par {
        Par::Seq => views.into_iter().for_each(run),
        Par::Rayon(_) => {
            use rayon::prelude::*;
            views.into_par_iter().for_each(run)
        }
    }
    out
}

/// In every column, make the entry of largest magnitude (the first on ties) positive.
pub fn fix_signs(phi: &mut Mat<f64>) {
    for c in 0..phi.ncols() {
        let col = phi
            .col_mut(c)
            .try_as_col_major_mut()
            .unwrap()
            .as_slice_mut();
        let mut best = 0usize;
        for i in 1..col.len() {
            if col[i].abs() > col[best].abs() {
                best = i;
            }
        }
        if col.get(best).is_some_and(|x| *x < 0.0) {
            col.iter_mut().for_each(|x| *x = -*x);
        }
    }
}
