//! The streamed two-level descriptor on synthetic inputs (no spectrum needed): it equals the
//! plain per-source reference path, the prune changes nothing (bit for bit), the thread count
//! changes nothing (bit for bit), subsets equal the full run, and the feature matrix, subspaces
//! and scalings have the documented layout.

use meshsal::biharmonic::Embedding;
use meshsal::descriptor::{
    Features, Scaling, StreamOptions, TwoLevel, feature_matrix, feature_rows, features,
    features_exact_dmax, features_for, global_rows, local_rows, subspaces,
};
use meshsal::linalg::Par;
use meshsal::mesh::generate::{Bump, bumpy_sphere, icosphere};
use meshsal::shape_context::{ShapeContextParams, source_contours};
use meshsal::{ErrorKind, Progress, TriMesh};

/// A smooth stand-in for the biharmonic embedding of a sphere-like mesh: leading coordinates
/// the positions, then decaying smooth functions of them (like higher eigenfunctions / λ).
fn smooth_embedding(mesh: &TriMesh) -> Embedding {
    let dim = 14;
    let mut rows = Vec::with_capacity(mesh.n_vertices() * dim);
    for p in &mesh.vertices {
        let [x, y, z] = *p;
        rows.extend_from_slice(&[
            x,
            y,
            0.8 * z,
            0.3 * (x * x - y * y),
            0.25 * x * y,
            0.2 * y * z,
            0.15 * (3.0 * x).sin(),
            0.12 * (2.0 * y + z).cos(),
            0.1 * x * y * z,
            0.08 * (5.0 * z).sin(),
            0.05 * (4.0 * x - y).cos(),
            0.04 * (x * 7.0).sin() * y,
            0.02 * (z * 9.0).cos(),
            0.01 * (x + y + z).sin(),
        ]);
    }
    Embedding::from_rows(mesh.n_vertices(), dim, rows)
}

/// A low model that differs from the mesh (a smoothed, shrunk copy) and curvatures.
fn low_model(mesh: &TriMesh) -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let low = mesh
        .vertices
        .iter()
        .map(|p| [0.9 * p[0], 0.95 * p[1], 0.9 * p[2] + 0.05 * p[0] * p[1]])
        .collect();
    let hh = mesh.vertices.iter().map(|p| 1.0 + 0.3 * p[0]).collect();
    let hl = mesh.vertices.iter().map(|p| 1.1 - 0.2 * p[2]).collect();
    (low, hh, hl)
}

/// A mesh with its synthetic embedding, low model and curvatures.
struct Case {
    mesh: TriMesh,
    emb: Embedding,
    low: Vec<[f64; 3]>,
    hh: Vec<f64>,
    hl: Vec<f64>,
    dmax: f64,
}

impl Case {
    fn new(mesh: TriMesh) -> Case {
        let emb = smooth_embedding(&mesh);
        let (low, hh, hl) = low_model(&mesh);
        let dmax = emb.dmax(Par::Seq);
        Case {
            mesh,
            emb,
            low,
            hh,
            hl,
            dmax,
        }
    }
    fn lv(&self) -> TwoLevel<'_> {
        TwoLevel {
            mesh: &self.mesh,
            low: &self.low,
            curvature_high: &self.hh,
            curvature_low: &self.hl,
        }
    }
    fn run(&self, opts: &StreamOptions) -> Features {
        features(
            &self.lv(),
            &self.emb,
            self.dmax,
            &ShapeContextParams::default(),
            opts,
            &Progress::hidden(),
        )
        .unwrap()
    }
}

fn bits(f: &Features) -> Vec<u64> {
    let mut v = Vec::new();
    for m in [&f.high, &f.low] {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                v.push(m[(i, j)].to_bits());
            }
        }
    }
    v
}

fn bumpy() -> TriMesh {
    bumpy_sphere(
        4,
        &[
            Bump {
                center: [1.0, 0.0, 0.0],
                height: 0.3,
                width: 0.25,
            },
            Bump {
                center: [0.0, 0.0, -1.0],
                height: 0.2,
                width: 0.4,
            },
        ],
    )
}

