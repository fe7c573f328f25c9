//! Hand-written passes over the eigensolver's basis `V` (#n by j, column-major) with a block
//! of b = 4 or 8 right-hand sides, compiled for AVX2+FMA and for the baseline, chosen at run
//! time. Every pass runs over the row chunks of [`row_chunks`]`(#n)` (fixed by #n alone, in
//! parallel under `Par::Rayon`); reductions over rows add the chunks' partials in chunk
//! order, so the results are bit-identical for every thread count.
//!
//! **Classical Gram–Schmidt** (the default block step of [`super::lanczos`]): [`project`]
//! `g = Vᵀ w`, then [`update`] `w −= V g`, 2·j·#n·b flops each. The projection takes two
//! basis columns against w's columns per sweep over a sub-block of rows (w's sub-block stays
//! in L1, accumulators in registers, four rows per vector); the update holds w's sub-block
//! row-major (b lanes per row) and four basis columns' coefficients in registers. On the
//! project's machine both reach ~21 / ~14 GFLOP/s with the basis in cache, ~10.5 from DRAM
//! at one thread (one flop per byte of basis: bound by memory bandwidth) and ~20 at two.
//!
//! **The fused pass of the lagged step** (DESIGN.md §3: "the next gains are fewer passes
//! over the basis"), [`fused_correct_project`]: for each chunk of rows
//!
//! ```text
//! q −= V[:, 0..a]   cq        (the pending Gram–Schmidt correction of the current block)
//! w −= V[:, 0..a+b] dw        (its image under the operator, from the Krylov relation)
//! g += V[:, 0..j0]ᵀ w         (the projection of the corrected image)
//! ```
//!
//! The chunk is read from memory once, for the updates, and again from cache for the
//! projection, so the basis streams once per block step instead of twice, at 3/2 of the
//! flops of classical Gram–Schmidt (~14.5 GFLOP/s at one thread, ~19 at two). Right-hand
//! sides are held row-major in a small buffer (`B` lanes per row) so that every inner
//! operation is a `B`-wide fused multiply-add.

use crate::linalg::rows::{row_chunks, split_rows};
use crate::linalg::{MatMut, MatRef, Par, Reborrow, ReborrowMut};
use rayon::prelude::*;

/// Rows per chunk: 128 rows × up to ~420 columns × 8 B ≈ 430 KB, within a 512 KB L2.
const CHUNK: usize = 128;

#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

