//! The `aerobot-planner` binary: `solve` and `show`, exit codes and messages.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_msgs::{PlanKind, PlanStatus};
use aerobot_planner_service::{PlanFile, read_plan};
use common::{temp_dir, urdf};
use std::path::Path;
use std::process::{Command, Output};

fn planner(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aerobot-planner"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

fn solve(extra: &[&str], out: &Path) -> Output {
    let urdf = urdf();
    let mut args = vec![
        "solve",
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    planner(&args)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn solve_writes_a_plan_and_show_prints_it() {
    let dir = temp_dir("cli");
    let out = dir.join("stand.bin");
    let o = solve(
        &[
            "--method",
            "tsid-improved",
            "--target",
            "stand",
            "--profile",
            "slow",
        ],
        &out,
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let line = text(&o.stdout);
    assert_eq!(line.lines().count(), 1, "{line}");
    assert!(line.starts_with("Ok: com plan of 1.60 s"), "{line}");
    assert!(line.contains("worst ratio"), "{line}");
    let plan = read_plan(&out).unwrap();
    assert_eq!(plan.status, u32::from(PlanStatus::Ok));
    assert_eq!(plan.kind, u32::from(PlanKind::Com));
    assert!(plan.solve_time_ns > 0);

    let o = planner(&["show", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let shown: PlanFile = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(shown, PlanFile::from(&plan));

    // --json writes the same plan as JSON, which `show` reads too.
    let json = dir.join("stand.json");
    let o = solve(&["--method", "tsid", "--target", "sit", "--json"], &json);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(std::fs::read_to_string(&json).unwrap().starts_with('{'));
    assert!(planner(&["show", json.to_str().unwrap()]).status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failures_exit_non_zero_with_the_reason_on_stderr() {
    let dir = temp_dir("clifail");
    let out = dir.join("high.bin");
    let o = solve(
        &["--method", "tsid", "--target", "height", "--height", "3.0"],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("Infeasible") && err.contains("final-pose"),
        "{err}"
    );
    // The failed plan is still written, with its status.
    assert_eq!(
        read_plan(&out).unwrap().status,
        u32::from(PlanStatus::Infeasible)
    );

    let o = solve(&["--method", "tsid", "--target", "height"], &out);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("--height"), "{}", text(&o.stderr));

    let missing = dir.join("nowhere.json");
    let o = solve(
        &[
            "--method",
            "tsid",
            "--target",
            "stand",
            "--from",
            missing.to_str().unwrap(),
        ],
        &out,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("nowhere.json"),
        "{}",
        text(&o.stderr)
    );

    let o = planner(&["show", dir.join("absent.bin").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("absent.bin"),
        "{}",
        text(&o.stderr)
    );

    let o = solve(&["--method", "walk", "--target", "stand"], &out);
    assert!(!o.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[cfg_attr(debug_assertions, ignore = "TO: run with --release")]
fn to_stand_then_back_to_sit_from_the_written_end_pose() {
    let dir = temp_dir("clito");
    let stand = dir.join("stand.json");
    let o = solve(&["--method", "to", "--target", "stand", "--json"], &stand);
    assert!(o.status.success(), "{}", text(&o.stderr));
    eprintln!("{}", text(&o.stdout));
    assert!(text(&o.stdout).starts_with("Ok: joint plan of 0.90 s"));
    let plan = read_plan(&stand).unwrap();
    let start = dir.join("start.json");
    std::fs::write(&start, format!("{{\"q\": {:?}}}", plan.qn)).unwrap();
    let sit = dir.join("sit.bin");
    let o = solve(
        &[
            "--method",
            "to",
            "--target",
            "sit",
            "--from",
            start.to_str().unwrap(),
        ],
        &sit,
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    eprintln!("{}", text(&o.stdout));
    let back = read_plan(&sit).unwrap();
    assert_eq!(back.kind, u32::from(PlanKind::Joint));
    assert_eq!(back.q0[3..], plan.qn[3..]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn serve_signals_ready_and_exits_0_on_sigint() {
    let dir = temp_dir("cliserve");
    let ready = dir.join("ready");
    let prefix = format!("aplancli{}x_", std::process::id());
    let urdf = urdf();
    let mut child = Command::new(env!("CARGO_BIN_EXE_aerobot-planner"))
        .args(["serve", "--urdf", urdf.to_str().unwrap(), "--ready-file"])
        .arg(&ready)
        .env("AEROBOT_IOX_PREFIX", &prefix)
        .env("RUST_LOG", "warn")
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !ready.exists() {
        assert!(t0.elapsed().as_secs() < 20, "no ready file");
        assert!(child.try_wait().unwrap().is_none(), "serve exited early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    let cfg = aerobot_transport::TransportConfig::new("cleanup").with_prefix(prefix);
    aerobot_transport::Transport::remove_instance_segment(&cfg).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn to_density_and_objective_flags_plan_or_name_the_bad_flag() {
    let dir = temp_dir("cli-to-flags");
    let out = dir.join("to.bin");
    let to = ["--method", "to", "--target", "stand"];
    for extra in [
        &["--objective", "per-link"][..],
        &["--objective", "paper", "--checks-per-interval", "19"][..],
        &["--waypoints", "6", "--checks-per-interval", "9"][..],
        &["--hessian", "gauss-newton"][..],
        &["--hessian", "damped-bfgs"][..],
        &["--hessian", "gauss-newton-secant"][..],
    ] {
        let args: Vec<&str> = to.iter().chain(extra).copied().collect();
        let o = solve(&args, &out);
        assert!(o.status.success(), "{extra:?}: {}", text(&o.stderr));
        assert!(
            text(&o.stdout).starts_with("Ok: joint plan of 0.90 s"),
            "{extra:?}"
        );
    }
    for (extra, message) in [
        (
            &["--waypoints", "1"][..],
            "--waypoints 1: expected at least 2",
        ),
        (
            &["--checks-per-interval", "51"][..],
            "--checks-per-interval 51: expected at most 50",
        ),
        (&["--waypoints", "two"][..], "--waypoints"),
        (&["--objective", "sum"][..], "--objective"),
        (&["--hessian", "newton"][..], "--hessian"),
    ] {
        let args: Vec<&str> = to.iter().chain(extra).copied().collect();
        let o = solve(&args, &out);
        assert!(!o.status.success(), "{extra:?} was accepted");
        assert!(
            text(&o.stderr).contains(message),
            "{extra:?}: {}",
            text(&o.stderr)
        );
    }
}

#[test]
fn bench_prints_every_problem_of_the_table_or_names_the_bad_flag() {
    let urdf = urdf();
    let urdf = urdf.to_str().unwrap();
    let out = planner(&["bench", "--runs", "1", "--urdf", urdf]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ")).collect();
    // Header + the eight problems, each with the paper's column and a verdict on its goal.
    assert_eq!(rows.len(), 9, "{table}");
    assert!(
        rows[0].starts_with("| problem | the paper | p50"),
        "{table}"
    );
    for row in &rows[1..] {
        assert!(row.contains(" ms |") && row.contains("met |"), "{row}");
    }
    assert!(
        table.contains("2940 ms (fmincon)") && table.contains("8.95 ms"),
        "{table}"
    );
    // A filter keeps the matching rows only.
    let out = planner(&["bench", "--runs", "2", "--filter", "COM", "--urdf", urdf]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let rows = text(&out.stdout)
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains("COM profile"))
        .count();
    assert_eq!(rows, 2);
    // Another Hessian model: named in the heading, the same problems.
    let out = planner(&[
        "bench",
        "--runs",
        "1",
        "--filter",
        "re-plan",
        "--hessian",
        "gauss-newton",
        "--urdf",
        urdf,
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    assert!(table.contains("TO Hessian gauss-newton;"), "{table}");
    assert_eq!(
        table.lines().filter(|l| l.starts_with("| re-plan")).count(),
        2,
        "{table}"
    );
    for (args, expected) in [
        (
            vec!["bench", "--runs", "0"],
            "--runs 0: expected 1 to 10000",
        ),
        (
            vec!["bench", "--filter", "nose"],
            "--filter \"nose\" matches no problem",
        ),
    ] {
        let out = planner(&args);
        assert_eq!(out.status.code(), Some(1));
        assert!(
            text(&out.stderr).contains(expected),
            "{}",
            text(&out.stderr)
        );
    }
}
