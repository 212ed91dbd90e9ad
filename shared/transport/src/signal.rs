//! Process-wide stop latch, set by our own SIGINT/SIGTERM handler.
//!
//! iceoryx2's `SignalHandler` captures the non-fatal signals into an atomic, but reading it
//! (`SignalHandler::termination_requested`) locks the handler's process-wide mutex. Asked
//! every wait, that put a mutex lock in every 1 kHz cycle. So, once iceoryx2's handlers are
//! in place, [`install_handlers`] puts ours in front of them for SIGINT and SIGTERM: it sets
//! [`STOP`] (an async-signal-safe atomic store) and then calls iceoryx2's handler, so the
//! node's own waits still see the request. [`stop_requested`] is then one atomic load.

use std::sync::Once;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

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
/// `true` once our handler is in front of iceoryx2's for both signals.
static OWN_HANDLERS: AtomicBool = AtomicBool::new(false);
/// The handlers ours replaced (`sa_sigaction` as an address), SIGINT's and SIGTERM's.
static PREVIOUS_INT: AtomicUsize = AtomicUsize::new(libc::SIG_DFL);
static PREVIOUS_TERM: AtomicUsize = AtomicUsize::new(libc::SIG_DFL);
/// Whether each replaced handler took `(signal, info, context)` (`SA_SIGINFO`).
static PREVIOUS_INT_SIGINFO: AtomicBool = AtomicBool::new(false);
static PREVIOUS_TERM_SIGINFO: AtomicBool = AtomicBool::new(false);

/// `true` once SIGINT or SIGTERM has been received by this process (after the first
/// [`crate::Transport::open`], which installs the handlers). One atomic load: it locks
/// nothing and makes no system call, so it may be asked every tick.
pub fn stop_requested() -> bool {
    if STOP.load(Ordering::Relaxed) {
        return true;
    }
    // Before our handlers are in (no transport opened yet), or if they could not be
    // installed: ask iceoryx2 (locks its mutex; reads and resets its "last signal", so the
    // answer is latched and never lost).
    if !OWN_HANDLERS.load(Ordering::Relaxed) && SignalHandler::termination_requested() {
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
/// and the first wait is not fatal; then puts ours in front of them for SIGINT and SIGTERM.
/// Idempotent.
pub(crate) fn install_handlers() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The first access creates iceoryx2's handler singleton, which registers its handlers.
        let _ = stop_requested();
        let chained = chain(libc::SIGINT, &PREVIOUS_INT, &PREVIOUS_INT_SIGINFO)
            && chain(libc::SIGTERM, &PREVIOUS_TERM, &PREVIOUS_TERM_SIGINFO);
        if chained {
            OWN_HANDLERS.store(true, Ordering::Relaxed);
        } else {
            tracing::warn!(
                "could not install the SIGINT/SIGTERM stop handler (sigaction failed); \
                 every wait asks iceoryx2's signal handler instead"
            );
        }
    });
}

/// Replaces `signal`'s handler by [`on_termination`], keeping the old one in `previous`.
fn chain(signal: libc::c_int, previous: &AtomicUsize, previous_siginfo: &AtomicBool) -> bool {
    // SAFETY: zeroed `sigaction` structs are valid (empty mask, no flags); `sigaction` reads
    // `new` and writes `old`, both valid for the call.
    unsafe {
        let mut old: libc::sigaction = core::mem::zeroed();
        if libc::sigaction(signal, core::ptr::null(), &mut old) != 0 {
            return false;
        }
        // Store the old handler before ours can run.
        previous.store(old.sa_sigaction, Ordering::SeqCst);
        previous_siginfo.store(old.sa_flags & libc::SA_SIGINFO != 0, Ordering::SeqCst);
        let mut new: libc::sigaction = core::mem::zeroed();
        new.sa_sigaction = on_termination as *const () as libc::sighandler_t;
        // Keep iceoryx2's SA_RESTART (interrupted calls are repeated) and mask.
        new.sa_flags = (old.sa_flags & libc::SA_RESTART) | libc::SA_SIGINFO;
        new.sa_mask = old.sa_mask;
        libc::sigaction(signal, &new, core::ptr::null_mut()) == 0
    }
}

/// Our SIGINT/SIGTERM handler: latch the stop, then run the handler it replaced.
/// Async-signal-safe: atomic loads and stores, and a call of the replaced handler.
extern "C" fn on_termination(
    signal: libc::c_int,
    info: *mut libc::siginfo_t,
    context: *mut libc::c_void,
) {
    STOP.store(true, Ordering::SeqCst);
    let (previous, siginfo) = if signal == libc::SIGINT {
        (&PREVIOUS_INT, &PREVIOUS_INT_SIGINFO)
    } else {
        (&PREVIOUS_TERM, &PREVIOUS_TERM_SIGINFO)
    };
    let handler = previous.load(Ordering::SeqCst);
    if handler == libc::SIG_DFL || handler == libc::SIG_IGN {
        // Our latch is the stop; the default action (termination) is what iceoryx2's handler
        // exists to prevent, so it is not taken here either.
        return;
    }
    // SAFETY: `handler` is the address `sigaction` reported for this signal, a function of
    // the signature its SA_SIGINFO flag names.
    unsafe {
        if siginfo.load(Ordering::SeqCst) {
            let f: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
                core::mem::transmute(handler);
            f(signal, info, context);
        } else {
            let f: extern "C" fn(libc::c_int) = core::mem::transmute(handler);
            f(signal);
        }
    }
}
