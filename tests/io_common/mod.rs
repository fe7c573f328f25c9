//! Helpers shared by the io_* integration tests: a temporary folder and a reference mesh.
#![allow(dead_code, unused_imports)]

use meshsal::TriMesh;
use std::path::{Path, PathBuf};

/// A fresh temporary folder for one test ([`super::common::TmpDir`]: removed when dropped).
pub fn tmp_dir(test: &str) -> super::common::TmpDir {
    super::common::TmpDir::new(test)
}

/// Writes `bytes` to `dir/name` and returns the path.
pub fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

pub use meshsal::testdata::corpus::{obj_text, off_text, sphere};

/// `m`'s vertices listed twice (copy 2 at offset #V) and faces `faces` over them.
pub fn doubled(m: &TriMesh, faces: Vec<[usize; 3]>) -> TriMesh {
    let mut v = m.vertices.clone();
    v.extend_from_slice(&m.vertices);
    TriMesh::new(v, faces)
}
