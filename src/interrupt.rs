//! Ctrl-C (SIGINT, and SIGTERM) as a request, not a kill: long runs poll
//! [`requested`] once per step or iteration, finish the step they are in, write a
//! checkpoint, a summary marked "interrupted" and whole CSV lines, and return
//! [`Interrupted`] so the binary exits non-zero.
//!
//! A second Ctrl-C while the first is being honoured exits at once (status 130,
//! the shell's convention for SIGINT), so a run stuck in one long step can still be
//! stopped.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

static REQUESTED: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Exit status of a run stopped by a second Ctrl-C (128 + SIGINT).
pub const FORCED_EXIT: i32 = 130;

/// Install the handler (idempotent). Library users that want Ctrl-C to stop runs
/// gracefully call this once; the `granflow` binary does it at start-up. Failing
/// to install (another handler is already set by the embedding program) leaves
/// the default behaviour, which is reported, not fatal.
pub fn install() {
    INSTALL.call_once(|| {
        let set = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::SeqCst) {
                std::process::exit(FORCED_EXIT);
            }
            eprintln!("\ninterrupt: finishing the current step, then writing a checkpoint (Ctrl-C again to quit at once)");
        });
        if let Err(e) = set {
            eprintln!("warning: Ctrl-C handler not installed ({e}); Ctrl-C will stop runs without a checkpoint");
        }
    });
}

/// Whether an interrupt has been requested since start-up (or the last [`reset`]).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Request an interrupt from code (tests, or an embedding program's own signal).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Clear a request (tests; a sweep that handles one run's interrupt itself).
pub fn reset() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// The error a run returns when it stopped on an interrupt after writing its state.
#[derive(Debug, thiserror::Error)]
#[error("interrupted: {what} (state written to {})", checkpoint.display())]
pub struct Interrupted {
    /// Where the run stood, e.g. "step 12000 of 50000" or "iteration 140".
    pub what: String,
    /// The checkpoint to `--restart` from.
    pub checkpoint: std::path::PathBuf,
}
