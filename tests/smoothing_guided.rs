//! Saliency-guided vs plain least-squares Laplacian smoothing on a noisy fandisk (issue 7):
//! Gaussian noise along the normals, σ = 0.2 × mean edge length, seed 7 (as
//! `examples/smoothing_eval.rs`), the local saliency of the noisy copy by the pipeline, both
//! smoothed at the default strength. The guided result must be closer to the clean mesh in RMS
//! vertex distance and in mean face-normal angle.

use meshsal::io::read_clean_mesh;
use meshsal::linalg::Par;
use meshsal::operators::vertex_normals;
use meshsal::saliency::{Params, saliency_mesh};
use meshsal::smoothing::{
    DEFAULT_ALPHA, DEFAULT_STRENGTH, add_normal_noise, laplacian_smooth, saliency_weights,
    shape_error,
};
use meshsal::testdata::shared_or_skip;
use meshsal::{Progress, TriMesh};

#[test]
fn guided_smoothing_beats_plain_on_noisy_fandisk() {
    let Some(shared) = shared_or_skip("guided_smoothing_beats_plain_on_noisy_fandisk") else {
        return;
    };
    let clean = read_clean_mesh(&shared.join("data/meshes/fandisk.obj"))
        .unwrap()
        .mesh;
    let noisy = TriMesh::new(
        add_normal_noise(&clean, &vertex_normals(&clean), 0.2, 7),
        clean.faces.clone(),
    );
    let e0 = shape_error(&clean, &noisy.vertices);
    assert!((e0.rms_edges - 0.2).abs() < 0.01, "noise {e0:?}");
    let sal = saliency_mesh(&noisy, &Params::default(), &Progress::hidden()).unwrap();
    let n = noisy.n_vertices();
    let plain = laplacian_smooth(&noisy, &vec![1.0; n], DEFAULT_STRENGTH, Par::Seq).unwrap();
    let c = saliency_weights(&sal.local, DEFAULT_ALPHA).unwrap();
    let guided = laplacian_smooth(&noisy, &c, DEFAULT_STRENGTH, Par::Seq).unwrap();
    let (ep, eg) = (shape_error(&clean, &plain), shape_error(&clean, &guided));
    eprintln!("noisy {e0:?}\nplain {ep:?}\nguided {eg:?}");
    // both smooth (less error than the noisy input) …
    assert!(ep.rms_edges < e0.rms_edges && ep.normal_deg < e0.normal_deg);
    // … and the guided one is closer to the clean mesh on both measures
    assert!(
        eg.rms_edges < 0.95 * ep.rms_edges,
        "RMS guided {} vs plain {}",
        eg.rms_edges,
        ep.rms_edges
    );
    assert!(
        eg.normal_deg < 0.9 * ep.normal_deg,
        "normals guided {} vs plain {}",
        eg.normal_deg,
        ep.normal_deg
    );
    // the salient vertices moved less than under plain smoothing (they are the held ones)
    let moved =
        |v: &[[f64; 3]], i: usize| meshsal::mesh::norm(meshsal::mesh::sub(v[i], noisy.vertices[i]));
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| sal.local[b].total_cmp(&sal.local[a]));
    let top = &order[..n / 20];
    let (mp, mg): (f64, f64) = top.iter().fold((0.0, 0.0), |(p, g), &i| {
        (p + moved(&plain, i), g + moved(&guided, i))
    });
    assert!(
        mg < mp,
        "top-5% salient vertices moved {mg} guided vs {mp} plain"
    );
}
