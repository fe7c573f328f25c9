//! The README's comparison table: for each shared mesh of at most 50k vertices, the run time
//! of each saliency method (lowrank = the paper's local saliency, lee2005, song2014) and the
//! Spearman correlation between each pair of methods.
//!
//! ```text
//! nice cargo run --release --example compare_methods -- [--threads 2] [--max-vertices 50000]
//!     [--json FILE] [MESH…]
//! ```
//! Without MESH it takes every mesh of `../shared/data/meshes` with at most `--max-vertices`
//! vertices (after cleaning), smallest first. Prints a Markdown table on stdout (progress on
//! stderr), a row as soon as its mesh is done; `--json FILE` also writes the measurements.

use meshsal::baselines::compare::spearman;
use meshsal::baselines::{Lee2005Params, Method, Song2014Params, lee2005_mesh, song2014};
use meshsal::io::read_clean_mesh;
use meshsal::linalg::par_for_threads;
use meshsal::saliency::{Params, saliency_mesh};
use meshsal::{Progress, Result, TriMesh};
use std::path::PathBuf;
use std::time::Instant;

struct Row {
    name: String,
    n: usize,
    seconds: [f64; 3],
    rho: [f64; 3],
}

fn run(method: Method, mesh: &TriMesh, threads: usize, q: &Progress) -> Result<Vec<f64>> {
    Ok(match method {
        Method::Lowrank => {
            let p = Params {
                threads,
                ..Params::default()
            };
            saliency_mesh(mesh, &p, q)?.local
        }
        Method::Lee2005 => lee2005_mesh(mesh, &Lee2005Params::default(), q)?.saliency,
        Method::Song2014 => {
            song2014(
                mesh,
                &Song2014Params::default(),
                par_for_threads(threads),
                q,
            )?
            .saliency
        }
    })
}

fn main() -> Result<()> {
    let mut threads = 2usize;
    let mut max_vertices = 50_000usize;
    let mut json_out: Option<PathBuf> = None;
    let mut meshes: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |what: &str| {
            args.next()
                .ok_or_else(|| meshsal::Error::usage(format!("{what} needs a value")))
        };
        match a.as_str() {
            "--threads" => {
                threads = value("--threads")?
                    .parse()
                    .map_err(|e| meshsal::Error::usage(format!("--threads: {e}")))?
            }
            "--max-vertices" => {
                max_vertices = value("--max-vertices")?
                    .parse()
                    .map_err(|e| meshsal::Error::usage(format!("--max-vertices: {e}")))?
            }
            "--json" => json_out = Some(PathBuf::from(value("--json")?)),
            _ => meshes.push(PathBuf::from(a)),
        }
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .map_err(|e| meshsal::Error::other(format!("thread pool: {e}")))?;
    if meshes.is_empty() {
        let dir = meshsal::testdata::shared_dir()
            .ok_or_else(|| meshsal::Error::usage("no MESH given and ../shared not found"))?
            .join("data/meshes");
        let entries = std::fs::read_dir(&dir).map_err(|e| meshsal::Error::input(&dir, e))?;
        for e in entries.flatten() {
            let p = e.path();
            let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("");
            if ["obj", "off", "ply", "stl"].contains(&ext) {
                meshes.push(p);
            }
        }
    }
    let mut loaded = Vec::new();
    for p in meshes {
        let cm = read_clean_mesh(&p)?;
        if cm.mesh.n_vertices() <= max_vertices {
            loaded.push((p, cm.mesh));
        }
    }
    loaded.sort_by_key(|(_, m)| m.n_vertices());
    let q = Progress::hidden();
    let mut rows = Vec::new();
    println!(
        "| mesh | #V | lowrank (s) | lee2005 (s) | song2014 (s) | ρ lowrank–lee2005 | ρ lowrank–song2014 | ρ lee2005–song2014 |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (p, mesh) in &loaded {
        let name = p
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut maps = Vec::new();
        let mut seconds = [0.0; 3];
        for (i, m) in Method::ALL.into_iter().enumerate() {
            let t = Instant::now();
            // A failure is reported in the row (NaN) rather than ending the table.
            maps.push(run(m, mesh, threads, &q).unwrap_or_else(|e| {
                eprintln!("{name}: {} failed: {e}", m.name());
                vec![f64::NAN; mesh.n_vertices()]
            }));
            seconds[i] = t.elapsed().as_secs_f64();
            eprintln!("{name}: {} {:.2} s", m.name(), seconds[i]);
        }
        let rho = [
            spearman(&maps[0], &maps[1]),
            spearman(&maps[0], &maps[2]),
            spearman(&maps[1], &maps[2]),
        ];
        let r = Row {
            name,
            n: mesh.n_vertices(),
            seconds,
            rho,
        };
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r.name, r.n, r.seconds[0], r.seconds[1], r.seconds[2], r.rho[0], r.rho[1], r.rho[2]
        );
        rows.push(r);
    }
    if let Some(path) = json_out {
        let doc: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "mesh": r.name, "n": r.n, "threads": threads,
                    "seconds": {"lowrank": r.seconds[0], "lee2005": r.seconds[1], "song2014": r.seconds[2]},
                    "spearman": {"lowrank_lee2005": r.rho[0], "lowrank_song2014": r.rho[1], "lee2005_song2014": r.rho[2]},
                })
            })
            .collect();
        let text = serde_json::to_string_pretty(&doc)
            .map_err(|e| meshsal::Error::other(format!("json: {e}")))?;
        meshsal::io::atomic::write_bytes_atomic(&path, text.as_bytes())?;
    }
    Ok(())
}
