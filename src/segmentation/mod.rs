//! Saliency-guided k-means segmentation (§5.3, Shlafman et al. 2002) and the Princeton
//! Segmentation Benchmark metrics.
//!
//! - [`eval`]: the benchmark's metrics exactly as its evaluator computes them;
//! - [`psb`]: `.seg` files, benchmark folders, the benchmark's segment count K;
//! - [`kmeans`]: k-means over faces (Shlafman et al. 2002), plain or saliency-guided;
//! - [`graph`]: weighted graphs and Dijkstra (mesh edge graph, dual graph).

pub mod eval;
pub mod graph;
pub mod kmeans;
pub mod psb;

pub use eval::{EvalMesh, PreparedSeg, SegMetrics, mean_metrics};
pub use kmeans::{Guidance, KMeansParams, KMeansResult, kmeans_segment};
pub use psb::{BenchmarkModel, LoadedModel, benchmark_k, open_benchmark, read_seg, write_seg};

/// A fixed categorical palette (the colour-blind-safe Okabe–Ito colours first, then Kelly's
/// colours of maximum contrast):
/// label `l` gets entry `l mod 20`; further rounds of the palette are darkened or lightened.
pub const PALETTE: [[u8; 3]; 20] = [
    [230, 159, 0],
    [86, 180, 233],
    [0, 158, 115],
    [240, 228, 66],
    [0, 114, 178],
    [213, 94, 0],
    [204, 121, 167],
    [128, 62, 117],
    [166, 189, 215],
    [193, 0, 32],
    [206, 162, 98],
    [129, 112, 102],
    [0, 125, 52],
    [246, 118, 142],
    [83, 55, 122],
    [255, 122, 92],
    [179, 40, 81],
    [244, 200, 0],
    [127, 24, 13],
    [147, 170, 0],
];

/// Per-face RGB colors for segment labels (`labels` #F → #F colors), from [`PALETTE`].
pub fn label_colors(labels: &[usize]) -> Vec<[u8; 3]> {
    labels
        .iter()
        .map(|&l| {
            let base = PALETTE[l % PALETTE.len()];
            let round = l / PALETTE.len();
            if round == 0 {
                base
            } else {
                // darken/lighten alternately per round so repeated entries differ
                let f = if round % 2 == 1 { 0.65 } else { 1.25 };
                base.map(|c| ((c as f64) * f).clamp(0.0, 255.0) as u8)
            }
        })
        .collect()
}
