//! `docs/load_recording.py` (docs/analysis.md's example) reads a recording into pandas. Runs
//! when `python3` with the `mcap`, `mcap_protobuf` and `pandas` packages is there; otherwise
//! it prints why it is skipped and passes.

use aerobot_msgs::{Header, SensorSample, StateEstimate};
use aerobot_recording::{RecordingWriter, RunDescription, Sample};

#[test]
fn the_python_example_loads_a_recording_into_pandas() {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import mcap, mcap_protobuf, pandas"])
        .output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            eprintln!(
                "SKIPPED: python3 lacks mcap / mcap-protobuf-support / pandas ({}); \
                 pip install mcap mcap-protobuf-support pandas",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            return;
        }
        Err(e) => {
            eprintln!("SKIPPED: no python3 ({e})");
            return;
        }
    }
    let dir = std::env::temp_dir().join(format!("aerobot-py-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("rec.mcap");
    let mut run = RunDescription::default();
    run.metadata.insert(
        "scenario".to_owned(),
        [("name".to_owned(), "synthetic".to_owned())].into(),
    );
    let mut w = RecordingWriter::create_with(&path, &run).expect("writer");
    let n = 500u64;
    let mut com_sum = 0.0;
    for seq in 1..=n {
        let header = Header {
            seq,
            sim_time_ns: (seq - 1) * 1_000_000,
            ..Header::default()
        };
        let com_z = 0.5 + 1e-4 * seq as f64;
        com_sum += com_z;
        w.write(&Sample::Sensor(SensorSample {
            header,
            ..SensorSample::default()
        }))
        .expect("write");
        w.write(&Sample::Estimate(StateEstimate {
            header,
            com: [-0.1, com_z],
            ..StateEstimate::default()
        }))
        .expect("write");
    }
    w.finish().expect("finish");
    let script = aerobot_tests::repo_root().join("docs/load_recording.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    assert_eq!(line["scenario"], "synthetic");
    assert_eq!(line["layout"], aerobot_recording::LAYOUT);
    assert_eq!(line["estimate_rows"], n);
    assert_eq!(line["sensor_rows"], n);
    assert_eq!(line["seq_contiguous"], true);
    let mean = line["mean_com_z_m"].as_f64().expect("mean");
    assert!((mean - com_sum / n as f64).abs() < 1e-12, "mean {mean}");
    std::fs::remove_dir_all(&dir).ok();
}
