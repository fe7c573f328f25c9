//! Sparse matrices (CSC) and a reusable sparse Cholesky solver, over faer's `SparseColMat` and
//! its supernodal `LLᵀ`.
//!
//! - [`SparseMatrix`] is faer's `SparseColMat<usize, f64>`: compressed sparse columns, sorted
//!   row indices, no duplicates. Build one with [`from_triplets`].
//! - [`mul_vec`], [`mul_mat`], [`mul_mat_into`]: `A x` and `A X` for a dense block `X`.
//! - [`Cholesky`]: factor a symmetric positive definite matrix once (AMD ordering, supernodal by
//!   default — the fastest variant for mesh Laplacians), then solve as often as needed
//!   (geometry-central style: [`solve_spd`] is the one-off function, [`Cholesky`] the reusable
//!   solver object that keeps its factorization).

use super::{Mat, MatMut, MatRef, Par};
use crate::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltError;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky, supernodal::SupernodalLltRef,
};
use faer::sparse::{SparseColMatRef, Triplet};
use faer::{Accum, Conj, Side};
use std::sync::Arc;

/// A sparse matrix in compressed sparse column form (`usize` indices, `f64` values).
///
/// This is faer's `SparseColMat<usize, f64>`: `A.nrows()`, `A.ncols()`, `A.col_ptr()`,
/// `A.row_idx()`, `A.val()`, `A.as_ref()` are its accessors. Row indices within a column are
/// sorted and unique.
pub type SparseMatrix = faer::sparse::SparseColMat<usize, f64>;

/// Builds an `nrows` by `ncols` sparse matrix from `(row, col, value)` triplets; entries at the
/// same position are summed (libigl / Eigen `setFromTriplets` semantics).
///
/// - `triplets`  any order, duplicates allowed
///
/// Fails with an input error when an index is out of range.
pub fn from_triplets(
    nrows: usize,
    ncols: usize,
    triplets: &[(usize, usize, f64)],
) -> Result<SparseMatrix> {
    let t: Vec<Triplet<usize, usize, f64>> = triplets
        .iter()
        .map(|&(r, c, v)| Triplet::new(r, c, v))
        .collect();
    if let Some(&(r, c, _)) = triplets.iter().find(|&&(r, c, _)| r >= nrows || c >= ncols) {
        return Err(Error::invalid(format!(
            "sparse triplet ({r}, {c}) outside a {nrows} by {ncols} matrix"
        )));
    }
    SparseMatrix::try_new_from_triplets(nrows, ncols, &t)
        .map_err(|e| Error::other(format!("cannot build a sparse matrix: {e:?}")))
}

/// The diagonal of a square (or rectangular: `min(nrows, ncols)` entries) sparse matrix;
/// absent entries are 0.
pub fn diagonal(a: &SparseMatrix) -> Vec<f64> {
    let k = a.nrows().min(a.ncols());
    let (cp, ri, val) = (a.col_ptr(), a.row_idx(), a.val());
    (0..k)
        .map(|j| {
            (cp[j]..cp[j + 1])
                .find(|&p| ri[p] == j)
                .map_or(0.0, |p| val[p])
        })
        .collect()
}

/// `y = A x`.
///
/// - `a`  #rows by #cols
/// - `x`  #cols values
/// - returns #rows values
///
/// Panics if `x.len() != a.ncols()` (a programming error, not an input error).
pub fn mul_vec(a: &SparseMatrix, x: &[f64]) -> Vec<f64> {
    assert_eq!(x.len(), a.ncols(), "mul_vec: x has the wrong length");
    let mut y = vec![0.0; a.nrows()];
    let (cp, ri, val) = (a.col_ptr(), a.row_idx(), a.val());
    for j in 0..a.ncols() {
        let xj = x[j];
        if xj != 0.0 {
            for p in cp[j]..cp[j + 1] {
                y[ri[p]] += val[p] * xj;
            }
        }
    }
    y
}

