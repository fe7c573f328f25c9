//! Operators against the independent libigl/scipy reference (`../shared/reference/`): the
//! Voronoi mass diagonal within 1e-12 (relative, per vertex) and the signed mean curvature
//! within 1e-9 of its largest magnitude. The reference meshes have no duplicate vertices, so
//! the comparison is in file order.

use meshsal::io::npy::read_npy;
use meshsal::io::read_mesh;
use meshsal::operators::{cotan_laplacian, mass_voronoi, mean_curvature, vertex_normals};
use meshsal::testdata::{reference_dir, shared_mesh, shared_or_skip};

const CASES: [(&str, &str); 3] = [
    ("dinosaur", "dinosaur.obj"),
    ("fertility", "fertility.off"),
    ("max-planck", "max-planck-decimated.obj"),
];

#[test]
fn mass_and_curvature_match_the_reference() {
    if shared_or_skip("mass_and_curvature_match_the_reference").is_none() {
        return;
    }
    for (case, file) in CASES {
        let mesh = read_mesh(&shared_mesh(file).unwrap()).unwrap();
        let dir = reference_dir(case).unwrap();
        let (shape, m_ref) = read_npy(&dir.join("M_diag.npy")).unwrap();
        assert_eq!(shape, vec![mesh.n_vertices()]);
        let mass = mass_voronoi(&mesh);
        let worst = mass
            .iter()
            .zip(&m_ref)
            .map(|(a, b)| (a - b).abs() / b.abs())
            .fold(0.0, f64::max);
        eprintln!("{case}: mass max relative error {worst:.2e}");
        assert!(worst <= 1e-12, "{case}: mass relative error {worst:.2e}");

        let l = cotan_laplacian(&mesh);
        let h = mean_curvature(&mesh, &l, &mass);
        let (_, h_ref) = read_npy(&dir.join("H_cotan.npy")).unwrap();
        let hmax = h_ref.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let err = h
            .iter()
            .zip(&h_ref)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{case}: H max error {:.2e} of max |H| {hmax:.3e}",
            err / hmax
        );
        assert!(
            err <= 1e-9 * hmax,
            "{case}: H error {:.2e} relative",
            err / hmax
        );
    }
}

#[test]
fn operators_have_their_defining_properties() {
    // closed mesh: L·1 = 0, L symmetric PSD-ish (positive diagonal), Σ mass = area,
    // normals unit and outward on a sphere
    let m = meshsal::mesh::generate::icosphere(4);
    let l = cotan_laplacian(&m);
    let n = m.n_vertices();
    let r = meshsal::linalg::sparse::mul_vec(&l, &vec![1.0; n]);
    assert!(r.iter().all(|x| x.abs() < 1e-12));
    let d = meshsal::linalg::sparse::diagonal(&l);
    assert!(d.iter().all(|&x| x > 0.0));
    let dense = l.to_dense();
    assert!((&dense - dense.transpose()).norm_max() < 1e-14);
    let mass = mass_voronoi(&m);
    let total: f64 = mass.iter().sum();
    assert!((total - m.area()).abs() < 1e-12 * m.area());
    for (p, nrm) in m.vertices.iter().zip(vertex_normals(&m)) {
        let dot = p[0] * nrm[0] + p[1] * nrm[1] + p[2] * nrm[2];
        assert!(dot > 0.999, "outward unit normal");
    }
    // a sphere of radius 3: H ≈ +1/3; flipped orientation: H ≈ −1/3
    let mut big = m.clone();
    for p in big.vertices.iter_mut() {
        *p = p.map(|x| 3.0 * x);
    }
    let (lb, mb) = (cotan_laplacian(&big), mass_voronoi(&big));
    let h = mean_curvature(&big, &lb, &mb);
    assert!(h.iter().all(|x| (x - 1.0 / 3.0).abs() < 0.01 / 3.0));
    let mut flipped = big.clone();
    for f in flipped.faces.iter_mut() {
        f.swap(1, 2);
    }
    let hf = mean_curvature(
        &flipped,
        &cotan_laplacian(&flipped),
        &mass_voronoi(&flipped),
    );
    assert!(hf.iter().all(|x| (x + 1.0 / 3.0).abs() < 0.01 / 3.0));
}
