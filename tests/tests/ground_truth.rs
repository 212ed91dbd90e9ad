//! The truth is for the recorder and the analysis only: no estimator, controller or planner
//! source reads the sensor sample's ground-truth fields (`q_true`, `v_true`, `com_true`,
//! `zmp_true`, issue 19). A source scan: a field read anywhere in these folders fails the test.
#![allow(clippy::unwrap_used)] // tests may unwrap

use std::path::{Path, PathBuf};

const TRUTH_FIELDS: [&str; 4] = ["q_true", "v_true", "com_true", "zmp_true"];

/// Folders and files whose code works from what a real robot would have (the processes' nodes
/// are in `shared/nodes`; the physics' is the one that writes the truth).
const BLIND: [&str; 10] = [
    "services/estimator",
    "services/controller",
    "services/planner",
    "shared/nodes/src/estimator",
    "shared/nodes/src/controller.rs",
    "shared/nodes/src/planner.rs",
    "shared/control",
    "shared/filters",
    "shared/observer",
    "shared/planner",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    if dir.is_file() {
        out.push(dir.to_path_buf());
        return;
    }
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `file:line: text` of every line of the Rust files under `dir` (or of the file `dir`) that
/// names a truth field.
fn truth_reads(dir: &Path) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(dir, &mut files);
    let mut hits = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (n, line) in text.lines().enumerate() {
            if TRUTH_FIELDS.iter().any(|t| line.contains(t)) {
                hits.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
            }
        }
    }
    hits
}

#[test]
fn no_estimator_controller_or_planner_reads_the_ground_truth() {
    let mut hits = Vec::new();
    for d in BLIND {
        hits.extend(truth_reads(&root().join(d)));
    }
    assert!(
        hits.is_empty(),
        "ground truth read where it must not be:\n{}",
        hits.join("\n")
    );
}

#[test]
fn the_scan_finds_the_fields_where_they_are_written() {
    // The physics writes them and the message defines them: the scan sees both, in a folder
    // and in a single file.
    assert!(!truth_reads(&root().join("shared/nodes/src/physics")).is_empty());
    assert!(!truth_reads(&root().join("shared/nodes/src/physics/core.rs")).is_empty());
    assert!(!truth_reads(&root().join("shared/msgs/src")).is_empty());
}
