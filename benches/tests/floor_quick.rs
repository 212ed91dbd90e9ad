//! The floor of the full loop for three seconds: the three floor nodes (this benchmark's own
//! binary) move real samples over iceoryx2 at 1 kHz, the latency analysis and the CPU samples
//! fill, and the report has the ratio table. Then the lockstep throughput of one short
//! scenario, when the stack's binaries are built beside this one (as in CI). Nothing of the
//! floor chain may remain in `/dev/shm` or the iceoryx2 root afterwards.
#![allow(clippy::unwrap_used)]
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const EXE: &str = env!("CARGO_BIN_EXE_aerobot-bench");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn three_seconds_of_the_floor_chain_are_measured_like_the_stack() {
    let out = std::env::temp_dir().join(format!("aerobot-floor-quick-{}", std::process::id()));
    let child = Command::new(EXE)
        .current_dir(root())
        .args(["loop", "--configs", "floor", "--duration", "3", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The floor chain's iceoryx2 prefix is the bench process's pid.
    let prefix = format!("aerobot_floor_{}_", child.id());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let left = aerobot_transport::leftovers(&prefix);
    assert!(left.is_empty(), "the floor chain left {left:?}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    let floor = &report["loops"][0];
    assert_eq!(floor["config"]["name"], "floor");
    let stats = &floor["stats"];
    // Three seconds at 1 kHz, each tick answered (a loaded machine may miss a few).
    let ticks = stats["ticks"].as_u64().unwrap();
    assert!((2900..=3001).contains(&ticks), "{ticks} ticks");
    assert!(
        stats["applied_in_time_fraction"].as_f64().unwrap() > 0.5,
        "{stats}"
    );
    assert!(stats["sensor_to_command"]["p50_ns"].as_u64().unwrap() > 0);
    for p in ["physics", "estimator", "controller"] {
        let us = floor["cpu"][p]["us_per_cycle"].as_f64().unwrap();
        assert!(us > 0.0 && us < 1000.0, "{p}: {us} µs per cycle");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| floor |"), "{md}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_lockstep_run_is_timed_two_ways() {
    let launcher = Path::new(EXE).with_file_name("aerobot-launch");
    if !launcher.exists() {
        eprintln!(
            "skipped: {} is not built (cargo build --release --bins builds it)",
            launcher.display()
        );
        return;
    }
    let out = std::env::temp_dir().join(format!("aerobot-lockstep-quick-{}", std::process::id()));
    let o = Command::new(EXE)
        .current_dir(root())
        .args([
            "lockstep",
            "--quick",
            "--scenarios",
            "launch/scenarios/hold.toml",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    let run = &report["lockstep"][0];
    let (sim, stepping, total) = (
        run["sim_s"].as_f64().unwrap(),
        run["stepping_wall_s"].as_f64().unwrap(),
        run["total_wall_s"].as_f64().unwrap(),
    );
    assert!(sim > 0.0 && stepping > 0.0 && total > stepping, "{run}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Lockstep throughput"), "{md}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn an_unknown_lockstep_scenario_exits_2() {
    let o = Command::new(EXE)
        .current_dir(root())
        .args([
            "lockstep",
            "--scenarios",
            "no/such.toml",
            "--out",
            "/tmp/aerobot-x",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such.toml"));
}
