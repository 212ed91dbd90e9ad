//! Issue 17, names: a scenario `name` of any valid length runs. The iceoryx2 prefix is derived
//! from a hash (`aerobot_transport::run_prefix`), the full name is only the output folder.
//! Before, a 40-character name failed at the recorder's first subscriber
//! (`ListenerCreateError::ResourceCreationFailed`: the event socket's path was longer than a
//! unix socket address allows).
//!
//! Needs the release binaries next to this test's executable (`cargo test --workspace
//! --release` builds them first).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_recording::read_recording;
use aerobot_tests::launch_run;
use aerobot_transport::{IOX_ROOT, SHM_DIR, leftovers, leftovers_in, run_prefix};
use std::path::Path;
use std::process::Stdio;

/// A 1 s lockstep hold with a push, named `name`: the run succeeds, records every tick, takes
/// the push, and leaves no file of its prefix (nor any file carrying the name) behind.
fn run_named(name: &str) {
    let out = std::env::temp_dir().join(format!(
        "aerobot-names-test-{}-{}",
        std::process::id(),
        name.len()
    ));
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("scenario.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"{name}\"\nduration = 1.0\nclock = \"lockstep\"\nstart_pose = \"sitting\"\n\n\
             [[push]]\nat = 0.5\nlink = \"torso\"\npoint = \"hip\"\nfx = 50.0\nduration = 0.1\n"
        ),
    )
    .unwrap();
    let child = launch_run(&file, &out)
        .args(["--timeout", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher runs");
    let prefix = run_prefix(name, child.id());
    let result = child.wait_with_output().expect("launcher exits");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        result.status.success(),
        "a {}-character name: {}\n{stderr}",
        name.len(),
        result.status
    );
    let rec = read_recording(&out.join(name).join("recording.mcap")).expect("recording");
    assert!(
        rec.sensor.len() >= 1000,
        "{} sensor samples",
        rec.sensor.len()
    );
    assert!(
        rec.sensor.iter().any(|s| s.disturbance.active != 0),
        "no push"
    );
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "files of {prefix} remain: {left:#?}");
    let named = leftovers_in(name, &[Path::new(SHM_DIR), Path::new(IOX_ROOT)]);
    assert!(
        named.is_empty(),
        "files named after the run remain: {named:#?}"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_40_character_name_runs_and_leaves_nothing_behind() {
    let name = "hold-with-a-rather-long-descriptive-name";
    assert_eq!(name.len(), 40);
    run_named(name);
}

#[test]
fn a_64_character_name_runs_and_leaves_nothing_behind() {
    let name = "a-64-character-name-for-a-scenario-that-says-what-it-does-in-ful";
    assert_eq!(name.len(), 64);
    run_named(name);
}
