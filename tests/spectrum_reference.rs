//! The spectrum, the low-frequency model and its curvature against the independent
//! scipy/libigl reference (`../shared/reference/`, made by `shared/oracle/meshsal_ref.py`):
//! - eigenvalues 2…200 within 1e-8 relative, |λ₁| ≤ 1e-10·λ₂₀₀;
//! - V^m (Eq. 1, all 200 modes) within 1e-6·R, R = `TriMesh::extent_radius` of V;
//! - the mean curvature of V^m (its own L, M, normals) within 1e-9 of its largest magnitude on
//!   the reference's V^m, and within 1e-7 end to end (ill-conditioned on decimated meshes).
//!
//! On dinosaur (14k vertices, 14 row chunks) also: 1 and 2 threads give the same bits.
//!
//! The reference meshes have no duplicate vertices: compared in file order.

use meshsal::Progress;
use meshsal::TriMesh;
use meshsal::io::npy::read_npy;
use meshsal::io::read_mesh;
use meshsal::linalg::Par;
use meshsal::operators::{cotan_laplacian, mass_voronoi, mean_curvature};
use meshsal::spectrum::{eigs, lowfreq};
use meshsal::testdata::{reference_dir, shared_mesh, shared_or_skip};

fn check_case(case: &str, file: &str, threads_check: bool) {
    let mesh = read_mesh(&shared_mesh(file).unwrap()).unwrap();
    let dir = reference_dir(case).unwrap();
    let n = mesh.n_vertices();
    let l = cotan_laplacian(&mesh);
    let mass = mass_voronoi(&mesh);
    let s = eigs(&l, &mass, 200, Par::Seq, &Progress::hidden()).unwrap();
    let r = &s.report;
    eprintln!(
        "{case}: n {n}, {:.3} s, residual {:.1e}, orth {:.1e}, {} solves, inertia {:?}",
        r.seconds.total, r.max_rel_residual, r.orth_err, r.n_matvec, r.inertia_count
    );
    assert_eq!(s.values.len(), 200);
    assert_eq!(s.vectors.nrows(), n);
    assert_eq!(r.n_null, 1);
    if threads_check {
        // two threads: the same bits (row chunks fixed by n, partials added in order)
        let s2 = eigs(&l, &mass, 200, Par::rayon(2), &Progress::hidden()).unwrap();
        eprintln!("{case}: 2 threads {:.3} s", s2.report.seconds.total);
        assert_eq!(
            s2.values, s.values,
            "{case}: 2 threads changed the eigenvalues"
        );
        assert!(
            s2.vectors == s.vectors,
            "{case}: 2 threads changed the eigenvectors"
        );
        assert_eq!(s2.report.orth_err, r.orth_err);
        assert_eq!(s2.report.max_rel_residual, r.max_rel_residual);
        assert_eq!(s2.report.inertia_count, r.inertia_count);
    }

    let (_, ev) = read_npy(&dir.join("evals.npy")).unwrap();
    let worst = (1..200)
        .map(|i| (s.values[i] - ev[i]).abs() / ev[i])
        .fold(0.0, f64::max);
    eprintln!(
        "{case}: eigenvalues 2..200 max relative error {worst:.2e}, λ₁ = {:.1e}",
        s.values[0]
    );
    assert!(
        worst <= 1e-8,
        "{case}: eigenvalue relative error {worst:.2e}"
    );
    assert!(s.values[0].abs() <= 1e-10 * s.values[199]);

    // low-frequency model
    let vm = lowfreq(&s, &mass, &mesh.vertices);
    let (shape, vref) = read_npy(&dir.join("V_lowfreq.npy")).unwrap();
    assert_eq!(shape, vec![n, 3]);
    let rad = mesh.extent_radius();
    let err = (0..n)
        .flat_map(|i| (0..3).map(move |k| (i, k)))
        .map(|(i, k)| (vm[i][k] - vref[3 * i + k]).abs())
        .fold(0.0, f64::max);
    eprintln!("{case}: V^m max error {:.2e}·R", err / rad);
    assert!(err <= 1e-6 * rad, "{case}: V^m error {:.2e}·R", err / rad);

    // Curvature on the low-frequency model, with its own operators. Two checks:
    // (1) the operator, on the reference's own V^m: within 1e-9 of max |H| (the bar);
    // (2) end to end, on our V^m: the cotan curvature of a decimated mesh's V^m is
    //     ill-conditioned (thin triangles: max-planck turns a 3e-14·R position difference into
    //     ~5e-9 of max |H|), so the bound there is 1e-7, reported.
    let (_, href) = read_npy(&dir.join("H_cotan_lowfreq.npy")).unwrap();
    let hmax = href.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let curvature_error = |verts: Vec<[f64; 3]>| {
        let low = TriMesh::new(verts, mesh.faces.clone());
        let (ll, ml) = (cotan_laplacian(&low), mass_voronoi(&low));
        let h = mean_curvature(&low, &ll, &ml);
        h.iter()
            .zip(&href)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / hmax
    };
    let ref_vm: Vec<[f64; 3]> = (0..n)
        .map(|i| [vref[3 * i], vref[3 * i + 1], vref[3 * i + 2]])
        .collect();
    let op_err = curvature_error(ref_vm);
    let e2e_err = curvature_error(vm);
    eprintln!(
        "{case}: H on the reference V^m max error {op_err:.2e} of max |H|; on our V^m {e2e_err:.2e}"
    );
    assert!(
        op_err <= 1e-9,
        "{case}: H(V^m_ref) error {op_err:.2e} relative"
    );
    assert!(
        e2e_err <= 1e-7,
        "{case}: H(V^m) error {e2e_err:.2e} relative"
    );
}

#[test]
fn fertility_matches_the_reference() {
    if shared_or_skip("fertility_matches_the_reference").is_some() {
        check_case("fertility", "fertility.off", false);
    }
}

#[test]
fn max_planck_matches_the_reference() {
    if shared_or_skip("max_planck_matches_the_reference").is_some() {
        check_case("max-planck", "max-planck-decimated.obj", false);
    }
}

#[test]
fn dinosaur_matches_the_reference() {
    if shared_or_skip("dinosaur_matches_the_reference").is_some() {
        check_case("dinosaur", "dinosaur.obj", true);
    }
}
