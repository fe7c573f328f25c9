//! Cooperative cancellation: a process-wide flag that long stages poll at block and iteration
//! boundaries (spectrum iterations, the O(n²) feature stream's blocks, GoDec iterations), so an
//! interrupted run stops within about a second instead of finishing the stage.
//!
//! The command line's signal handler calls [`request_signal`] on SIGINT / SIGTERM; a stage that
//! sees the flag returns [`interrupted`] (kind `Other`), which unwinds through `?` to the CLI,
//! where the temporaries are removed and the process exits with 128 + the signal number
//! (130 for SIGINT, 143 for SIGTERM). Library users may call [`request`] from their own code
//! (e.g. a GUI's cancel button) and [`reset`] before the next run.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The message of the error that cancelled stages return.
pub const INTERRUPTED: &str = "interrupted";

/// Asks every running stage to stop at its next check.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// [`request`] on behalf of signal number `signal` (remembered for the exit code; the first
/// signal wins).
pub fn request_signal(signal: i32) {
    let _ = SIGNAL.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst);
    request();
}

/// Whether a cancellation was requested.
#[inline]
pub fn is_requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// The signal number passed to [`request_signal`], if any.
pub fn signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Clears the flag (for library users that run several jobs in one process).
pub fn reset() {
    SIGNAL.store(0, Ordering::SeqCst);
    REQUESTED.store(false, Ordering::SeqCst);
}

/// The error a cancelled stage returns: kind `Other`, message `"interrupted"`.
pub fn interrupted() -> Error {
    Error::other(INTERRUPTED)
}

/// `Err(interrupted())` once a cancellation was requested, else `Ok(())`. Cheap (one relaxed
/// atomic load): call it at every block or iteration boundary.
#[inline]
pub fn check() -> Result<()> {
    if is_requested() {
        Err(interrupted())
    } else {
        Ok(())
    }
}

/// Whether `e` is the error of a cancelled stage.
pub fn is_interrupted(e: &Error) -> bool {
    e.kind == crate::ErrorKind::Other && e.message == INTERRUPTED
}
