//! GoDec's outputs hashed, and its time per iteration, on the real Loc and Glo subspaces of a
//! mesh (not a timed test): the check that a change of the GoDec code keeps every bit.
//!
//! ```sh
//! cargo run --release --example godec_bits -- MESH CACHE_DIR [runs] [local|global|both] [threads]
//! ```
//!
//! The first run computes the features of MESH (pipeline defaults), the scaled local and global
//! subspace matrices and their automatic ranks, and stores them in CACHE_DIR (`.npy`, ~110 MB
//! for armadillo); later runs read them back. Then, per subspace, GoDec with the pipeline's
//! parameters (stall stop on) runs `runs` times on 1 and on 2 threads. Printed per run: a hash
//! of every output bit (the factors L = left·right, the entries of S, the rmse sequence, the
//! iteration count and the stop reason), the iterations and the time per iteration; the
//! 1- and 2-thread hashes must be equal, and equal to those of the code before a change.
mod common;

use meshsal::Progress;
use meshsal::io::npy::{read_npy, read_npy_matrix, write_npy_1d, write_npy_2d};
use meshsal::io::read_clean_mesh;
use meshsal::linalg::{Mat, Par};
use meshsal::lowrank::godec::{GodecResult, godec};
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use meshsal::saliency::{Params, RankChoice, Subspace, saliency, subspace_matrix};
use meshsal::stats::median;
use std::path::Path;
use std::time::Instant;

/// FNV-1a over 64-bit words.
struct Hash(u64);

impl Hash {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f(&mut self, v: f64) {
        self.word(v.to_bits());
    }
}

fn hash(res: &GodecResult) -> u64 {
    let mut h = Hash(0xcbf2_9ce4_8422_2325);
    let l = &res.low_rank;
    for m in [&l.left, &l.right] {
        h.word(m.nrows() as u64);
        h.word(m.ncols() as u64);
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                h.f(m[(i, j)]);
            }
        }
    }
    for (i, j, v) in res.sparse.iter() {
        h.word(i as u64);
        h.word(j as u64);
        h.f(v);
    }
    for &e in &res.rmse {
        h.f(e);
    }
    h.word(res.iterations as u64);
    h.word(res.converged as u64 | (res.stalled as u64) << 1);
    h.word(res.rank_used as u64);
    h.f(res.x_norm);
    h.0
}

/// The scaled subspace matrix and its automatic rank, from the cache or computed.
fn subspaces(mesh_path: &Path, cache: &Path, params: &Params) -> Vec<(Subspace, Mat<f64>, usize)> {
    let stem = common::mesh_stem(mesh_path);
    let file = |sub: Subspace, what: &str| common::cache_file(cache, &stem, sub.name(), what);
    let subs = [Subspace::Local, Subspace::Global];
    if subs.iter().all(|&s| file(s, "x").exists()) {
        return subs
            .iter()
            .map(|&s| {
                let x = read_npy_matrix(&file(s, "x")).unwrap();
                let (_, r) = read_npy(&file(s, "rank")).unwrap();
                (s, x, r[0] as usize)
            })
            .collect();
    }
    std::fs::create_dir_all(cache).unwrap();
    let mesh = read_clean_mesh(mesh_path).unwrap().mesh;
    let p = Params {
        keep_features: true,
        rank_local: RankChoice::Fixed(1),
        rank_global: RankChoice::Fixed(1),
        ..params.clone()
    };
    let f = saliency(&mesh, &p, &Progress::hidden())
        .unwrap()
        .features
        .unwrap();
    subs.iter()
        .map(|&s| {
            let x = subspace_matrix(&f, s, params).unwrap();
            let rp = RankParams {
                seed: params.seed,
                ..params.rank.clone()
            };
            let rank = estimate_rank(x.as_ref(), &rp, Par::rayon(2)).unwrap().rank;
            let rows: Vec<f64> = (0..x.nrows())
                .flat_map(|i| (0..x.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| x[(i, j)])
                .collect();
            write_npy_2d(&file(s, "x"), x.nrows(), x.ncols(), &rows).unwrap();
            write_npy_1d(&file(s, "rank"), &[rank as f64]).unwrap();
            (s, x, rank)
        })
        .collect()
}

fn main() {
    let (mesh, cache, rest) =
        common::mesh_and_cache("godec_bits MESH CACHE_DIR [runs] [local|global|both] [threads]");
    let (mesh_path, cache) = (mesh.as_path(), cache.as_path());
    let runs: usize = rest.first().map_or(3, |s| s.parse().unwrap());
    let only = rest.get(1).cloned().filter(|o| o != "both");
    let threads: Vec<usize> = match rest.get(2) {
        Some(t) => vec![t.parse().unwrap()],
        None => vec![1, 2],
    };
    let params = Params::default();
    let n_vertices = |x: &Mat<f64>| x.ncols() / 2;
    for (sub, x, rank) in subspaces(mesh_path, cache, &params) {
        if only.as_deref().is_some_and(|o| o != sub.name()) {
            continue;
        }
        let card = params.card_factor * n_vertices(&x);
        let gp = params.godec_params(rank, card.min(x.nrows() * x.ncols()));
        for &threads in &threads {
            let par = meshsal::linalg::par_for_threads(threads);
            let mut per_it = Vec::new();
            let mut hashes = Vec::new();
            let mut iters = 0;
            let mut fallbacks = 0;
            for _ in 0..runs {
                let t = Instant::now();
                let res = godec(x.as_ref(), &gp, par).unwrap();
                per_it.push(1e3 * t.elapsed().as_secs_f64() / res.iterations as f64);
                iters = res.iterations;
                fallbacks = res.threshold_fallbacks;
                hashes.push(hash(&res));
            }
            hashes.dedup();
            println!(
                "{:6} {}x{} r {rank} card {}: {threads} thread(s): hash {:016x}{} {iters} it ({fallbacks} fallbacks), {:.2} ms/it (median of {runs}; all {:?})",
                sub.name(),
                x.nrows(),
                x.ncols(),
                gp.card,
                hashes[0],
                if hashes.len() > 1 {
                    " (RUNS DIFFER)"
                } else {
                    ""
                },
                median(&mut per_it.clone()),
                per_it
                    .iter()
                    .map(|t| (t * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
        }
    }
}