/// The kernel body; `g` is row-major j0 × B.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fused_body<const B: usize, const FMA: bool>(
    v: MatRef<'_, f64>,
    j0: usize,
    a: usize,
    cq: &[[f64; B]],
    dw: &[[f64; B]],
    mut q: MatMut<'_, f64>,
    mut w: MatMut<'_, f64>,
    g: &mut [[f64; B]],
) {
    let n = v.nrows();
    let ad = dw.len(); // a + b
    let mut xq = [[0.0f64; B]; CHUNK];
    let mut xw = [[0.0f64; B]; CHUNK];
    let col = |c: usize| -> &[f64] { v.col(c).try_as_col_major().unwrap().as_slice() };
    let mut r0 = 0;
    while r0 < n {
        let rows = CHUNK.min(n - r0);
        for k in 0..B {
            let qc = q.rb().col(k);
            let wc = w.rb().col(k);
            for r in 0..rows {
                xq[r][k] = qc[r0 + r];
                xw[r][k] = wc[r0 + r];
            }
        }
        // updates, 2 basis columns at a time
        let mut c = 0;
        while c + 2 <= a {
            let (v0, v1) = (&col(c)[r0..r0 + rows], &col(c + 1)[r0..r0 + rows]);
            let (q0, q1, w0, w1) = (cq[c], cq[c + 1], dw[c], dw[c + 1]);
            for r in 0..rows {
                let (a0, a1) = (v0[r], v1[r]);
                for k in 0..B {
                    xq[r][k] = madd::<FMA>(-a1, q1[k], madd::<FMA>(-a0, q0[k], xq[r][k]));
                    xw[r][k] = madd::<FMA>(-a1, w1[k], madd::<FMA>(-a0, w0[k], xw[r][k]));
                }
            }
            c += 2;
        }
        while c < a {
            let v0 = &col(c)[r0..r0 + rows];
            let (q0, w0) = (cq[c], dw[c]);
            for r in 0..rows {
                for k in 0..B {
                    xq[r][k] = madd::<FMA>(-v0[r], q0[k], xq[r][k]);
                    xw[r][k] = madd::<FMA>(-v0[r], w0[k], xw[r][k]);
                }
            }
            c += 1;
        }
        while c < ad {
            let v0 = &col(c)[r0..r0 + rows];
            let w0 = dw[c];
            for r in 0..rows {
                for k in 0..B {
                    xw[r][k] = madd::<FMA>(-v0[r], w0[k], xw[r][k]);
                }
            }
            c += 1;
        }
        // projection, 4 basis columns at a time
        let mut c = 0;
        while c + 4 <= j0 {
            let vs = [
                &col(c)[r0..r0 + rows],
                &col(c + 1)[r0..r0 + rows],
                &col(c + 2)[r0..r0 + rows],
                &col(c + 3)[r0..r0 + rows],
            ];
            let mut acc = [[0.0f64; B]; 4];
            for r in 0..rows {
                for (t, vt) in vs.iter().enumerate() {
                    let s = vt[r];
                    for k in 0..B {
                        acc[t][k] = madd::<FMA>(s, xw[r][k], acc[t][k]);
                    }
                }
            }
            for t in 0..4 {
                for k in 0..B {
                    g[c + t][k] += acc[t][k];
                }
            }
            c += 4;
        }
        while c < j0 {
            let v0 = &col(c)[r0..r0 + rows];
            let mut acc = [0.0f64; B];
            for r in 0..rows {
                for k in 0..B {
                    acc[k] = madd::<FMA>(v0[r], xw[r][k], acc[k]);
                }
            }
            for k in 0..B {
                g[c][k] += acc[k];
            }
            c += 1;
        }
        for k in 0..B {
            let mut qc = q.rb_mut().col_mut(k);
            for r in 0..rows {
                qc[r0 + r] = xq[r][k];
            }
            let mut wc = w.rb_mut().col_mut(k);
            for r in 0..rows {
                wc[r0 + r] = xw[r][k];
            }
        }
        r0 += rows;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn fused_avx2<const B: usize>(
    v: MatRef<'_, f64>,
    j0: usize,
    a: usize,
    cq: &[[f64; B]],
    dw: &[[f64; B]],
    q: MatMut<'_, f64>,
    w: MatMut<'_, f64>,
    g: &mut [[f64; B]],
) {
    fused_body::<B, true>(v, j0, a, cq, dw, q, w, g)
}

/// Hand-vectorized AVX2+FMA body for B = 4: one `__m256d` per row of q and of w; updates
/// four basis columns per sweep (coefficients in registers), projections eight per sweep.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn fused_avx2_b4(
    v: MatRef<'_, f64>,
    j0: usize,
    a: usize,
    cq: &[[f64; 4]],
    dw: &[[f64; 4]],
    mut q: MatMut<'_, f64>,
    mut w: MatMut<'_, f64>,
    g: &mut [[f64; 4]],
) {
    use std::arch::x86_64::*;
    let n = v.nrows();
    let ad = dw.len();
    let mut xq = [[0.0f64; 4]; CHUNK];
    let mut xw = [[0.0f64; 4]; CHUNK];
    let mut wt = [[0.0f64; CHUNK]; 4];
    let col = |c: usize| -> *const f64 { v.col(c).try_as_col_major().unwrap().as_slice().as_ptr() };
    let mut r0 = 0;
    while r0 < n {
        let rows = CHUNK.min(n - r0);
        for k in 0..4 {
            let qc = q.rb().col(k).try_as_col_major().unwrap().as_slice();
            let wc = w.rb().col(k).try_as_col_major().unwrap().as_slice();
            for r in 0..rows {
                xq[r][k] = qc[r0 + r];
                xw[r][k] = wc[r0 + r];
            }
        }
        // SAFETY (whole block): all pointers index rows r0..r0+rows of columns < ad ≤ j0 or
        // < j0 of `v` (#n rows, contiguous columns) and rows < rows ≤ CHUNK of the buffers.
        unsafe {
            let pq = xq.as_mut_ptr() as *mut f64;
            let pw = xw.as_mut_ptr() as *mut f64;
            let mut c = 0;
            // columns < a update q and w
            while c + 4 <= a {
                let (v0, v1, v2, v3) = (
                    col(c).add(r0),
                    col(c + 1).add(r0),
                    col(c + 2).add(r0),
                    col(c + 3).add(r0),
                );
                let cq0 = _mm256_loadu_pd(cq[c].as_ptr());
                let cq1 = _mm256_loadu_pd(cq[c + 1].as_ptr());
                let cq2 = _mm256_loadu_pd(cq[c + 2].as_ptr());
                let cq3 = _mm256_loadu_pd(cq[c + 3].as_ptr());
                let cw0 = _mm256_loadu_pd(dw[c].as_ptr());
                let cw1 = _mm256_loadu_pd(dw[c + 1].as_ptr());
                let cw2 = _mm256_loadu_pd(dw[c + 2].as_ptr());
                let cw3 = _mm256_loadu_pd(dw[c + 3].as_ptr());
                for r in 0..rows {
                    let mut x = _mm256_loadu_pd(pq.add(4 * r));
                    let mut y = _mm256_loadu_pd(pw.add(4 * r));
                    let a0 = _mm256_broadcast_sd(&*v0.add(r));
                    let a1 = _mm256_broadcast_sd(&*v1.add(r));
                    let a2 = _mm256_broadcast_sd(&*v2.add(r));
                    let a3 = _mm256_broadcast_sd(&*v3.add(r));
                    x = _mm256_fnmadd_pd(a0, cq0, x);
                    y = _mm256_fnmadd_pd(a0, cw0, y);
                    x = _mm256_fnmadd_pd(a1, cq1, x);
                    y = _mm256_fnmadd_pd(a1, cw1, y);
                    x = _mm256_fnmadd_pd(a2, cq2, x);
                    y = _mm256_fnmadd_pd(a2, cw2, y);
                    x = _mm256_fnmadd_pd(a3, cq3, x);
                    y = _mm256_fnmadd_pd(a3, cw3, y);
                    _mm256_storeu_pd(pq.add(4 * r), x);
                    _mm256_storeu_pd(pw.add(4 * r), y);
                }
                c += 4;
            }
            while c < a {
                let v0 = col(c).add(r0);
                let cq0 = _mm256_loadu_pd(cq[c].as_ptr());
                let cw0 = _mm256_loadu_pd(dw[c].as_ptr());
                for r in 0..rows {
                    let a0 = _mm256_broadcast_sd(&*v0.add(r));
                    let x = _mm256_fnmadd_pd(a0, cq0, _mm256_loadu_pd(pq.add(4 * r)));
                    let y = _mm256_fnmadd_pd(a0, cw0, _mm256_loadu_pd(pw.add(4 * r)));
                    _mm256_storeu_pd(pq.add(4 * r), x);
                    _mm256_storeu_pd(pw.add(4 * r), y);
                }
                c += 1;
            }
            // columns a..a+b update w only
            while c < ad {
                let v0 = col(c).add(r0);
                let cw0 = _mm256_loadu_pd(dw[c].as_ptr());
                for r in 0..rows {
                    let a0 = _mm256_broadcast_sd(&*v0.add(r));
                    let y = _mm256_fnmadd_pd(a0, cw0, _mm256_loadu_pd(pw.add(4 * r)));
                    _mm256_storeu_pd(pw.add(4 * r), y);
                }
                c += 1;
            }
            // projections g[c][k] += Σ_r v_c[r] w_k[r], with w transposed to column-major so
            // that four consecutive rows of a basis column are one vector: per element one
            // FMA and a quarter of a load
            let rows4 = rows / 4 * 4;
            for r in 0..rows4 {
                for k in 0..4 {
                    wt[k][r] = xw[r][k];
                }
            }
            let pt = wt.as_ptr() as *const f64;
            let hsum = |a: __m256d| -> f64 {
                let lo = _mm256_castpd256_pd128(a);
                let hi = _mm256_extractf128_pd(a, 1);
                let s2 = _mm_add_pd(lo, hi);
                _mm_cvtsd_f64(_mm_add_sd(s2, _mm_unpackhi_pd(s2, s2)))
            };
            let mut c = 0;
            while c + 2 <= j0 {
                let (v0, v1) = (col(c).add(r0), col(c + 1).add(r0));
                let mut acc = [_mm256_setzero_pd(); 8];
                let mut r = 0;
                while r < rows4 {
                    let a0 = _mm256_loadu_pd(v0.add(r));
                    let a1 = _mm256_loadu_pd(v1.add(r));
                    for k in 0..4 {
                        let wk = _mm256_loadu_pd(pt.add(k * CHUNK + r));
                        acc[k] = _mm256_fmadd_pd(a0, wk, acc[k]);
                        acc[4 + k] = _mm256_fmadd_pd(a1, wk, acc[4 + k]);
                    }
                    r += 4;
                }
                for k in 0..4 {
                    let mut s0 = hsum(acc[k]);
                    let mut s1 = hsum(acc[4 + k]);
                    for rr in rows4..rows {
                        s0 += *v0.add(rr) * xw[rr][k];
                        s1 += *v1.add(rr) * xw[rr][k];
                    }
                    g[c][k] += s0;
                    g[c + 1][k] += s1;
                }
                c += 2;
            }
            while c < j0 {
                let v0 = col(c).add(r0);
                for k in 0..4 {
                    let mut s0 = 0.0;
                    for rr in 0..rows {
                        s0 += *v0.add(rr) * xw[rr][k];
                    }
                    g[c][k] += s0;
                }
                c += 1;
            }
        }
        for k in 0..4 {
            let qc = q
                .rb_mut()
                .col_mut(k)
                .try_as_col_major_mut()
                .unwrap()
                .as_slice_mut();
            for r in 0..rows {
                qc[r0 + r] = xq[r][k];
            }
            let wc = w
                .rb_mut()
                .col_mut(k)
                .try_as_col_major_mut()
                .unwrap()
                .as_slice_mut();
            for r in 0..rows {
                wc[r0 + r] = xw[r][k];
            }
        }
        r0 += rows;
    }
}

/// One chunk of rows through the kernel: `g` (row-major j0 × B) accumulates.
type ChunkKernel<const B: usize> = fn(
    MatRef<'_, f64>,
    usize,
    usize,
    &[[f64; B]],
    &[[f64; B]],
    MatMut<'_, f64>,
    MatMut<'_, f64>,
    &mut [[f64; B]],
);

#[allow(clippy::too_many_arguments)]
fn kernel_b4(
    v: MatRef<'_, f64>,
    j0: usize,
    a: usize,
    cq: &[[f64; 4]],
    dw: &[[f64; 4]],
    q: MatMut<'_, f64>,
    w: MatMut<'_, f64>,
    g: &mut [[f64; 4]],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::linalg::has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { fused_avx2_b4(v, j0, a, cq, dw, q, w, g) };
            return;
        }
    }
    fused_body::<4, false>(v, j0, a, cq, dw, q, w, g)
}

