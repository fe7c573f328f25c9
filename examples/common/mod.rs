//! Helpers shared by the examples (`mod common;`): the subspace cache that `godec_bits`
//! writes and `rank_bits` / `loc_glo_join` read.

use std::path::{Path, PathBuf};

/// The file name stem of the mesh at `mesh` (`armadillo` for `…/armadillo.obj`).
pub fn mesh_stem(mesh: &Path) -> String {
    mesh.file_stem().unwrap().to_string_lossy().to_string()
}

/// The cache file `CACHE/{stem}_{sub}_{what}.npy` of one subspace (`sub` = `local` or
/// `global`; `what` = `x` for the scaled subspace matrix, or another array of it).
pub fn cache_file(cache: &Path, stem: &str, sub: &str, what: &str) -> PathBuf {
    cache.join(format!("{stem}_{sub}_{what}.npy"))
}

/// The command line `MESH CACHE_DIR [more…]` of the cache examples: the two paths and the
/// remaining arguments; prints `usage` and exits with code 2 when MESH or CACHE_DIR is missing.
pub fn mesh_and_cache(usage: &str) -> (PathBuf, PathBuf, Vec<String>) {
    let mut args = std::env::args().skip(1);
    match (args.next(), args.next()) {
        (Some(mesh), Some(cache)) => (mesh.into(), cache.into(), args.collect()),
        _ => {
            eprintln!("usage: {usage}");
            std::process::exit(2);
        }
    }
}
