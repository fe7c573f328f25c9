//! Parameter sweep of plain and saliency-guided k-means on a Princeton benchmark folder
//! (the numbers behind the README's "Segmentation" section).
//!
//! `cargo run --release --example psb_tune -- BENCHMARK_DIR [SALIENCY_CACHE_DIR] [grid]`
//!
//! Environment: `KM_SEED_GEODESIC=0|1`, `KM_MIN_SHARE=x` override those k-means parameters,
//! `KM_PLAIN_SEEDS=0` chooses the guided run's seeds on the guided distance;
//! `PSB_TUNE_DUMP=FILE` appends one line per model and setting (`δ η μ b id 1−RI GCEa LCEa`).
//!
//! grid: `plain[:δ,…[:η,…]]` (δ × η) or `guided[:μ,…[:b,…[:δ[:η]]]]` (μ × b; needs the cache
//! folder with `<id>/global.npy` per model).

use meshsal::Progress;
use meshsal::segmentation::kmeans::{Guidance, KMeansParams, face_saliency, kmeans_segment};
use meshsal::segmentation::{LoadedModel, SegMetrics, mean_metrics, open_benchmark};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(
        args.get(1)
            .ok_or("usage: psb_tune BENCHMARK_DIR [CACHE] [grid]")?,
    );
    let cache = args.get(2).map(PathBuf::from);
    let grid = args.get(3).map(String::as_str).unwrap_or("plain");
    let models: Vec<LoadedModel> = open_benchmark(&dir)?
        .iter()
        .map(LoadedModel::load)
        .collect::<Result<_, _>>()?;
    let sal: Vec<Option<Vec<f64>>> = models
        .iter()
        .map(|m| {
            let p = cache.as_ref()?.join(&m.id).join("global.npy");
            let (_, v) = meshsal::io::npy::read_npy(&p).ok()?;
            face_saliency(&m.mesh, &v).ok()
        })
        .collect();
    let run = |delta: f64, eta: f64, g: Guidance| -> (SegMetrics, f64) {
        let t = Instant::now();
        let per: Vec<SegMetrics> = models
            .iter()
            .zip(&sal)
            .map(|(m, s)| {
                let mut p = KMeansParams::new(m.k);
                p.delta = delta;
                p.eta_convex = eta;
                if let Ok(v) = std::env::var("KM_SEED_GEODESIC") {
                    p.seed_geodesic = v == "1";
                }
                if let Ok(v) = std::env::var("KM_MIN_SHARE") {
                    p.min_cluster_share = v.parse().expect("KM_MIN_SHARE number");
                }
                let s = if g == Guidance::NONE {
                    None
                } else {
                    s.as_deref()
                };
                let r = kmeans_segment(&m.mesh, &p, s, g, &Progress::hidden()).unwrap();
                let sc = m.score(&r.labels).unwrap();
                if let Ok(f) = std::env::var("PSB_TUNE_DUMP") {
                    use std::io::Write;
                    let mut w = std::fs::OpenOptions::new()
                        .create(true)
                        .append(true)
                        .open(f)
                        .expect("PSB_TUNE_DUMP file");
                    writeln!(
                        w,
                        "{delta} {eta} {} {} {} {} {} {}",
                        g.weight, g.seed_bias, m.id, sc.rand_index, sc.gce_area, sc.lce_area
                    )
                    .expect("write PSB_TUNE_DUMP");
                }
                sc
            })
            .collect();
        (mean_metrics(&per), t.elapsed().as_secs_f64())
    };
    println!("| δ | η | μ | b | CD | Hamming | Rm | Rf | 1−RI | GCE | LCE | GCEa | LCEa | s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let print = |d: f64, e: f64, g: Guidance, (m, t): (SegMetrics, f64)| {
        println!(
            "| {d} | {e} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {t:.1} |",
            g.weight,
            g.seed_bias,
            m.cut_discrepancy.unwrap_or(f64::NAN),
            m.hamming,
            m.hamming_rm,
            m.hamming_rf,
            m.rand_index,
            m.gce,
            m.lce,
            m.gce_area,
            m.lce_area
        )
    };
    // grid: `plain[:δ,…[:η,…]]` or `guided[:μ,…[:b,…[:δ[:η]]]]`
    let parts: Vec<&str> = grid.split(':').collect();
    let list = |i: usize, default: &[f64]| -> Vec<f64> {
        parts.get(i).map_or(default.to_vec(), |s| {
            s.split(',').map(|x| x.parse().expect("number")).collect()
        })
    };
    if parts[0] == "plain" {
        for delta in list(1, &[0.2, 0.5, 0.8]) {
            for eta in list(2, &[0.05, 0.1, 0.2]) {
                print(delta, eta, Guidance::NONE, run(delta, eta, Guidance::NONE));
            }
        }
    } else {
        let p = KMeansParams::new(1);
        let delta = list(3, &[p.delta])[0];
        let eta = list(4, &[p.eta_convex])[0];
        for weight in list(1, &[0.0, 0.25, 0.5, 0.75]) {
            for seed_bias in list(2, &[f64::INFINITY, 1.0, 0.25]) {
                let g = Guidance {
                    weight,
                    seed_bias,
                    plain_seeds: std::env::var("KM_PLAIN_SEEDS").as_deref() != Ok("0"),
                };
                print(delta, eta, g, run(delta, eta, g));
            }
        }
    }
    Ok(())
}
