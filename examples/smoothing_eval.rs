//! Saliency-guided vs plain Laplacian smoothing on noisy copies of shared meshes (the numbers
//! behind the README's smoothing table).
//!
//! `cargo run --release --example smoothing_eval -- OUT_DIR [alpha,…] [w,…] [--write W]`
//!
//! For fandisk.obj and max-planck-decimated.obj: Gaussian noise along the clean vertex normals,
//! σ = 0.2 × mean edge length, ChaCha8 seed 7 (`OUT_DIR/<name>.noisy.ply`); the local saliency
//! of the *noisy* mesh by the pipeline (default parameters, cached as
//! `OUT_DIR/<name>.noisy.local.npy`); then, per strength w, RMS vertex distance (in mean edge
//! lengths) and mean face-normal angle error (degrees) to the clean mesh, plain vs guided.
//! With `--write W` also writes `<name>.plain.ply` and `<name>.guided.ply` smoothed at strength W
//! (for renders).

use meshsal::io::npy::{read_npy, write_npy_1d};
use meshsal::io::ply::{PlyOptions, write_ply_with};
use meshsal::io::read_clean_mesh;
use meshsal::linalg::Par;
use meshsal::operators::vertex_normals;
use meshsal::saliency::{Params, saliency_mesh};
use meshsal::smoothing::{
    DEFAULT_ALPHA, add_normal_noise, laplacian_smooth, saliency_weights, shape_error,
};
use meshsal::testdata::shared_mesh;
use meshsal::{Progress, TriMesh};
use std::path::PathBuf;

const MESHES: [(&str, &str); 2] = [
    ("fandisk", "fandisk.obj"),
    ("max-planck", "max-planck-decimated.obj"),
];

fn list(s: Option<&String>, default: Vec<f64>) -> Vec<f64> {
    s.map_or(default, |s| {
        s.split(',').map(|x| x.parse().expect("a number")).collect()
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut a: Vec<String> = std::env::args().collect();
    let write = match a.iter().position(|x| x == "--write") {
        Some(i) => {
            let w: f64 = a.get(i + 1).ok_or("--write W")?.parse()?;
            a.drain(i..i + 2);
            Some(w)
        }
        None => None,
    };
    let out = PathBuf::from(
        a.get(1)
            .ok_or("usage: smoothing_eval OUT_DIR [alpha,…] [w,…] [--write W]")?,
    );
    let alphas = list(a.get(2), vec![DEFAULT_ALPHA]);
    let strengths = list(a.get(3), vec![1.0, 2.0, 4.0]);
    std::fs::create_dir_all(&out)?;
    let double = PlyOptions {
        double_positions: true,
        ..Default::default()
    };
    for (name, file) in MESHES {
        let path = shared_mesh(file).ok_or("shared meshes not found")?;
        let clean = read_clean_mesh(&path)?.mesh;
        let v = add_normal_noise(&clean, &vertex_normals(&clean), 0.2, 7);
        let noisy = TriMesh::new(v, clean.faces.clone());
        write_ply_with(&out.join(format!("{name}.noisy.ply")), &noisy, &double)?;
        let cache = out.join(format!("{name}.noisy.local.npy"));
        let local = if cache.is_file() {
            read_npy(&cache)?.1
        } else {
            let t = std::time::Instant::now();
            let s = saliency_mesh(&noisy, &Params::default(), &Progress::hidden())?;
            eprintln!(
                "{name}: saliency of the noisy copy in {:.1} s",
                t.elapsed().as_secs_f64()
            );
            write_npy_1d(&cache, &s.local)?;
            s.local
        };
        let e0 = shape_error(&clean, &noisy.vertices);
        println!(
            "\n{name}: {} vertices; noisy input RMS {:.3} ē, normals {:.2}°",
            clean.n_vertices(),
            e0.rms_edges,
            e0.normal_deg
        );
        println!("| w | α | plain RMS (ē) | guided RMS (ē) | plain normal ° | guided normal ° |");
        println!("|---|---|---|---|---|---|");
        let ones = vec![1.0; noisy.n_vertices()];
        for &w in &strengths {
            let p = laplacian_smooth(&noisy, &ones, w, Par::Seq)?;
            let ep = shape_error(&clean, &p);
            for &alpha in &alphas {
                let c = if std::env::var("SW_MODE").as_deref() == Ok("hold") {
                    meshsal::segmentation::kmeans::normalize_saliency(&local)
                        .iter()
                        .map(|s| 1.0 + s / alpha)
                        .collect()
                } else {
                    saliency_weights(&local, alpha)?
                };
                let g = laplacian_smooth(&noisy, &c, w, Par::Seq)?;
                let eg = shape_error(&clean, &g);
                println!(
                    "| {w} | {alpha} | {:.3} | {:.3} | {:.2} | {:.2} |",
                    ep.rms_edges, eg.rms_edges, ep.normal_deg, eg.normal_deg
                );
            }
        }
        if let Some(w) = write {
            let p = laplacian_smooth(&noisy, &ones, w, Par::Seq)?;
            let g = laplacian_smooth(&noisy, &saliency_weights(&local, alphas[0])?, w, Par::Seq)?;
            for (tag, v) in [("plain", p), ("guided", g)] {
                let m = TriMesh::new(v, clean.faces.clone());
                write_ply_with(&out.join(format!("{name}.{tag}.ply")), &m, &double)?;
            }
        }
    }
    Ok(())
}