#[test]
fn stream_matches_the_reference_path() {
    let c = Case::new(bumpy());
    let (mesh, low) = (&c.mesh, &c.low);
    let params = ShapeContextParams::default();
    let f = c.run(&StreamOptions::default());
    assert_eq!((f.high.nrows(), f.high.ncols()), (mesh.n_vertices(), 161));
    let levels = params.level_values(c.dmax);
    let rh = mesh.extent_radius();
    let rl = TriMesh::new(low.clone(), mesh.faces.clone()).extent_radius();
    assert_eq!((f.radius_high, f.radius_low), (rh, rl));
    let (mut worst, mut off) = (0.0f64, 0usize);
    let sources: Vec<usize> = (0..mesh.n_vertices()).step_by(37).collect();
    for &s in &sources {
        let d = c.emb.distance_from(s);
        let (ch, cl) = source_contours(&mesh.faces, &d, &mesh.vertices, low, rh, rl, &levels, 15);
        assert_eq!(f.high[(s, 0)], c.hh[s] * rh);
        assert_eq!(f.low[(s, 0)], c.hl[s] * rl);
        for k in 0..160 {
            for (a, b) in [(f.high[(s, k + 1)], ch[k]), (f.low[(s, k + 1)], cl[k])] {
                let e = (a - b).abs();
                if e > 1e-9 {
                    off += 1;
                } else {
                    worst = worst.max(e);
                }
            }
        }
        // every level of a source is non-empty here (ecc ≥ Dmax/2 > Dmax/4)
        for j in 0..10 {
            assert!(f.high[(s, 1 + 16 * j)] > 0.0, "source {s} level {j}");
            let hs: f64 = (0..15).map(|b| f.high[(s, 2 + 16 * j + b)]).sum();
            assert!((hs - 1.0).abs() < 1e-12);
        }
    }
    // GEMM vs direct differences move d by ~1e-15·Dmax: only a vertex lying on a level
    // within that could flip an entry
    assert!(worst < 1e-10, "worst {worst}");
    assert!(off <= 4, "{off} entries differ by more than 1e-9");
}

#[test]
fn prune_and_threads_change_nothing() {
    let c = Case::new(icosphere(4)); // 2,562 vertices: 41 tiles of 64
    let run = |prune: bool, threads: usize| {
        c.run(&StreamOptions {
            prune,
            threads,
            tile: 64,
            ..Default::default()
        })
    };
    let base = run(true, 1);
    let unpruned = run(false, 1);
    let two = run(true, 2);
    assert!(
        base.stats.fraction_skipped() > 0.4,
        "skipped {}",
        base.stats.fraction_skipped()
    );
    // the 32-vertex target groups skip distances inside the tiles that pass the tile bound
    eprintln!(
        "skipped: distances {:.4}, tiles {:.4}",
        base.stats.fraction_skipped(),
        base.stats.fraction_tiles_skipped()
    );
    assert!(base.stats.fraction_skipped() > base.stats.fraction_tiles_skipped() + 0.01);
    assert!(base.stats.target_pairs_computed < base.stats.target_pairs);
    assert_eq!(unpruned.stats.fraction_skipped(), 0.0);
    assert_eq!(unpruned.stats.fraction_tiles_skipped(), 0.0);
    assert!(unpruned.stats.gemm_flop > 1.5 * base.stats.gemm_flop);
    assert_eq!(base.stats.segments, unpruned.stats.segments);
    assert!(bits(&base) == bits(&unpruned), "prune changed the features");
    assert!(bits(&base) == bits(&two), "threads changed the features");

    // a subset of sources gives the same rows (different GEMM shapes: ≤ 1e-12)
    let sub: Vec<usize> = vec![2_500, 3, 1_500, 4, 777];
    let opts = StreamOptions {
        tile: 64,
        ..Default::default()
    };
    let params = ShapeContextParams::default();
    let fs = features_for(
        &c.lv(),
        &c.emb,
        c.dmax,
        &sub,
        &params,
        &opts,
        &Progress::hidden(),
    )
    .unwrap();
    assert_eq!(fs.vertices, sub);
    for (r, &s) in sub.iter().enumerate() {
        for k in 0..161 {
            assert!((fs.high[(r, k)] - base.high[(s, k)]).abs() <= 1e-12);
            assert!((fs.low[(r, k)] - base.low[(s, k)]).abs() <= 1e-12);
        }
    }
}

