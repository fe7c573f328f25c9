//! Reading a saliency folder written by `meshsal saliency` (the contract of issue 3):
//! `DIR/local.npy` and `DIR/global.npy`, f64, one value per input vertex in file order.

use meshsal::io::npy::read_npy;
use meshsal::{Error, Result};
use std::path::Path;

/// Reads `DIR/<field>.npy` (`field` = `local` or `global`) and checks it holds one finite value
/// per input vertex (`n_input_vertices`).
pub fn read_field(dir: &Path, field: &str, n_input_vertices: usize) -> Result<Vec<f64>> {
    if !dir.is_dir() {
        return Err(Error::input(
            dir,
            "not a saliency folder (run `meshsal saliency` first)",
        ));
    }
    let path = dir.join(format!("{field}.npy"));
    let (shape, values) = read_npy(&path)?;
    let n: usize = shape.iter().product();
    if shape.len() > 2 || n != n_input_vertices || (shape.len() == 2 && shape[1] != 1) {
        return Err(Error::input(
            &path,
            format!(
                "shape {shape:?} does not hold one value per vertex of the mesh ({n_input_vertices})"
            ),
        ));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(Error::input(&path, "non-finite saliency value"));
    }
    Ok(values)
}
