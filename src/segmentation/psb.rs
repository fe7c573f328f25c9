//! The Princeton Segmentation Benchmark's files: `.seg` segmentations, the layout of a benchmark
//! folder, and the benchmark's rule for the number of segments K of a model.

use super::eval::{EvalMesh, PreparedSeg, SegMetrics, mean_metrics};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::mesh::TriMesh;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Parses a `.seg` file's text: one non-negative integer label per face, whitespace separated
/// (the benchmark writes one per line). Returns #F labels; errors name `path` and the token.
pub fn parse_seg(text: &str, path: &Path) -> Result<Vec<usize>> {
    text.split_whitespace()
        .enumerate()
        .map(|(i, tok)| {
            tok.parse::<usize>().map_err(|_| {
                Error::input(
                    path,
                    format!("label {} ({tok:?}) is not a non-negative integer", i + 1),
                )
            })
        })
        .collect()
}

/// Reads a `.seg` file; when `n_faces` is given the label count must match it.
pub fn read_seg(path: &Path, n_faces: Option<usize>) -> Result<Vec<usize>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(path, e))?;
    let labels = parse_seg(&text, path)?;
    if let Some(n) = n_faces
        && labels.len() != n
    {
        return Err(Error::input(
            path,
            format!("{} labels for a mesh of {n} faces", labels.len()),
        ));
    }
    if labels.is_empty() {
        return Err(Error::input(path, "no labels"));
    }
    Ok(labels)
}

/// Writes labels in the benchmark's `.seg` format (one per line), atomically.
pub fn write_seg(path: &Path, labels: &[usize]) -> Result<()> {
    write_atomic(path, |w| {
        for l in labels {
            writeln!(w, "{l}")?;
        }
        Ok(())
    })
}

/// Number of distinct labels.
pub fn segment_count(labels: &[usize]) -> usize {
    let mut l = labels.to_vec();
    l.sort_unstable();
    l.dedup();
    l.len()
}

/// The benchmark's segment count for a model: the most common segment count among its human
/// segmentations; a tie goes to the count nearest the median of all counts (the lower median for
/// an even number), and a remaining tie to the smaller count. `None` for no counts.
pub fn benchmark_k(counts: &[usize]) -> Option<usize> {
    if counts.is_empty() {
        return None;
    }
    let mut freq: BTreeMap<usize, usize> = BTreeMap::new();
    for &c in counts {
        *freq.entry(c).or_default() += 1;
    }
    let top = *freq.values().max()?;
    let mut sorted = counts.to_vec();
    sorted.sort_unstable();
    let n = sorted.len();
    // The median as a doubled integer: exact for even counts.
    let median2 = if n % 2 == 1 {
        2 * sorted[n / 2]
    } else {
        sorted[n / 2 - 1] + sorted[n / 2]
    };
    freq.iter()
        .filter(|&(_, &f)| f == top)
        .map(|(&c, _)| c)
        .min_by_key(|&c| ((2 * c).abs_diff(median2), c))
}

/// One model of a benchmark folder: its mesh and its human segmentations (`<id>_<k>.seg`,
/// ordered by k).
#[derive(Clone, Debug)]
pub struct BenchmarkModel {
    pub id: String,
    pub mesh: PathBuf,
    pub humans: Vec<PathBuf>,
}

/// A Princeton benchmark folder, in either layout:
/// - the shared subset's: `DIR/off/<id>.off` and `DIR/seg/<id>/<id>_<k>.seg`;
/// - the full benchmark's: `DIR/data/off/<id>.off` and `DIR/data/seg/Benchmark/<id>/<id>_<k>.seg`.
///
/// Models are ordered by numeric id; models without a human segmentation are left out.
pub fn open_benchmark(dir: &Path) -> Result<Vec<BenchmarkModel>> {
    let (off, seg) = if dir.join("off").is_dir() {
        (dir.join("off"), dir.join("seg"))
    } else if dir.join("data/off").is_dir() {
        (dir.join("data/off"), dir.join("data/seg/Benchmark"))
    } else {
        return Err(Error::input(
            dir,
            "not a segmentation benchmark folder (expected off/ and seg/, or data/off/ and data/seg/Benchmark/)",
        ));
    };
    let mut models = Vec::new();
    let entries = std::fs::read_dir(&off).map_err(|e| Error::input(&off, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| Error::input(&off, e))?;
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some("off") {
            continue;
        }
        let Some(id) = path.file_stem().and_then(|s| s.to_str()).map(str::to_owned) else {
            continue;
        };
        let hdir = seg.join(&id);
        let mut humans: Vec<(u64, PathBuf)> = Vec::new();
        if let Ok(rd) = std::fs::read_dir(&hdir) {
            for h in rd.flatten() {
                let hp = h.path();
                let Some(name) = hp.file_name().and_then(|s| s.to_str()) else {
                    continue;
                };
                let Some(k) = name
                    .strip_prefix(&format!("{id}_"))
                    .and_then(|r| r.strip_suffix(".seg"))
                    .and_then(|k| k.parse::<u64>().ok())
                else {
                    continue;
                };
                humans.push((k, hp));
            }
        }
        if humans.is_empty() {
            continue;
        }
        humans.sort();
        models.push(BenchmarkModel {
            id,
            mesh: path,
            humans: humans.into_iter().map(|(_, p)| p).collect(),
        });
    }
    models.sort_by(|a, b| {
        let na = a.id.parse::<u64>().ok();
        let nb = b.id.parse::<u64>().ok();
        na.cmp(&nb).then_with(|| a.id.cmp(&b.id))
    });
    if models.is_empty() {
        return Err(Error::input(dir, "no model with human segmentations found"));
    }
    Ok(models)
}

