//! The distance stream computes `−2 W_S W_Tᵀ` over a varying set of target columns (the runs of
//! target groups that survive the prune) and relies on every entry being bit-identical to the
//! one the whole-tile product gives. This checks it for faer's `matmul` as the stream calls it
//! (row-major operands, row-major destination with a row stride): wherever
//! `linalg::matmul_entries_shape_independent` holds for both calls, every entry of a product
//! over a contiguous column run, and over a gathered panel of 32-column groups, equals the same
//! entry of the whole 256-column product, for source counts 1 to 256 and depths below and
//! above faer's 512-deep k-block. (Outside it — one column, or m·n·k ≤ 16³ — faer's
//! matrix-vector and small-matrix kernels do round differently; the stream never splits there.)

use meshsal::linalg::{MatRef, Par, matmul, matmul_entries_shape_independent, row_major_mut};

/// Deterministic pseudo-random values in (−1, 1) with varied magnitudes.
fn values(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            (2.0 * u - 1.0) / (1.0 + (i % 37) as f64)
        })
        .collect()
}

/// `out` (b by cols, row-major) = −2 · lhs · rhsᵀ as the stream does it; `lhs` b by dim and
/// `rhs` cols by dim, both row-major.
fn product(lhs: &[f64], b: usize, rhs: &[f64], cols: usize, dim: usize) -> Vec<f64> {
    let mut out = vec![f64::NAN; b * cols];
    let l = MatRef::from_row_major_slice(lhs, b, dim);
    let r = MatRef::from_row_major_slice(rhs, cols, dim);
    matmul(
        row_major_mut(&mut out, b, cols, cols),
        l,
        r.transpose(),
        -2.0,
        Par::Seq,
    );
    out
}

#[test]
fn entries_do_not_depend_on_the_column_set() {
    let full = 256;
    let mut checked = 0usize;
    for &dim in &[2usize, 7, 14, 199, 600] {
        let w = values(full * dim, dim as u64);
        for &b in &[1usize, 2, 3, 5, 12, 13, 64, 100, 256] {
            let lhs = values(b * dim, 1000 + b as u64);
            if !matmul_entries_shape_independent(b, full, dim) {
                continue;
            }
            let reference = product(&lhs, b, &w, full, dim);
            let mut sets: Vec<Vec<usize>> = [
                (0usize, 1usize),
                (0, 2),
                (5, 3),
                (32, 32),
                (0, 64),
                (64, 96),
                (224, 32),
                (250, 6),
                (31, 33),
                (0, 255),
                (1, 255),
            ]
            .iter()
            .map(|&(s, l)| (s..s + l).collect())
            .collect();
            // a gathered panel of groups 0, 2, 3, 7 (32 columns each)
            sets.push(
                [0usize, 2, 3, 7]
                    .iter()
                    .flat_map(|&g| g * 32..(g + 1) * 32)
                    .collect(),
            );
            for cols in &sets {
                if !matmul_entries_shape_independent(b, cols.len(), dim) {
                    continue;
                }
                let panel: Vec<f64> = cols
                    .iter()
                    .flat_map(|&c| w[c * dim..(c + 1) * dim].iter().copied())
                    .collect();
                let out = product(&lhs, b, &panel, cols.len(), dim);
                for r in 0..b {
                    for (q, &c) in cols.iter().enumerate() {
                        assert_eq!(
                            out[r * cols.len() + q].to_bits(),
                            reference[r * full + c].to_bits(),
                            "dim {dim} b {b} columns {}..: entry ({r}, {c})",
                            cols[0]
                        );
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "only {checked} cases in the regime");
}
