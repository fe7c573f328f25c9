//! Loc and Glo one after the other against side by side (not a timed test), on the cached
//! subspace matrices of `godec_bits`: `cargo run --release --example loc_glo_join -- MESH
//! CACHE_DIR [pairs]` (run `godec_bits` on MESH first to fill CACHE_DIR).
//!
//! Each pair times, in one process and back to back, the two decompositions of the pipeline
//! (rank estimate, GoDec, Eq. 7/8 of each subspace on two threads) one after the other, then
//! side by side (`rayon::join`, as `saliency::saliency` runs them); both must give the same
//! bits. Prints each pair, the medians and how many pairs the side-by-side run won.
mod common;

use meshsal::io::npy::read_npy_matrix;
use meshsal::linalg::{Mat, Par};
use meshsal::lowrank::godec::godec;
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use meshsal::lowrank::saliency_from_sparse;
use meshsal::saliency::Params;
use meshsal::stats::median;
use std::time::Instant;

/// Rank estimate, GoDec and the saliency of one subspace matrix.
fn decompose(x: &Mat<f64>, params: &Params, par: Par) -> Vec<f64> {
    let rp = RankParams {
        seed: params.seed,
        ..params.rank.clone()
    };
    let r = estimate_rank(x.as_ref(), &rp, par).unwrap().rank;
    let card = params.card_factor * x.ncols() / 2;
    let gp = params.godec_params(r, card.min(x.nrows() * x.ncols()));
    let res = godec(x.as_ref(), &gp, par).unwrap();
    saliency_from_sparse(&res.sparse).unwrap()
}

fn main() {
    let (mesh, cache, rest) = common::mesh_and_cache("loc_glo_join MESH CACHE_DIR [pairs]");
    let stem = common::mesh_stem(&mesh);
    let cache = cache.as_path();
    let pairs: usize = rest.first().map_or(5, |s| s.parse().unwrap());
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build_global()
        .unwrap();
    let params = Params::default();
    let par = Par::rayon(2);
    let load = |sub: &str| read_npy_matrix(&common::cache_file(cache, &stem, sub, "x")).unwrap();
    let (xl, xg) = (load("local"), load("global"));
    let bits =
        |a: &[f64], b: &[f64]| -> Vec<u64> { a.iter().chain(b).map(|v| v.to_bits()).collect() };
    let (mut ts, mut tj) = (Vec::new(), Vec::new());
    let mut wins = 0;
    for _ in 0..pairs {
        let t = Instant::now();
        let (a, b) = (decompose(&xl, &params, par), decompose(&xg, &params, par));
        let seq = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (c, d) = rayon::join(
            || decompose(&xl, &params, par),
            || decompose(&xg, &params, par),
        );
        let join = t.elapsed().as_secs_f64();
        assert!(
            bits(&a, &b) == bits(&c, &d),
            "side by side changed the bits"
        );
        wins += usize::from(join < seq);
        println!("one after the other {seq:.3} s, side by side {join:.3} s");
        ts.push(seq);
        tj.push(join);
    }
    println!(
        "{stem}: one after the other {:.3} s, side by side {:.3} s (medians of {pairs}); side by side faster in {wins}/{pairs} pairs",
        median(&mut ts),
        median(&mut tj)
    );
}
