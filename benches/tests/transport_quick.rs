//! The transport benchmark for a fraction of a second: every mechanism moves real samples
//! between two processes (or threads), the histograms fill, the ratios to the socket baseline
//! exist, the report files are written and no iceoryx2 resource of the run is left behind.
#![allow(clippy::unwrap_used)]
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use aerobot_benches::codec::SampleKind;
use aerobot_benches::report::{BenchReport, MachineInfo, write_report};
use aerobot_benches::transport::{
    Mechanism, Pacing, Placement, TransportBenchConfig, run_transport_bench,
};

const EXE: &str = env!("CARGO_BIN_EXE_aerobot-bench");

#[test]
fn short_transport_bench_fills_histograms_and_writes_the_report() {
    let mut cfg = TransportBenchConfig::new(PathBuf::from(EXE), Duration::from_millis(150), 200);
    cfg.samples = vec![SampleKind::Command];
    cfg.placements = vec![Placement::SplitCores];
    cfg.flat_max_duration = Duration::from_millis(200);
    cfg.warmup = 5;
    cfg.iox_prefix = format!("aerobot_benchtest_{}_", std::process::id());
    cfg.socket_dir = std::env::temp_dir().join(format!("aerobot-benchtest-{}", std::process::id()));
    let mut seen = 0;
    let t = run_transport_bench(&cfg, |_| seen += 1).unwrap();
    assert_eq!(seen, Mechanism::ALL.len() * 2);
    assert_eq!(t.cases.len(), Mechanism::ALL.len() * 2);
    for c in &t.cases {
        assert!(c.skipped.is_none());
        let what = format!("{} {}", c.mechanism.name(), c.pacing.name());
        // Busy-polling on a loaded 2-CPU machine can take tens of ms per round trip (each
        // spinner waits for the time slice of whatever else runs there): only ask for data.
        assert!(c.round_trip.count >= 3, "{what}: {:?}", c.round_trip);
        assert!(
            c.round_trip.p50_ns > 0 && c.round_trip.p50_ns <= c.round_trip.max_ns,
            "{what}"
        );
        assert!(
            c.one_way.count > 0 && c.one_way.p50_ns <= c.round_trip.p50_ns * 2,
            "{what}: {:?}",
            c.one_way
        );
        assert!(
            c.round_trip_histogram
                .as_ref()
                .is_some_and(|h| h.len() == c.round_trip.count)
        );
        if c.pacing == Pacing::Hz1000 {
            // ~150 ticks of 1 ms (minus warm-up and scheduling slips).
            assert!(
                c.round_trip.count + c.lost <= 160,
                "{what}: {}",
                c.round_trip.count
            );
        }
        let ratio = c.ratio_p50_vs_socket.unwrap();
        if c.mechanism == Mechanism::UnixSocket {
            assert_eq!(ratio, 1.0);
        } else {
            assert!(ratio > 0.0);
        }
    }
    assert!(t.leftover_files.is_empty(), "{:?}", t.leftover_files);
    assert!(!cfg.socket_dir.exists());

    let out = std::env::temp_dir().join(format!("aerobot-benchtest-report-{}", std::process::id()));
    let report = BenchReport {
        machine: MachineInfo::now(),
        transport: Some(t),
        ..BenchReport::default()
    };
    let files = write_report(&report, &out).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files.json).unwrap()).unwrap();
    assert_eq!(
        json["transport"]["cases"].as_array().unwrap().len(),
        Mechanism::ALL.len() * 2
    );
    assert!(
        json["transport"]["cases"][0]["round_trip"]["p99_ns"]
            .as_u64()
            .unwrap()
            > 0
    );
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    assert!(
        md.contains("| command | 1kHz | split-cores | iox-block |"),
        "{md}"
    );
    assert!(md.contains("unix-socket"));
    let svg = std::fs::read_to_string(&files.figure).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("<polyline"),
        "{}",
        &svg[..200.min(svg.len())]
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_malformed_aerobot_rt_exits_2_naming_the_token() {
    let out = Command::new(EXE)
        .args(["loop", "--configs", "no-such-config"])
        .env("AEROBOT_RT", "cpu=1,fifo=high")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("AEROBOT_RT") && err.contains("fifo=high"),
        "{err}"
    );
}

#[test]
fn bad_arguments_exit_2() {
    let out = Command::new(EXE)
        .args(["transport", "--paced-s=0", "--out", "/nonexistent/x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--paced-s"));
}
