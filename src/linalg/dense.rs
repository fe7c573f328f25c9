//! Dense helpers over faer with explicit parallelism: GEMM, thin QR, symmetric eigenpairs,
//! Gram matrices and singular values by a streaming (TSQR) reduction.
//!
//! Every routine here is deterministic for a given input: parallel work is split into chunks
//! whose boundaries depend on the matrix shape only, and partial results are combined in chunk
//! order, so the result does not depend on the number of threads.

use super::{Mat, MatRef, Par};
use crate::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::{evd, householder, qr, svd};
use rayon::prelude::*;

pub use faer::Accum;

/// `dst = [dst +] alpha · lhs · rhs` (faer's GEMM; `Accum::Add` accumulates into `dst`):
/// [`super::matmul_accum`] under the name the dense routines use.
pub use super::matmul_accum as matmul;

/// `lhs · rhs` as a new matrix.
pub fn mul(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut out = Mat::zeros(lhs.nrows(), rhs.ncols());
    matmul(out.as_mut(), Accum::Replace, lhs, rhs, 1.0, par);
    out
}

/// Thin Q of the Householder QR of `a` (#m by #n, #m ≥ #n): #m by #n with orthonormal columns
/// whose first k span the first k columns of `a` (where those are independent). Rank-deficient
/// input still gives orthonormal columns. Sequential (meant for small panels).
pub fn thin_q(a: MatRef<'_, f64>) -> Mat<f64> {
    let (m, n) = a.shape();
    assert!(m >= n, "thin_q needs #rows >= #cols");
    if n == 0 {
        return Mat::zeros(m, 0);
    }
    let mut qr_mat = a.to_owned();
    let bs = qr::no_pivoting::factor::recommended_block_size::<f64>(m, n);
    let mut coeff = Mat::<f64>::zeros(bs, n);
    let mut buf = MemBuffer::new(
        qr::no_pivoting::factor::qr_in_place_scratch::<f64>(m, n, bs, Par::Seq, Default::default())
            .or(
                householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(
                    m, bs, n,
                ),
            ),
    );
    qr::no_pivoting::factor::qr_in_place(
        qr_mat.as_mut(),
        coeff.as_mut(),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    );
    let mut q = Mat::<f64>::identity(m, n);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        qr_mat.as_ref(),
        coeff.as_ref(),
        faer::Conj::No,
        q.as_mut(),
        Par::Seq,
        MemStack::new(&mut buf),
    );
    q
}

/// Eigenpairs of the symmetric #n by #n matrix `a` (only its lower triangle is read), in
/// nonincreasing order of eigenvalue: `(values, vectors)` with `vectors` #n by #n orthonormal,
/// column k belonging to `values[k]`. Sequential.
pub fn sym_eigen_desc(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "sym_eigen_desc needs a square matrix");
    if n == 0 {
        return Ok((Vec::new(), Mat::zeros(0, 0)));
    }
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut buf = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        evd::ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    evd::self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| Error::numerical(format!("symmetric eigendecomposition failed: {e:?}")))?;
    let vals: Vec<f64> = (0..n).rev().map(|k| s.column_vector()[k]).collect();
    let vecs = Mat::from_fn(n, n, |i, k| u[(i, n - 1 - k)]);
    Ok((vals, vecs))
}

/// Singular values of the square (or any) matrix `a`, nonincreasing. Sequential; meant for
/// small matrices (e.g. a TSQR factor). For a large matrix use [`singular_values`].
pub fn singular_values_small(a: MatRef<'_, f64>) -> Result<Vec<f64>> {
    let (m, n) = a.shape();
    let k = m.min(n);
    if k == 0 {
        return Ok(Vec::new());
    }
    let mut s = faer::diag::Diag::<f64>::zeros(k);
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(
        m,
        n,
        svd::ComputeSvdVectors::No,
        svd::ComputeSvdVectors::No,
        Par::Seq,
        Default::default(),
    ));
    svd::svd(
        a,
        s.as_mut(),
        None,
        None,
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| Error::numerical(format!("singular value decomposition failed: {e:?}")))?;
    let out: Vec<f64> = (0..k).map(|i| s.column_vector()[i]).collect();
    if out.iter().any(|v| !v.is_finite()) {
        return Err(Error::numerical("singular values are not finite"));
    }
    Ok(out)
}

