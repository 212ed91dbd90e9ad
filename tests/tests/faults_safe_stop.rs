//! Issue 17, "a safe stop that stops": SIGKILL of the estimator and of the controller (restart
//! on-failure) in every phase — sitting, at the TO stand-up's peak joint speed, standing, at
//! the TO sit-down's peak joint speed, and standing under a 300 N hip push toward the castor
//! and toward the wheel — with the real processes in lockstep. The physics' safe mode
//! (`--safe-stop ramp`, the default, with its balancing wheel) must bring the robot to rest
//! without opening a contact, with the total normal force within 1.5× the weight (a landing
//! shows there), and each contact's peak after the push has ended within 1.5× its static load
//! at rest at the end (issue 17's goal). Asserted for all six phases; the lock brake is
//! reported by an ignored test. The per-contact goal is asserted since the static preload
//! (`RampStop::static_preload`, 2026-12-17): the robot killed mid-push toward the castor used
//! to rest leaning forward on its castor (36 N) and the castor peaked at 3.3× that; it now
//! rests upright (84 N) and peaks at 1.41–1.42× (119 N, at the push's release, 2.100–2.101 s),
//! the wheel at 1.17×; the largest ratio elsewhere is the sit-down's castor, 1.34× (`cargo
//! test --release --offline -p aerobot-tests --test faults_safe_stop -- --nocapture
//! --test-threads 1`, 2026-12-17, docs/FAULTS.md).
//!
//! The kill times at peak speed come from the no-fault reference run of the same scenario,
//! made first: the tick at which the joints' speed `‖q̇‖` (stabiliser, thigh, torso, arms)
//! peaks during the stand-up and during the sit-down. Lockstep is deterministic, so the kill
//! hits that tick's state.
//!
//! Each case prints one row of docs/FAULTS.md's safe-stop table (`cargo test --release -p
//! aerobot-tests --test faults_safe_stop -- --nocapture --test-threads 1`); the lock brake
//! before 2026-12-17 (`[safe_mode] stop = "lock"`) prints its rows with `-- --ignored`.
//!
//! Needs the release binaries next to this test's executable.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_msgs::SensorSample;
use aerobot_recording::read_recording;
use aerobot_tests::launch_run;
use aerobot_transport::leftovers;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::Mutex;

static STACK: Mutex<()> = Mutex::new(());

/// The stand-up (TO) starts here (s), 0.9 s long.
const STAND_AT: f64 = 0.2;
/// The sit-down (TO) starts here (s).
const SIT_AT: f64 = 1.6;
/// The pushes: 300 N at the hip for 0.1 s from here (s); the kill is half-way through.
const PUSH_AT: f64 = 2.0;
const PUSH_N: f64 = 300.0;
/// Largest ratio of the peak total normal force to the weight (issue 17).
const MAX_LOAD_RATIO: f64 = 1.5;
/// Joint speed (rad/s) under which the robot counts as at rest.
const REST_SPEED: f64 = 0.02;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Sitting,
    StandUpPeak,
    Standing,
    SitDownPeak,
    /// Pushed toward the castor (`fx = −300`).
    PushedBack,
    /// Pushed toward the wheel (`fx = +300`).
    PushedFwd,
}

const PHASES: [Phase; 6] = [
    Phase::Sitting,
    Phase::StandUpPeak,
    Phase::Standing,
    Phase::SitDownPeak,
    Phase::PushedBack,
    Phase::PushedFwd,
];

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Sitting => "sitting",
            Phase::StandUpPeak => "stand-up, peak joint speed",
            Phase::Standing => "standing",
            Phase::SitDownPeak => "sit-down, peak joint speed",
            Phase::PushedBack => "standing, 300 N push toward the castor",
            Phase::PushedFwd => "standing, 300 N push toward the wheel",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            Phase::Sitting => "sit",
            Phase::StandUpPeak => "up",
            Phase::Standing => "std",
            Phase::SitDownPeak => "dn",
            Phase::PushedBack => "pb",
            Phase::PushedFwd => "pf",
        }
    }

    fn push_fx(self) -> Option<f64> {
        match self {
            Phase::PushedBack => Some(-PUSH_N),
            Phase::PushedFwd => Some(PUSH_N),
            _ => None,
        }
    }
}

/// The kill times of the peak-speed phases, from the reference run.
#[derive(Debug, Clone, Copy)]
struct Peaks {
    stand_up: f64,
    sit_down: f64,
}

