//! Ctrl-C (SIGINT) as a request to stop: the binary's signal thread sets one flag,
//! and the stages that can run long check it where they already count their work
//! (the symbolic [`Budget`](super::Budget) at every term product, the batch
//! loop before it starts a file), so an interrupted derivation ends with an error that
//! names the stage and how far it got, and the run exits with [`STATUS`].

use std::sync::atomic::{AtomicBool, Ordering};

/// The exit status of an interrupted run: 128 + SIGINT (2), the shell's convention.
pub const STATUS: u8 = 130;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Whether an interrupt was requested (one relaxed load: cheap enough for a hot loop).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Requests the stop (the signal thread; tests).
pub fn request() {
    REQUESTED.store(true, Ordering::Relaxed);
}
