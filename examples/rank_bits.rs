//! The rank estimate (k-means + numerical rank) on the cached Loc and Glo subspaces of
//! `godec_bits` (not a timed test): `cargo run --release --example rank_bits -- MESH CACHE_DIR
//! [runs] [threads]`. CACHE_DIR must hold `godec_bits`' `.npy` files for MESH (run that first).
//! Prints per subspace a hash of the k-means output bits (centres, labels, inertia, iterations)
//! and the rank, and the median time of `estimate_rank` and of the k-means alone.
mod common;

use meshsal::io::npy::read_npy_matrix;
use meshsal::lowrank::kmeans::{KMeansParams, kmeans};
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use meshsal::saliency::Params;
use meshsal::stats::median;
use std::time::Instant;

fn main() {
    let (mesh, cache, rest) = common::mesh_and_cache("rank_bits MESH CACHE_DIR [runs] [threads]");
    let stem = common::mesh_stem(&mesh);
    let cache = cache.as_path();
    let runs: usize = rest.first().map_or(3, |s| s.parse().unwrap());
    let threads: usize = rest.get(1).map_or(2, |s| s.parse().unwrap());
    let par = meshsal::linalg::par_for_threads(threads);
    let params = Params::default();
    for sub in ["local", "global"] {
        let x = read_npy_matrix(&common::cache_file(cache, &stem, sub, "x")).unwrap();
        let rp = RankParams {
            seed: params.seed,
            ..params.rank.clone()
        };
        let kp = KMeansParams {
            k: rp.n_clusters.clamp(1, x.ncols()),
            restarts: rp.restarts,
            max_iter: rp.max_iter,
            tol: rp.tol,
            seed: rp.seed,
            sample: rp.kmeans_sample,
            exhaustive: false,
        };
        let (mut te, mut tk) = (vec![], vec![]);
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut rank = 0;
        let mut its = 0;
        for _ in 0..runs {
            let t = Instant::now();
            rank = estimate_rank(x.as_ref(), &rp, par).unwrap().rank;
            te.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let km = kmeans(x.as_ref(), &kp, par).unwrap();
            tk.push(t.elapsed().as_secs_f64());
            its = km.iterations;
            h = 0xcbf2_9ce4_8422_2325u64;
            let mut word = |w: u64| {
                for b in w.to_le_bytes() {
                    h ^= b as u64;
                    h = h.wrapping_mul(0x100_0000_01b3);
                }
            };
            for j in 0..km.centers.ncols() {
                for i in 0..km.centers.nrows() {
                    word(km.centers[(i, j)].to_bits());
                }
            }
            for &l in &km.labels {
                word(l as u64);
            }
            word(km.inertia.to_bits());
            word(km.iterations as u64);
            word(km.best_restart as u64);
        }
        println!(
            "{sub:6} {}x{}: {threads} thread(s): kmeans hash {h:016x}, rank {rank}, {its} Lloyd it; estimate_rank {:.3} s, kmeans {:.3} s (medians of {runs})",
            x.nrows(),
            x.ncols(),
            median(&mut te),
            median(&mut tk)
        );
    }
}
