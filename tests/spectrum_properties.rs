//! Properties of the eigensolver that hold on any mesh: clamping on tiny meshes, one null pair
//! per connected component, invariance under vertex permutation and scaling, determinism,
//! agreement of the solver variants, bit-identical results for 1 and 2 threads, and errors instead of panics on bad input.

use meshsal::linalg::Par;
use meshsal::mesh::generate::icosphere;
use meshsal::operators::{cotan_laplacian, mass_voronoi};
use meshsal::spectrum::{EigenSolver, EigsOptions, eigs, eigs_per_component};
use meshsal::{ErrorKind, Progress, TriMesh};

fn spectrum(m: &TriMesh, k: usize) -> meshsal::spectrum::Spectrum {
    eigs(
        &cotan_laplacian(m),
        &mass_voronoi(m),
        k,
        Par::Seq,
        &Progress::hidden(),
    )
    .unwrap()
}

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .skip(1)
        .map(|(x, y)| (x - y).abs() / y.abs())
        .fold(0.0, f64::max)
}

#[test]
fn tiny_mesh_clamps_k_and_says_so() {
    let m = icosphere(0); // 12 vertices
    let s = spectrum(&m, 200);
    assert_eq!(s.values.len(), 11);
    assert_eq!(s.report.k, 11);
    assert_eq!(s.report.clamped_from, Some(200));
    assert_eq!(s.report.method, "dense");
    assert!(s.values.windows(2).all(|w| w[0] <= w[1]));
    assert!(s.values[0].abs() < 1e-12 * s.values[10]);
    // the icosahedron: the first nonzero eigenvalue has multiplicity 3
    assert!((s.values[1] - s.values[3]).abs() < 1e-12 * s.values[3]);
    assert!(s.values[4] > s.values[3] * 1.01);
}

#[test]
fn two_components_have_two_null_pairs() {
    let a = icosphere(4); // 2562 vertices each
    let mut b = a.clone();
    for p in b.vertices.iter_mut() {
        *p = [p[0] * 2.0 + 5.0, p[1] * 2.0, p[2] * 2.0];
    }
    let n = a.n_vertices();
    let mut both = a.clone();
    both.vertices.extend(b.vertices.iter().copied());
    both.faces.extend(b.faces.iter().map(|f| f.map(|i| i + n)));
    let k = 40;
    let s = spectrum(&both, k);
    assert_eq!(s.report.method, "krylov-schur");
    assert_eq!(s.report.n_null, 2);
    // the union of the two spectra: unit sphere λ and radius-2 sphere λ/4
    let sa = spectrum(&a, k);
    let mut union: Vec<f64> = sa.values.iter().chain(sa.values.iter()).copied().collect();
    for v in union.iter_mut().skip(k) {
        *v /= 4.0;
    }
    union.sort_by(|x, y| x.total_cmp(y));
    assert!(max_rel_diff(&s.values[2..], &union[2..k]) < 1e-9);
    // per component: one spectrum each, with one null pair
    let comps = eigs_per_component(&both, k, Par::Seq, &Progress::hidden()).unwrap();
    assert_eq!(comps.len(), 2);
    assert_eq!(comps[1].vertices[0], n);
    for c in &comps {
        let sp = c.spectrum.as_ref().unwrap();
        assert_eq!(sp.report.n_null, 1);
        assert_eq!(sp.values.len(), k);
    }
    let s1 = comps[1].spectrum.as_ref().unwrap();
    let scaled: Vec<f64> = sa.values.iter().map(|x| x / 4.0).collect();
    assert!(max_rel_diff(&s1.values, &scaled) < 1e-9);
}

