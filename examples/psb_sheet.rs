//! A picture of segmentations on Princeton benchmark models: per model the first human
//! segmentation, plain k-means and (with a saliency cache) saliency-guided k-means.
//!
//! `cargo run --release --example psb_sheet -- BENCHMARK_DIR OUT.png [CACHE_DIR] [ID,ID,…]`

use meshsal::Progress;
use meshsal::render::{Colors, Panel, RenderOptions, Sheet, View, render};
use meshsal::segmentation::kmeans::{Guidance, KMeansParams, face_saliency, kmeans_segment};
use meshsal::segmentation::{LoadedModel, label_colors, open_benchmark, read_seg};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 3 {
        return Err("usage: psb_sheet BENCHMARK_DIR OUT.png [CACHE_DIR] [ID,…]".into());
    }
    let dir = PathBuf::from(&a[1]);
    let out = PathBuf::from(&a[2]);
    let cache = a.get(3).filter(|s| !s.is_empty()).map(PathBuf::from);
    let ids: Option<Vec<String>> = a.get(4).map(|s| s.split(',').map(String::from).collect());
    let mut sheet = Sheet::new().title("Princeton subset: human 0 | k-means | saliency k-means");
    let opts = RenderOptions::square(360);
    for bm in open_benchmark(&dir)? {
        if ids.as_ref().is_some_and(|ids| !ids.contains(&bm.id)) {
            continue;
        }
        let m = LoadedModel::load(&bm)?;
        let human = read_seg(&bm.humans[0], Some(m.mesh.n_faces()))?;
        let plain = kmeans_segment(
            &m.mesh,
            &KMeansParams::new(m.k),
            None,
            Guidance::NONE,
            &Progress::hidden(),
        )?;
        let mut panels = Vec::new();
        for (title, labels) in [("human 0", &human), ("k-means", &plain.labels)] {
            let c = label_colors(labels);
            panels.push(
                Panel::new(render(&m.mesh, Colors::PerFace(&c), View::Front, &opts)?).title(title),
            );
        }
        if let Some(cache) = &cache {
            let (_, v) = meshsal::io::npy::read_npy(&cache.join(&m.id).join("global.npy"))?;
            let s = face_saliency(&m.mesh, &v)?;
            let g = kmeans_segment(
                &m.mesh,
                &KMeansParams::new(m.k),
                Some(&s),
                Guidance::default(),
                &Progress::hidden(),
            )?;
            let c = label_colors(&g.labels);
            panels.push(
                Panel::new(render(&m.mesh, Colors::PerFace(&c), View::Front, &opts)?)
                    .title("saliency k-means"),
            );
        }
        sheet = sheet.row(format!("{} (K = {})", m.id, m.k), panels);
    }
    sheet.write_png(&out)?;
    Ok(())
}
