//! The Princeton benchmark metrics against the benchmark's own evaluator (`segEval`) on every
//! human-vs-human (`h0`) and trivial (`triv`) pair of the shared subset
//! (`shared/reference/psb/segeval.json`, README there).

use meshsal::TriMesh;
use meshsal::segmentation::eval::{EvalMesh, SegMetrics, rand_index_as_printed};
use meshsal::segmentation::{benchmark_k, open_benchmark, psb, read_seg};
use meshsal::testdata::shared_or_skip;

fn close(ours: f64, theirs: f64) -> bool {
    // segEval prints ~6 significant digits; values that are 0 up to rounding (e.g. -4e-15)
    // need an absolute floor.
    (ours - theirs).abs() <= 1e-4 * theirs.abs() + 1e-9
}

#[test]
fn identical_segmentations_score_zero() {
    // Two triangles of a square, and a tetrahedron-ish closed mesh.
    let mesh = TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
    );
    let em = EvalMesh::new(&mesh).unwrap();
    for labels in [vec![0, 0, 1, 1], vec![3, 1, 2, 0], vec![7, 7, 7, 2]] {
        let s = em.prepare(&labels).unwrap();
        let m = em.compare(&s, &s);
        assert_eq!(m.cut_discrepancy, Some(0.0));
        assert_eq!(
            [
                m.hamming,
                m.hamming_rm,
                m.hamming_rf,
                m.rand_index,
                m.gce,
                m.lce,
                m.gce_area,
                m.lce_area
            ],
            [0.0; 8]
        );
    }
}

#[test]
fn segeval_reference_reproduced() {
    let Some(shared) = shared_or_skip("segeval_reference_reproduced") else {
        return;
    };
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(shared.join("reference/psb/segeval.json")).unwrap(),
    )
    .unwrap();
    let models = open_benchmark(&shared.join("data/psb-seg-subset")).unwrap();
    assert_eq!(models.len(), 19);
    let expected_k = [
        ("1", 15),
        ("21", 2),
        ("41", 4),
        ("61", 6),
        ("81", 11),
        ("101", 8),
        ("121", 9),
        ("141", 5),
        ("161", 8),
        ("181", 7),
        ("201", 5),
        ("221", 6),
        ("241", 5),
        ("281", 18),
        ("301", 8),
        ("321", 2),
        ("341", 5),
        ("361", 11),
        ("381", 15),
    ];
    let (mut checked, mut failed, mut worst) = (0usize, Vec::new(), 0.0f64);
    for model in &models {
        let mesh = meshsal::io::read_mesh(&model.mesh).unwrap();
        let em = EvalMesh::new(&mesh).unwrap();
        let nf = mesh.n_faces();
        let humans: Vec<Vec<usize>> = model
            .humans
            .iter()
            .map(|p| read_seg(p, Some(nf)).unwrap())
            .collect();
        let counts: Vec<usize> = humans.iter().map(|h| psb::segment_count(h)).collect();
        let k = expected_k.iter().find(|(id, _)| *id == model.id).unwrap().1;
        assert_eq!(benchmark_k(&counts), Some(k), "K of model {}", model.id);
        let prepared: Vec<_> = humans.iter().map(|h| em.prepare(h).unwrap()).collect();
        let triv = em.prepare(&vec![0; nf]).unwrap();
        let cases = &json[model.id.as_str()];
        for (case, cand) in [("h0", &prepared[0]), ("triv", &triv)] {
            let refs = cases[case].as_object().unwrap();
            for (rk, want) in refs {
                let idx: usize = rk.rsplit('_').next().unwrap().parse().unwrap();
                let got: SegMetrics = em.compare(cand, &prepared[idx]);
                let ri_printed = rand_index_as_printed(got.rand_index, nf);
                let pairs = [
                    ("gce", got.gce),
                    ("lce", got.lce),
                    ("gce_area", got.gce_area),
                    ("lce_area", got.lce_area),
                    ("hamming", got.hamming),
                    ("hamming_rm", got.hamming_rm),
                    ("hamming_rf", got.hamming_rf),
                    ("one_minus_ri_as_printed", ri_printed),
                ];
                for (key, ours) in pairs {
                    let theirs = want[key].as_f64().unwrap();
                    checked += 1;
                    if theirs.abs() > 1e-6 {
                        worst = worst.max((ours - theirs).abs() / theirs.abs());
                    }
                    if !close(ours, theirs) {
                        failed.push(format!(
                            "{} {case} {rk} {key}: ours {ours} theirs {theirs}",
                            model.id
                        ));
                    }
                }
                checked += 1;
                match (got.cut_discrepancy, want["cut_discrepancy"].as_f64()) {
                    (None, None) => {}
                    (Some(o), Some(t)) => {
                        worst = worst.max((o - t).abs() / t.abs());
                        if !close(o, t) {
                            failed
                                .push(format!("{} {case} {rk} cd: ours {o} theirs {t}", model.id));
                        }
                    }
                    (o, t) => failed.push(format!(
                        "{} {case} {rk} cd: ours {o:?} theirs {t:?}",
                        model.id
                    )),
                }
            }
        }
    }
    eprintln!(
        "segEval reference: {checked} values checked, {} outside 1e-4 relative, worst relative difference {worst:.2e} (values above 1e-6)",
        failed.len()
    );
    assert!(
        failed.is_empty(),
        "{} mismatches:\n{}",
        failed.len(),
        failed.join("\n")
    );
    assert!(checked > 4000);
}