/// Column chunks `[start, end)` of a matrix with `ncols` columns, at least `min_cols` wide and
/// at most `max_chunks` of them. Depends on the shape only (never on the thread count), which
/// is what makes the chunked reductions here deterministic.
pub fn column_chunks(ncols: usize, min_cols: usize, max_chunks: usize) -> Vec<(usize, usize)> {
    if ncols == 0 {
        return Vec::new();
    }
    let width = min_cols.max(ncols.div_ceil(max_chunks.max(1))).max(1);
    (0..ncols.div_ceil(width))
        .map(|c| (c * width, ((c + 1) * width).min(ncols)))
        .collect()
}

/// Runs `f` on every index of `0..n` — in parallel under `Par::Rayon` (on the current rayon
/// pool) — and returns the results in index order.
pub fn par_map<T: Send>(n: usize, par: Par, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    match par {
        Par::Seq => (0..n).map(f).collect(),
        Par::Rayon(_) => (0..n).into_par_iter().map(f).collect(),
    }
}

/// The Gram matrix `X Xᵀ` (#rows by #rows) of `x` (#rows by #cols), summed over fixed column
/// chunks in order: identical for every `par`.
pub fn gram(x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let d = x.nrows();
    let chunks = column_chunks(x.ncols(), 4096, 64);
    let parts = par_map(chunks.len(), par, |c| {
        let (a, b) = chunks[c];
        let xc = x.subcols(a, b - a);
        let mut g = Mat::<f64>::zeros(d, d);
        matmul(
            g.as_mut(),
            Accum::Replace,
            xc,
            xc.transpose(),
            1.0,
            Par::Seq,
        );
        g
    });
    let mut g = Mat::<f64>::zeros(d, d);
    for p in &parts {
        g += p;
    }
    // Exactly symmetric.
    for j in 0..d {
        for i in j + 1..d {
            let v = 0.5 * (g[(i, j)] + g[(j, i)]);
            g[(i, j)] = v;
            g[(j, i)] = v;
        }
    }
    g
}

/// The R factor (#rows by #rows, upper triangular) of the QR decomposition of `xᵀ`, where `x` is
/// #rows by #cols: `RᵀR = X Xᵀ`, computed by a streaming TSQR over column blocks, so memory is
/// O(#rows²) plus one block, and the accuracy is that of Householder QR (not of the Gram
/// matrix). Deterministic for every `par`.
pub fn tsqr_r(x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let d = x.nrows();
    let chunks = column_chunks(x.ncols(), 8192, 32);
    let parts = par_map(chunks.len(), par, |c| {
        let (a, b) = chunks[c];
        let mut acc = TsqrAcc::new(d);
        let mut j = a;
        while j < b {
            let w = (b - j).min(1024);
            acc.push(x.subcols(j, w).transpose());
            j += w;
        }
        acc.r
    });
    let mut acc = TsqrAcc::new(d);
    for p in &parts {
        acc.push(p.as_ref());
    }
    acc.r
}

/// Running R of a stacked tall matrix: `push(block)` replaces R by the R of `[R; block]`.
struct TsqrAcc {
    d: usize,
    r: Mat<f64>,
    started: bool,
}

