//! Where the shared research data lives (`../shared` beside the project, or `$MESHSAL_SHARED`).
//!
//! The meshes there are research-use data: read from that folder, never copied into the project.
//! Tests that need it call [`shared_dir`] and skip with a printed notice when it is absent.

pub mod corpus;

use std::path::PathBuf;

/// The shared folder: `$MESHSAL_SHARED` if set, else `<crate root>/../shared`; `None` if absent.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("MESHSAL_SHARED") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"),
    };
    dir.join("data").is_dir().then_some(dir)
}

/// `shared/data/meshes/<name>`, if the shared folder is present.
pub fn shared_mesh(name: &str) -> Option<PathBuf> {
    shared_dir().map(|d| d.join("data/meshes").join(name))
}

/// `shared/reference/<case>/`, if the shared folder is present.
pub fn reference_dir(case: &str) -> Option<PathBuf> {
    shared_dir().map(|d| d.join("reference").join(case))
}

/// For tests: the shared folder, or `None` after printing a skip notice naming `test`.
pub fn shared_or_skip(test: &str) -> Option<PathBuf> {
    let d = shared_dir();
    if d.is_none() {
        eprintln!(
            "SKIP {test}: ../shared (or $MESHSAL_SHARED) not found; this test needs the shared data"
        );
    }
    d
}