#[test]
fn permutation_scaling_determinism_and_variants() {
    let m = meshsal::mesh::generate::bumpy_sphere(3, &meshsal::mesh::generate::demo_bumps()); // no symmetry
    let n = m.n_vertices();
    let k = 60;
    let s = spectrum(&m, k);
    assert_eq!(s.report.method, "krylov-schur");
    // same input, same output (bit for bit)
    let again = spectrum(&m, k);
    assert_eq!(s.values, again.values);
    assert_eq!(s.vectors, again.vectors);
    // permuted vertices: same eigenvalues, eigenvectors permuted (up to sign)
    let perm: Vec<usize> = (0..n).map(|i| (i * 7919) % n).collect(); // 7919 prime, n not a multiple
    let mut inv = vec![0; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new;
    }
    let pm = TriMesh::new(
        perm.iter().map(|&old| m.vertices[old]).collect(),
        m.faces.iter().map(|f| f.map(|i| inv[i])).collect(),
    );
    let sp = spectrum(&pm, k);
    assert!(max_rel_diff(&sp.values, &s.values) < 1e-10);
    for c in [1, 2, 10, k - 1] {
        let dot: f64 = (0..n)
            .map(|new| {
                sp.vectors[(new, c)] * s.vectors[(perm[new], c)] * mass_voronoi(&m)[perm[new]]
            })
            .sum();
        assert!(
            (dot.abs() - 1.0).abs() < 1e-6,
            "eigenvector {c} permuted: |φ·Mφ'| = {dot}"
        );
    }
    // scaled mesh: λ / s²
    let sc = TriMesh::new(
        m.vertices.iter().map(|p| p.map(|x| 3.0 * x)).collect(),
        m.faces.clone(),
    );
    let ss = spectrum(&sc, k);
    let want: Vec<f64> = s.values.iter().map(|x| x / 9.0).collect();
    assert!(max_rel_diff(&ss.values, &want) < 1e-10);
    // lagged reorthogonalization and block size 8 agree
    let (l, mass) = (cotan_laplacian(&m), mass_voronoi(&m));
    for opts in [
        EigsOptions {
            lagged: true,
            ..Default::default()
        },
        EigsOptions {
            block: 8,
            ..Default::default()
        },
        EigsOptions {
            block: 3,
            ..Default::default()
        },
    ] {
        let sv = EigenSolver::with_options(opts, Par::Seq)
            .eigs(&l, &mass, k, &Progress::hidden())
            .unwrap();
        assert!(max_rel_diff(&sv.values, &s.values) < 1e-10, "{opts:?}");
    }
    // the dense path agrees with the Krylov path
    let sd = EigenSolver::with_options(
        EigsOptions {
            dense_factor: 1000,
            ..Default::default()
        },
        Par::Seq,
    )
    .eigs(&l, &mass, k, &Progress::hidden())
    .unwrap();
    assert_eq!(sd.report.method, "dense");
    assert!(max_rel_diff(&sd.values, &s.values) < 1e-9);
}

/// The thread count does not change a single bit: the orthogonalization's products run over
/// row chunks fixed by n with their partials added in order, and the check works column by
/// column. 10242 vertices = 10 row chunks; block 4 (the hand-written kernels)
/// and 8, unlagged (the default) and lagged.
#[test]
fn one_and_two_threads_give_the_same_bits() {
    let m = meshsal::mesh::generate::bumpy_sphere(5, &meshsal::mesh::generate::demo_bumps());
    let (l, mass) = (cotan_laplacian(&m), mass_voronoi(&m));
    for opts in [
        EigsOptions::default(),
        EigsOptions {
            block: 8,
            ..Default::default()
        },
        EigsOptions {
            lagged: true,
            ..Default::default()
        },
    ] {
        let run = |par| {
            EigenSolver::with_options(opts, par)
                .eigs(&l, &mass, 80, &Progress::hidden())
                .unwrap()
        };
        let (s1, s2) = (run(Par::Seq), run(Par::rayon(2)));
        assert_eq!(s1.report.method, "krylov-schur");
        assert_eq!(s1.values, s2.values, "{opts:?}");
        assert!(s1.vectors == s2.vectors, "{opts:?}");
        assert_eq!(s1.report.orth_err, s2.report.orth_err);
        assert_eq!(s1.report.max_rel_residual, s2.report.max_rel_residual);
        assert_eq!(s1.report.n_matvec, s2.report.n_matvec);
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let m = icosphere(2);
    let l = cotan_laplacian(&m);
    let mut mass = mass_voronoi(&m);
    let p = Progress::hidden();
    assert_eq!(
        eigs(&l, &mass, 0, Par::Seq, &p).unwrap_err().kind,
        ErrorKind::Usage
    );
    assert_eq!(
        eigs(&l, &mass[1..], 10, Par::Seq, &p).unwrap_err().kind,
        ErrorKind::Input
    );
    mass[5] = 0.0;
    assert_eq!(
        eigs(&l, &mass, 10, Par::Seq, &p).unwrap_err().kind,
        ErrorKind::Input
    );
    mass[5] = f64::NAN;
    assert_eq!(
        eigs(&l, &mass, 10, Par::Seq, &p).unwrap_err().kind,
        ErrorKind::Input
    );
    let one = TriMesh::new(vec![[0.0; 3]], vec![]);
    let e = eigs(&cotan_laplacian(&one), &[1.0], 3, Par::Seq, &p).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
}