#[allow(clippy::too_many_arguments)]
fn kernel_generic<const B: usize>(
    v: MatRef<'_, f64>,
    j0: usize,
    a: usize,
    cq: &[[f64; B]],
    dw: &[[f64; B]],
    q: MatMut<'_, f64>,
    w: MatMut<'_, f64>,
    g: &mut [[f64; B]],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::linalg::has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { fused_avx2::<B>(v, j0, a, cq, dw, q, w, g) };
            return;
        }
    }
    fused_body::<B, false>(v, j0, a, cq, dw, q, w, g)
}

/// The pass over the row chunks of [`row_chunks`]`(#n)` (fixed by #n alone), in parallel
/// under `Par::Rayon`; each chunk's projection starts from zero and the partials are added in
/// chunk order, so `g` is identical for every thread count.
#[allow(clippy::too_many_arguments)]
fn fused_width<const B: usize>(
    kernel: ChunkKernel<B>,
    v: MatRef<'_, f64>,
    j0: usize,
    cq: MatRef<'_, f64>,
    dw: MatRef<'_, f64>,
    q: MatMut<'_, f64>,
    w: MatMut<'_, f64>,
    mut g: MatMut<'_, f64>,
    par: Par,
) {
    let a = cq.nrows();
    let rows = |m: MatRef<'_, f64>| -> Vec<[f64; B]> {
        (0..m.nrows())
            .map(|i| std::array::from_fn(|k| m[(i, k)]))
            .collect()
    };
    let (cq, dw) = (rows(cq), rows(dw));
    let chunks = row_chunks(v.nrows());
    let qs = split_rows(q, &chunks);
    let ws = split_rows(w, &chunks);
    let run = |(c, (qc, wc)): (usize, (MatMut<'_, f64>, MatMut<'_, f64>))| -> Vec<[f64; B]> {
        let (r0, r1) = chunks[c];
        let mut gr = vec![[0.0f64; B]; j0];
        kernel(v.subrows(r0, r1 - r0), j0, a, &cq, &dw, qc, wc, &mut gr);
        gr
    };
    let parts: Vec<Vec<[f64; B]>> = match par {
        Par::Seq => qs.into_iter().zip(ws).enumerate().map(run).collect(),
        Par::Rayon(_) => qs.into_par_iter().zip(ws).enumerate().map(run).collect(),
    };
    for i in 0..j0 {
        for k in 0..B {
            let mut s = 0.0;
            for p in &parts {
                s += p[i][k];
            }
            g[(i, k)] = s;
        }
    }
}

