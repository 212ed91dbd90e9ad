//! Issue 3: the real process set in lockstep (`tests/scenarios/kill_estimator.toml`), the
//! estimator killed with SIGKILL at 1.0 s simulated. The physics reports missed commands (and
//! brakes), the launcher exits non-zero naming the dead process, and no shared-memory or
//! iceoryx2 file of the run remains once the launcher has exited.
//!
//! Needs the release binaries next to this test's executable (`cargo test --release -p
//! aerobot-tests --test kill` after `cargo build --release --workspace --bins`).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_tests::launch_run;
use aerobot_transport::{IOX_ROOT, leftovers, run_prefix};
use std::path::Path;

fn json_u64(text: &str, key: &str) -> u64 {
    let v: serde_json::Value = serde_json::from_str(text).expect("JSON");
    v[key].as_u64().unwrap_or_else(|| panic!("{key} in {text}"))
}

#[test]
fn killing_the_estimator_is_reported_and_leaves_nothing_behind() {
    let out = std::env::temp_dir().join(format!("aerobot-kill-test-{}", std::process::id()));
    let child = launch_run("tests/scenarios/kill_estimator.toml", &out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("launcher runs");
    let prefix = run_prefix("kill-estimator", child.id());
    let result = child.wait_with_output().expect("launcher exits");
    let stderr = String::from_utf8_lossy(&result.stderr);
    let run = out.join("kill-estimator");

    // The launcher fails, naming the estimator and how it died.
    assert!(!result.status.success(), "launcher succeeded:\n{stderr}");
    assert!(
        stderr.contains("error: estimator exited during the run with signal: 9 (SIGKILL)"),
        "{stderr}"
    );
    assert!(
        stderr.contains("last heartbeat #"),
        "who stopped and when: {stderr}"
    );
    // The physics noticed: it counted missed commands and braked.
    let summary = std::fs::read_to_string(run.join("logs/physics.summary.json")).expect("summary");
    let missed = json_u64(&summary, "missed_commands");
    assert!(
        missed >= 20,
        "physics missed only {missed} commands: {summary}"
    );
    assert!(json_u64(&summary, "safe_mode_entries") >= 1, "{summary}");
    assert_eq!(json_u64(&summary, "lift_offs"), 0, "{summary}");
    let physics_log = std::fs::read_to_string(run.join("logs/physics.log")).unwrap();
    assert!(physics_log.contains("peer gone"), "{physics_log}");
    assert!(stderr.contains("physics summary: {"), "{stderr}");
    // The event log has the kill and the death, at 1.0 s simulated.
    let events = std::fs::read_to_string(run.join("events.jsonl")).unwrap();
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"killed\"") && l.contains("\"sim_s\":1.0")),
        "{events}"
    );
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"died\"") && l.contains("estimator"))
    );
    // Nothing of the run remains.
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "files of {prefix} remain: {left:#?}");
    assert!(
        !Path::new(IOX_ROOT).join(&prefix).exists(),
        "root folder of the run remains"
    );
    std::fs::remove_dir_all(&out).ok();
}
