//! The whole pipeline (spectrum, stream, rank estimate, GoDec) gives the same features and the
//! same local / global saliency with the tile prune on or off and with 1 or 2 threads.
//!
//! Finding (asserted): bit for bit identical. The stream gives each thread whole source blocks
//! and computes every kept tile exactly as without the prune; the dense stages reduce over
//! chunks fixed by the shape (never faer's threaded reductions: with those the features moved
//! by ~1e-13 and the non-converging GoDec amplified that to ~4e-2 in the local saliency).

use meshsal::Progress;
use meshsal::mesh::generate::{Bump, bumpy_sphere};
use meshsal::saliency::{Params, RankChoice, Saliency, saliency};

fn run(prune: bool, threads: usize, rank: RankChoice) -> Saliency {
    let mesh = bumpy_sphere(
        4,
        &[
            Bump {
                center: [1.0, 0.0, 0.0],
                height: 0.3,
                width: 0.25,
            },
            Bump {
                center: [0.0, 0.6, -0.8],
                height: 0.2,
                width: 0.4,
            },
        ],
    );
    let params = Params {
        eigen: 60,
        prune,
        threads,
        rank_local: rank,
        rank_global: rank,
        keep_features: true,
        ..Params::default()
    };
    saliency(&mesh, &params, &Progress::hidden()).unwrap()
}

fn bits(s: &Saliency) -> Vec<u64> {
    let f = s.features.as_ref().unwrap();
    let mut v = Vec::new();
    for m in [&f.high, &f.low] {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                v.push(m[(i, j)].to_bits());
            }
        }
    }
    v.extend(s.local.iter().chain(&s.global).map(|x| x.to_bits()));
    v
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = a
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn prune_and_threads_leave_the_saliency_unchanged() {
    for rank in [RankChoice::Auto] {
        let base = run(true, 1, rank);
        let variants = [
            ("no prune, 1 thread", run(false, 1, rank)),
            ("prune, 2 threads", run(true, 2, rank)),
            ("no prune, 2 threads", run(false, 2, rank)),
        ];
        assert!(
            base.stream.fraction_skipped() > 0.0,
            "the prune skipped nothing"
        );
        for (name, v) in &variants {
            assert_eq!(v.rank_local.rank, base.rank_local.rank, "{name} ({rank})");
            assert_eq!(v.rank_global.rank, base.rank_global.rank, "{name} ({rank})");
            assert_eq!(
                v.dmax.to_bits(),
                base.dmax.to_bits(),
                "{name} ({rank}): Dmax"
            );
            let (dl, dg) = (
                max_rel(&base.local, &v.local),
                max_rel(&base.global, &v.global),
            );
            assert!(
                bits(v) == bits(&base),
                "{name} ({rank}): not identical (local max rel diff {dl:e}, global {dg:e})"
            );
        }
    }
}
