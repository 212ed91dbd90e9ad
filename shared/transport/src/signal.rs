//! Process-wide stop latch fed by iceoryx2's SIGINT/SIGTERM handler.

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2_bb_posix::signal::SignalHandler;
use thiserror::Error;

/// SIGINT or SIGTERM was received: leave the main loop and exit with code 0.
///
/// Returned by [`crate::Transport::wait`]; once it has been observed every later wait in the
/// process returns it as well (the request is latched).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("termination requested (SIGINT/SIGTERM)")]
pub struct Stop;

static STOP: AtomicBool = AtomicBool::new(false);

/// `true` once SIGINT or SIGTERM has been received by this process (after the first
/// [`crate::Transport::open`], which installs the handlers). Cheap enough to call every tick:
/// an atomic load, plus a lock of iceoryx2's signal-handler mutex until a signal arrives.
pub fn stop_requested() -> bool {
    if STOP.load(Ordering::Relaxed) {
        return true;
    }
    // Reads and resets iceoryx2's "last signal"; we latch the answer so it is never lost.
    if SignalHandler::termination_requested() {
        latch_stop();
        return true;
    }
    false
}

/// Latched value only (no signal-handler access): for hot spin loops between real polls.
pub(crate) fn stop_latched() -> bool {
    STOP.load(Ordering::Relaxed)
}

pub(crate) fn latch_stop() {
    STOP.store(true, Ordering::Relaxed);
}

/// Installs iceoryx2's handlers for SIGINT/SIGTERM (and the other non-fatal signals it
/// captures) now, instead of lazily at the first wait, so a signal arriving between start-up
/// and the first wait is not fatal. Idempotent.
pub(crate) fn install_handlers() {
    // The first access creates the handler singleton, which registers the handlers.
    let _ = stop_requested();
}
