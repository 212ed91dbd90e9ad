//! Shared parts of the `fuzz_*` proptest harnesses: every harness runs `ci_cases` cases in
//! the test command and more by hand (`PROPTEST_CASES=N`), and a property that hangs fails
//! the binary instead of stalling CI.

use proptest::test_runner::Config;
use std::sync::mpsc::{RecvTimeoutError, Sender, channel};
use std::time::Duration;

/// The proptest configuration: `ci_cases` cases unless `PROPTEST_CASES` says otherwise.
#[must_use]
pub fn config(ci_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(ci_cases);
    Config {
        cases,
        ..Config::default()
    }
}

/// Aborts the test binary if the returned sender is not dropped within `limit` (hold it for
/// the property's duration: a hang is a failure too). `harness` names it in the message.
#[must_use]
pub fn watchdog(harness: &'static str, limit: Duration) -> Sender<()> {
    let (tx, rx) = channel::<()>();
    std::thread::spawn(move || {
        if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(limit) {
            eprintln!("{harness}: a property ran longer than {limit:?}: a hang");
            std::process::abort();
        }
    });
    tx
}
