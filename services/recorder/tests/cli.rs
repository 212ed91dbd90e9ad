//! The `aerobot-record` binary: exit codes, summary line, signals, export.
#![allow(clippy::unwrap_used)]

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_recording::{TOPIC_COUNT, read_recording};
use aerobot_transport::{ENV_PREFIX, Transport, TransportConfig};
use common::{prefix, temp_dir};

const BIN: &str = env!("CARGO_BIN_EXE_aerobot-record");

fn cleanup(prefix: &str) {
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
}

#[test]
fn run_with_a_duration_prints_the_summary_and_writes_the_files() {
    let prefix = prefix("cd");
    let dir = temp_dir("cd");
    let out = dir.join("sub").join("rec.mcap");
    let ready = dir.join("ready");
    std::fs::write(&ready, b"stale").unwrap();
    let output = Command::new(BIN)
        .args(["run", "--duration-s", "0.5", "--out"])
        .arg(&out)
        .arg("--ready-file")
        .arg(&ready)
        .env(ENV_PREFIX, &prefix)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["topics"].as_object().unwrap().len(), TOPIC_COUNT);
    assert_eq!(summary["topics"]["aerobot/sensor"]["received"], 0);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sub/rec.summary.json")).unwrap())
            .unwrap();
    assert_eq!(file, summary);
    assert_eq!(std::fs::read(&ready).unwrap(), b"", "a fresh ready file");
    // Only the recorder's own heartbeats (10 Hz) are in the file.
    let rec = read_recording(&out).unwrap();
    assert_eq!(rec.total(), rec.heartbeat.len());
    assert!(rec.heartbeat.len() >= 2, "{}", rec.heartbeat.len());
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sigterm_stops_the_recorder_cleanly() {
    let prefix = prefix("ct");
    let dir = temp_dir("ct");
    let out = dir.join("rec.mcap");
    let ready = dir.join("ready");
    let child = Command::new(BIN)
        .args(["run", "--out"])
        .arg(&out)
        .arg("--ready-file")
        .arg(&ready)
        .env(ENV_PREFIX, &prefix)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !ready.exists() {
        assert!(start.elapsed() < Duration::from_secs(20), "no ready file");
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let output = child.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(
        summary["topics"]["aerobot/heartbeat"]["received"]
            .as_u64()
            .unwrap()
            >= 1
    );
    read_recording(&out).unwrap();
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn an_unwritable_output_fails_naming_the_file() {
    let prefix = prefix("cu");
    let dir = temp_dir("cu");
    std::fs::write(dir.join("blocker"), b"x").unwrap();
    let out = dir.join("blocker").join("rec.mcap");
    let output = Command::new(BIN)
        .args(["run", "--duration-s", "0.2", "--out"])
        .arg(&out)
        .env(ENV_PREFIX, &prefix)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!(
            "aerobot-record: error: cannot create recording file {}",
            out.display()
        )),
        "{stderr}"
    );
    assert!(output.stdout.is_empty());
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_arguments_exit_2_and_export_writes_csv() {
    let output = Command::new(BIN)
        .args(["run", "--out", "x.mcap", "--duration-s", "nan"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("expected a finite duration > 0"));

    let dir = temp_dir("ce");
    let mcap = dir.join("r.mcap");
    let mut w = aerobot_recording::RecordingWriter::create(&mcap).unwrap();
    for seq in 1..=3 {
        let mut s = aerobot_msgs::SensorSample::default();
        s.header.seq = seq;
        w.write(&aerobot_recording::Sample::Sensor(s)).unwrap();
    }
    w.finish().unwrap();
    let csv = dir.join("csv");
    let output = Command::new(BIN)
        .arg("export")
        .arg(&mcap)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let listing: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(listing["files"].as_array().unwrap().len(), TOPIC_COUNT);
    assert_eq!(listing["files"][0]["rows"], 3);
    let text = std::fs::read_to_string(csv.join("sensor.csv")).unwrap();
    assert_eq!(text.lines().count(), 4);
    assert_eq!(
        std::fs::read_to_string(csv.join("plan.csv"))
            .unwrap()
            .lines()
            .count(),
        1
    );

    let output = Command::new(BIN)
        .arg("export")
        .arg(dir.join("missing.mcap"))
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("missing.mcap"));
    std::fs::remove_dir_all(dir).unwrap();
}
