//! `launch/mc.sh --quick` (issue 19): one seeded plant drawn around the realistic preset, the
//! three controllers' stand/sit experiments through the real process set; the report counts
//! each controller's completed cycles and the true ZMP margin.
//!
//! Needs the release binaries next to this test's executable.
use aerobot_tests::{bin_dir, repo_root};

#[test]
fn the_quick_monte_carlo_runs_every_controller_and_reports_it() {
    let out = std::env::temp_dir().join(format!("aerobot-mc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = std::process::Command::new("bash")
        .arg("launch/mc.sh")
        .arg("--quick")
        .arg("--out")
        .arg(&out)
        .arg("--bin-dir")
        .arg(bin_dir())
        .current_dir(repo_root())
        .status()
        .expect("bash runs launch/mc.sh");
    let report = std::fs::read_to_string(out.join("README.md")).unwrap_or_default();
    let plant = std::fs::read_to_string(out.join("plants/plant-1.toml")).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&out);
    assert!(status.success(), "mc.sh --quick failed: {status}\n{report}");
    assert!(
        plant.contains("[sensors.imu]"),
        "the plant has its IMU: {plant}"
    );
    for experiment in ["to", "tsid-slow", "improved-slow"] {
        let row = report
            .lines()
            .find(|l| l.starts_with(&format!("| {experiment} |")))
            .unwrap_or_else(|| panic!("no row for {experiment}:\n{report}"));
        // `| name | k/1 (..%) | min / p10 / median | ... |`: one run, reported.
        assert!(row.contains("/1 ("), "{experiment}: {row}");
    }
}