/// `A X` for a dense block `X`.
///
/// - `a`  #rows by #cols
/// - `x`  #cols by k
/// - returns #rows by k
pub fn mul_mat(a: &SparseMatrix, x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut y = Mat::zeros(a.nrows(), x.ncols());
    mul_mat_into(a, x, y.as_mut(), Accum::Replace, par);
    y
}

/// `Y = A X` (`Accum::Replace`) or `Y += A X` (`Accum::Add`), in place.
///
/// - `a`  #rows by #cols, `x`  #cols by k, `y`  #rows by k
pub fn mul_mat_into(
    a: &SparseMatrix,
    x: MatRef<'_, f64>,
    y: MatMut<'_, f64>,
    accum: Accum,
    par: Par,
) {
    faer::sparse::linalg::matmul::sparse_dense_matmul(y, accum, a.as_ref(), x, 1.0, par);
}

/// `Y = A X` for a block of many columns, sequential: `X` is copied row-major and every
/// stored entry `a_ij` adds `a_ij · X[j, :]` to row i of a row-major `Y` (one contiguous,
/// vectorized k-wide update per entry, against faer's column-at-a-time product — ~4× faster
/// for the 200 eigenvectors of the spectrum check). Each entry of `Y` sums its terms in the
/// column order of `A`, whatever the shape of the call.
///
/// - `a`  #rows by #cols, `x`  #cols by k, `y`  #rows by k (overwritten)
pub fn mul_mat_rowmajor_into(a: &SparseMatrix, x: MatRef<'_, f64>, mut y: MatMut<'_, f64>) {
    let (m, nc, k) = (a.nrows(), a.ncols(), x.ncols());
    assert!(x.nrows() == nc && y.nrows() == m && y.ncols() == k);
    if k == 0 {
        return;
    }
    let mut xr = vec![0.0f64; nc * k];
    for c in 0..k {
        let xc = x.col(c);
        for j in 0..nc {
            xr[j * k + c] = xc[j];
        }
    }
    let mut yr = vec![0.0f64; m * k];
    let (cp, ri, val) = (a.col_ptr(), a.row_idx(), a.val());
    for j in 0..nc {
        let xj = &xr[j * k..(j + 1) * k];
        for p in cp[j]..cp[j + 1] {
            let (i, v) = (ri[p], val[p]);
            let yi = &mut yr[i * k..(i + 1) * k];
            for (o, &xv) in yi.iter_mut().zip(xj) {
                *o += v * xv;
            }
        }
    }
    for c in 0..k {
        let mut yc = y.rb_mut().col_mut(c);
        for i in 0..m {
            yc[i] = yr[i * k + c];
        }
    }
}

/// Fill-reducing ordering for [`Cholesky`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ordering {
    /// Approximate minimum degree (default).
    #[default]
    Amd,
    /// The matrix's own order.
    Identity,
}

/// Options for [`Cholesky::factor_with`].
#[derive(Clone, Copy, Debug)]
pub struct CholeskyOptions {
    pub ordering: Ordering,
    /// Force the supernodal variant (default `true`: measured the fastest on mesh Laplacians,
    /// for factorization and even more for multi-right-hand-side solves). `false` lets faer
    /// choose by its flop heuristic.
    pub force_supernodal: bool,
}

impl Default for CholeskyOptions {
    fn default() -> Self {
        CholeskyOptions {
            ordering: Ordering::Amd,
            force_supernodal: true,
        }
    }
}