impl TsqrAcc {
    fn new(d: usize) -> Self {
        TsqrAcc {
            d,
            r: Mat::zeros(d, d),
            started: false,
        }
    }
    /// `rows` is #b by d.
    fn push(&mut self, rows: MatRef<'_, f64>) {
        let d = self.d;
        let b = rows.nrows();
        if d == 0 || b == 0 {
            return;
        }
        let top = if self.started { d } else { 0 };
        let m = top + b;
        let mut stack = Mat::<f64>::zeros(m, d);
        if top > 0 {
            stack.as_mut().subrows_mut(0, d).copy_from(self.r.as_ref());
        }
        stack.as_mut().subrows_mut(top, b).copy_from(rows);
        let k = m.min(d);
        let bs = qr::no_pivoting::factor::recommended_block_size::<f64>(m, d);
        let mut coeff = Mat::<f64>::zeros(bs, k);
        let mut buf = MemBuffer::new(qr::no_pivoting::factor::qr_in_place_scratch::<f64>(
            m,
            d,
            bs,
            Par::Seq,
            Default::default(),
        ));
        qr::no_pivoting::factor::qr_in_place(
            stack.as_mut(),
            coeff.as_mut(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        );
        let mut r = Mat::<f64>::zeros(d, d);
        for j in 0..d {
            for i in 0..k.min(j + 1) {
                r[(i, j)] = stack[(i, j)];
            }
        }
        self.r = r;
        self.started = true;
    }
}

/// Singular values of `x` (any shape), nonincreasing, `min(#rows, #cols)` of them: the
/// singular values of the TSQR factor of the long side (see [`tsqr_r`]). O(short²) memory.
pub fn singular_values(x: MatRef<'_, f64>, par: Par) -> Result<Vec<f64>> {
    let wide = if x.nrows() <= x.ncols() {
        x
    } else {
        x.transpose()
    };
    if wide.nrows() == 0 {
        return Ok(Vec::new());
    }
    let r = tsqr_r(wide, par);
    singular_values_small(r.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_mat(m: usize, n: usize, seed: u64) -> Mat<f64> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        Mat::from_fn(m, n, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    #[test]
    fn thin_q_is_orthonormal_and_spans() {
        let a = test_mat(20, 4, 1);
        let q = thin_q(a.as_ref());
        let qtq = mul(q.transpose(), q.as_ref(), Par::Seq);
        for i in 0..4 {
            for j in 0..4 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((qtq[(i, j)] - e).abs() < 1e-13);
            }
        }
        // a = Q Qᵀ a
        let p = mul(
            q.as_ref(),
            mul(q.transpose(), a.as_ref(), Par::Seq).as_ref(),
            Par::Seq,
        );
        assert!((&p - &a).norm_max() < 1e-13);
    }

    #[test]
    fn thin_q_rank_deficient_stays_orthonormal() {
        let mut a = test_mat(10, 3, 2);
        for i in 0..10 {
            a[(i, 2)] = 2.0 * a[(i, 0)];
        }
        let z = Mat::<f64>::zeros(10, 2);
        for m in [a, z] {
            let q = thin_q(m.as_ref());
            let qtq = mul(q.transpose(), q.as_ref(), Par::Seq);
            let n = q.ncols();
            assert!((&qtq - Mat::<f64>::identity(n, n)).norm_max() < 1e-12);
        }
    }

    #[test]
    fn singular_values_match_small_svd_and_threads() {
        let a = test_mat(7, 20000, 3);
        let s1 = singular_values(a.as_ref(), Par::Seq).unwrap();
        let s2 = singular_values(a.as_ref(), Par::rayon(2)).unwrap();
        assert_eq!(s1, s2);
        let s3 = singular_values_small(a.as_ref()).unwrap();
        for (x, y) in s1.iter().zip(&s3) {
            assert!((x - y).abs() <= 1e-12 * s3[0]);
        }
        // tall input: same values as its transpose
        let t = a.transpose().to_owned();
        let s4 = singular_values(t.as_ref(), Par::Seq).unwrap();
        for (x, y) in s1.iter().zip(&s4) {
            assert!((x - y).abs() <= 1e-12 * s1[0]);
        }
    }

    #[test]
    fn gram_is_deterministic_and_correct() {
        let a = test_mat(5, 10000, 4);
        let g1 = gram(a.as_ref(), Par::Seq);
        let g2 = gram(a.as_ref(), Par::rayon(2));
        assert_eq!(g1, g2);
        let g3 = mul(a.as_ref(), a.transpose(), Par::Seq);
        assert!((&g1 - &g3).norm_max() < 1e-10);
    }

    #[test]
    fn sym_eigen_descending() {
        let a = test_mat(6, 6, 5);
        let s = mul(a.as_ref(), a.transpose(), Par::Seq);
        let (vals, vecs) = sym_eigen_desc(s.as_ref()).unwrap();
        for k in 1..6 {
            assert!(vals[k - 1] >= vals[k]);
        }
        let sv = mul(s.as_ref(), vecs.as_ref(), Par::Seq);
        for k in 0..6 {
            for i in 0..6 {
                assert!((sv[(i, k)] - vals[k] * vecs[(i, k)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn chunks_cover() {
        for n in [0, 1, 5, 4096, 4097, 1_000_000] {
            let c = column_chunks(n, 4096, 64);
            let mut next = 0;
            for &(a, b) in &c {
                assert_eq!(a, next);
                assert!(b > a);
                next = b;
            }
            assert_eq!(next, n);
            assert!(c.len() <= 64);
        }
    }
}
