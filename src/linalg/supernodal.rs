//! A multi-right-hand-side triangular solve kernel for faer's supernodal `LLᵀ` factor.
//!
//! faer's own supernodal solve calls its general triangular-solve and GEMM routines once per
//! supernode; a mesh Laplacian's factor has thousands of tiny supernodes, so that solve is
//! dominated by per-call overhead (≈ 1 GFLOP/s measured). This kernel instead keeps the
//! right-hand sides **row-major** (`B` values per row, contiguous) and runs straight loops
//! over the supernode columns: every update is a `B`-wide vector operation, the factor is
//! streamed once forward and once backward. `B` is a compile-time width (1, 2, 4, 8); the
//! code is compiled twice, for AVX2 and for the baseline, and chosen at run time.
//! No fused multiply-add is used, so both paths give identical results.

use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;

/// The supernode structure of a factor, copied out of faer's symbolic object.
#[derive(Clone, Debug)]
pub(crate) struct SupernodePlan {
    /// First column of each supernode, and one past the last (`n_super + 1` entries).
    begin: Vec<usize>,
    /// Offsets into `rows` (`n_super + 1` entries).
    row_ptr: Vec<usize>,
    /// Off-diagonal row pattern of each supernode (rows below its diagonal block).
    rows: Vec<usize>,
    /// Offset of each supernode's column-major value block in the factor values.
    val_ptr: Vec<usize>,
}

impl SupernodePlan {
    pub(crate) fn new(s: &SymbolicSupernodalCholesky<usize>) -> Self {
        let ns = s.n_supernodes();
        let mut begin = s.supernode_begin()[..ns].to_vec();
        begin.push(s.supernode_end()[ns - 1]);
        let rp = s.col_ptr_for_row_idx();
        let row_ptr = rp[..=ns].to_vec();
        let rows = s.row_idx()[..rp[ns]].to_vec();
        let val_ptr = s.col_ptr_for_val()[..=ns].to_vec();
        let n = begin[ns];
        // the solve kernel relies on these (it indexes without bounds checks)
        assert!(
            rows.iter().all(|&r| r < n),
            "supernodal pattern row out of range"
        );
        assert!(
            begin.windows(2).all(|w| w[0] <= w[1]),
            "supernode columns not ordered"
        );
        SupernodePlan {
            begin,
            row_ptr,
            rows,
            val_ptr,
        }
    }
}

#[inline(always)]
fn solve_generic<const B: usize>(plan: &SupernodePlan, l: &[f64], x: &mut [f64]) {
    let ns = plan.begin.len() - 1;
    let n = plan.begin[ns];
    assert!(
        x.len() >= n * B,
        "solve_row_major: right-hand side too short"
    );
    assert!(
        l.len() >= plan.val_ptr[ns],
        "solve_row_major: factor values too short"
    );
    let xp = x.as_mut_ptr();
    // SAFETY (both sweeps): every row index is < n (checked in `SupernodePlan::new`), so `xp.add(row * B + c)`
    // with c < B stays inside x (length ≥ n·B); supernode columns are < n; `ls` slices are
    // bounds-checked.
    unsafe {
        // forward: L y = x
        for s in 0..ns {
            let c0 = plan.begin[s];
            let nc = plan.begin[s + 1] - c0;
            let pat = &plan.rows[plan.row_ptr[s]..plan.row_ptr[s + 1]];
            let nr = nc + pat.len();
            let ls = &l[plan.val_ptr[s]..plan.val_ptr[s] + nr * nc];
            for j in 0..nc {
                let col = &ls[j * nr..(j + 1) * nr];
                let d = 1.0 / col[j];
                let pj = xp.add((c0 + j) * B);
                let mut xj = [0.0; B];
                for c in 0..B {
                    xj[c] = *pj.add(c) * d;
                    *pj.add(c) = xj[c];
                }
                for i in j + 1..nc {
                    let lij = col[i];
                    let pi = xp.add((c0 + i) * B);
                    for c in 0..B {
                        *pi.add(c) -= lij * xj[c];
                    }
                }
                let off = &col[nc..];
                for (r, &row) in pat.iter().enumerate() {
                    let lij = *off.get_unchecked(r);
                    let pi = xp.add(row * B);
                    for c in 0..B {
                        *pi.add(c) -= lij * xj[c];
                    }
                }
            }
        }
        // backward: Lᵀ z = y
        for s in (0..ns).rev() {
            let c0 = plan.begin[s];
            let nc = plan.begin[s + 1] - c0;
            let pat = &plan.rows[plan.row_ptr[s]..plan.row_ptr[s + 1]];
            let nr = nc + pat.len();
            let ls = &l[plan.val_ptr[s]..plan.val_ptr[s] + nr * nc];
            for j in (0..nc).rev() {
                let col = &ls[j * nr..(j + 1) * nr];
                let mut acc = [0.0; B];
                let off = &col[nc..];
                for (r, &row) in pat.iter().enumerate() {
                    let lij = *off.get_unchecked(r);
                    let pi = xp.add(row * B);
                    for c in 0..B {
                        acc[c] += lij * *pi.add(c);
                    }
                }
                for i in j + 1..nc {
                    let lij = col[i];
                    let pi = xp.add((c0 + i) * B);
                    for c in 0..B {
                        acc[c] += lij * *pi.add(c);
                    }
                }
                let d = 1.0 / col[j];
                let pj = xp.add((c0 + j) * B);
                for c in 0..B {
                    *pj.add(c) = (*pj.add(c) - acc[c]) * d;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn solve_avx2<const B: usize>(plan: &SupernodePlan, l: &[f64], x: &mut [f64]) {
    solve_generic::<B>(plan, l, x)
}

fn solve_width<const B: usize>(plan: &SupernodePlan, l: &[f64], x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { solve_avx2::<B>(plan, l, x) };
            return;
        }
    }
    solve_generic::<B>(plan, l, x)
}

/// Solves `L Lᵀ X = X` in place for `b` right-hand sides stored row-major in `x`
/// (`x[i*b + c]`, length n·b), in the factor's (permuted) order. `b` must be 1, 2, 4 or 8.
pub(crate) fn solve_row_major(plan: &SupernodePlan, l: &[f64], x: &mut [f64], b: usize) {
    match b {
        1 => solve_width::<1>(plan, l, x),
        2 => solve_width::<2>(plan, l, x),
        4 => solve_width::<4>(plan, l, x),
        8 => solve_width::<8>(plan, l, x),
        _ => panic!("solve_row_major: unsupported width {b}"),
    }
}