/// Whether [`fused_correct_project`] supports block width `b`.
pub fn supported(b: usize) -> bool {
    matches!(b, 4 | 8)
}

/// The fused pass (module docs). Shapes: `v` #n by ≥ j0 (column-major, contiguous columns),
/// `cq` a by b, `dw` (a+b) by b with a+b ≤ j0, `q` and `w` #n by b, `g` j0 by b (overwritten).
/// Row chunks run in parallel under `Par::Rayon`; the result is the same for every `par`.
#[allow(clippy::too_many_arguments)]
pub fn fused_correct_project(
    v: MatRef<'_, f64>,
    j0: usize,
    cq: MatRef<'_, f64>,
    dw: MatRef<'_, f64>,
    q: MatMut<'_, f64>,
    w: MatMut<'_, f64>,
    g: MatMut<'_, f64>,
    par: Par,
) {
    let b = q.ncols();
    debug_assert!(dw.nrows() <= j0 && cq.nrows() <= dw.nrows());
    match b {
        4 => fused_width::<4>(kernel_b4, v, j0, cq, dw, q, w, g, par),
        8 => fused_width::<8>(kernel_generic::<8>, v, j0, cq, dw, q, w, g, par),
        _ => panic!("fused_correct_project: unsupported block width {b}"),
    }
}