impl Peaks {
    fn kill_at(&self, phase: Phase) -> f64 {
        match phase {
            Phase::Sitting => 0.5,
            Phase::StandUpPeak => self.stand_up,
            Phase::Standing => 1.5,
            Phase::SitDownPeak => self.sit_down,
            Phase::PushedBack | Phase::PushedFwd => PUSH_AT + 0.05,
        }
    }
}

/// Scenario text: stand up and (for the sit-down phase) sit down, the phase's push, the kill.
fn scenario(name: &str, phase: Phase, kill: Option<(&str, f64)>, lock: bool) -> String {
    let duration = match phase {
        Phase::Sitting => 1.5,
        Phase::StandUpPeak => 2.0,
        Phase::Standing => 2.4,
        Phase::SitDownPeak => 3.2,
        // The balancing wheel brakes the roll a push leaves at the deceleration the castor's
        // load allows (about 1.5 s): the robot is at rest by the end.
        Phase::PushedBack | Phase::PushedFwd => 4.3,
    };
    let mut s = format!(
        "name = \"{name}\"\nduration = {duration}\nclock = \"lockstep\"\n\n[outputs]\ncsv = false\n\n\
         [restart]\nestimator = \"on-failure\"\ncontroller = \"on-failure\"\nmax_restarts = 2\n"
    );
    if lock {
        s += "\n[safe_mode]\nstop = \"lock\"\n";
    }
    if phase != Phase::Sitting {
        s += &format!("\n[[motion]]\nat = {STAND_AT}\ntarget = \"stand\"\nmethod = \"to\"\n");
    }
    if phase == Phase::SitDownPeak {
        // Also the reference run's: both peaks are found in it.
        s += &format!("\n[[motion]]\nat = {SIT_AT}\ntarget = \"sit\"\nmethod = \"to\"\n");
    }
    if let Some(fx) = phase.push_fx() {
        s += &format!("\n[[push]]\nat = {PUSH_AT}\nfx = {fx}\nduration = 0.1\n");
    }
    if let Some((victim, at)) = kill {
        s += &format!("\n[[kill]]\nat = {at}\nprocess = \"{victim}\"\n");
    }
    s
}

fn out_dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("aerobot-stop-{}-{tag}", std::process::id()))
}

