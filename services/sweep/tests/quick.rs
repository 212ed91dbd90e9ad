//! `aerobot-sweep --quick` against the real process set: runs only when the workspace's release
//! binaries sit next to this test (`cargo test --workspace --release` builds them first);
//! otherwise it says so and passes.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The folder of the workspace binaries: this test executable lives in `<target>/release/deps/`.
fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(Path::parent)
        .expect("target dir")
        .to_path_buf()
}

/// The binaries a sweep runs: the launcher, the recorder, and every process they start.
const BINARIES: [&str; 8] = [
    "aerobot-launch",
    "aerobot-record",
    "aerobot-physics",
    "aerobot-estimator",
    "aerobot-controller",
    "aerobot-planner",
    "aerobot-ctl",
    "aerobot-disturb",
];

#[test]
fn quick_sweep_writes_the_map_and_deletes_the_recordings() {
    let bins = bin_dir();
    let missing: Vec<&str> = BINARIES
        .iter()
        .copied()
        .filter(|b| !bins.join(b).is_file())
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "skipped: {missing:?} not in {} (build them with cargo build --release --workspace --bins)",
            bins.display()
        );
        return;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = std::env::temp_dir().join(format!("aerobot-sweep-quick-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_aerobot-sweep"))
        .current_dir(&root)
        .arg("--quick")
        .arg("--out")
        .arg(&out)
        .arg("--bin-dir")
        .arg(&bins)
        .output()
        .expect("run aerobot-sweep");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "aerobot-sweep --quick failed\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    // The plan line, then one progress line per run (at most 3).
    assert!(stdout.contains("at most 3 runs"), "{stdout}");
    let runs = stdout.lines().filter(|l| l.starts_with('[')).count();
    assert!((1..=3).contains(&runs), "{runs} progress lines:\n{stdout}");

    let readme = std::fs::read_to_string(out.join("README.md")).expect("README.md");
    assert!(
        readme.contains("| to | toward castor (−fx) | mid sit-down |"),
        "{readme}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json"))
            .expect("sweep.json is JSON");
    let cells = json["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 1);
    let trials = cells[0]["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), runs);
    // The first trial is the paper's 300 N, with its verdict.
    assert_eq!(trials[0]["force_n"], 300.0);
    assert!(
        trials[0]["verdict"]["survived"].is_boolean(),
        "{}",
        trials[0]
    );
    for t in trials {
        let dir = out.join("trials").join(t["name"].as_str().expect("name"));
        assert!(dir.join("summary.json").is_file(), "{}", dir.display());
        assert!(dir.join("scenario.toml").is_file());
        assert!(
            !dir.join("recording.mcap").exists(),
            "recording kept in {}",
            dir.display()
        );
    }
    for f in ["figure.svg", "figure.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    std::fs::remove_dir_all(&out).expect("remove the sweep's output");
}