/// A benchmark model loaded for scoring: the raw mesh (file order, as the `.seg` files index
/// it), the evaluator's view of it, the prepared human segmentations and the benchmark's K.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    pub id: String,
    /// Raw mesh in file order.
    pub mesh: TriMesh,
    pub eval: EvalMesh,
    pub humans: Vec<PreparedSeg>,
    /// Segment count of each human segmentation.
    pub human_counts: Vec<usize>,
    /// The benchmark's K ([`benchmark_k`] of the human counts).
    pub k: usize,
}

impl LoadedModel {
    /// Reads the mesh and every human segmentation of `model`.
    pub fn load(model: &BenchmarkModel) -> Result<Self> {
        Self::load_with(model, &crate::io::ReadOptions::default())
    }

    /// [`LoadedModel::load`] with limits on the mesh read (`--max-vertices`).
    pub fn load_with(model: &BenchmarkModel, opts: &crate::io::ReadOptions) -> Result<Self> {
        let mesh = crate::io::load_mesh_with(&model.mesh, opts)?.mesh;
        let eval = EvalMesh::new(&mesh).map_err(|e| Error::input(&model.mesh, e))?;
        let mut humans = Vec::with_capacity(model.humans.len());
        let mut human_counts = Vec::with_capacity(model.humans.len());
        for h in &model.humans {
            let labels = read_seg(h, Some(mesh.n_faces()))?;
            human_counts.push(segment_count(&labels));
            humans.push(eval.prepare(&labels)?);
        }
        let k = benchmark_k(&human_counts)
            .ok_or_else(|| Error::input(&model.mesh, "no human segmentation"))?;
        Ok(LoadedModel {
            id: model.id.clone(),
            mesh,
            eval,
            humans,
            human_counts,
            k,
        })
    }

    /// Scores `labels` (#F, file order) against every human segmentation of the model and
    /// averages over them as the benchmark does ([`mean_metrics`]).
    pub fn score(&self, labels: &[usize]) -> Result<SegMetrics> {
        let c = self.eval.prepare(labels)?;
        let all: Vec<SegMetrics> = self
            .humans
            .iter()
            .map(|h| self.eval.compare(&c, h))
            .collect();
        Ok(mean_metrics(&all))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_rule_mode_then_median() {
        assert_eq!(benchmark_k(&[]), None);
        assert_eq!(benchmark_k(&[5, 5, 7]), Some(5));
        // 10 and 11 tie; median (11 + 11)/2 = 11
        assert_eq!(
            benchmark_k(&[10, 10, 10, 10, 11, 11, 11, 11, 12, 12]),
            Some(11)
        );
        // 11, 15, 17 tie at 2; the median is 14 → 15
        assert_eq!(
            benchmark_k(&[3, 6, 9, 10, 11, 11, 14, 15, 15, 16, 17, 17, 26]),
            Some(15)
        );
        // equidistant tie → the smaller
        assert_eq!(benchmark_k(&[2, 4]), Some(2));
    }

    #[test]
    fn seg_parse_rejects_garbage() {
        let p = Path::new("x.seg");
        assert_eq!(parse_seg("0\n1\n 2\n", p).unwrap(), vec![0, 1, 2]);
        assert!(parse_seg("0\n-1\n", p).is_err());
        assert!(parse_seg("0\nab\n", p).is_err());
    }
}