/// Runs the scenario; returns the sensor samples and the physics summary. Asserts success and
/// that nothing of the run remains.
fn run(name: &str, text: &str) -> (Vec<SensorSample>, serde_json::Value) {
    let out = out_dir(name);
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let child = launch_run(&file, &out)
        .args(["--timeout", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher runs");
    let prefix = format!("aerobot_{}_{}_", name.replace('-', "_"), child.id());
    let output = child.wait_with_output().expect("launcher exits");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "{name}: launcher failed:\n{stderr}"
    );
    let dir = out.join(name);
    let rec = read_recording(&dir.join("recording.mcap")).unwrap();
    let text = std::fs::read_to_string(dir.join("logs/physics.summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    let left = leftovers(&prefix);
    assert!(left.is_empty(), "files of {prefix} remain: {left:#?}");
    std::fs::remove_dir_all(&out).ok();
    (rec.sensor, summary)
}

fn t(s: &SensorSample) -> f64 {
    s.header.sim_time_ns as f64 * 1e-9
}

/// `‖q̇‖` of the stabiliser, thigh, torso and arms (rad/s): the wheel's rolling is the base's
/// translation, not a joint swinging a link.
fn joint_speed(s: &SensorSample) -> f64 {
    s.v[4..9].iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The tick (s) of peak [`joint_speed`] within `[from, to)`.
fn peak_time(sensor: &[SensorSample], from: f64, to: f64) -> (f64, f64) {
    sensor
        .iter()
        .filter(|s| (from..to).contains(&t(s)))
        .map(|s| (t(s), joint_speed(s)))
        .fold((from, 0.0), |best, x| if x.1 > best.1 { x } else { best })
}

/// What the stop did, from the sensor samples at and after the kill.
#[derive(Debug, Clone, Copy)]
struct Stop {
    /// Samples with a contact open, and the longest run of them (s).
    open_samples: usize,
    longest_open_s: f64,
    min_wheel: f64,
    min_castor: f64,
    max_wheel: f64,
    max_castor: f64,
    max_total: f64,
    /// Static loads at rest: the mean over the last 0.1 s of the run.
    static_wheel: f64,
    static_castor: f64,
    /// Peaks after the push has ended (the whole window without a push).
    max_wheel_unpushed: f64,
    max_castor_unpushed: f64,
    /// Joint speed at the kill, and the largest at the end (rad/s).
    speed_at_kill: f64,
    speed_at_end: f64,
    /// From the kill to the first sample from which the joints stay below [`REST_SPEED`] (s).
    rest_after_s: Option<f64>,
    max_tilt: f64,
}

fn stop_metrics(sensor: &[SensorSample], kill_at: f64, push_end: Option<f64>) -> Stop {
    let after: Vec<&SensorSample> = sensor.iter().filter(|s| t(s) >= kill_at - 1e-9).collect();
    assert!(after.len() > 200, "too few samples after the kill");
    let end_t = t(after[after.len() - 1]);
    let tail: Vec<&&SensorSample> = after.iter().filter(|s| t(s) > end_t - 0.1).collect();
    let mean = |k: usize| tail.iter().map(|s| s.contact_force[k]).sum::<f64>() / tail.len() as f64;
    let mut m = Stop {
        open_samples: 0,
        longest_open_s: 0.0,
        min_wheel: f64::INFINITY,
        min_castor: f64::INFINITY,
        max_wheel: 0.0,
        max_castor: 0.0,
        max_total: 0.0,
        static_wheel: mean(0),
        static_castor: mean(2),
        max_wheel_unpushed: 0.0,
        max_castor_unpushed: 0.0,
        speed_at_kill: joint_speed(after[0]),
        speed_at_end: tail.iter().map(|s| joint_speed(s)).fold(0.0, f64::max),
        rest_after_s: None,
        max_tilt: 0.0,
    };
    let pitch0 = after[0].q[2];
    let mut open_since = None;
    for s in &after {
        let (w, c) = (s.contact_force[0], s.contact_force[2]);
        m.min_wheel = m.min_wheel.min(w);
        m.min_castor = m.min_castor.min(c);
        m.max_wheel = m.max_wheel.max(w);
        m.max_castor = m.max_castor.max(c);
        m.max_total = m.max_total.max(w + c);
        m.max_tilt = m.max_tilt.max((s.q[2] - pitch0).abs());
        if push_end.is_none_or(|e| t(s) >= e) {
            m.max_wheel_unpushed = m.max_wheel_unpushed.max(w);
            m.max_castor_unpushed = m.max_castor_unpushed.max(c);
        }
        let closed = s.contact_flags & 0b11 == 0b11;
        if !closed {
            m.open_samples += 1;
            let t0 = *open_since.get_or_insert(t(s));
            m.longest_open_s = m.longest_open_s.max(t(s) - t0 + 1e-3);
        } else {
            open_since = None;
        }
    }
    // Rest: the first sample after which every later one is below REST_SPEED.
    let last_moving = after.iter().rposition(|s| joint_speed(s) >= REST_SPEED);
    m.rest_after_s = match last_moving {
        None => Some(0.0),
        Some(i) if i + 1 < after.len() => Some(t(after[i + 1]) - kill_at),
        Some(_) => None,
    };
    m
}

fn row(victim: &str, phase: Phase, at: f64, m: &Stop, law: &str, summary: &serde_json::Value) {
    let weight = m.static_wheel + m.static_castor;
    println!(
        "| {law} | {victim} | {} | {at:.3} | {:.2} | {} | {:.1} / {:.1} | {:.0} / {:.0} ({:.2}× / {:.2}×) | {:.0} ({:.2}× weight) | {:.2} | {} | {} |",
        phase.name(),
        m.speed_at_kill,
        if m.open_samples == 0 {
            "none".to_string()
        } else {
            format!("{:.3} s", m.longest_open_s)
        },
        m.min_wheel,
        m.min_castor,
        m.max_wheel_unpushed,
        m.max_castor_unpushed,
        m.max_wheel_unpushed / m.static_wheel,
        m.max_castor_unpushed / m.static_castor,
        m.max_total,
        m.max_total / weight,
        m.max_tilt.to_degrees(),
        match m.rest_after_s {
            Some(r) => format!("{r:.2} s"),
            None => "not at rest".into(),
        },
        summary["safe_mode_steps"].as_u64().unwrap_or(0),
    );
}

/// The reference run (no fault, both motions): the peak-speed ticks.
fn reference() -> Peaks {
    let name = "ss-ref";
    let (sensor, _) = run(name, &scenario(name, Phase::SitDownPeak, None, false));
    let (up, up_speed) = peak_time(&sensor, STAND_AT, SIT_AT);
    let (down, down_speed) = peak_time(&sensor, SIT_AT, SIT_AT + 1.4);
    println!(
        "reference run: peak joint speed {up_speed:.2} rad/s at {up:.3} s (stand-up), \
         {down_speed:.2} rad/s at {down:.3} s (sit-down)"
    );
    assert!(
        up_speed > 0.5 && down_speed > 0.5,
        "no motion in the reference run"
    );
    Peaks {
        stand_up: up,
        sit_down: down,
    }
}

/// Kills `victim` in `phase` and measures the stop. `lock`: the lock brake.
fn stop_case(victim: &str, phase: Phase, peaks: &Peaks, lock: bool) -> Stop {
    let at = peaks.kill_at(phase);
    let law = if lock { "lock" } else { "ramp" };
    let name = format!("ss-{}{}-{}", &law[..1], &victim[..3], phase.tag());
    let text = scenario(&name, phase, Some((victim, at)), lock);
    let (sensor, summary) = run(&name, &text);
    assert!(
        summary["safe_mode_entries"].as_u64().unwrap() >= 1,
        "{name}: no safe mode: {summary}"
    );
    let push_end = phase.push_fx().map(|_| PUSH_AT + 0.1);
    let m = stop_metrics(&sensor, at, push_end);
    row(victim, phase, at, &m, law, &summary);
    m
}

/// The acceptance of one stop: no contact opened, no landing, at rest at the end.
fn check(victim: &str, phase: Phase, m: &Stop) {
    let what = format!("{victim} killed, {}", phase.name());
    assert_eq!(
        m.open_samples, 0,
        "{what}: a contact opened ({:.3} s): {m:?}",
        m.longest_open_s
    );
    assert!(
        m.min_wheel > 0.0 && m.min_castor > 0.0,
        "{what}: a normal force reached zero: {m:?}"
    );
    let weight = m.static_wheel + m.static_castor;
    assert!(
        m.max_total <= MAX_LOAD_RATIO * weight,
        "{what}: total normal force {:.0} N > {MAX_LOAD_RATIO} × the weight {weight:.0} N",
        m.max_total
    );
    // Issue 17: "landing forces stay ≤ 1.5× the static load", each contact against its own
    // load at rest at the end, after the push has ended.
    for (contact, peak, load) in [
        ("wheel", m.max_wheel_unpushed, m.static_wheel),
        ("castor", m.max_castor_unpushed, m.static_castor),
    ] {
        assert!(
            peak <= MAX_LOAD_RATIO * load,
            "{what}: the {contact} peaks at {peak:.0} N > {MAX_LOAD_RATIO} × its static load \
             {load:.0} N"
        );
    }
    assert!(
        m.speed_at_end < REST_SPEED,
        "{what}: not at rest at the end ({:.3} rad/s)",
        m.speed_at_end
    );
}

fn all_phases(phases: &[Phase], lock: bool, assert: bool) {
    let _guard = STACK.lock().unwrap_or_else(|e| e.into_inner());
    let peaks = reference();
    println!(
        "| stop | killed | phase | kill at (s) | joint speed at the kill (rad/s) | contact open | min wheel / castor N (N) | peak wheel / castor N after the push (N; × static) | peak total (N) | max tilt (°) | at rest after | safe-mode ticks |"
    );
    let mut failures = Vec::new();
    for &phase in phases {
        for victim in ["estimator", "controller"] {
            let m = stop_case(victim, phase, &peaks, lock);
            if assert && let Err(e) = std::panic::catch_unwind(|| check(victim, phase, &m)) {
                failures.push(
                    e.downcast_ref::<String>()
                        .cloned()
                        .unwrap_or_else(|| format!("{victim} {phase:?}")),
                );
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn the_safe_stop_keeps_both_contacts_in_every_phase() {
    all_phases(&PHASES, false, true);
}

/// The lock brake before 2026-12-17, for docs/FAULTS.md's comparison (reports only: it opens
/// contacts). `cargo test --release -p aerobot-tests --test faults_safe_stop -- --ignored
/// --nocapture`.
#[test]
#[ignore = "reports the old lock brake's numbers (docs/FAULTS.md); about 40 s"]
fn the_lock_brake_for_comparison() {
    all_phases(&PHASES, true, false);
}
