//! The supernodal solve's two-thread split of the elimination tree (`linalg::supernodal`):
//! on a factor large enough to split, the split is taken and balanced, the solution is that of
//! faer's own supernodal solve (to rounding), and `Par::Seq` and `Par::Rayon` give the same
//! bits for every supported block width.

use meshsal::linalg::{Cholesky, Mat, Par, sparse};
use meshsal::mesh::generate::icosphere;
use meshsal::operators::cotan_laplacian;

/// `L + 0.01 I` of a 10,242-vertex icosphere: symmetric positive definite, a factor of a few
/// hundred thousand values.
fn shifted_laplacian() -> meshsal::linalg::SparseMatrix {
    let mut a = cotan_laplacian(&icosphere(5));
    let n = a.nrows();
    let (cp, ri) = (a.col_ptr().to_vec(), a.row_idx().to_vec());
    for j in 0..n {
        let diag = (cp[j]..cp[j + 1]).find(|&p| ri[p] == j).unwrap();
        a.val_mut()[diag] += 0.01;
    }
    a
}

#[test]
fn split_solve_is_balanced_exact_and_thread_count_independent() {
    let a = shifted_laplacian();
    let n = a.nrows();
    let ch = Cholesky::factor(&a, Par::Seq).unwrap();
    let (top, g0, g1) = ch
        .tree_split_work()
        .expect("a 10k-vertex mesh factor should split");
    let total = (top + g0 + g1) as f64;
    // the critical path is well under the sequential work, the groups about equal
    assert!(((top + g0.max(g1)) as f64) < 0.8 * total, "{top} {g0} {g1}");
    assert!(g0.min(g1) as f64 > 0.5 * g0.max(g1) as f64, "{g0} {g1}");
    for k in [1, 2, 4, 8, 13] {
        let b = Mat::from_fn(n, k, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let mut seq = b.clone();
        ch.solve_in_place_with(seq.as_mut(), Par::Seq);
        let mut par = b.clone();
        ch.solve_in_place_with(par.as_mut(), Par::rayon(2));
        for j in 0..k {
            for i in 0..n {
                assert_eq!(
                    seq[(i, j)].to_bits(),
                    par[(i, j)].to_bits(),
                    "k {k} ({i}, {j})"
                );
            }
        }
        let mut faer = b.clone();
        ch.solve_in_place_faer(faer.as_mut());
        assert!((&seq - &faer).norm_max() < 1e-12 * faer.norm_max(), "k {k}");
        let r = sparse::mul_mat(&a, seq.as_ref(), Par::Seq) - &b;
        assert!(r.norm_max() < 1e-9 * b.norm_max(), "k {k}");
    }
}
