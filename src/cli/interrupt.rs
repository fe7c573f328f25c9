//! SIGINT / SIGTERM: stop promptly, leave no partial output, exit with 128 + the signal number
//! (130 for SIGINT, 143 for SIGTERM).
//!
//! The first signal sets the library's cancellation flag ([`meshsal::cancel`]); the running
//! stage returns `interrupted` at its next block or iteration boundary and [`finish`] reports
//! it. If the process is still running [`GRACE`] later (a stage without checks), or on a second
//! signal, the handler removes the temporary files itself and exits. Either way the outputs the
//! command had already completed, and the folders it created, are removed too: an interrupted
//! run leaves nothing ([`meshsal::io::atomic::discard_outputs`]).

use meshsal::cancel;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// How long a cooperative stop may take before the handler exits on its own.
pub const GRACE: Duration = Duration::from_millis(1000);

static ANNOUNCED: AtomicBool = AtomicBool::new(false);

fn signal_name(sig: i32) -> String {
    match sig {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

/// The exit code for signal `sig`: 128 + sig.
pub fn exit_code(sig: i32) -> i32 {
    128 + sig
}

/// Prints the one line about the interrupt (once per process, whoever gets there first).
fn announce(sig: i32) {
    if !ANNOUNCED.swap(true, Ordering::SeqCst) {
        eprintln!(
            "meshsal: interrupted by {}; partial output removed (exit code {})",
            signal_name(sig),
            exit_code(sig)
        );
    }
}

/// Removes the temporaries and exits now (deadline passed, or a second signal).
fn force_exit(sig: i32) -> ! {
    announce(sig);
    meshsal::io::atomic::discard_outputs_and_exit(exit_code(sig))
}

/// Installs the handler thread. Without it (non-Unix) signals keep their default action.
pub fn install() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        std::thread::spawn(move || {
            for sig in signals.forever() {
                if cancel::is_requested() {
                    force_exit(sig);
                }
                cancel::request_signal(sig);
                std::thread::spawn(move || {
                    std::thread::sleep(GRACE);
                    force_exit(sig)
                });
            }
        });
    }
}

/// After the command returned: if a signal arrived, remove the temporaries and every output the
/// command had completed (and the folders it created), announce it and give its exit code (whatever the command returned).
pub fn finish() -> Option<i32> {
    let sig = cancel::signal()?;
    meshsal::io::atomic::discard_outputs();
    announce(sig);
    Some(exit_code(sig))
}