#[test]
fn dmax_found_by_the_stream_changes_nothing() {
    // the exact Dmax computed beside the preparation, on 1 and 2 threads, prune on and off:
    // the same Dmax and features as Dmax computed first and passed in
    let c = Case::new(bumpy());
    let base = c.run(&StreamOptions::default());
    for (prune, threads) in [(true, 1), (true, 2), (false, 2)] {
        let opts = StreamOptions {
            prune,
            threads,
            ..Default::default()
        };
        let params = ShapeContextParams::default();
        let f = features_exact_dmax(&c.lv(), &c.emb, &params, &opts, &Progress::hidden()).unwrap();
        assert_eq!(
            f.dmax.to_bits(),
            c.dmax.to_bits(),
            "prune {prune} threads {threads}"
        );
        assert!(bits(&f) == bits(&base), "prune {prune} threads {threads}");
        assert!(f.stats.prepare_seconds > 0.0);
    }
}

#[test]
fn vertex_permutation_permutes_the_features() {
    let c = Case::new(bumpy());
    let n = c.mesh.n_vertices();
    let base = c.run(&StreamOptions::default());
    // new vertex k = old vertex p[k]
    let p: Vec<usize> = (0..n).map(|k| (k * 7919 + 13) % n).collect();
    let mut q = vec![0; n];
    for (k, &o) in p.iter().enumerate() {
        q[o] = k;
    }
    let pm = TriMesh::new(
        p.iter().map(|&o| c.mesh.vertices[o]).collect(),
        c.mesh.faces.iter().map(|f| f.map(|v| q[v])).collect(),
    );
    let mut pc = Case::new(pm);
    pc.low = p.iter().map(|&o| c.low[o]).collect();
    pc.hh = p.iter().map(|&o| c.hh[o]).collect();
    pc.hl = p.iter().map(|&o| c.hl[o]).collect();
    assert!((pc.dmax - c.dmax).abs() <= 1e-14 * c.dmax);
    let perm = pc.run(&StreamOptions::default());
    let mut off = 0;
    for (k, &o) in p.iter().enumerate() {
        for j in 0..161 {
            if (perm.high[(k, j)] - base.high[(o, j)]).abs() > 1e-9
                || (perm.low[(k, j)] - base.low[(o, j)]).abs() > 1e-9
            {
                off += 1;
            }
        }
    }
    assert!(off <= 8, "{off} entries moved");
}