// ---------------------------------------------------------------------------------------
// The two passes of classical Gram–Schmidt (the unlagged step): g = Vᵀ w, then w −= V g.

/// Rows per sub-block of the Gram–Schmidt kernels: w's sub-block (512 × 4 × 8 B = 16 KB)
/// stays in L1 while the basis columns stream through.
const SUB: usize = 512;

/// `g += V[rows]ᵀ w[rows]` over one block of rows in sub-blocks of [`SUB`]; `g` row-major
/// j × B.
#[inline(always)]
fn project_body<const B: usize, const FMA: bool>(
    v: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    g: &mut [[f64; B]],
) {
    let (n, j) = (v.nrows(), g.len());
    fn col<'m>(m: MatRef<'m, f64>, c: usize) -> &'m [f64] {
        m.col(c).try_as_col_major().unwrap().as_slice()
    }
    let mut r0 = 0;
    while r0 < n {
        let rows = SUB.min(n - r0);
        let ws: [&[f64]; B] = std::array::from_fn(|k| &col(w, k)[r0..r0 + rows]);
        let mut c = 0;
        while c + 2 <= j {
            let (v0, v1) = (&col(v, c)[r0..r0 + rows], &col(v, c + 1)[r0..r0 + rows]);
            let mut acc = [[0.0f64; B]; 2];
            for r in 0..rows {
                for k in 0..B {
                    acc[0][k] = madd::<FMA>(v0[r], ws[k][r], acc[0][k]);
                    acc[1][k] = madd::<FMA>(v1[r], ws[k][r], acc[1][k]);
                }
            }
            for k in 0..B {
                g[c][k] += acc[0][k];
                g[c + 1][k] += acc[1][k];
            }
            c += 2;
        }
        while c < j {
            let v0 = &col(v, c)[r0..r0 + rows];
            let mut acc = [0.0f64; B];
            for r in 0..rows {
                for k in 0..B {
                    acc[k] = madd::<FMA>(v0[r], ws[k][r], acc[k]);
                }
            }
            for k in 0..B {
                g[c][k] += acc[k];
            }
            c += 1;
        }
        r0 += rows;
    }
}

