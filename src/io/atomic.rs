//! Atomic file output: write to `<dir>/.<name>.tmp-<pid>`, flush, then rename over `<name>`.

use crate::error::{Error, Result};
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files currently being written, removed by [`remove_temporaries`]
/// (the interrupt handler calls it so a SIGINT leaves nothing half-written). A temporary is
/// created and registered under this lock, so once [`remove_temporaries`] holds it no new one
/// can appear.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// Writes `path` atomically: `fill` writes the content into a buffered writer on a temporary
/// file next to `path`; on success the file is synced and renamed to `path`, on any error the
/// temporary is removed and `path` is left as it was. Once a cancellation was requested
/// ([`crate::cancel`]) nothing new is renamed into place: the write returns the `interrupted`
/// error and leaves `path` as it was.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    crate::cancel::check()?;
    let tmp = temp_path(path);
    let file = {
        let mut p = pending();
        let file = File::create(&tmp).map_err(|e| Error::output(path, e))?;
        p.push(tmp.clone());
        file
    };
    let result = (|| -> Result<()> {
        let io = |e: std::io::Error| Error::output(path, e);
        let mut w = BufWriter::with_capacity(1 << 20, file);
        fill(&mut w).map_err(io)?;
        w.flush().map_err(io)?;
        let file = w.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        crate::cancel::check()?;
        fs::rename(&tmp, path).map_err(io)
    })();
    pending().retain(|p| p != &tmp);
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Removes every temporary file still being written, without waiting for a writer that holds
/// the registry at this instant (then nothing is removed).
pub fn remove_temporaries() {
    let paths = match PENDING.try_lock() {
        Ok(p) => p.clone(),
        Err(std::sync::TryLockError::Poisoned(e)) => e.into_inner().clone(),
        Err(std::sync::TryLockError::WouldBlock) => return,
    };
    for p in paths {
        let _ = fs::remove_file(p);
    }
}

/// For an exit that does not wait for the writers (the interrupt handler's deadline): removes
/// every temporary, then exits the process with `code` while holding the registry, so no
/// writer can create a new temporary in between.
pub fn remove_temporaries_and_exit(code: i32) -> ! {
    let mut p = pending();
    for t in p.drain(..) {
        let _ = fs::remove_file(t);
    }
    std::process::exit(code)
}

/// Creates the output folder `dir` (and its parents) if missing.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| Error::output(dir, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("meshsal-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.txt");
        write_bytes_atomic(&p, b"first").unwrap();
        let r = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"first");
        let left: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "temporary removed");
        fs::remove_dir_all(&dir).unwrap();
    }
}
