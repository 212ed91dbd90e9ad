//! A scenario with more motions than the motion topic has publishers (8): the launcher injects
//! them a few at a time, every one reaches the controller, and the motions start in the order
//! of their times, whatever order they arrived in.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_tests::launch_run;
use std::process::Stdio;

#[test]
fn ten_scheduled_motions_are_all_injected_and_recorded() {
    let out = std::env::temp_dir().join(format!("aerobot-many-motions-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let mut text = String::from(
        "name = \"many-motions\"\nduration = 0.9\nclock = \"lockstep\"\nstart_pose = \"sitting\"\n[outputs]\ncsv = false\n",
    );
    // Ten stand-ups, listed out of time order (the first due one runs; the others stay queued).
    for k in [9, 0, 8, 1, 7, 2, 6, 3, 5, 4] {
        text.push_str(&format!(
            "\n[[motion]]\nat = {:.2}\ntarget = \"stand\"\nmethod = \"tsid-improved\"\nprofile = \"fast\"\n",
            0.05 + 0.09 * f64::from(k)
        ));
    }
    let file = out.join("many-motions.toml");
    std::fs::write(&file, text).unwrap();
    let o = launch_run(&file, &out)
        .args(["--timeout", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("injected 0 scheduled pushes, 10 motions"),
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        report["recorder"]["topics"]["aerobot/motion"]["received"], 10,
        "{report}"
    );
    let ctl = std::fs::read_to_string(out.join("many-motions/logs/controller.log")).unwrap();
    // The earliest is the scenario's second motion (id 2), whichever arrived first; each
    // later one takes over when its time comes, in the order of their times.
    assert!(ctl.contains("motion 2 due at 0.050 s"), "{ctl}");
    let due: Vec<f64> = ctl
        .lines()
        .filter_map(|l| l.split(" due at ").nth(1))
        .filter_map(|r| r.split(' ').next()?.parse().ok())
        .collect();
    assert_eq!(due.len(), 10, "{ctl}");
    assert!(due.windows(2).all(|w| w[1] > w[0]), "{due:?}");
    assert!(ctl.contains("0 rejected motions"), "{ctl}");
    std::fs::remove_dir_all(&out).unwrap();
}
