//! The `aerobot-physics` binary: exit codes for SIGTERM (0), a duration run (0), a broken
//! URDF (1) and an invalid argument (2).
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_aerobot-physics");

fn physics(prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.arg("--urdf")
        .arg(urdf())
        .arg("--iceoryx-prefix")
        .arg(prefix)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

#[test]
fn sigterm_ends_a_realtime_run_with_exit_code_0() {
    let prefix = unique_prefix("bs");
    let ready = std::env::temp_dir().join(format!("{prefix}ready"));
    let child = physics(
        &prefix,
        &[
            "--clock",
            "realtime",
            "--ready-file",
            ready.to_str().unwrap(),
        ],
    )
    .spawn()
    .unwrap();
    let start = Instant::now();
    while !ready.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "never became ready"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{log}");
    assert!(
        log.contains("Signal"),
        "the summary says why it stopped: {log}"
    );
    let _ = std::fs::remove_file(&ready);
    finish(&prefix);
}

#[test]
fn exit_codes_of_duration_runs_and_errors() {
    let prefix = unique_prefix("be");
    let out = physics(&prefix, &["--clock", "realtime", "--duration", "0.02"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let out = physics(&prefix, &["--rate-hz", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate-hz 0"));

    let out = Command::new(BIN)
        .args([
            "--urdf",
            "/nonexistent/robot.urdf",
            "--iceoryx-prefix",
            &prefix,
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/robot.urdf"));
    finish(&prefix);
}
