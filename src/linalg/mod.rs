//! Our facade over faer (pinned `=0.24.4` in Cargo.toml): every other module reaches dense and
//! sparse linear algebra through here, so a faer upgrade touches one folder.
//!
//! Parallelism is explicit, faer style: functions that can use threads take a [`Par`].
//!
//! - [`sparse`]: the CSC [`SparseMatrix`], products with dense blocks, the reusable
//!   [`Cholesky`] solver.
//! - [`rows`]: products over tall matrices by row chunks fixed by the shape, bit-identical for
//!   every thread count (the eigensolver's orthogonalization).

pub mod rows;
pub mod sparse;
mod supernodal;

pub use faer::prelude::{IntoConst, Reborrow, ReborrowMut};
pub use faer::{Accum, Col, ColMut, ColRef, Mat, MatMut, MatRef, Par, Side};
pub use sparse::{Cholesky, SparseMatrix};

/// `Par` for `threads` worker threads (`Par::Seq` for 0 or 1).
pub fn par_for_threads(threads: usize) -> Par {
    if threads <= 1 {
        Par::Seq
    } else {
        Par::rayon(threads)
    }
}

/// Column `c` of a column-major matrix (row stride 1, as every owned [`Mat`]) as a slice of
/// its #rows values. Panics if the column is not contiguous.
#[inline]
pub fn col_slice(m: MatRef<'_, f64>, c: usize) -> &[f64] {
    m.col(c)
        .try_as_col_major()
        .expect("column-major matrix")
        .as_slice()
}

/// [`col_slice`] for writing.
#[inline]
pub fn col_slice_mut(m: MatMut<'_, f64>, c: usize) -> &mut [f64] {
    m.col_mut(c)
        .try_as_col_major_mut()
        .expect("column-major matrix")
        .as_slice_mut()
}

/// Sets faer's global parallelism (used by its high-level dense decompositions: QR,
/// Cholesky, eigen). Library stages that call those set it explicitly from their `Par`.
pub fn set_global_par(par: Par) {
    faer::set_global_parallelism(par);
}

/// `dst = alpha · lhs · rhs` (dense GEMM, faer's kernels; any strides).
///
/// - `dst`  m by n, overwritten
/// - `lhs`  m by k
/// - `rhs`  k by n
pub fn matmul(
    dst: MatMut<'_, f64>,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    faer::linalg::matmul::matmul(dst, faer::Accum::Replace, lhs, rhs, alpha, par);
}

/// Whether [`matmul`] of an m by k times k by n product (sequential, f64) computes every entry
/// with faer's blocked kernel, whose value per entry does not depend on n, on the column offset
/// or on how the right-hand columns are laid out: m = 1 (faer's dot-product path, also
/// shape-independent), or n ≥ 2, k ≥ 2 and m·n·k above faer's 16³ threshold for its small-matrix
/// kernels (those, and the n = 1 matrix-vector path, round differently). Checked bit for bit
/// by `tests/linalg_gemm_bits.rs`; the distance stream uses it to split a tile's product into
/// runs of columns without changing a bit.
pub fn matmul_entries_shape_independent(m: usize, n: usize, k: usize) -> bool {
    m == 1 || (n >= 2 && k >= 2 && m.saturating_mul(n).saturating_mul(k) > 16 * 16 * 16)
}

/// Whether the CPU has AVX2: the requirement of our kernels compiled for AVX2 without fused
/// multiply-adds (same results as the baseline build), checked at run time before each
/// dispatch (false off x86_64).
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has AVX2 and FMA: the requirement of our hand-vectorized kernels, checked
/// at run time before each dispatch (false off x86_64).
#[inline]
pub fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        has_avx2() && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `(a(), b())`: side by side on two threads under `Par::Rayon`, one after the other (`a`
/// first) under `Par::Seq`. For independent tasks, so the results do not depend on `par`.
pub fn join<A: Send, B: Send>(
    par: Par,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    match par {
        Par::Seq => {
            let ra = a();
            (ra, b())
        }
        Par::Rayon(_) => rayon::join(a, b),
    }
}

/// `dst = alpha · lhs · rhs` (`Accum::Replace`) or `dst += alpha · lhs · rhs` (`Accum::Add`).
///
/// - `dst`  m by n
/// - `lhs`  m by k
/// - `rhs`  k by n
pub fn matmul_accum(
    dst: MatMut<'_, f64>,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    faer::linalg::matmul::matmul(dst, accum, lhs, rhs, alpha, par);
}

/// The lower triangle (diagonal included) of the Gram matrix `aᵀ a`, half the work of the
/// full product; the strict upper triangle of `dst` is left untouched.
///
/// - `dst`  k by k
/// - `a`    n by k
pub fn gram_lower(dst: MatMut<'_, f64>, a: MatRef<'_, f64>, par: Par) {
    use faer::linalg::matmul::triangular::{BlockStructure, matmul};
    matmul(
        dst,
        BlockStructure::TriangularLower,
        Accum::Replace,
        a.transpose(),
        BlockStructure::Rectangular,
        a,
        BlockStructure::Rectangular,
        1.0,
        par,
    );
}

/// A mutable row-major view: `nrows` by `ncols`, rows `row_stride` elements apart.
///
/// Use this, not faer's `MatMut::from_row_major_slice_with_stride_mut`: in faer 0.24.4 that
/// constructor swaps the strides (row stride 1, column stride `row_stride`) and so addresses
/// the wrong elements.
pub fn row_major_mut(
    slice: &mut [f64],
    nrows: usize,
    ncols: usize,
    row_stride: usize,
) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_with_stride_mut(slice, ncols, nrows, row_stride).transpose_mut()
}

pub mod dense;