/// A reusable sparse Cholesky solver `A = P Lᶜ Lᶜᵀ Pᵀ` for a symmetric positive definite `A`.
///
/// The symbolic analysis (ordering, supernodes) is kept, so [`Cholesky::refactor`] with a new
/// matrix of the same sparsity pattern only redoes the numeric part.
/// Only the upper triangle of `A` is read (a full symmetric matrix is fine).
#[derive(Debug, Clone)]
pub struct Cholesky {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
    /// `perm[i]` = original index of the i-th pivot (faer's forward permutation); `None` for
    /// the identity.
    perm: Option<Vec<usize>>,
    /// Supernode layout for our row-major multi-RHS solve kernel (supernodal factors only).
    plan: Option<super::supernodal::SupernodePlan>,
    n: usize,
    par: Par,
}

impl Cholesky {
    /// Factors the symmetric positive definite `a` (#n by #n, upper triangle read) with the
    /// default options. Fails with a numerical error if `a` is not (numerically) positive
    /// definite, an input error if it is not square.
    pub fn factor(a: &SparseMatrix, par: Par) -> Result<Self> {
        Self::factor_with(a, CholeskyOptions::default(), par)
    }

    /// [`Cholesky::factor`] with explicit options.
    pub fn factor_with(a: &SparseMatrix, opts: CholeskyOptions, par: Par) -> Result<Self> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(Error::invalid(format!(
                "Cholesky: matrix is {} by {}, not square",
                a.nrows(),
                a.ncols()
            )));
        }
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: if opts.force_supernodal {
                SupernodalThreshold::FORCE_SUPERNODAL
            } else {
                SupernodalThreshold::AUTO
            },
            ..Default::default()
        };
        // The identity goes in as an explicit permutation: faer's `Identity` ordering skips
        // the step that keeps only one triangle, and then misreads a full symmetric matrix.
        let id_fwd: Vec<usize> = (0..n).collect();
        let id_inv = id_fwd.clone();
        let id_perm = faer::perm::PermRef::new_checked(&id_fwd, &id_inv, n);
        let ord = match opts.ordering {
            Ordering::Amd => SymmetricOrdering::Amd,
            Ordering::Identity => SymmetricOrdering::Custom(id_perm),
        };
        let symbolic = factorize_symbolic_cholesky(a.symbolic(), Side::Upper, ord, params)
            .map_err(|e| Error::resource(format!("Cholesky symbolic analysis failed: {e:?}")))?;
        let perm = symbolic.perm().map(|p| p.arrays().0.to_vec());
        let plan = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) if n > 0 => {
                Some(super::supernodal::SupernodePlan::new(s))
            }
            _ => None,
        };
        let mut this = Cholesky {
            plan,
            values: vec![0.0; symbolic.len_val()],
            symbolic: Arc::new(symbolic),
            perm,
            n,
            par,
        };
        this.refactor(a)?;
        Ok(this)
    }

    /// Redoes the numeric factorization for a new matrix with the same sparsity pattern as
    /// the one this solver was built from.
    pub fn refactor(&mut self, a: &SparseMatrix) -> Result<()> {
        if a.nrows() != self.n || a.ncols() != self.n {
            return Err(Error::invalid("Cholesky::refactor: matrix size changed"));
        }
        let req = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(self.par, Default::default());
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| Error::resource("Cholesky: out of memory for the factorization"))?;
        let stack = MemStack::new(&mut mem);
        self.symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a.as_ref(),
                Side::Upper,
                Default::default(),
                self.par,
                stack,
                Default::default(),
            )
            .map_err(|e| {
                let LltError::NonPositivePivot { index } = e;
                Error::numerical(format!(
                    "Cholesky: matrix is not positive definite (pivot {index})"
                ))
            })?;
        Ok(())
    }

    /// Matrix size #n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The work (stored lower-trapezoid values) of the two-thread split of the solves:
    /// `(top, group 0, group 1)`, or `None` when the solves run sequentially
    /// ([`Cholesky::solve_in_place_with`]).
    pub fn tree_split_work(&self) -> Option<(usize, usize, usize)> {
        self.plan.as_ref().and_then(|p| p.split_summary())
    }

    /// Number of stored values of the factor (its fill).
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }

    /// Whether the supernodal variant was chosen.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Sylvester inertia: the number of negative eigenvalues of the symmetric (possibly
    /// indefinite) `a`, which must have the sparsity pattern this solver was built from, from
    /// an unpivoted supernodal `LDLᵀ` (reusing the symbolic analysis) — the count of negative
    /// pivots in `D`. `None` when it cannot be trusted: the simplicial variant, or a zero or
    /// non-finite pivot (the shift hit an eigenvalue).
    pub fn count_negative_eigenvalues(&self, a: &SparseMatrix) -> Result<Option<usize>> {
        if a.nrows() != self.n || a.ncols() != self.n {
            return Err(Error::invalid("Cholesky: matrix size changed"));
        }
        let SymbolicCholeskyRaw::Supernodal(sym) = self.symbolic.raw() else {
            return Ok(None);
        };
        let req = self
            .symbolic
            .factorize_numeric_ldlt_scratch::<f64>(self.par, Default::default());
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| Error::resource("Cholesky: out of memory for the factorization"))?;
        let stack = MemStack::new(&mut mem);
        let mut values = vec![0.0; self.symbolic.len_val()];
        if self
            .symbolic
            .factorize_numeric_ldlt(
                &mut values,
                a.as_ref(),
                Side::Upper,
                Default::default(),
                self.par,
                stack,
                Default::default(),
            )
            .is_err()
        {
            return Ok(None);
        }
        let f = faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef::new(sym, &values);
        let mut neg = 0;
        for s in 0..sym.n_supernodes() {
            let d = f.supernode(s).val();
            for i in 0..d.ncols() {
                let x = d[(i, i)];
                if !x.is_finite() || x == 0.0 {
                    return Ok(None);
                }
                if x < 0.0 {
                    neg += 1;
                }
            }
        }
        Ok(Some(neg))
    }

    /// Solves `A X = B` in place: `rhs` holds `B` (#n by k) on entry and `X` on exit.
    ///
    /// Supernodal factors use our row-major kernel (`linalg::supernodal`), 8, 4, 2 or 1
    /// right-hand sides at a time; simplicial ones faer's solve.
    ///
    /// Panics if `rhs.nrows() != n` (a programming error).
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        self.solve_in_place_with(rhs, self.par)
    }

    /// [`Cholesky::solve_in_place`] with explicit parallelism: under `Par::Rayon` the row-major
    /// kernel runs the two halves of the supernodal elimination tree on two threads when the
    /// tree splits well (`linalg::supernodal`), with the same bits as `Par::Seq`.
    ///
    /// - `rhs`  #n by k, `B` on entry, `X = A⁻¹ B` on exit
    pub fn solve_in_place_with(&self, rhs: MatMut<'_, f64>, par: Par) {
        let mut rhs = rhs;
        assert_eq!(
            rhs.nrows(),
            self.n,
            "Cholesky::solve_in_place: wrong row count"
        );
        let k = rhs.ncols();
        let n = self.n;
        if k == 0 || n == 0 {
            return;
        }
        let Some(plan) = &self.plan else {
            return self.solve_in_place_faer(rhs);
        };
        let mut buf = vec![0.0; n * k.min(8)];
        let mut c0 = 0;
        while c0 < k {
            let w = match k - c0 {
                r if r >= 8 => 8,
                r if r >= 4 => 4,
                r if r >= 2 => 2,
                _ => 1,
            };
            let x = &mut buf[..n * w];
            // gather into pivot order, row-major
            for c in 0..w {
                let col = rhs.rb().col(c0 + c);
                match &self.perm {
                    Some(p) => {
                        for (i, &pi) in p.iter().enumerate() {
                            x[i * w + c] = col[pi];
                        }
                    }
                    None => {
                        for i in 0..n {
                            x[i * w + c] = col[i];
                        }
                    }
                }
            }
            super::supernodal::solve_row_major(plan, &self.values, x, w, par);
            for c in 0..w {
                let mut col = rhs.rb_mut().col_mut(c0 + c);
                match &self.perm {
                    Some(p) => {
                        for (i, &pi) in p.iter().enumerate() {
                            col[pi] = x[i * w + c];
                        }
                    }
                    None => {
                        for i in 0..n {
                            col[i] = x[i * w + c];
                        }
                    }
                }
            }
            c0 += w;
        }
    }

    /// faer's own solve (simplicial factors, and the reference for tests).
    #[doc(hidden)]
    pub fn solve_in_place_faer(&self, rhs: MatMut<'_, f64>) {
        let mut rhs = rhs;
        let k = rhs.ncols();
        let mut x = Mat::<f64>::zeros(self.n, k);
        // x = Pᵀ b (gather into pivot order)
        match &self.perm {
            Some(p) => {
                for j in 0..k {
                    let src = rhs.rb().col(j);
                    let dst = x.col_mut(j).try_as_col_major_mut().unwrap().as_slice_mut();
                    dst.iter_mut().zip(p).for_each(|(d, &pi)| *d = src[pi]);
                }
            }
            None => x.copy_from(rhs.rb()),
        }
        self.solve_permuted(x.as_mut());
        match &self.perm {
            Some(p) => {
                for j in 0..k {
                    let src = x.col(j).try_as_col_major().unwrap().as_slice();
                    for (i, &pi) in p.iter().enumerate() {
                        rhs[(pi, j)] = src[i];
                    }
                }
            }
            None => rhs.copy_from(x.as_ref()),
        }
    }

    /// `A⁻¹ B` as a new matrix.
    pub fn solve(&self, b: MatRef<'_, f64>) -> Mat<f64> {
        let mut x = b.to_owned();
        self.solve_in_place(x.as_mut());
        x
    }

    /// The triangular solves on a right-hand side already in pivot order.
    fn solve_permuted(&self, x: MatMut<'_, f64>) {
        let k = x.ncols();
        let req = self.symbolic.solve_in_place_scratch::<f64>(k, self.par);
        let mut mem = MemBuffer::new(req);
        let stack = MemStack::new(&mut mem);
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => {
                SupernodalLltRef::new(s, &self.values).solve_in_place_with_conj(
                    Conj::No,
                    x,
                    self.par,
                    stack,
                );
            }
            SymbolicCholeskyRaw::Simplicial(s) => {
                faer::sparse::linalg::cholesky::simplicial::SimplicialLltRef::new(s, &self.values)
                    .solve_in_place_with_conj(Conj::No, x, self.par, stack);
            }
        }
    }
}

