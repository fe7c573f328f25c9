//! Dense products over tall matrices (#n rows, few columns) split into row chunks fixed by
//! #n alone: every chunk is computed with `Par::Seq`, chunks run in parallel under
//! `Par::Rayon` (on the current rayon pool), and reductions over rows add the chunks'
//! partial products in chunk order. The result is therefore bit-identical for every thread
//! count — the property faer's own threaded GEMM does not have for its reductions.
//!
//! Used by the eigensolver's orthogonalization (`spectrum::lanczos`), whose basis is #n by
//! up to a few hundred columns and whose right-hand blocks have 4 or 8 columns.

use super::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;

/// Row chunks are multiples of this many rows (the fused kernel's cache chunk).
pub const ROW_ALIGN: usize = 128;
/// At most this many chunks …
const MAX_CHUNKS: usize = 16;
/// … of at least this many rows (fewer only when #n is smaller).
const MIN_ROWS: usize = 1024;

/// Row chunks `[start, end)` covering `0..n`: at most 16, each at least 1024 rows and a
/// multiple of 128 (except the last). Depends on `n` only.
pub fn row_chunks(n: usize) -> Vec<(usize, usize)> {
    if n == 0 {
        return Vec::new();
    }
    let width = n.div_ceil(MAX_CHUNKS).max(MIN_ROWS).div_ceil(ROW_ALIGN) * ROW_ALIGN;
    (0..n.div_ceil(width))
        .map(|c| (c * width, ((c + 1) * width).min(n)))
        .collect()
}

/// Splits `m` into the row blocks of `chunks` (which must cover `0..m.nrows()` in order).
pub fn split_rows<'a>(mut m: MatMut<'a, f64>, chunks: &[(usize, usize)]) -> Vec<MatMut<'a, f64>> {
    let mut out = Vec::with_capacity(chunks.len());
    for &(a, b) in chunks {
        let (top, rest) = m.split_at_row_mut(b - a);
        out.push(top);
        m = rest;
    }
    out
}

