//! Lee et al. 2005 against the independent oracle (`shared/reference/*/saliency_lee2005.npy`).

use meshsal::Progress;
use meshsal::baselines::{Lee2005Params, lee2005};
use meshsal::io::{npy::read_npy, read_mesh};
use meshsal::testdata::{reference_dir, shared_mesh, shared_or_skip};

const CASES: [(&str, &str); 3] = [
    ("max-planck", "max-planck-decimated.obj"),
    ("fertility", "fertility.off"),
    ("dinosaur", "dinosaur.obj"),
];

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The oracle's conventions: its `lee_saliency` counts the centre vertex twice in its own
/// Gaussian means (scipy's `sparse_distance_matrix` keeps the distance-0 self pairs, and the
/// oracle adds them again), hence `centre_weight: 2.0`.
fn oracle_params() -> Lee2005Params {
    Lee2005Params {
        centre_weight: 2.0,
        ..Default::default()
    }
}

/// With the oracle's own curvature (`H_cotan.npy`), the saliency matches to 1e-6.
#[test]
fn lee2005_matches_reference_with_reference_curvature() {
    if shared_or_skip("lee2005_matches_reference_with_reference_curvature").is_none() {
        return;
    }
    for (case, file) in CASES {
        let mesh = read_mesh(&shared_mesh(file).unwrap()).unwrap();
        let dir = reference_dir(case).unwrap();
        let (_, h) = read_npy(&dir.join("H_cotan.npy")).unwrap();
        let (_, want) = read_npy(&dir.join("saliency_lee2005.npy")).unwrap();
        let t = std::time::Instant::now();
        let got = lee2005(&mesh, &h, &oracle_params(), &Progress::hidden()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let err = max_abs_diff(&got.saliency, &want);
        eprintln!(
            "{case}: n = {}, max |Δ| = {err:.2e} (saliency max {:.3}), {secs:.3} s",
            mesh.n_vertices(),
            want.iter().cloned().fold(0.0, f64::max)
        );
        assert!(err <= 1e-6, "{case}: max |Δ| = {err:e}");
    }
}
