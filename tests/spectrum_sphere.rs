#![allow(clippy::needless_range_loop)]
//! The spectrum of a fine icosphere against the unit sphere's `l(l+1)` (multiplicity 2l+1).

use meshsal::Progress;
use meshsal::linalg::Par;
use meshsal::mesh::generate::icosphere;
use meshsal::operators::{cotan_laplacian, mass_voronoi};
use meshsal::spectrum::eigs;

#[test]
fn icosphere_eigenvalues_match_spherical_harmonics() {
    let m = icosphere(6); // 40,962 vertices (level 5 puts λ₅₀ at 0.504 % from 56)
    let l = cotan_laplacian(&m);
    let mass = mass_voronoi(&m);
    let k = 64;
    let s = eigs(&l, &mass, k, Par::Seq, &Progress::hidden()).unwrap();
    eprintln!(
        "{:.3} s, {} solves, residual {:.1e}",
        s.report.seconds.total, s.report.n_matvec, s.report.max_rel_residual
    );
    assert!(s.values[0].abs() <= 1e-10 * s.values[k - 1]);
    // l = 1..6 (3 + 5 + ... + 13 = 48 values) and the first of l = 7
    let mut want = Vec::new();
    for deg in 1..=7usize {
        for _ in 0..(2 * deg + 1) {
            want.push((deg * (deg + 1)) as f64);
        }
    }
    for i in 0..49 {
        let got = s.values[i + 1];
        let rel = (got - want[i]).abs() / want[i];
        assert!(
            rel < 0.005,
            "λ_{} = {got}, sphere {} (rel {rel:.2e})",
            i + 2,
            want[i]
        );
    }
    assert!(s.report.max_rel_residual <= 1e-8);
    assert!(s.report.orth_err <= 1e-10);
}
