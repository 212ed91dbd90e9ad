//! Issue 8 acceptance with the real processes in lockstep: SIGKILL of each of the estimator,
//! controller, planner, recorder and the disturbance injector in three phases (sitting,
//! mid-stand-up, standing under a 300 N push), with `on-failure` restarts; SIGKILL of the
//! physics; a second instance of a service; a sample-layout mismatch between processes; the
//! permissions of the run's iceoryx2 files. After every run no file of the run may remain.
//!
//! Each case prints one row of the table in docs/FAULTS.md (`cargo test --release -p
//! aerobot-tests --test faults -- --nocapture`). The tests are serialised (one process set at
//! a time: the machine has 2 cores, and the wall-clock-paced outage and the 50 ms detection
//! bound should not depend on another run's load).
//!
//! Needs the release binaries next to this test's executable.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_msgs::{ControlMode, SensorSample, sensor_status};
use aerobot_recording::read_recording;
use aerobot_tests::{bin_dir, launch_run, repo_root as repo};
use aerobot_transport::{IOX_ROOT, SHM_DIR, leftovers, run_prefix};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static STACK: Mutex<()> = Mutex::new(());

/// The push of the pushed phase (N, world x): 300 N toward the castor, as in the experiments
/// (`launch/scenarios/*-push.toml`). A forward push of 300 N tips the standing robot with any
/// controller — `hold` brakes the wheel — fault or not.
const PUSH_FX: f64 = -300.0;

fn out_dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("aerobot-faults-{}-{tag}", std::process::id()))
}

/// The phases of the acceptance (plus standing without a push). The pushed phase takes the
/// experiments' 300 N push toward the castor ([`PUSH_FX`]): `hold` (joint PD, wheel braked)
/// survives it, while a forward 300 N push tips the standing robot without any fault — see
/// docs/FAULTS.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Sitting in hold, fault at 0.5 s.
    Sitting,
    /// TO stand-up from 0.2 s (0.9 s long), fault at 0.65 s.
    StandUp,
    /// Standing (stand-up 0.2–1.1 s, hold from 1.4 s), fault at 2.05 s.
    Standing,
    /// Standing, 300 N push at the hip 2.0–2.1 s (the experiments' push: toward the castor),
    /// fault at 2.05 s.
    Pushed,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Sitting => "sitting",
            Phase::StandUp => "mid-stand-up",
            Phase::Standing => "standing",
            Phase::Pushed => "standing, 300 N push",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            Phase::Sitting => "sit",
            Phase::StandUp => "up",
            Phase::Standing => "stand",
            Phase::Pushed => "push",
        }
    }

    fn kill_at(self) -> f64 {
        match self {
            Phase::Sitting => 0.5,
            Phase::StandUp => 0.65,
            Phase::Standing | Phase::Pushed => 2.05,
        }
    }

    fn duration(self) -> f64 {
        match self {
            Phase::Sitting => 2.0,
            Phase::StandUp => 2.5,
            Phase::Standing => 3.0,
            // The stop after a kill mid-push lasts until the wheel is at rest (at most
            // `RampStop::max_roll_time_s`, 3 s), then the stack must be back within 1 s.
            Phase::Pushed => 6.5,
        }
    }

    /// Longest allowed recovery (kill → first tick after which no sample is COMMAND_MISSING
    /// or SAFE_MODE), s. 1 s in every phase until 2026-12-17. Since then the safe stop of a
    /// pushed, rolling robot lasts until the wheel is at rest, at most 3 s (issue 17: braking
    /// the roll sooner lifts the castor, handing a rolling robot to the restarted `hold`
    /// tips it), so the pushed phase allows those 3 s plus the same 1 s (docs/FAULTS.md).
    fn max_recovery_s(self) -> f64 {
        match self {
            Phase::Pushed => 3.0 + 1.0,
            _ => 1.0,
        }
    }
}

