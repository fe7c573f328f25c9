//! Reading a saliency folder written by `meshsal saliency` (the contract of issue 3):
//! `DIR/local.npy` and `DIR/global.npy`, f64, one value per input vertex in file order; or
//! computing the same fields with the pipeline when no folder is given.

use super::Ctx;
use meshsal::TriMesh;
use meshsal::io::npy::read_npy;
use meshsal::saliency::{Params, saliency_mesh};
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

/// The local and global saliency of a clean mesh computed by the pipeline
/// ([`meshsal::saliency::saliency_mesh`], default [`Params`] with the command's thread count),
/// for the commands that take `--saliency DIR` and compute it themselves without one.
///
/// - `mesh` a clean mesh (#V vertices)
/// - returns (local, global), each #V per clean vertex
pub fn compute(mesh: &TriMesh, params: Params, ctx: &Ctx) -> Result<(Vec<f64>, Vec<f64>)> {
    ctx.progress.info(format!(
        "computing the saliency ({} vertices; pass --saliency DIR to reuse a `meshsal saliency` folder)",
        mesh.n_vertices()
    ));
    let s = saliency_mesh(mesh, &params, &ctx.progress)?;
    Ok((s.local, s.global))
}

/// Default pipeline [`Params`] with `threads` workers.
pub fn default_params(threads: usize) -> Params {
    Params {
        threads,
        ..Params::default()
    }
}
