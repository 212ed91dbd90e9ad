//! Issue 18, the local case: a running stack is addressed by its scenario name. Two realtime
//! runs of different names at once, started as a user starts them (`aerobot-launch run`);
//! `aerobot-disturb --run A push …` pushes A and only A, `aerobot-ctl --run B stand` reaches
//! B's controller and only B's, `aerobot-launch list` shows both, an unknown name fails naming
//! what runs, and once the runs are over the registry and the iceoryx2 files are gone.
//!
//! Needs the release binaries next to this test's executable (`cargo test --workspace
//! --release` builds them first).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_recording::read_recording;
use aerobot_runs::{ENV_RUNS_DIR, running};
use aerobot_tests::{bin_dir, launch_run, repo_root};
use aerobot_transport::leftovers;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Realtime, long enough for the tools to act after the stack is up.
const DURATION_S: f64 = 6.0;

fn start(out: &Path, runs: &Path, name: &str) -> Child {
    std::fs::create_dir_all(out).unwrap();
    let file = out.join(format!("{name}.toml"));
    std::fs::write(
        &file,
        format!(
            "name = \"{name}\"\nduration = {DURATION_S}\nclock = \"realtime\"\nstart_pose = \"sitting\"\n"
        ),
    )
    .unwrap();
    launch_run(&file, out)
        .args(["--no-rt", "--timeout", "60"])
        .env(ENV_RUNS_DIR, runs)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher runs")
}

/// Waits until `name` is registered and its physics has been let go.
fn wait_up(out: &Path, runs: &Path, name: &str) {
    let go = out.join(name).join(".ready/go");
    let end = Instant::now() + Duration::from_secs(30);
    while !(go.exists() && running(runs).unwrap().runs.iter().any(|r| r.name == name)) {
        assert!(Instant::now() < end, "{name} did not come up");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn tool(name: &str, runs: &Path, args: &[&str]) -> Output {
    Command::new(bin_dir().join(name))
        .current_dir(repo_root())
        .env(ENV_RUNS_DIR, runs)
        .args(args)
        .output()
        .expect("tool runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn two_runs_are_addressed_by_name_and_an_unknown_name_lists_them() {
    let base = std::env::temp_dir().join(format!("aerobot-addressing-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let runs: PathBuf = base.join("runs");
    let out = base.join("out");
    let a = start(&out, &runs, "addr-a");
    let b = start(&out, &runs, "addr-b");
    let (pid_a, pid_b) = (a.id(), b.id());
    wait_up(&out, &runs, "addr-a");
    wait_up(&out, &runs, "addr-b");

    let push = tool(
        "aerobot-disturb",
        &runs,
        &[
            "--run",
            "addr-a",
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "80",
            "--duration",
            "0.2",
            "--connect-timeout-s",
            "5",
        ],
    );
    assert!(push.status.success(), "push: {}", text(&push));
    let stand = tool(
        "aerobot-ctl",
        &runs,
        &["--run", "addr-b", "stand", "--connect-timeout", "5"],
    );
    assert!(stand.status.success(), "stand: {}", text(&stand));

    let list = tool("aerobot-launch", &runs, &["list"]);
    let listed = text(&list);
    assert!(list.status.success(), "{listed}");
    for (name, pid) in [("addr-a", pid_a), ("addr-b", pid_b)] {
        let line = listed
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} not listed: {listed}"));
        assert!(
            line.contains("realtime") && line.contains(&pid.to_string()),
            "{line}"
        );
        assert!(
            line.contains("physics(") && line.contains("controller("),
            "{line}"
        );
        // Simulated time is known from the heartbeats.
        let sim: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
        assert!(sim > 0.0 && sim <= DURATION_S, "{line}");
    }

    let unknown = tool(
        "aerobot-disturb",
        &runs,
        &[
            "--run",
            "addr-c",
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "80",
            "--duration",
            "0.2",
        ],
    );
    let said = text(&unknown);
    assert!(!unknown.status.success(), "{said}");
    assert!(
        said.contains("no running stack named \"addr-c\"")
            && said.contains(&format!("addr-a@{pid_a} (realtime)"))
            && said.contains(&format!("addr-b@{pid_b} (realtime)")),
        "{said}"
    );

    let done_a = a.wait_with_output().unwrap();
    let done_b = b.wait_with_output().unwrap();
    let err_a = String::from_utf8_lossy(&done_a.stderr);
    assert!(done_a.status.success(), "addr-a: {err_a}");
    assert!(
        done_b.status.success(),
        "addr-b: {}",
        String::from_utf8_lossy(&done_b.stderr)
    );
    // The launcher said how to reach it.
    assert!(
        err_a.contains("aerobot-disturb --run addr-a push")
            && err_a.contains("aerobot-ctl --run addr-a stand"),
        "{err_a}"
    );

    // The push went to A only, the motion to B only.
    let rec_a = read_recording(&out.join("addr-a/recording.mcap")).unwrap();
    let rec_b = read_recording(&out.join("addr-b/recording.mcap")).unwrap();
    assert!(
        rec_a.sensor.iter().any(|s| s.disturbance.active != 0),
        "A not pushed"
    );
    assert!(
        rec_b.sensor.iter().all(|s| s.disturbance.active == 0),
        "B pushed"
    );
    assert_eq!((rec_a.motion.len(), rec_b.motion.len()), (0, 1), "motions");

    // Nothing left: no registry entry, no iceoryx2 file of either run.
    let l = running(&runs).unwrap();
    assert!(l.runs.is_empty() && l.stale_removed.is_empty(), "{l:?}");
    for pid in [pid_a, pid_b] {
        for name in ["addr-a", "addr-b"] {
            let p = aerobot_transport::run_prefix(name, pid);
            let left = leftovers(&p);
            assert!(left.is_empty(), "files of {p} remain: {left:#?}");
        }
    }
    std::fs::remove_dir_all(&base).ok();
}
