//! Atomic file output: write to `<dir>/.<name>.tmp-<pid>`, flush, then rename over `<name>`.
//!
//! The process also remembers what it completed (files renamed into place, folders it created),
//! so an interrupted command can take back its whole set of outputs ([`discard_outputs`]): after
//! a SIGINT nothing of the run is left, neither a temporary nor the first files of a set.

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

/// What this process completed: files renamed into place and folders it created (in order).
struct Completed {
    files: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
}

/// Completed outputs, removed by [`discard_outputs`]. A file is renamed into place and
/// recorded under this lock, so once [`discard_outputs`] holds it every completed file is known.
static COMPLETED: Mutex<Completed> = Mutex::new(Completed {
    files: Vec::new(),
    dirs: Vec::new(),
});

fn completed() -> std::sync::MutexGuard<'static, Completed> {
    COMPLETED.lock().unwrap_or_else(|e| e.into_inner())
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
        let mut done = completed();
        crate::cancel::check()?;
        fs::rename(&tmp, path).map_err(io)?;
        done.files.push(path.to_path_buf());
        Ok(())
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

/// Removes every output of this process: the temporaries being written, the files completed
/// so far and the folders [`create_dir`] created (when empty). For an interrupted command, so it
/// leaves none of its outputs; a file that replaced an older one is removed too (the older
/// content was already gone). Does not wait for a writer that holds a registry at this instant
/// (then that registry is left alone).
pub fn discard_outputs() {
    remove_temporaries();
    if let Ok(mut done) = COMPLETED.try_lock() {
        remove_completed(&mut done);
    }
}

fn remove_completed(done: &mut Completed) {
    for f in done.files.drain(..) {
        let _ = fs::remove_file(f);
    }
    for d in done.dirs.drain(..).rev() {
        let _ = fs::remove_dir(d);
    }
}

/// [`discard_outputs`] that waits for the registries, then exits the process with `code` while
/// holding them, so no writer can create a temporary or complete a file in between (the
/// interrupt handler's deadline).
pub fn discard_outputs_and_exit(code: i32) -> ! {
    let mut p = pending();
    for t in p.drain(..) {
        let _ = fs::remove_file(t);
    }
    let mut done = completed();
    remove_completed(&mut done);
    std::process::exit(code)
}

/// Creates the output folder `dir` (and its parents) if missing, remembering the folders it
/// created for [`discard_outputs`].
pub fn create_dir(dir: &Path) -> Result<()> {
    crate::cancel::check()?;
    let missing: Vec<PathBuf> = dir
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .map(Path::to_path_buf)
        .collect();
    let mut done = completed();
    fs::create_dir_all(dir).map_err(|e| Error::output(dir, e))?;
    done.dirs.extend(missing.into_iter().rev());
    Ok(())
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