/// Scenario text of `victim` (None: no fault) killed in `phase`, every restartable process
/// `on-failure`.
fn scenario(name: &str, phase: Phase, victim: Option<&str>) -> String {
    let mut s = format!(
        "name = \"{name}\"\nduration = {}\nclock = \"lockstep\"\n\n[outputs]\ncsv = false\n\n\
         [restart]\nestimator = \"on-failure\"\ncontroller = \"on-failure\"\n\
         planner = \"on-failure\"\nrecord = \"on-failure\"\nmax_restarts = 2\n",
        phase.duration()
    );
    if phase != Phase::Sitting {
        s += "\n[[motion]]\nat = 0.2\ntarget = \"stand\"\nmethod = \"to\"\n";
    }
    let at = phase.kill_at();
    let live = victim == Some("disturb");
    match phase {
        Phase::Pushed => {
            // The 300 N push; for the injector case it is the live one, sent at 2.05 s.
            let push_at = if live { at } else { 2.0 };
            s += &format!(
                "\n[[push]]\nat = {push_at}\nfx = {PUSH_FX}\nduration = 0.1\nlive = {live}\n"
            );
        }
        _ if live => {
            s += &format!("\n[[push]]\nat = {at}\nfx = 20.0\nduration = 0.1\nlive = true\n");
        }
        _ => {}
    }
    if let Some(v) = victim {
        s += &format!("\n[[kill]]\nat = {at}\nprocess = \"{v}\"\n");
    }
    s
}

/// One launcher run.
struct RunOut {
    output: Output,
    prefix: String,
    dir: PathBuf,
    stderr: String,
}

fn launch(tag: &str, text: &str, name: &str) -> RunOut {
    let out = out_dir(tag);
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let child = launch_run(&file, &out)
        .args(["--timeout", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher runs");
    let prefix = run_prefix(name, child.id());
    let output = child.wait_with_output().expect("launcher exits");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    RunOut {
        output,
        prefix,
        dir: out.join(name),
        stderr,
    }
}

fn events(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).expect("event JSON"))
        .collect()
}

fn physics_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("logs/physics.summary.json")).expect("summary");
    serde_json::from_str(&text).expect("summary JSON")
}

/// Safety numbers from the sensor samples at and after `from` (s).
#[derive(Debug, Clone, Copy)]
struct Metrics {
    min_wheel: f64,
    min_castor: f64,
    max_tilt: f64,
    longest_open_s: f64,
    closed_at_end: bool,
    /// First time after `from` from which no sample is COMMAND_MISSING / SAFE_MODE, minus
    /// `from` (0 when the loop never broke); `None`: never recovered.
    recovery_s: Option<f64>,
    /// Ticks that missed their command after `from`.
    missed: usize,
}

fn metrics(sensor: &[SensorSample], from: f64) -> Metrics {
    let t = |s: &SensorSample| s.header.sim_time_ns as f64 * 1e-9;
    let after: Vec<&SensorSample> = sensor.iter().filter(|s| t(s) >= from - 1e-9).collect();
    assert!(!after.is_empty(), "no samples after {from} s");
    let pitch0 = after[0].q[2];
    let mut m = Metrics {
        min_wheel: f64::INFINITY,
        min_castor: f64::INFINITY,
        max_tilt: 0.0,
        longest_open_s: 0.0,
        closed_at_end: false,
        recovery_s: Some(0.0),
        missed: 0,
    };
    let mut open_since: Option<f64> = None;
    let broken = sensor_status::COMMAND_MISSING | sensor_status::SAFE_MODE;
    let mut last_broken = None;
    for s in &after {
        m.min_wheel = m.min_wheel.min(s.contact_force[0]);
        m.min_castor = m.min_castor.min(s.contact_force[2]);
        m.max_tilt = m.max_tilt.max((s.q[2] - pitch0).abs());
        let closed = s.contact_flags & 0b11 == 0b11;
        match (closed, open_since) {
            (false, None) => open_since = Some(t(s)),
            (true, Some(t0)) => {
                m.longest_open_s = m.longest_open_s.max(t(s) - t0);
                open_since = None;
            }
            _ => {}
        }
        if s.status_flags & broken != 0 {
            last_broken = Some(t(s));
        }
        if s.status_flags & sensor_status::COMMAND_MISSING != 0 {
            m.missed += 1;
        }
    }
    let end = t(after[after.len() - 1]);
    if let Some(t0) = open_since {
        m.longest_open_s = m.longest_open_s.max(end - t0);
    }
    m.closed_at_end = open_since.is_none();
    if let Some(tb) = last_broken {
        // The first clean sample after the last broken one.
        m.recovery_s = after
            .iter()
            .map(|s| t(s))
            .find(|&ts| ts > tb)
            .map(|ts| ts - from);
    }
    m
}

