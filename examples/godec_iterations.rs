//! How many GoDec iterations the saliency needs (evidence for `--godec-iter-max`):
//! `cargo run --release --example godec_iterations -- [MESH…]` (default: dinosaur.obj).
//!
//! `GoDec.m` draws a fresh Gaussian test matrix every iteration and its absolute error bound
//! (1e-3) is never reached on real features, so it always runs its cap of 101 iterations. The
//! reference is the saliency (Eq. 7 / Eq. 8) of a 101-iteration run with seed 0, at the
//! automatic rank. For seeds 1–3 this prints the mean Pearson correlation and top-10% overlap
//! with the reference of (a) 101-iteration runs — the yardstick: how much the result moves with
//! nothing but the random test matrices — and (b) runs ended by the stall stop (`WINDOW=w`,
//! default 10), with the iterations they took. If (b) matches (a), the iterations after the
//! stall only resample the same stationary state. `SCALING=none|row-std-joint` and
//! `RANK_LOCAL=r`, `RANK_GLOBAL=r` study other settings than the defaults; `SUBDIV=1` runs on the
//! Loop subdivision of each mesh.
use meshsal::Progress;
use meshsal::io::read_clean_mesh;
use meshsal::linalg::Par;
use meshsal::lowrank::godec::{GodecParams, godec};
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use meshsal::lowrank::saliency_from_sparse;
use meshsal::saliency::{
    Params, RankChoice, Subspace, pearson, saliency, subspace_matrix, top_overlap,
};
use meshsal::testdata::shared_mesh;

fn main() {
    let mut names: Vec<String> = std::env::args().skip(1).collect();
    if names.is_empty() {
        names.push("dinosaur.obj".into());
    }
    let window: usize = std::env::var("WINDOW").map_or(10, |w| w.parse().unwrap());
    println!(
        "| mesh | subspace | r | 101 iterations: Pearson / top-10% | stall stop (w = {window}): iterations | stall stop: Pearson / top-10% | GoDec s (101 → stall) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let params = Params {
        threads: 2,
        keep_features: true,
        rank_local: RankChoice::Fixed(1),
        rank_global: RankChoice::Fixed(1),
        ..Params::default()
    };
    for name in &names {
        let path = shared_mesh(name).unwrap_or_else(|| std::path::PathBuf::from(name));
        let mut mesh = read_clean_mesh(&path).expect("mesh").mesh;
        if std::env::var("SUBDIV").is_ok() {
            mesh = meshsal::mesh::generate::loop_subdivide(&mesh);
        }
        let n = mesh.n_vertices();
        let f = saliency(&mesh, &params, &Progress::hidden())
            .unwrap()
            .features
            .unwrap();
        for subspace in [Subspace::Local, Subspace::Global] {
            let sub = subspace.name();
            let p = Params {
                scaling: std::env::var("SCALING").map_or(params.scaling, |s| s.parse().unwrap()),
                ..params.clone()
            };
            let xs = subspace_matrix(&f, subspace, &p).unwrap();
            let rp = RankParams {
                seed: params.seed,
                ..params.rank.clone()
            };
            let fixed = std::env::var(if sub == "local" {
                "RANK_LOCAL"
            } else {
                "RANK_GLOBAL"
            });
            let r = match fixed {
                Ok(v) => v.parse().unwrap(),
                Err(_) => estimate_rank(xs.as_ref(), &rp, Par::Seq).unwrap().rank,
            };
            // GoDec with the stall window, seed and cap given: (saliency, iterations, seconds,
            // final relative error).
            let run = |stall_window: usize, seed: u64, iterations: usize| {
                let gp = GodecParams {
                    seed,
                    stall_window,
                    iter_max: iterations - 1,
                    ..GodecParams::new(r, params.card_factor * n)
                };
                let t = std::time::Instant::now();
                let res = godec(xs.as_ref(), &gp, Par::rayon(2)).unwrap();
                (
                    saliency_from_sparse(&res.sparse).unwrap(),
                    res.iterations,
                    t.elapsed().as_secs_f64(),
                    res.relative_error(),
                )
            };
            if std::env::var("TRACE").is_ok() {
                // Saliency every 10 iterations (seed 0): agreement with the previous check and
                // with the final (101-iteration) state.
                let sal = |iterations: usize| {
                    let (s, _, _, e) = run(0, 0, iterations);
                    (s, e)
                };
                let (last, _) = sal(101);
                let mut prev: Option<Vec<f64>> = None;
                for k in (10..=100).step_by(10) {
                    let (s, e) = sal(k);
                    println!(
                        "  {sub} {k:3}: rel. error {e:.4}, Pearson with {} {:.4}, with 101 {:.4}",
                        k - 10,
                        prev.as_ref().map_or(f64::NAN, |p| pearson(&s, p)),
                        pearson(&s, &last)
                    );
                    prev = Some(s);
                }
                continue;
            }
            let (reference, _, t_full, _) = run(0, 0, 101);
            let seeds = 1..=3u64;
            let (mut pa, mut oa, mut pb, mut ob, mut its, mut tb) =
                (0.0, 0.0, 0.0, 0.0, vec![], 0.0);
            for seed in seeds.clone() {
                let (full, _, _, _) = run(0, seed, 101);
                let (short, it, t, _) = run(window, seed, 101);
                pa += pearson(&full, &reference);
                oa += top_overlap(&full, &reference, 0.1);
                pb += pearson(&short, &reference);
                ob += top_overlap(&short, &reference, 0.1);
                its.push(it);
                tb += t;
            }
            let k = seeds.count() as f64;
            println!(
                "| {name} | {sub} | {r} | {:.4} / {:.3} | {:?} | {:.4} / {:.3} | {:.2} → {:.2} |",
                pa / k,
                oa / k,
                its,
                pb / k,
                ob / k,
                t_full,
                tb / k
            );
        }
    }
}