/// Runs `f(chunk index, (start, end), rows of dst)` for every chunk of [`row_chunks`]`(n)`,
/// in parallel under `Par::Rayon`.
pub fn for_row_chunks(
    dst: MatMut<'_, f64>,
    par: Par,
    f: impl Fn(usize, (usize, usize), MatMut<'_, f64>) + Sync + Send,
) {
    let chunks = row_chunks(dst.nrows());
    let parts = split_rows(dst, &chunks);
    match par {
        Par::Seq => parts
            .into_iter()
            .enumerate()
            .for_each(|(i, d)| f(i, chunks[i], d)),
        Par::Rayon(_) => parts
            .into_par_iter()
            .enumerate()
            .for_each(|(i, d)| f(i, chunks[i], d)),
    }
}

/// `partial((start, end))` for every chunk of [`row_chunks`]`(n)`, in chunk order (computed
/// in parallel under `Par::Rayon`); the caller adds them in that order.
pub(crate) fn chunk_partials<T: Send>(
    n: usize,
    par: Par,
    partial: impl Fn((usize, usize)) -> T + Sync + Send,
) -> Vec<T> {
    let chunks = row_chunks(n);
    super::dense::par_map(chunks.len(), par, |c| partial(chunks[c]))
}

/// `dst = alpha · lhs · rhs` (`Accum::Replace`) or `dst += alpha · lhs · rhs` (`Accum::Add`),
/// by row chunks of `dst` and `lhs`; identical for every `par`.
///
/// - `dst`  #n by m
/// - `lhs`  #n by k
/// - `rhs`  k by m
pub fn matmul_rows(
    dst: MatMut<'_, f64>,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    assert_eq!(dst.nrows(), lhs.nrows(), "matmul_rows: row counts differ");
    if dst.nrows() == 0 || dst.ncols() == 0 {
        return;
    }
    for_row_chunks(dst, par, |_, (a, b), d| {
        super::matmul_accum(d, accum, lhs.subrows(a, b - a), rhs, alpha, Par::Seq);
    });
}

/// `dst = alpha · lhsᵀ · rhs` (`Accum::Replace`) or `dst += alpha · lhsᵀ · rhs`, the sum over
/// rows taken as per-chunk partial products added in chunk order; identical for every `par`.
///
/// - `dst`  p by q
/// - `lhs`  #n by p
/// - `rhs`  #n by q
pub fn matmul_tn(
    mut dst: MatMut<'_, f64>,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    assert_eq!(lhs.nrows(), rhs.nrows(), "matmul_tn: row counts differ");
    let (p, q) = (lhs.ncols(), rhs.ncols());
    let parts = chunk_partials(lhs.nrows(), par, |(a, b)| {
        let mut g = Mat::<f64>::zeros(p, q);
        super::matmul_accum(
            g.as_mut(),
            Accum::Replace,
            lhs.subrows(a, b - a).transpose(),
            rhs.subrows(a, b - a),
            1.0,
            Par::Seq,
        );
        g
    });
    let mut sum = Mat::<f64>::zeros(p, q);
    for g in &parts {
        sum += g;
    }
    match accum {
        Accum::Replace => {
            for j in 0..q {
                for i in 0..p {
                    dst[(i, j)] = alpha * sum[(i, j)];
                }
            }
        }
        Accum::Add => {
            for j in 0..q {
                for i in 0..p {
                    dst[(i, j)] += alpha * sum[(i, j)];
                }
            }
        }
    }
}

/// The lower triangle (diagonal included) of `aᵀ a`, summed over the row chunks in order;
/// identical for every `par`. The strict upper triangle of `dst` is left untouched.
///
/// - `dst`  k by k
/// - `a`    #n by k
pub fn gram_lower_rows(mut dst: MatMut<'_, f64>, a: MatRef<'_, f64>, par: Par) {
    let k = a.ncols();
    let parts = chunk_partials(a.nrows(), par, |(r0, r1)| {
        let mut g = Mat::<f64>::zeros(k, k);
        super::gram_lower(g.as_mut(), a.subrows(r0, r1 - r0), Par::Seq);
        g
    });
    for j in 0..k {
        for i in j..k {
            let mut s = 0.0;
            for g in &parts {
                s += g[(i, j)];
            }
            dst[(i, j)] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_depend_on_n_only_and_cover() {
        for n in [1usize, 127, 1024, 1025, 14000, 43000, 200_000] {
            let c = row_chunks(n);
            assert!(c.len() <= MAX_CHUNKS && !c.is_empty());
            assert_eq!(c[0].0, 0);
            assert_eq!(c.last().unwrap().1, n);
            for w in c.windows(2) {
                assert_eq!(w[0].1, w[1].0);
                assert_eq!(w[0].0 % ROW_ALIGN, 0);
            }
        }
        assert_eq!(row_chunks(0), Vec::new());
    }

    #[test]
    fn products_match_and_are_identical_across_par() {
        let n = 5000;
        let x = Mat::from_fn(n, 37, |i, j| ((i * 31 + j * 17) % 23) as f64 / 7.0 - 1.3);
        let y = Mat::from_fn(n, 4, |i, j| ((i * 13 + j * 5) % 19) as f64 / 3.0 - 2.9);
        let h = Mat::from_fn(37, 4, |i, j| ((i + 3 * j) % 7) as f64 * 0.1 - 0.2);
        let mut out = Vec::new();
        for par in [Par::Seq, Par::rayon(2)] {
            let mut g = Mat::<f64>::zeros(37, 4);
            matmul_tn(g.as_mut(), Accum::Replace, x.as_ref(), y.as_ref(), 1.0, par);
            let ge = x.transpose() * &y;
            assert!((&g - &ge).norm_max() <= 1e-10 * ge.norm_max());
            let mut w = y.clone();
            matmul_rows(w.as_mut(), Accum::Add, x.as_ref(), h.as_ref(), -1.0, par);
            let we = &y - &x * &h;
            assert!((&w - &we).norm_max() <= 1e-12 * we.norm_max());
            out.push((g, w));
        }
        assert!(out[0].0 == out[1].0 && out[0].1 == out[1].1);
    }
}
