//! What several integration tests share (each includes it with `mod common;`).
#![allow(dead_code)] // each test uses what it needs

/// Runs the shipped scenario `launch/scenarios/<name>.toml` to completion into `out` (removed
/// afterwards) with the launcher arguments `extra`, and returns its recording and the analysis
/// summary of it. Panics if the launcher fails.
pub fn run_experiment(
    name: &str,
    extra: &[&str],
    out: &std::path::Path,
) -> (aerobot_recording::Recording, aerobot_analysis::Summary) {
    let _ = std::fs::remove_dir_all(out);
    let status = aerobot_tests::launch_run(format!("launch/scenarios/{name}.toml"), out)
        .args(extra)
        .status()
        .expect("aerobot-launch runs (build the workspace binaries first)");
    assert!(status.success(), "{name}: launcher failed: {status}");
    assert_described(&out.join(name));
    let rec = aerobot_recording::read_recording(&out.join(name).join("recording.mcap"))
        .expect("recording");
    let _ = std::fs::remove_dir_all(out);
    let (model, _, _) = aerobot_tests::aerobot();
    let view = aerobot_report::recording_view(&rec);
    let summary = aerobot_analysis::summarize(
        &model,
        &view,
        &aerobot_analysis::AnalysisSettings::default(),
    )
    .expect("summary");
    (rec, summary)
}

/// The run folder's `run.json` holds every process's effective settings, none of them
/// "unavailable: …" (which the launcher writes when a process cannot print them: before
/// 2026-12-17 with every `--plant`, whose file the description was written before).
pub fn assert_described(run_dir: &std::path::Path) {
    let path = run_dir.join("run.json");
    let text = std::fs::read_to_string(&path).expect("run.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("run.json is JSON");
    let settings = json["settings"].as_object().expect("run.json has settings");
    for process in ["physics", "planner", "estimator", "controller"] {
        let s = settings
            .get(process)
            .and_then(|v| v.as_str())
            .unwrap_or("missing");
        assert!(
            !s.starts_with("unavailable") && s != "missing",
            "{}: the settings of {process} are {s}",
            path.display()
        );
    }
}