fn row(victim: &str, phase: Phase, m: &Metrics, restarts: u64, note: &str) {
    println!(
        "| kill -9 {victim} | {} | {:.1} | {:.1} | {:.2} | {} | {} | {restarts} | {note} |",
        phase.name(),
        m.min_wheel,
        m.min_castor,
        m.max_tilt.to_degrees(),
        if m.longest_open_s > 0.0 {
            format!("{:.3} s", m.longest_open_s)
        } else {
            "none".into()
        },
        match m.recovery_s {
            Some(r) if r > 0.0 => format!("{:.3} s", r),
            Some(_) => "no break".into(),
            None => "never".into(),
        },
    );
}

/// Runs one kill case and checks the acceptance; prints a table row. `baseline_tips`: the
/// phase tips the robot over without a fault (then tipping is not the fault's doing and is
/// only reported).
fn kill_case(victim: &str, phase: Phase, baseline_tips: bool) {
    let name = format!("f-{victim}-{}", phase.tag());
    let run = launch(&name, &scenario(&name, phase, Some(victim)), &name);
    let ev = events(&run.dir);
    let at = phase.kill_at();
    assert!(
        run.output.status.success(),
        "{victim} in {}: launcher failed:\n{}",
        phase.name(),
        run.stderr
    );
    // The kill happened at its tick, the victim was restarted (the injector is not).
    assert!(
        ev.iter().any(|e| e["event"] == "killed"
            && e["process"] == victim
            && (e["sim_s"].as_f64().unwrap() - at).abs() < 1e-9),
        "no kill event: {ev:?}"
    );
    let restarts = ev
        .iter()
        .filter(|e| e["event"] == "restarted" && e["process"] == victim)
        .count() as u64;
    if victim == "disturb" {
        assert_eq!(restarts, 0);
    } else {
        assert_eq!(restarts, 1, "{victim} restarted once: {ev:?}");
        assert!(
            ev.iter()
                .any(|e| e["event"] == "cleaned" && e["process"] == victim),
            "stale resources cleaned before the restart"
        );
        if victim != "record" {
            // Before that, the recorder was asked to take what the dead process had published,
            // and answered (the recording's check is below).
            let drained = ev
                .iter()
                .position(|e| e["event"] == "drained" && e["process"] == victim);
            let cleaned = ev
                .iter()
                .position(|e| e["event"] == "cleaned" && e["process"] == victim);
            assert!(
                drained.is_some() && drained < cleaned,
                "drained, then cleaned: {ev:?}"
            );
            let detail = ev[drained.unwrap_or(0)]["detail"].as_str().unwrap_or("");
            assert!(detail.contains("took what it had published"), "{detail}");
        }
    }
    // The recording: the dead recorder's file is cut, the restarted one's starts later.
    let recording = if victim == "record" {
        run.dir.join("recording.r1.mcap")
    } else {
        run.dir.join("recording.mcap")
    };
    let rec = read_recording(&recording).unwrap_or_else(|e| panic!("{}: {e}", recording.display()));
    let ps = physics_summary(&run.dir);
    let m = if victim == "record" {
        // The restarted recorder joins when the lockstep run is nearly over (it needs ~0.3 s
        // of wall time, the robot's loop does not wait for it): the physics' own numbers.
        let f = |k: &str| ps[k].as_f64().unwrap();
        Metrics {
            min_wheel: f("min_wheel_normal_n"),
            min_castor: f("min_castor_normal_n"),
            max_tilt: f("max_pitch_change_rad"),
            longest_open_s: f("longest_lift_off_steps") * 1e-3,
            closed_at_end: f("open_steps_at_end") == 0.0,
            recovery_s: Some(0.0),
            missed: ps["missed_commands"].as_u64().unwrap() as usize,
        }
    } else {
        metrics(&rec.sensor, at)
    };
    // The robot does not tip over: a contact that lifts is back within 0.5 s and stays.
    if !baseline_tips {
        assert!(
            m.longest_open_s < 0.5 && m.closed_at_end,
            "{victim} in {}: contact open {:.3} s, closed at end {}",
            phase.name(),
            m.longest_open_s,
            m.closed_at_end
        );
    }
    let chain = matches!(victim, "estimator" | "controller");
    if chain {
        // The loop broke, physics braked, and the stack is back (in hold) within 1 s (after a
        // kill mid-push: within 1 s of the end of the stop, which waits for the wheel to rest).
        assert!(m.missed > 0, "no missed command after killing the {victim}");
        assert!(ps["safe_mode_entries"].as_u64().unwrap() >= 1, "{ps}");
        let r = m.recovery_s.expect("the stack never came back");
        assert!(
            r <= phase.max_recovery_s(),
            "{victim} in {}: recovery {r:.3} s (allowed {} s)",
            phase.name(),
            phase.max_recovery_s()
        );
        let back = at + r;
        let cmd = rec
            .command
            .iter()
            .find(|c| c.header.sim_time_ns as f64 * 1e-9 >= back - 1e-9)
            .expect("a command after the recovery");
        assert_eq!(cmd.control_mode(), Ok(ControlMode::Hold), "hold first");
    } else {
        assert_eq!(m.missed, 0, "killing the {victim} broke the loop");
        assert_eq!(ps["safe_mode_entries"].as_u64().unwrap(), 0, "{ps}");
    }
    if victim != "record" {
        // The recorder lost nothing: every tick of the physics, no gap; a restarted estimator
        // shows as a restart of its stream (seq back to 1), not as a gap.
        let text = std::fs::read_to_string(run.dir.join("recording.summary.json")).unwrap();
        let sum: serde_json::Value = serde_json::from_str(&text).unwrap();
        let sensor = &sum["topics"]["aerobot/sensor"];
        assert_eq!(sensor["gaps"], 0, "{text}");
        assert_eq!(sensor["dropped"], 0, "{text}");
        assert_eq!(
            rec.sensor.len() as u64,
            ps["steps"].as_u64().unwrap() + 1,
            "every tick recorded"
        );
        if victim == "estimator" {
            let restarts = sum["topics"]["aerobot/estimate"]["restarts"].as_u64();
            assert!(restarts.unwrap() >= 1, "{text}");
        }
        if chain {
            // The killed process's samples are in the recording (the launcher lets the recorder
            // take them before the dead node's resources go), one per tick up to the kill.
            let sim_s = |h: &aerobot_msgs::Header| h.sim_time_ns as f64 * 1e-9;
            let before = if victim == "estimator" {
                rec.estimate
                    .iter()
                    .filter(|e| sim_s(&e.header) < at - 0.01)
                    .count()
            } else {
                rec.command
                    .iter()
                    .filter(|c| sim_s(&c.header) < at - 0.01)
                    .count()
            };
            assert!(
                before as f64 >= (at - 0.01) * 1000.0 - 1.0,
                "{victim}: {before} samples recorded before the kill at {at} s: {text}"
            );
        }
        // The victim's heartbeats stop at the kill and start again after the restart.
        if chain {
            let id = if victim == "estimator" { 1 } else { 2 };
            let starts = rec
                .heartbeat
                .iter()
                .filter(|h| h.process == id && h.header.seq == 1)
                .count();
            assert_eq!(
                starts, 2,
                "the {victim}'s heartbeats start again after the restart"
            );
        }
    }
    if victim == "disturb" {
        // The injector died after sending: its push was applied all the same.
        let f = if phase == Phase::Pushed {
            PUSH_FX
        } else {
            20.0
        };
        assert!(
            rec.sensor
                .iter()
                .any(|s| s.disturbance.active != 0 && (s.disturbance.force[0] - f).abs() < 1e-9),
            "the killed injector's push was not applied"
        );
    }
    let left = leftovers(&run.prefix);
    assert!(left.is_empty(), "files of {} remain: {left:#?}", run.prefix);
    let note = if baseline_tips {
        "tips over as without a fault".to_string()
    } else if chain {
        format!(
            "{} missed ticks, safe mode {} ticks",
            m.missed,
            ps["safe_mode_steps"].as_u64().unwrap()
        )
    } else if victim == "record" {
        format!(
            "whole run, from the physics summary; the restarted recorder's file holds {} sensor samples",
            rec.sensor.len()
        )
    } else {
        String::new()
    };
    row(victim, phase, &m, restarts, &note);
    std::fs::remove_dir_all(out_dir(&name)).ok();
}

