//! Rank-estimate stability study: `cargo run --release --example rank_study -- [MESH|demo] [seeds]`.
//! Prints the raw Eq. 9 count per k-means seed for the mesh, a rotated+scaled copy and a
//! vertex-permuted copy, local and global subspaces (`VARIANTS=orig,rot,perm`). With `DIFF=1`
//! it instead compares the features and the k-means runs of the mesh and its rotated copy.
use meshsal::Progress;
use meshsal::descriptor::{feature_matrix, local_rows};
use meshsal::io::read_clean_mesh;
use meshsal::linalg::Par;
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use meshsal::mesh::generate::{demo, permute_vertices, similarity};
use meshsal::saliency::{Params, RankChoice, Subspace, saliency, subspace_matrix};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mesh = match args.get(1).map(|s| s.as_str()) {
        None | Some("demo") => demo(),
        Some(p) => read_clean_mesh(std::path::Path::new(p)).unwrap().mesh,
    };
    let seeds: u64 = args.get(2).map_or(8, |s| s.parse().unwrap());
    let variants = std::env::var("VARIANTS").unwrap_or("orig,rot,perm".into());
    let params = Params {
        threads: 2,
        keep_features: true,
        rank_local: RankChoice::Fixed(1),
        rank_global: RankChoice::Fixed(1),
        ..Params::default()
    };
    if std::env::var("DIFF").is_ok() {
        let a = saliency(&mesh, &params, &Progress::hidden())
            .unwrap()
            .features
            .unwrap();
        let b = saliency(
            &similarity(&mesh, 37.5, [4.0, -120.0, 9.5]),
            &params,
            &Progress::hidden(),
        )
        .unwrap()
        .features
        .unwrap();
        let (xa, xb) = (feature_matrix(&a), feature_matrix(&b));
        let (mut big, mut maxd, mut cols) = (0usize, 0.0f64, std::collections::BTreeSet::new());
        for j in 0..xa.ncols() {
            for i in 0..xa.nrows() {
                let d = (xa[(i, j)] - xb[(i, j)]).abs();
                maxd = maxd.max(d);
                if d > 1e-6 {
                    big += 1;
                    cols.insert(j);
                }
            }
        }
        use meshsal::lowrank::kmeans::{KMeansParams, kmeans};
        let rows = local_rows(&params.shape_context, params.local_contours);
        let mut la = xa.subrows(rows.start, rows.len()).to_owned();
        let mut lb = xb.subrows(rows.start, rows.len()).to_owned();
        params.scaling.apply(la.as_mut());
        params.scaling.apply(lb.as_mut());
        for seed in 0..4u64 {
            let kp = KMeansParams {
                seed,
                sample: Some(4096),
                ..KMeansParams::new(50)
            };
            let ra = kmeans(la.as_ref(), &kp, Par::rayon(2)).unwrap();
            let rb = kmeans(lb.as_ref(), &kp, Par::rayon(2)).unwrap();
            let same = ra
                .labels
                .iter()
                .zip(&rb.labels)
                .filter(|(a, b)| a == b)
                .count();
            println!(
                "seed {seed}: inertia {:.10e} vs {:.10e}, best {} vs {}, iters {} vs {}, same labels {same}/{}",
                ra.inertia,
                rb.inertia,
                ra.best_restart,
                rb.best_restart,
                ra.iterations,
                rb.iterations,
                ra.labels.len()
            );
        }
        println!(
            "rotated features: max |diff| {maxd:.3e}, entries > 1e-6: {big} of {} in {} columns",
            xa.nrows() * xa.ncols(),
            cols.len()
        );
        return;
    }
    for name in variants.split(',') {
        let m = match name {
            "rot" => similarity(&mesh, 37.5, [4.0, -120.0, 9.5]),
            "perm" => {
                let n = mesh.n_vertices();
                let perm: Vec<usize> = (0..n).map(|j| (j * 7919 + 13) % n).collect();
                permute_vertices(&mesh, &perm).0
            }
            _ => mesh.clone(),
        };
        let s = saliency(&m, &params, &Progress::hidden()).unwrap();
        let f = s.features.unwrap();
        for subspace in [Subspace::Local, Subspace::Global] {
            let sub = subspace.name();
            let xs = subspace_matrix(&f, subspace, &params).unwrap();
            let mut counts = vec![];
            let t = std::time::Instant::now();
            for seed in 0..seeds {
                let rp = RankParams {
                    seed,
                    ..RankParams::default()
                };
                let r = estimate_rank(xs.as_ref(), &rp, Par::rayon(2)).unwrap();
                counts.push(r.raw);
            }
            println!(
                "{name:5} {sub:6} raw per seed {counts:?}  ({:.2} s/seed)",
                t.elapsed().as_secs_f64() / seeds as f64
            );
        }
    }
}