/// `w[rows] −= V[rows] g` over one block of rows in sub-blocks of [`SUB`] rows (w held
/// row-major, B lanes per row); `g` row-major j × B.
#[inline(always)]
fn update_body<const B: usize, const FMA: bool>(
    v: MatRef<'_, f64>,
    g: &[[f64; B]],
    mut w: MatMut<'_, f64>,
) {
    let (n, j) = (v.nrows(), g.len());
    let mut xw = vec![[0.0f64; B]; SUB.min(n)];
    fn col<'m>(m: MatRef<'m, f64>, c: usize) -> &'m [f64] {
        m.col(c).try_as_col_major().unwrap().as_slice()
    }
    let mut r0 = 0;
    while r0 < n {
        let rows = SUB.min(n - r0);
        for k in 0..B {
            let wc = w.rb().col(k);
            for r in 0..rows {
                xw[r][k] = wc[r0 + r];
            }
        }
        let mut c = 0;
        while c + 2 <= j {
            let (v0, v1) = (&col(v, c)[r0..r0 + rows], &col(v, c + 1)[r0..r0 + rows]);
            let (g0, g1) = (g[c], g[c + 1]);
            for r in 0..rows {
                let (a0, a1) = (v0[r], v1[r]);
                for k in 0..B {
                    xw[r][k] = madd::<FMA>(-a1, g1[k], madd::<FMA>(-a0, g0[k], xw[r][k]));
                }
            }
            c += 2;
        }
        while c < j {
            let v0 = &col(v, c)[r0..r0 + rows];
            let g0 = g[c];
            for r in 0..rows {
                for k in 0..B {
                    xw[r][k] = madd::<FMA>(-v0[r], g0[k], xw[r][k]);
                }
            }
            c += 1;
        }
        for k in 0..B {
            let mut wc = w.rb_mut().col_mut(k);
            for r in 0..rows {
                wc[r0 + r] = xw[r][k];
            }
        }
        r0 += rows;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn project_avx2<const B: usize>(v: MatRef<'_, f64>, w: MatRef<'_, f64>, g: &mut [[f64; B]]) {
    project_body::<B, true>(v, w, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn update_avx2<const B: usize>(v: MatRef<'_, f64>, g: &[[f64; B]], w: MatMut<'_, f64>) {
    update_body::<B, true>(v, g, w)
}

/// Hand-vectorized projection for B = 4: per sweep over a sub-block's rows, two basis
/// columns against w's four columns (eight accumulators, four rows per vector).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn project_avx2_b4(v: MatRef<'_, f64>, w: MatRef<'_, f64>, g: &mut [[f64; 4]]) {
    use std::arch::x86_64::*;
    let (n, j) = (v.nrows(), g.len());
    let col = |m: MatRef<'_, f64>, c: usize| -> *const f64 {
        m.col(c).try_as_col_major().unwrap().as_slice().as_ptr()
    };
    let wp: [*const f64; 4] = std::array::from_fn(|k| col(w, k));
    let hsum = |x: __m256d| -> f64 {
        let lo = _mm256_castpd256_pd128(x);
        let hi = _mm256_extractf128_pd(x, 1);
        let s2 = _mm_add_pd(lo, hi);
        _mm_cvtsd_f64(_mm_add_sd(s2, _mm_unpackhi_pd(s2, s2)))
    };
    let mut r0 = 0;
    while r0 < n {
        let rows = SUB.min(n - r0);
        let rows4 = rows / 4 * 4;
        // SAFETY (whole block): pointers index rows r0..r0+rows of columns < j of `v` and of
        // the 4 columns of `w` (#n rows each, contiguous columns).
        unsafe {
            let mut c = 0;
            while c + 2 <= j {
                let (v0, v1) = (col(v, c).add(r0), col(v, c + 1).add(r0));
                // the next pair's rows, fetched while this pair is summed
                let (p0, p1) = if c + 4 <= j {
                    (col(v, c + 2).add(r0), col(v, c + 3).add(r0))
                } else {
                    (v0, v1)
                };
                let mut acc = [_mm256_setzero_pd(); 8];
                let mut r = 0;
                while r < rows4 {
                    if r % 8 == 0 {
                        _mm_prefetch::<_MM_HINT_T0>(p0.add(r) as *const i8);
                        _mm_prefetch::<_MM_HINT_T0>(p1.add(r) as *const i8);
                    }
                    let a0 = _mm256_loadu_pd(v0.add(r));
                    let a1 = _mm256_loadu_pd(v1.add(r));
                    for k in 0..4 {
                        let wk = _mm256_loadu_pd(wp[k].add(r0 + r));
                        acc[k] = _mm256_fmadd_pd(a0, wk, acc[k]);
                        acc[4 + k] = _mm256_fmadd_pd(a1, wk, acc[4 + k]);
                    }
                    r += 4;
                }
                for k in 0..4 {
                    let mut s0 = hsum(acc[k]);
                    let mut s1 = hsum(acc[4 + k]);
                    for rr in rows4..rows {
                        let wk = *wp[k].add(r0 + rr);
                        s0 += *v0.add(rr) * wk;
                        s1 += *v1.add(rr) * wk;
                    }
                    g[c][k] += s0;
                    g[c + 1][k] += s1;
                }
                c += 2;
            }
            while c < j {
                let v0 = col(v, c).add(r0);
                for k in 0..4 {
                    let mut s0 = 0.0;
                    for rr in 0..rows {
                        s0 += *v0.add(rr) * *wp[k].add(r0 + rr);
                    }
                    g[c][k] += s0;
                }
                c += 1;
            }
        }
        r0 += rows;
    }
}

/// Hand-vectorized update for B = 4: w's sub-block row-major (one `__m256d` per row),
/// four basis columns per sweep with their coefficients in registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn update_avx2_b4(v: MatRef<'_, f64>, g: &[[f64; 4]], mut w: MatMut<'_, f64>) {
    use std::arch::x86_64::*;
    let (n, j) = (v.nrows(), g.len());
    let mut xw = vec![[0.0f64; 4]; SUB.min(n)];
    let col = |c: usize| -> *const f64 { v.col(c).try_as_col_major().unwrap().as_slice().as_ptr() };
    let mut r0 = 0;
    while r0 < n {
        let rows = SUB.min(n - r0);
        for k in 0..4 {
            let wc = w.rb().col(k).try_as_col_major().unwrap().as_slice();
            for r in 0..rows {
                xw[r][k] = wc[r0 + r];
            }
        }
        // SAFETY (whole block): pointers index rows r0..r0+rows of columns < j of `v` (#n
        // rows, contiguous columns) and rows < rows ≤ xw.len() of the buffer.
        unsafe {
            let pw = xw.as_mut_ptr() as *mut f64;
            let mut c = 0;
            while c + 4 <= j {
                let (v0, v1, v2, v3) = (
                    col(c).add(r0),
                    col(c + 1).add(r0),
                    col(c + 2).add(r0),
                    col(c + 3).add(r0),
                );
                let g0 = _mm256_loadu_pd(g[c].as_ptr());
                let g1 = _mm256_loadu_pd(g[c + 1].as_ptr());
                let g2 = _mm256_loadu_pd(g[c + 2].as_ptr());
                let g3 = _mm256_loadu_pd(g[c + 3].as_ptr());
                // the next four columns' rows, fetched while these are applied
                let pf: [*const f64; 4] = if c + 8 <= j {
                    std::array::from_fn(|t| col(c + 4 + t).add(r0))
                } else {
                    [v0, v1, v2, v3]
                };
                for r in 0..rows {
                    if r % 8 == 0 {
                        for p in pf {
                            _mm_prefetch::<_MM_HINT_T0>(p.add(r) as *const i8);
                        }
                    }
                    let mut x = _mm256_loadu_pd(pw.add(4 * r));
                    x = _mm256_fnmadd_pd(_mm256_broadcast_sd(&*v0.add(r)), g0, x);
                    x = _mm256_fnmadd_pd(_mm256_broadcast_sd(&*v1.add(r)), g1, x);
                    x = _mm256_fnmadd_pd(_mm256_broadcast_sd(&*v2.add(r)), g2, x);
                    x = _mm256_fnmadd_pd(_mm256_broadcast_sd(&*v3.add(r)), g3, x);
                    _mm256_storeu_pd(pw.add(4 * r), x);
                }
                c += 4;
            }
            while c < j {
                let v0 = col(c).add(r0);
                let g0 = _mm256_loadu_pd(g[c].as_ptr());
                for r in 0..rows {
                    let a0 = _mm256_broadcast_sd(&*v0.add(r));
                    let x = _mm256_fnmadd_pd(a0, g0, _mm256_loadu_pd(pw.add(4 * r)));
                    _mm256_storeu_pd(pw.add(4 * r), x);
                }
                c += 1;
            }
        }
        for k in 0..4 {
            let wc = w
                .rb_mut()
                .col_mut(k)
                .try_as_col_major_mut()
                .unwrap()
                .as_slice_mut();
            for r in 0..rows {
                wc[r0 + r] = xw[r][k];
            }
        }
        r0 += rows;
    }
}