fn kill_all_in(phase: Phase) {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    // Baseline: the phase without a fault.
    let name = format!("f-none-{}", phase.tag());
    let run = launch(&name, &scenario(&name, phase, None), &name);
    assert!(
        run.output.status.success(),
        "baseline failed:\n{}",
        run.stderr
    );
    let rec = read_recording(&run.dir.join("recording.mcap")).unwrap();
    let m = metrics(&rec.sensor, phase.kill_at());
    let tips = !(m.longest_open_s < 0.5 && m.closed_at_end);
    assert!(!tips, "baseline {}: {m:?}", phase.name());
    row(
        "(none)",
        phase,
        &m,
        0,
        if tips {
            "baseline: tips over without a fault (hold controller)"
        } else {
            "baseline"
        },
    );
    assert!(leftovers(&run.prefix).is_empty());
    std::fs::remove_dir_all(out_dir(&name)).ok();
    for victim in ["estimator", "controller", "planner", "record", "disturb"] {
        kill_case(victim, phase, tips);
    }
}

#[test]
fn kill_each_process_while_sitting() {
    kill_all_in(Phase::Sitting);
}

#[test]
fn kill_each_process_mid_stand_up() {
    kill_all_in(Phase::StandUp);
}

#[test]
fn kill_each_process_while_standing() {
    kill_all_in(Phase::Standing);
}