#[test]
fn feature_matrix_layout_subspaces_and_scaling() {
    let c = Case::new(icosphere(2));
    let params = ShapeContextParams::default();
    let f = c.run(&StreamOptions::default());
    let n = c.mesh.n_vertices();
    let x = feature_matrix(&f);
    assert_eq!((x.nrows(), x.ncols()), (161, 2 * n));
    for i in 0..n {
        for r in 0..161 {
            assert_eq!(x[(r, 2 * i)], f.high[(i, r)]);
            assert_eq!(x[(r, 2 * i + 1)], f.low[(i, r)]);
        }
    }
    assert_eq!(local_rows(&params, 5), 0..81);
    assert_eq!(global_rows(&params, 5), 81..161);
    let (l, g) = subspaces(x.as_ref(), &params);
    assert_eq!((l.nrows(), g.nrows(), l.ncols()), (81, 80, 2 * n));
    assert_eq!(l[(0, 3)], x[(0, 3)]);
    assert_eq!(g[(0, 3)], x[(81, 3)]);
    assert_eq!(feature_rows(&f, local_rows(&params, 5)), l);
    assert_eq!(feature_rows(&f, global_rows(&params, 5)), g);
    assert_eq!(feature_rows(&f, 7..8), x.subrows(7, 1).to_owned());

    let mut none = x.clone();
    Scaling::None.apply(none.as_mut());
    assert_eq!(none, x);
    let mut s = x.clone();
    Scaling::RowStd.apply(s.as_mut());
    let std = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let mut zero_rows = 0;
    for r in 0..161 {
        for par in 0..2 {
            let orig: Vec<f64> = (par..2 * n).step_by(2).map(|k| x[(r, k)]).collect();
            let new: Vec<f64> = (par..2 * n).step_by(2).map(|k| s[(r, k)]).collect();
            if std(&orig) == 0.0 {
                assert_eq!(orig, new, "zero-deviation rows are left as they are");
                zero_rows += 1;
            } else {
                assert!((std(&new) - 1.0).abs() < 1e-12, "row {r}");
                // Bit for bit the row-by-row definition: each entry over its row's deviation.
                let sd = std(&orig);
                assert!(
                    orig.iter()
                        .zip(&new)
                        .all(|(a, b)| (a / sd).to_bits() == b.to_bits())
                );
            }
        }
    }
    assert!(zero_rows > 0, "histograms have all-zero bins on a sphere");
    let mut j = x.clone();
    Scaling::RowStdJoint.apply(j.as_mut());
    let row: Vec<f64> = (0..2 * n).map(|k| j[(1, k)]).collect();
    assert!((std(&row) - 1.0).abs() < 1e-12);
    for r in 0..161 {
        let orig: Vec<f64> = (0..2 * n).map(|k| x[(r, k)]).collect();
        let sd = std(&orig);
        for (k, &a) in orig.iter().enumerate() {
            let want = if sd > 0.0 { a / sd } else { a };
            assert_eq!(want.to_bits(), j[(r, k)].to_bits(), "row {r}, column {k}");
        }
    }
    for v in Scaling::ALL {
        assert_eq!(v.name().parse::<Scaling>().unwrap(), v);
    }
    assert_eq!(
        "bogus".parse::<Scaling>().unwrap_err().kind,
        ErrorKind::Usage
    );
}

#[test]
fn bad_inputs_are_errors() {
    let c = Case::new(icosphere(1));
    let params = ShapeContextParams::default();
    let opts = StreamOptions::default();
    let pr = Progress::hidden();
    let short = TwoLevel {
        curvature_high: &c.hh[1..],
        ..c.lv()
    };
    let e = features(&short, &c.emb, 1.0, &params, &opts, &pr).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
    let lv = c.lv();
    let nan = features(&lv, &c.emb, f64::NAN, &params, &opts, &pr).unwrap_err();
    assert_eq!(nan.kind, ErrorKind::Numerical);
    let oob = features_for(&lv, &c.emb, 1.0, &[1000], &params, &opts, &pr).unwrap_err();
    assert_eq!(oob.kind, ErrorKind::Input);
    let mut bad = c.mesh.clone();
    bad.faces[0][1] = 999;
    let badf = TwoLevel { mesh: &bad, ..lv };
    let e = features(&badf, &c.emb, 1.0, &params, &opts, &pr).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Input);
    let zero = ShapeContextParams { bins: 0, ..params };
    assert!(features(&lv, &c.emb, 1.0, &zero, &opts, &pr).is_err());
    // Dmax 0: every level is 0, nothing is inside, every contour empty
    let f = features(&lv, &c.emb, 0.0, &params, &opts, &pr).unwrap();
    for i in 0..c.mesh.n_vertices() {
        assert!((1..161).all(|k| f.high[(i, k)] == 0.0 && f.low[(i, k)] == 0.0));
    }
}
