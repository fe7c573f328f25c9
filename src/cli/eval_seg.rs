//! `meshsal eval-seg BENCHMARK_DIR [--models ID,…] [--seg FILE --model ID] [--json FILE]`:
//! the Princeton Segmentation Benchmark metrics of plain and saliency-guided k-means (or of one
//! given `.seg` file), each averaged over a model's human segmentations, then over models.

use super::{Ctx, saliency_input};
use meshsal::io::atomic::write_atomic;
use meshsal::io::npy;
use meshsal::mesh::clean::clean;
use meshsal::segmentation::kmeans::{Guidance, KMeansParams, face_saliency, kmeans_segment};
use meshsal::segmentation::{
    BenchmarkModel, LoadedModel, SegMetrics, mean_metrics, open_benchmark, read_seg,
};
use meshsal::{Error, Progress, Result};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Benchmark folder: `off/<id>.off` + `seg/<id>/<id>_<k>.seg` (the shared subset), or the full
    /// benchmark's `data/off/` + `data/seg/Benchmark/`.
    pub benchmark_dir: PathBuf,
    /// Only these model ids (comma separated).
    #[arg(long, value_delimiter = ',', value_name = "ID,…")]
    pub models: Option<Vec<String>>,
    /// Score this `.seg` file (one label per face) against the human segmentations of --model.
    #[arg(long, value_name = "FILE", requires = "model")]
    pub seg: Option<PathBuf>,
    /// The model --seg segments.
    #[arg(long, value_name = "ID", requires = "seg")]
    pub model: Option<String>,
    /// Also write the averages as JSON: {"kmeans": {metric: value}, "saliency-kmeans": {…}}.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Cache of the per-model saliency: `DIR/<id>/global.npy` (+ `local.npy`), the layout
    /// `meshsal saliency -o DIR/<id>` writes. A model whose folder is missing is computed by the
    /// pipeline and written there; an existing folder is reused as it is (delete it after
    /// changing the pipeline). Without this option the saliency is computed and not kept.
    #[arg(long, value_name = "DIR")]
    pub saliency_cache: Option<PathBuf>,
    /// μ ≥ 0 of the guided run (weight of the saliency jump relative to the angular term).
    #[arg(long, default_value_t = Guidance::default().weight)]
    pub saliency_weight: f64,
    /// b of the guided run (seeds maximize distance × (b + normalized saliency)).
    #[arg(long, default_value_t = Guidance::default().seed_bias)]
    pub seed_bias: f64,
    /// Choose the seeds on the saliency-guided distance (default: the plain k-means seeds, the
    /// saliency acting on assignment and re-centering only).
    #[arg(long)]
    pub saliency_seeds: bool,
    /// Only plain k-means.
    #[arg(long)]
    pub no_saliency: bool,
}

/// The seven numbers of the JSON, area-weighted consistency errors.
#[derive(serde::Serialize)]
struct JsonMetrics {
    cut_discrepancy: Option<f64>,
    hamming: f64,
    hamming_rm: f64,
    hamming_rf: f64,
    rand_index: f64,
    gce: f64,
    lce: f64,
}

impl From<&SegMetrics> for JsonMetrics {
    fn from(m: &SegMetrics) -> Self {
        JsonMetrics {
            cut_discrepancy: m.cut_discrepancy,
            hamming: m.hamming,
            hamming_rm: m.hamming_rm,
            hamming_rf: m.hamming_rf,
            rand_index: m.rand_index,
            gce: m.gce_area,
            lce: m.lce_area,
        }
    }
}

const HEADER: &str = "| method | Cut Discrepancy | Hamming | Hamming Rm | Hamming Rf | 1 − Rand Index | GCE | LCE |\n|---|---|---|---|---|---|---|---|";

fn row(name: &str, m: &SegMetrics) -> String {
    let cd = m
        .cut_discrepancy
        .map_or_else(|| "–".to_string(), |v| format!("{v:.4}"));
    format!(
        "| {name} | {cd} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
        m.hamming, m.hamming_rm, m.hamming_rf, m.rand_index, m.gce_area, m.lce_area
    )
}

fn write_json(path: &Path, entries: &[(&str, &SegMetrics)]) -> Result<()> {
    let map: serde_json::Map<String, serde_json::Value> = entries
        .iter()
        .map(|(k, m)| {
            (
                k.to_string(),
                serde_json::to_value(JsonMetrics::from(*m)).expect("plain struct"),
            )
        })
        .collect();
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(map)).expect("json");
    write_atomic(path, |w| writeln!(w, "{text}"))
}

fn select(
    all: Vec<BenchmarkModel>,
    ids: &Option<Vec<String>>,
    dir: &Path,
) -> Result<Vec<BenchmarkModel>> {
    let Some(ids) = ids else { return Ok(all) };
    let mut out = Vec::new();
    for id in ids {
        let id = id.trim();
        match all.iter().find(|m| m.id == id) {
            Some(m) => out.push(m.clone()),
            None => {
                return Err(Error::usage(format!(
                    "model {id:?} is not in {} (models: {})",
                    dir.display(),
                    all.iter()
                        .map(|m| m.id.as_str())
                        .collect::<Vec<_>>()
                        .join(",")
                )));
            }
        }
    }
    Ok(out)
}

