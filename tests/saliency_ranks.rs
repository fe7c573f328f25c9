//! `saliency_at_ranks` / `MeshSaliency::at_ranks` (the rank sweeps of Fig. 3): on the kept
//! features, `Auto` reproduces the pipeline's own result exactly, a fixed rank reports itself,
//! and different ranks give different saliency.

use meshsal::Progress;
use meshsal::mesh::generate::{bumpy_sphere, demo_bumps};
use meshsal::saliency::{Params, RankChoice, Subspace, saliency, saliency_at_ranks, saliency_mesh};

fn params() -> Params {
    Params {
        eigen: 40,
        threads: 2,
        keep_features: true,
        ..Params::default()
    }
}

#[test]
fn auto_rank_on_kept_features_reproduces_the_pipeline() {
    let mesh = bumpy_sphere(3, &demo_bumps());
    let p = params();
    let q = Progress::hidden();
    let s = saliency(&mesh, &p, &q).unwrap();
    let f = s.features.as_ref().unwrap();
    for (sub, want, used) in [
        (Subspace::Local, &s.local, &s.rank_local),
        (Subspace::Global, &s.global, &s.rank_global),
    ] {
        let runs = saliency_at_ranks(
            f,
            sub,
            &[RankChoice::Auto, RankChoice::Fixed(1), RankChoice::Fixed(3)],
            &p,
            &q,
        )
        .unwrap();
        assert_eq!(runs.len(), 3);
        assert_eq!(
            &runs[0].values, want,
            "{sub:?}: auto differs from the pipeline"
        );
        assert_eq!(runs[0].rank.rank, used.rank);
        assert!(runs[0].rank.auto);
        assert_eq!((runs[1].rank.rank, runs[1].rank.auto), (1, false));
        assert_eq!(runs[2].rank.rank, 3);
        assert_ne!(
            runs[1].values, runs[2].values,
            "{sub:?}: r = 1 and r = 3 agree"
        );
        assert!(runs.iter().all(|r| r.values.len() == mesh.n_vertices()));
        assert!(
            runs.iter()
                .flat_map(|r| &r.values)
                .all(|v| v.is_finite() && *v >= 0.0)
        );
    }
    // Bad ranks are errors, not panics.
    assert!(saliency_at_ranks(f, Subspace::Local, &[RankChoice::Fixed(100_000)], &p, &q).is_err());
}

#[test]
fn mesh_at_ranks_scatters_every_component_and_needs_features() {
    // Two copies of the critter, the second moved away: two components.
    let a = bumpy_sphere(3, &demo_bumps());
    let n1 = a.n_vertices();
    let mut v = a.vertices.clone();
    v.extend(a.vertices.iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
    let mut f = a.faces.clone();
    f.extend(a.faces.iter().map(|t| [t[0] + n1, t[1] + n1, t[2] + n1]));
    let mesh = meshsal::TriMesh::new(v, f);
    let q = Progress::hidden();
    let p = params();
    let ms = saliency_mesh(&mesh, &p, &q).unwrap();
    let runs = ms
        .at_ranks(
            mesh.n_vertices(),
            Subspace::Local,
            &[RankChoice::Auto],
            &p,
            &q,
        )
        .unwrap();
    assert_eq!(runs[0].0, ms.local);
    assert!(runs[0].0[..n1].iter().any(|&x| x > 0.0));
    assert!(runs[0].0[n1..].iter().any(|&x| x > 0.0));

    let without = saliency_mesh(
        &mesh,
        &Params {
            keep_features: false,
            ..p.clone()
        },
        &q,
    )
    .unwrap();
    let e = without
        .at_ranks(
            mesh.n_vertices(),
            Subspace::Global,
            &[RankChoice::Fixed(2)],
            &p,
            &q,
        )
        .unwrap_err();
    assert_eq!(e.kind, meshsal::ErrorKind::Input);
}