fn project_chunk<const B: usize>(v: MatRef<'_, f64>, w: MatRef<'_, f64>, g: &mut [[f64; B]]) {
    #[cfg(target_arch = "x86_64")]
    if crate::linalg::has_avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA (checked just above); `g` is B wide, and
        // the B = 4 kernel is only called when B is 4.
        unsafe {
            if B == 4 {
                let g4 = std::slice::from_raw_parts_mut(g.as_mut_ptr() as *mut [f64; 4], g.len());
                project_avx2_b4(v, w, g4);
            } else {
                project_avx2::<B>(v, w, g);
            }
        }
        return;
    }
    project_body::<B, false>(v, w, g)
}

fn update_chunk<const B: usize>(v: MatRef<'_, f64>, g: &[[f64; B]], w: MatMut<'_, f64>) {
    #[cfg(target_arch = "x86_64")]
    if crate::linalg::has_avx2_fma() {
        // SAFETY: as in `project_chunk`.
        unsafe {
            if B == 4 {
                let g4 = std::slice::from_raw_parts(g.as_ptr() as *const [f64; 4], g.len());
                update_avx2_b4(v, g4, w);
            } else {
                update_avx2::<B>(v, g, w);
            }
        }
        return;
    }
    update_body::<B, false>(v, g, w)
}

fn project_width<const B: usize>(
    v: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    mut g: MatMut<'_, f64>,
    par: Par,
) {
    let j = v.ncols();
    let parts = crate::linalg::rows::chunk_partials(v.nrows(), par, |(r0, r1)| {
        let mut gr = vec![[0.0f64; B]; j];
        project_chunk::<B>(v.subrows(r0, r1 - r0), w.subrows(r0, r1 - r0), &mut gr);
        gr
    });
    for i in 0..j {
        for k in 0..B {
            let mut s = 0.0;
            for p in &parts {
                s += p[i][k];
            }
            g[(i, k)] = s;
        }
    }
}

fn update_width<const B: usize>(
    v: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    w: MatMut<'_, f64>,
    par: Par,
) {
    let g: Vec<[f64; B]> = (0..g.nrows())
        .map(|i| std::array::from_fn(|k| g[(i, k)]))
        .collect();
    crate::linalg::rows::for_row_chunks(w, par, |_, (r0, r1), wc| {
        update_chunk::<B>(v.subrows(r0, r1 - r0), &g, wc);
    });
}

/// Whether [`project`] and [`update`] have kernels for block width `b` (otherwise the
/// caller uses `crate::linalg::rows`' products).
pub fn cgs_supported(b: usize) -> bool {
    matches!(b, 4 | 8)
}