/// The global saliency of a model's clean mesh, per face: from the cache folder when it holds
/// the model, else computed by the pipeline (and written to the cache when there is one).
fn model_saliency(args: &Args, m: &LoadedModel, ctx: &Ctx) -> Result<Vec<f64>> {
    let c = clean(&m.mesh);
    let dir = args.saliency_cache.as_ref().map(|d| d.join(&m.id));
    if let Some(dir) = dir.as_ref().filter(|d| d.join("global.npy").is_file()) {
        let v = saliency_input::read_field(dir, "global", m.mesh.n_vertices())?;
        return face_saliency(&c.mesh, &c.to_clean_vertices(&v));
    }
    let (local, global) =
        saliency_input::compute(&c.mesh, saliency_input::default_params(ctx.threads), ctx)?;
    if let Some(dir) = &dir {
        meshsal::io::atomic::create_dir(dir)?;
        npy::write_npy_1d(&dir.join("local.npy"), &c.to_input_vertices(&local, 0.0))?;
        npy::write_npy_1d(&dir.join("global.npy"), &c.to_input_vertices(&global, 0.0))?;
    }
    face_saliency(&c.mesh, &global)
}

/// Runs k-means on model `m` (clean mesh; labels back per input face) and scores it.
fn run_kmeans(m: &LoadedModel, saliency: Option<&[f64]>, guidance: Guidance) -> Result<SegMetrics> {
    let c = clean(&m.mesh);
    let r = kmeans_segment(
        &c.mesh,
        &KMeansParams::new(m.k),
        saliency,
        guidance,
        &Progress::hidden(),
    )?;
    m.score(&c.to_input_faces(&r.labels))
}

pub fn run(args: &Args, ctx: &Ctx) -> Result<()> {
    let t0 = Instant::now();
    let all = open_benchmark(&args.benchmark_dir)?;
    if let (Some(seg), Some(id)) = (&args.seg, &args.model) {
        let model = select(all, &Some(vec![id.clone()]), &args.benchmark_dir)?.remove(0);
        let m = LoadedModel::load_with(&model, &ctx.read)?;
        let labels = read_seg(seg, Some(m.mesh.n_faces()))?;
        let metrics = m.score(&labels)?;
        println!(
            "{} against the {} human segmentations of model {} (averaged over them)\n",
            seg.display(),
            m.humans.len(),
            m.id
        );
        println!("{HEADER}\n{}", row("seg", &metrics));
        if let Some(j) = &args.json {
            write_json(j, &[("seg", &metrics)])?;
        }
        return Ok(());
    }
    let models = select(all, &args.models, &args.benchmark_dir)?;
    let bar = ctx.progress.bar("models", models.len() as u64);
    let loaded: Vec<LoadedModel> = models
        .par_iter()
        .map(|m| {
            let r = LoadedModel::load_with(m, &ctx.read);
            bar.inc(1);
            r
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let saliency: Vec<Option<Vec<f64>>> = if args.no_saliency {
        vec![None; loaded.len()]
    } else {
        let bar = ctx.progress.bar("saliency", loaded.len() as u64);
        let s = loaded
            .iter()
            .map(|m| {
                let r = model_saliency(args, m, ctx).map(Some);
                bar.inc(1);
                r
            })
            .collect::<Result<_>>()?;
        bar.finish_and_clear();
        s
    };
    let t_saliency = t0.elapsed().as_secs_f64();
    if args.seed_bias.is_nan() || args.seed_bias < 0.0 {
        return Err(Error::usage("--seed-bias must be non-negative"));
    }
    let guidance = Guidance {
        weight: args.saliency_weight,
        seed_bias: args.seed_bias,
        plain_seeds: !args.saliency_seeds,
    };
    let bar = ctx.progress.bar("k-means", loaded.len() as u64);
    let per_model: Vec<(SegMetrics, Option<SegMetrics>)> = loaded
        .par_iter()
        .zip(&saliency)
        .map(|(m, s)| {
            let plain = run_kmeans(m, None, Guidance::NONE)?;
            let guided = match s {
                Some(s) => Some(run_kmeans(m, Some(s), guidance)?),
                None => None,
            };
            bar.inc(1);
            Ok((plain, guided))
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();

    println!(
        "| model | K | humans | kmeans 1 − RI | kmeans GCE | saliency-kmeans 1 − RI | saliency-kmeans GCE |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (m, (p, g)) in loaded.iter().zip(&per_model) {
        let (gr, gg) = g.as_ref().map_or(("–".into(), "–".into()), |g| {
            (format!("{:.4}", g.rand_index), format!("{:.4}", g.gce_area))
        });
        println!(
            "| {} | {} | {} | {:.4} | {:.4} | {gr} | {gg} |",
            m.id,
            m.k,
            m.humans.len(),
            p.rand_index,
            p.gce_area
        );
    }
    let plain = mean_metrics(&per_model.iter().map(|p| p.0).collect::<Vec<_>>());
    let guided: Vec<SegMetrics> = per_model.iter().filter_map(|p| p.1).collect();
    println!(
        "\nMean over {} models (each first averaged over its human segmentations); GCE and LCE area-weighted; lower is better:\n",
        loaded.len()
    );
    println!("{HEADER}\n{}", row("kmeans", &plain));
    let guided = (!guided.is_empty()).then(|| mean_metrics(&guided));
    if let Some(g) = &guided {
        println!("{}", row("saliency-kmeans", g));
    }
    println!(
        "\n({:.1} s: loading + saliency {t_saliency:.1} s, k-means {:.1} s; guidance μ = {}, b = {})",
        t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64() - t_saliency,
        guidance.weight,
        guidance.seed_bias
    );
    if let Some(j) = &args.json {
        let mut entries = vec![("kmeans", &plain)];
        if let Some(g) = &guided {
            entries.push(("saliency-kmeans", g));
        }
        write_json(j, &entries)?;
    }
    Ok(())
}