/// One-off `A⁻¹ B` for a symmetric positive definite sparse `A` (#n by #n) and dense `B`
/// (#n by k). Use [`Cholesky`] when solving with the same matrix more than once.
pub fn solve_spd(a: &SparseMatrix, b: MatRef<'_, f64>, par: Par) -> Result<Mat<f64>> {
    Ok(Cholesky::factor(a, par)?.solve(b))
}

/// A view of `a` (for faer functions that take `SparseColMatRef`).
pub fn as_ref(a: &SparseMatrix) -> SparseColMatRef<'_, usize, f64> {
    a.as_ref()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lap1d(n: usize, shift: f64) -> SparseMatrix {
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 2.0 + shift));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        from_triplets(n, n, &t).unwrap()
    }

    #[test]
    fn row_major_product_matches_faer() {
        // unsymmetric, rectangular, with an empty column and an empty row
        let mut t = Vec::new();
        for j in 0..40usize {
            if j == 7 {
                continue;
            }
            for i in 0..33usize {
                if i != 5 && (i * 7 + j * 3) % 5 == 0 {
                    t.push((i, j, ((i + 2 * j) % 9) as f64 - 4.0));
                }
            }
        }
        let a = from_triplets(33, 40, &t).unwrap();
        for k in [0usize, 1, 5, 64] {
            let x = Mat::from_fn(40, k, |i, c| ((i * 13 + c * 5) % 11) as f64 / 3.0 - 1.5);
            let want = mul_mat(&a, x.as_ref(), Par::Seq);
            let mut y = Mat::from_fn(33, k, |_, _| f64::NAN);
            mul_mat_rowmajor_into(&a, x.as_ref(), y.as_mut());
            assert!(
                (&y - &want).norm_max() <= 1e-12 * want.norm_max().max(1.0),
                "k {k}"
            );
        }
    }

    #[test]
    fn inertia_counts_eigenvalues_below_a_shift() {
        // eigenvalues of the 1D Laplacian: 2 - 2 cos(kπ/(n+1))
        let n = 200;
        let a = lap1d(n, 0.0);
        let ch = Cholesky::factor(&a, Par::Seq).unwrap();
        let tau = 0.5;
        let want = (1..=n)
            .filter(|&k| {
                2.0 - 2.0 * (k as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos() < tau
            })
            .count();
        let shifted = lap1d(n, -tau);
        assert_eq!(ch.count_negative_eigenvalues(&shifted).unwrap(), Some(want));
    }

    #[test]
    fn row_major_kernel_matches_faer_solve() {
        let m = crate::mesh::generate::icosphere(3);
        let mut a = crate::operators::cotan_laplacian(&m);
        let n = a.nrows();
        let (cp, ri) = (a.col_ptr().to_vec(), a.row_idx().to_vec());
        for j in 0..n {
            for p in cp[j]..cp[j + 1] {
                if ri[p] == j {
                    a.val_mut()[p] += 0.1;
                }
            }
        }
        let ch = Cholesky::factor(&a, Par::Seq).unwrap();
        assert!(ch.is_supernodal());
        for k in [1, 3, 4, 8, 13] {
            let b = Mat::from_fn(n, k, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let mut x1 = b.clone();
            ch.solve_in_place(x1.as_mut());
            let mut x2 = b.clone();
            ch.solve_in_place_faer(x2.as_mut());
            assert!((&x1 - &x2).norm_max() < 1e-12 * x2.norm_max());
            let r = mul_mat(&a, x1.as_ref(), Par::Seq) - &b;
            assert!(r.norm_max() < 1e-10);
        }
    }

    #[test]
    fn triplets_sum_duplicates_and_reject_out_of_range() {
        let a = from_triplets(2, 2, &[(0, 0, 1.0), (0, 0, 2.0), (1, 0, 4.0)]).unwrap();
        assert_eq!(diagonal(&a), vec![3.0, 0.0]);
        assert_eq!(mul_vec(&a, &[1.0, 1.0]), vec![3.0, 4.0]);
        assert!(from_triplets(2, 2, &[(2, 0, 1.0)]).is_err());
    }

    #[test]
    fn cholesky_solves_and_refactors() {
        let n = 300;
        for opts in [
            CholeskyOptions::default(),
            CholeskyOptions {
                ordering: Ordering::Identity,
                force_supernodal: false,
            },
        ] {
            let a = lap1d(n, 0.01);
            let mut ch = Cholesky::factor_with(&a, opts, Par::Seq).unwrap();
            let b = Mat::from_fn(n, 3, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let x = ch.solve(b.as_ref());
            let r = mul_mat(&a, x.as_ref(), Par::Seq) - &b;
            assert!(r.norm_max() < 1e-9, "residual {}", r.norm_max());
            let a2 = lap1d(n, 1.0);
            ch.refactor(&a2).unwrap();
            let x = ch.solve(b.as_ref());
            let r = mul_mat(&a2, x.as_ref(), Par::Seq) - &b;
            assert!(r.norm_max() < 1e-12);
        }
        // not positive definite
        let a = lap1d(10, -3.0);
        let e = Cholesky::factor(&a, Par::Seq).unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Numerical);
    }
}
