//! Where the Loc and Glo stages spend their time on a real mesh (not a timed test):
//! `cargo run --release --example loc_glo_profile -- MESH [runs]`.
//! Computes the features once, then times, per subspace: scaling, the rank estimate (k-means
//! part and numerical-rank part), GoDec at the estimated rank, with one and two threads.
use meshsal::Progress;
use meshsal::io::read_clean_mesh;
use meshsal::linalg::Par;
use meshsal::lowrank::godec::{GodecParams, godec};
use meshsal::lowrank::rank::{RankParams, estimate_rank, numerical_rank};
use meshsal::saliency::{Params, RankChoice, Subspace, saliency, subspace_matrix};
use meshsal::stats::median;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mesh = read_clean_mesh(std::path::Path::new(&args[1]))
        .unwrap()
        .mesh;
    let runs: usize = args.get(2).map_or(3, |s| s.parse().unwrap());
    let params = Params {
        threads: 2,
        keep_features: true,
        rank_local: RankChoice::Fixed(1),
        rank_global: RankChoice::Fixed(1),
        ..Params::default()
    };
    let f = saliency(&mesh, &params, &Progress::hidden())
        .unwrap()
        .features
        .unwrap();
    let n = mesh.n_vertices();
    for sub in [Subspace::Local, Subspace::Global] {
        let name = sub.name();
        let xs = subspace_matrix(&f, sub, &params).unwrap();
        for par in [Par::Seq, Par::rayon(2)] {
            let rp = RankParams {
                seed: params.seed,
                ..params.rank.clone()
            };
            let (mut te, mut tn, mut tg) = (vec![], vec![], vec![]);
            let mut rank = 0;
            let mut iters = 0;
            let mut kit = 0;
            for _ in 0..runs {
                let t = Instant::now();
                let rep = estimate_rank(xs.as_ref(), &rp, par).unwrap();
                te.push(t.elapsed().as_secs_f64());
                rank = rep.rank;
                kit = rep.kmeans_iterations;
                let t = Instant::now();
                numerical_rank(xs.as_ref(), rp.rank_rtol, par).unwrap();
                tn.push(t.elapsed().as_secs_f64());
                let gp = GodecParams {
                    seed: params.seed,
                    ..GodecParams::new(rank, params.card_factor * n)
                };
                let t = Instant::now();
                let res = godec(xs.as_ref(), &gp, par).unwrap();
                tg.push(t.elapsed().as_secs_f64());
                iters = res.iterations;
            }
            println!(
                "{name:6} {par:?}: {}x{} rank {rank}: estimate_rank {:.3} s ({kit} Lloyd iterations; of which numerical_rank {:.3} s), godec {:.3} s ({iters} it, {:.2} ms/it)",
                xs.nrows(),
                xs.ncols(),
                median(&mut te),
                median(&mut tn),
                median(&mut tg),
                1e3 * median(&mut tg) / iters as f64
            );
        }
    }
}