/// The projection pass of classical Gram–Schmidt, `g = Vᵀ w`, by the row chunks of
/// [`row_chunks`]`(#n)` with the partials added in chunk order: identical for every `par`.
///
/// - `v`  #n by j (contiguous columns)
/// - `w`  #n by b, b = 4 or 8 (contiguous columns)
/// - `g`  j by b, overwritten
pub fn project(v: MatRef<'_, f64>, w: MatRef<'_, f64>, g: MatMut<'_, f64>, par: Par) {
    assert!(v.nrows() == w.nrows() && g.nrows() == v.ncols() && g.ncols() == w.ncols());
    match w.ncols() {
        4 => project_width::<4>(v, w, g, par),
        8 => project_width::<8>(v, w, g, par),
        b => panic!("kernels::project: unsupported block width {b}"),
    }
}

/// The update pass of classical Gram–Schmidt, `w −= V g`, by the row chunks of
/// [`row_chunks`]`(#n)` (each row's sum over the basis columns in one fixed order):
/// identical for every `par`.
///
/// - `v`  #n by j (contiguous columns)
/// - `g`  j by b, b = 4 or 8
/// - `w`  #n by b (contiguous columns), updated
pub fn update(v: MatRef<'_, f64>, g: MatRef<'_, f64>, w: MatMut<'_, f64>, par: Par) {
    assert!(v.nrows() == w.nrows() && g.nrows() == v.ncols() && g.ncols() == w.ncols());
    match w.ncols() {
        4 => update_width::<4>(v, g, w, par),
        8 => update_width::<8>(v, g, w, par),
        b => panic!("kernels::update: unsupported block width {b}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Mat;

    #[test]
    fn fused_pass_matches_plain_products() {
        for &(n, j0, a, b) in &[
            (300usize, 37usize, 21usize, 4usize),
            (1000, 64, 56, 8),
            (129, 9, 0, 4),
            (3000, 41, 33, 4),
            (2500, 30, 22, 8),
        ] {
            let v = Mat::from_fn(n, j0 + 2 * b, |i, j| {
                (((i * 13 + j * 7) % 17) as f64 - 8.0) / 9.0
            });
            let cq = Mat::from_fn(a, b, |i, j| ((i + 2 * j) % 5) as f64 * 0.01);
            let dw = Mat::from_fn(a + b, b, |i, j| ((3 * i + j) % 7) as f64 * 0.01);
            let q0 = Mat::from_fn(n, b, |i, j| ((i * 3 + j) % 11) as f64);
            let w0 = Mat::from_fn(n, b, |i, j| ((i * 5 + j) % 13) as f64);
            let mut outs = Vec::new();
            for par in [Par::Seq, Par::rayon(2)] {
                let (mut q, mut w) = (q0.clone(), w0.clone());
                let mut g = Mat::<f64>::zeros(j0, b);
                fused_correct_project(
                    v.as_ref(),
                    j0,
                    cq.as_ref(),
                    dw.as_ref(),
                    q.as_mut(),
                    w.as_mut(),
                    g.as_mut(),
                    par,
                );
                let qe = &q0 - v.as_ref().subcols(0, a) * &cq;
                let we = &w0 - v.as_ref().subcols(0, a + b) * &dw;
                let ge = v.as_ref().subcols(0, j0).transpose() * &we;
                assert!((&q - &qe).norm_max() < 1e-10);
                assert!((&w - &we).norm_max() < 1e-10);
                assert!((&g - &ge).norm_max() < 1e-9 * ge.norm_max().max(1.0));
                outs.push((q, w, g));
            }
            // bit for bit the same with two threads
            assert!(outs[0] == outs[1], "n {n}: threads changed the bits");
        }
    }

    #[test]
    fn gram_schmidt_passes_match_plain_products() {
        for &(n, j, b) in &[
            (300usize, 37usize, 4usize),
            (1000, 64, 8),
            (129, 9, 4),
            (3000, 41, 4),
            (2500, 30, 8),
            (5000, 1, 4),
            (1500, 0, 4),
        ] {
            let v = Mat::from_fn(n, j, |i, c| (((i * 13 + c * 7) % 17) as f64 - 8.0) / 9.0);
            let w0 = Mat::from_fn(n, b, |i, c| ((i * 5 + c) % 13) as f64);
            let h = Mat::from_fn(j, b, |i, c| ((3 * i + c) % 7) as f64 * 0.01);
            let mut outs = Vec::new();
            for par in [Par::Seq, Par::rayon(2)] {
                let mut g = Mat::<f64>::zeros(j, b);
                project(v.as_ref(), w0.as_ref(), g.as_mut(), par);
                let ge = v.transpose() * &w0;
                assert!((&g - &ge).norm_max() <= 1e-12 * ge.norm_max().max(1.0));
                let mut w = w0.clone();
                update(v.as_ref(), h.as_ref(), w.as_mut(), par);
                let we = &w0 - &v * &h;
                assert!((&w - &we).norm_max() <= 1e-12 * we.norm_max().max(1.0));
                outs.push((g, w));
            }
            assert!(outs[0] == outs[1], "n {n}: threads changed the bits");
        }
    }
}
