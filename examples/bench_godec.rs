//! Benchmark of GoDec (Eq. 5) at the paper's Loc/Glo sizes (not a timed test).
//!
//! ```sh
//! cargo run --release --example bench_godec -- [--cols 86486] [--runs 3] [--threads 1]
//! ```
//!
//! The matrices are "real-ish": the local (81 rows) and global (80 rows) feature subspaces of
//! `../shared/reference/max-planck/` (all 5,272 vertices, 10,544 columns) tiled to `--cols`
//! columns, every copy after the first perturbed by a relative 1e-3 Gaussian on its nonzero
//! entries (zero rows stay zero, like real features). Without the shared folder a synthetic
//! low-rank + sparse + noise matrix with the same zero-row pattern share is used.
//! Runs: local rank 3 and global rank 25, card = 5n = 2.5 × cols, 101 iterations (error bound
//! 0, so the cap stops it as it does on real features), medians of `--runs`. With `--rank`
//! also the automatic rank estimate (§5.1) of each subspace, timed the same way.

use meshsal::linalg::{Mat, par_for_threads};
use meshsal::lowrank::godec::{GodecParams, godec};
use meshsal::lowrank::rank::{RankParams, estimate_rank};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn read_npy(path: &std::path::Path) -> Option<(Vec<usize>, Vec<f64>)> {
    meshsal::io::npy::read_npy(path).ok()
}

/// (local, global) subspace matrices of `cols` columns.
fn matrices(cols: usize) -> (Mat<f64>, Mat<f64>, &'static str) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let dir = meshsal::testdata::reference_dir("max-planck");
    let feats = dir.as_ref().and_then(|d| {
        let (sh, h) = read_npy(&d.join("features_h.npy"))?;
        let (_, l) = read_npy(&d.join("features_l.npy"))?;
        Some((sh[0], sh[1], h, l))
    });
    if let Some((n, f, h, l)) = feats {
        // X: f × 2n, column 2i = f_i^h, 2i+1 = f_i^l.
        let base = Mat::from_fn(f, 2 * n, |r, c| {
            let i = c / 2;
            if c % 2 == 0 {
                h[i * f + r]
            } else {
                l[i * f + r]
            }
        });
        let tiled = Mat::from_fn(f, cols, |r, c| base[(r, c % (2 * n))]);
        let mut x = tiled;
        for c in 2 * n..cols {
            for r in 0..f {
                let v = x[(r, c)];
                if v != 0.0 {
                    let g: f64 = StandardNormal.sample(&mut rng);
                    x[(r, c)] = v * (1.0 + 1e-3 * g);
                }
            }
        }
        let local = Mat::from_fn(81, cols, |r, c| x[(r, c)]);
        let global = Mat::from_fn(80, cols, |r, c| x[(81 + r, c)]);
        (local, global, "max-planck features tiled")
    } else {
        let mk = |d: usize, rank: usize, rng: &mut ChaCha8Rng| {
            let a = Mat::<f64>::from_fn(d, rank, |_, _| StandardNormal.sample(rng));
            let b = Mat::<f64>::from_fn(rank, cols, |_, _| StandardNormal.sample(rng));
            let mut x =
                meshsal::linalg::dense::mul(a.as_ref(), b.as_ref(), meshsal::linalg::Par::Seq);
            for c in 0..cols {
                for r in 0..d {
                    if r % 5 == 1 {
                        x[(r, c)] = 0.0;
                    } else {
                        let g: f64 = StandardNormal.sample(rng);
                        x[(r, c)] += 0.05 * g;
                    }
                }
            }
            x
        };
        let local = mk(81, 8, &mut rng);
        let global = mk(80, 40, &mut rng);
        (local, global, "synthetic (no ../shared)")
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str, def: usize| -> usize {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(def)
    };
    let cols = get("--cols", 86_486);
    let runs = get("--runs", 3).max(1);
    let threads = get("--threads", 1);
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let with_rank = args.iter().any(|a| a == "--rank");
    let par = par_for_threads(threads);
    let (local, global, what) = matrices(cols);
    println!("GoDec benchmark: {what}, {cols} columns, {threads} thread(s), median of {runs} runs");
    for (name, x, rank) in [("local", &local, 3usize), ("global", &global, 25usize)] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        if with_rank {
            let mut times = Vec::new();
            let mut rep = None;
            for _ in 0..runs {
                let t = Instant::now();
                rep = Some(estimate_rank(x.as_ref(), &RankParams::default(), par).expect("rank"));
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(|a, b| a.total_cmp(b));
            let rep = rep.unwrap();
            println!(
                "{name:>6}: rank estimate median {:.3} s (min {:.3}): raw {}, guarded {}, numerical rank {}, k-means iterations {}",
                times[times.len() / 2],
                times[0],
                rep.raw,
                rep.rank,
                rep.numerical_rank,
                rep.kmeans_iterations
            );
        }
        let mut p = GodecParams::new(rank, 5 * cols / 2);
        p.error_bound = 0.0;
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..runs {
            let t = Instant::now();
            let r = godec(x.as_ref(), &p, par).expect("godec");
            times.push(t.elapsed().as_secs_f64());
            last = Some(r);
        }
        times.sort_by(|a, b| a.total_cmp(b));
        let r = last.unwrap();
        println!(
            "{name:>6}: {}x{cols} rank {rank} card {}: median {:.3} s (min {:.3}, max {:.3}); {} iterations, final rel. error {:.3e}, nnz(S) {}",
            x.nrows(),
            p.card,
            times[times.len() / 2],
            times[0],
            times[times.len() - 1],
            r.iterations,
            r.relative_error(),
            r.sparse.nnz()
        );
    }
}
