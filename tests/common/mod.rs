//! Helpers shared by the integration tests (`mod common;` in each test file that uses them).

use std::path::{Path, PathBuf};

/// A fresh, empty directory `meshsal-{name}-{pid}` under the system temp dir, removed with
/// everything in it when dropped (also when the test fails), so repeated `cargo test` runs
/// leave nothing behind. Derefs to its `Path`.
pub struct TmpDir(PathBuf);

impl TmpDir {
    /// Creates the directory (emptied first, if an earlier process of the same pid left it).
    pub fn new(name: &str) -> TmpDir {
        let d = std::env::temp_dir().join(format!("meshsal-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TmpDir(d)
    }
}

impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl std::ops::Deref for TmpDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TmpDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for TmpDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}