#[test]
fn kill_each_process_standing_under_a_300_n_push() {
    kill_all_in(Phase::Pushed);
}

#[test]
fn kill_of_the_physics_is_noticed_within_50_ms_and_ends_the_run() {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    let name = "f-physics-sit";
    let run = launch(name, &scenario(name, Phase::Sitting, Some("physics")), name);
    assert!(!run.output.status.success());
    assert!(
        run.stderr
            .contains("error: physics exited during the run with signal: 9 (SIGKILL)"),
        "{}",
        run.stderr
    );
    let ev = events(&run.dir);
    let mut worst: f64 = 0.0;
    let mut worst_exit: f64 = 0.0;
    let ms_of = |detail: &str, lead: &str| -> f64 {
        detail
            .strip_prefix(lead)
            .and_then(|d| d.split(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{detail}"))
    };
    for who in ["estimator", "controller"] {
        let find = |event: &str| {
            ev.iter()
                .find(|e| e["event"] == event && e["process"] == who)
                .and_then(|e| e["detail"].as_str())
                .unwrap_or_else(|| panic!("no {event:?} of the {who}: {ev:?}"))
                .to_string()
        };
        let noticed = ms_of(&find("noticed physics loss"), "reported ");
        assert!(noticed < 50.0, "{who} noticed after {noticed} ms");
        worst = worst.max(noticed);
        let exited = find("exited after physics loss");
        assert!(exited.contains("exit status: 1"), "{who}: {exited}");
        worst_exit = worst_exit.max(ms_of(&exited, ""));
        let log = std::fs::read_to_string(run.dir.join(format!("logs/{who}.log"))).unwrap();
        assert!(log.contains("the physics process is gone"), "{log}");
    }
    let left = leftovers(&run.prefix);
    assert!(left.is_empty(), "files of {} remain: {left:#?}", run.prefix);
    println!(
        "| kill -9 physics | sitting | estimator and controller report it within {worst:.1} ms, exit 1 within {worst_exit:.1} ms; the launcher exits 1 naming physics |"
    );
    std::fs::remove_dir_all(out_dir(name)).ok();
}

/// A process started by hand with an iceoryx2 prefix of its own.
fn service(bin: &str, prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(bin_dir().join(bin));
    c.current_dir(repo())
        .env("AEROBOT_IOX_PREFIX", prefix)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn wait_for_file(path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn finish_instance(prefix: &str) {
    use aerobot_transport::{Transport, TransportConfig};
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
    let left = leftovers(prefix);
    assert!(left.is_empty(), "files of {prefix} remain: {left:#?}");
}

#[test]
fn a_second_instance_of_a_service_is_refused_with_a_clear_error() {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("af2nd{}_", std::process::id());
    let dir = out_dir("second");
    std::fs::create_dir_all(&dir).unwrap();
    for bin in ["aerobot-estimator", "aerobot-controller", "aerobot-physics"] {
        let ready = dir.join(format!("{bin}.ready"));
        let mut first = service(bin, &prefix, &["--ready-file", ready.to_str().unwrap()])
            .spawn()
            .unwrap();
        wait_for_file(&ready);
        let second = service(bin, &prefix, &[]).output().unwrap();
        let err = String::from_utf8_lossy(&second.stderr);
        assert!(!second.status.success(), "{bin}: a second one ran");
        let node = bin.trim_start_matches("aerobot-");
        let expected = format!(
            "another \"{node}\" process (pid {}) is already running with iceoryx2 prefix \"{prefix}\"",
            first.id()
        );
        assert!(err.contains(&expected), "{bin}: {err}");
        println!(
            "| second {bin} | `{}` |",
            err.lines().last().unwrap_or("").trim()
        );
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(first.id() as i32, libc::SIGTERM) };
        assert!(first.wait().unwrap().success());
    }
    finish_instance(&prefix);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_sample_layout_mismatch_between_processes_is_refused() {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    use aerobot_msgs::{Heartbeat, topics};
    use aerobot_transport::{PubSubQos, Transport, TransportConfig};
    let prefix = format!("aflay{}_", std::process::id());
    {
        // "Another build": a process whose `aerobot/sensor` carries a different sample type.
        let t = Transport::open(&TransportConfig::new("other_build").with_prefix(&prefix)).unwrap();
        let _p = t
            .publisher::<Heartbeat>(topics::SENSOR, &PubSubQos::stack())
            .unwrap();
        for bin in ["aerobot-estimator", "aerobot-physics"] {
            let out = service(
                bin,
                &prefix,
                &["--duration", "0.1"][..if bin == "aerobot-physics" { 2 } else { 0 }],
            )
            .output()
            .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{bin} ran against another layout");
            assert!(
                err.contains("topic `aerobot/sensor`") && err.contains("IncompatibleTypes"),
                "{bin}: {err}"
            );
            println!(
                "| layout mismatch, {bin} | `{}` |",
                err.lines().last().unwrap_or("").trim()
            );
        }
    }
    finish_instance(&prefix);
}

#[test]
fn the_iceoryx2_files_of_a_run_are_owner_only() {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("afperm{}_", std::process::id());
    let dir = out_dir("perm");
    std::fs::create_dir_all(&dir).unwrap();
    let ready = dir.join("ready");
    let mut est = service(
        "aerobot-estimator",
        &prefix,
        &["--ready-file", ready.to_str().unwrap()],
    )
    .spawn()
    .unwrap();
    wait_for_file(&ready);
    let files = leftovers(&prefix);
    assert!(files.len() > 5, "{files:?}");
    let mut modes = std::collections::BTreeMap::new();
    for f in &files {
        let Ok(meta) = std::fs::symlink_metadata(f) else {
            continue;
        };
        let mode = meta.permissions().mode() & 0o777;
        let kind = if f.starts_with(SHM_DIR) {
            "shm"
        } else if meta.is_dir() {
            "dir"
        } else {
            "file"
        };
        modes
            .entry((kind, mode))
            .or_insert_with(Vec::new)
            .push(f.clone());
    }
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(est.id() as i32, libc::SIGTERM) };
    assert!(est.wait().unwrap().success());
    // iceoryx2 0.10 without its `dev_permissions` feature: shared memory, sockets and files
    // 0600 or 0400, directories 0755 (others may list, not open or change); the instance's
    // node counter, which iceoryx2 creates 0666, is restricted to 0600 by the transport.
    let root = Path::new(IOX_ROOT);
    for d in [
        root.to_path_buf(),
        root.join("nodes"),
        root.join("services"),
    ] {
        if let Ok(meta) = std::fs::metadata(&d) {
            let mode = meta.permissions().mode() & 0o777;
            modes.entry(("dir", mode)).or_insert_with(Vec::new).push(d);
        }
    }
    for ((kind, mode), fs) in &modes {
        println!(
            "| {kind} | {mode:o} | {} files, e.g. {} |",
            fs.len(),
            fs[0].display()
        );
    }
    let open: Vec<_> = modes
        .iter()
        .filter(|((kind, mode), _)| match *kind {
            "dir" => mode & 0o022 != 0,
            _ => mode & 0o077 != 0,
        })
        .collect();
    assert!(open.is_empty(), "files other users can access: {open:#?}");
    finish_instance(&prefix);
    std::fs::remove_dir_all(&dir).ok();
}
