//! Safe mode of the physics (the motor drivers' behaviour without valid commands), the
//! initial contact state, command range checks, and the lockstep outage / pause protocol.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_msgs::{ActuatorCommand, SensorSample, contact_flags, sensor_status, topics};
use aerobot_physics::{CommandReject, PhysicsCore, RunEnd, SafeModeConfig, SafeStop, run};
use aerobot_sim::{SimConfig, Simulator};
use aerobot_transport::{Transport, TransportConfig, WaitStrategy};
use common::*;
use std::time::{Duration, Instant};

/// One tick: sample, optional answer, step. Returns the sample published before the step.
fn tick(core: &mut PhysicsCore, answer: Option<[f64; 6]>) -> SensorSample {
    let s = core.sensor_sample();
    core.sample_published();
    if let Some(tau) = answer {
        let seq = s.header.seq;
        core.offer_command(&command(seq, seq, tau)).unwrap();
    }
    core.step().unwrap();
    s
}

fn joints(q: &[f64; 9]) -> [f64; 6] {
    [q[3], q[4], q[5], q[6], q[7], q[8]]
}

#[test]
fn the_first_sample_reports_the_start_contacts() {
    let core = core();
    let s = core.sensor_sample();
    assert_eq!(s.header.seq, 1);
    let both = contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT;
    assert_eq!(
        s.contact_flags & both,
        both,
        "sitting: both contacts closed"
    );
    // A start pose lifted 5 cm off the ground has none.
    let (model, contacts) = aerobot();
    let (mut q, _) = sitting();
    q[1] += 0.05;
    let sim = Simulator::new(model, contacts, SimConfig::default(), &q).unwrap();
    let s = PhysicsCore::new(sim, 1_000_000).sensor_sample();
    assert_eq!(s.contact_flags & both, 0);
}

/// `--safe-stop lock` stays the brake it was before 2026-12-17: its damper uses
/// [`SafeModeConfig::LOCK_DAMPING`] (150 N m s/rad on stabiliser and thigh), not the ramp
/// stop's two-band gains, which replaced the shared damping then. Checked on a moving robot
/// (the sitting one is at rest, where the damper gives nothing).
#[test]
fn the_lock_brake_damps_a_moving_robot_with_its_own_gains() {
    let (_, tau) = sitting();
    let mut core = core_with(SafeModeConfig {
        stop: SafeStop::Lock,
        ..SafeModeConfig::default()
    });
    for _ in 0..100 {
        tick(&mut core, Some(tau));
    }
    // Set stabiliser and thigh moving.
    let mut push = tau;
    push[1] += 40.0;
    push[2] -= 40.0;
    for _ in 0..30 {
        tick(&mut core, Some(push));
    }
    for _ in 0..5 {
        tick(&mut core, None);
    }
    let v = *core.sim().v();
    tick(&mut core, None);
    let s = core.sensor_sample();
    assert_ne!(s.status_flags & sensor_status::SAFE_MODE, 0);
    let cfg = SafeModeConfig::default();
    assert_eq!(cfg.lock_damping, SafeModeConfig::LOCK_DAMPING);
    for k in [1, 2] {
        let expected = push[k] - cfg.lock_damping[k] * v[k + 3] / 20.0;
        let with_ramp_gains = push[k] - cfg.damping[k] * v[k + 3] / 20.0;
        assert!(
            (expected - with_ramp_gains).abs() > 0.1,
            "joint {k} barely moves ({} rad/s): the test would not tell the gains apart",
            v[k + 3]
        );
        assert!(
            (s.tau_applied[k] - expected).abs() < 1e-9 * (1.0 + expected.abs()),
            "first safe tick, joint {k}: {} vs the lock brake's {expected} (the ramp's gains: {with_ramp_gains})",
            s.tau_applied[k]
        );
    }
}

#[test]
fn missing_commands_hold_then_ramp_to_the_lock_brake_which_keeps_the_robot_up() {
    let (q0, tau) = sitting();
    let mut core = core_with(SafeModeConfig {
        stop: SafeStop::Lock,
        ..SafeModeConfig::default()
    });
    let cfg = *core.safe_mode_config();
    assert_eq!((cfg.timeout_ticks, cfg.ramp_ticks), (5, 20));
    for _ in 0..100 {
        tick(&mut core, Some(tau));
    }
    assert!(!core.in_safe_mode());
    // Commands stop. The timeout window holds the last command.
    for k in 1..=5 {
        tick(&mut core, None);
        let s = core.sensor_sample();
        assert_eq!(s.tau_applied, tau, "missed tick {k} holds the last command");
        assert_ne!(s.status_flags & sensor_status::COMMAND_MISSING, 0);
        assert_eq!(s.status_flags & sensor_status::SAFE_MODE, 0, "tick {k}");
    }
    // Then safe mode: the brake engages around the pose of this tick, preloaded with the
    // held command.
    let q_lock = joints(core.sim().q());
    let brake = SafeModeConfig::default();
    let v = *core.sim().v();
    tick(&mut core, None);
    let s = core.sensor_sample();
    assert_ne!(s.status_flags & sensor_status::SAFE_MODE, 0);
    assert_eq!(s.header.source_seq, 0, "no command acts in safe mode");
    for k in 0..6 {
        let expected = tau[k] - brake.lock_damping[k] * v[k + 3] / 20.0;
        assert!(
            (s.tau_applied[k] - expected).abs() < 1e-9 * (1.0 + expected.abs()),
            "first safe tick: {:?} vs held {tau:?}",
            s.tau_applied
        );
    }
    // Two seconds of brake: the robot stays seated, both contacts closed, pose kept.
    let mut min_normal = f64::INFINITY;
    for _ in 0..2000 {
        let s = tick(&mut core, None);
        assert_ne!(s.status_flags & sensor_status::SAFE_MODE, 0);
        min_normal = min_normal.min(s.contact_force[0].min(s.contact_force[2]));
        assert_eq!(
            s.contact_flags & 0b11,
            0b11,
            "a contact opened in safe mode"
        );
    }
    let q = core.sim().q();
    let drift = joints(q)
        .iter()
        .zip(q_lock)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 0.1, "braked joints moved by {drift} rad");
    assert!(
        (q[2] - q0[2]).abs() < 0.05,
        "base pitch {} vs {}",
        q[2],
        q0[2]
    );
    assert!(min_normal > 20.0, "min normal force {min_normal} N");
    // The engaged brake: the preload plus the spring and damper around the lock pose.
    let (q_before, v_before) = (*core.sim().q(), *core.sim().v());
    tick(&mut core, None);
    let s = core.sensor_sample();
    for k in 0..6 {
        let expected = tau[k] + brake.stiffness[k] * (q_lock[k] - q_before[k + 3])
            - brake.lock_damping[k] * v_before[k + 3];
        assert!(
            (s.tau_applied[k] - expected).abs() < 1e-9 * (1.0 + expected.abs()),
            "tau[{k}] = {} vs brake {expected}",
            s.tau_applied[k]
        );
    }
    let stats = *core.safety_stats();
    assert_eq!(stats.safe_mode_entries, 1);
    assert_eq!(stats.safe_mode_steps, 2002);
    assert_eq!(stats.lift_offs, 0);
    // A valid fresh command ends safe mode at once.
    tick(&mut core, Some(tau));
    let s = core.sensor_sample();
    assert_eq!(s.status_flags & sensor_status::SAFE_MODE, 0);
    assert_eq!(s.tau_applied, tau);
    assert!(!core.in_safe_mode());
    assert_eq!(core.safety_stats().last_safe_mode_exit_step, core.steps());
}

#[test]
fn rejected_commands_count_as_missing_and_lead_to_safe_mode() {
    let (_, tau) = sitting();
    let mut core = core();
    tick(&mut core, Some(tau));
    let mut too_big = tau;
    too_big[2] = 1e4;
    let mut nan = tau;
    nan[0] = f64::NAN;
    for k in 0..8 {
        let s = core.sensor_sample();
        core.sample_published();
        let seq = s.header.seq;
        let bad = if k % 2 == 0 { too_big } else { nan };
        let err = core.offer_command(&command(seq, seq, bad)).unwrap_err();
        if k == 0 {
            assert!(
                matches!(err, CommandReject::OutOfRange { index: 2, .. }),
                "{err}"
            );
            assert_eq!(
                err.to_string(),
                format!(
                    "command seq {seq}: tau[2] = 10000 N m: expected |tau| <= 250 N m (the joint's effort limit)"
                )
            );
        }
        assert!(!core.has_fresh_command());
        core.step().unwrap();
        let s = core.sensor_sample();
        assert_ne!(s.status_flags & sensor_status::COMMAND_REJECTED, 0);
        let safe = s.status_flags & sensor_status::SAFE_MODE != 0;
        if !safe {
            assert_eq!(s.tau_applied, tau, "tick {k}: the last valid torques stay");
        }
        assert_eq!(safe, k >= 5, "tick {k}: safe mode after 5 rejected ticks");
    }
    assert_eq!(core.rejected_commands(), 8);
}

#[test]
fn without_any_command_the_brake_holds_a_robot_that_zero_torque_drops() {
    let mut braked = core();
    let (model, contacts) = aerobot();
    let (q0, _) = sitting();
    let no_brake = SafeModeConfig {
        timeout_ticks: u64::MAX,
        ..SafeModeConfig::default()
    };
    let sim = Simulator::new(model, contacts, SimConfig::default(), &q0).unwrap();
    let mut limp = PhysicsCore::with_safe_mode(sim, 1_000_000, no_brake);
    for _ in 0..1000 {
        tick(&mut braked, None);
        tick(&mut limp, None);
    }
    let sag = |c: &PhysicsCore| (c.sim().q()[5] - q0[5]).abs();
    // Without a preload (no command ever) the brake's spring alone carries the thigh's load:
    // τ_g / K ≈ 118 / 2500 rad. The limp thigh falls to its joint-limit stop (0.21 rad away).
    assert!(
        sag(&braked) < 0.06,
        "braked thigh moved {} rad",
        sag(&braked)
    );
    assert!(
        sag(&limp) > 0.12,
        "limp thigh only moved {} rad",
        sag(&limp)
    );
}

/// A controller (node name `controller`, so physics watches it) that answers every sample with
/// the sitting statics until sample `stop_at`, then leaves (its node disappears).
fn controller_until(prefix: &str, stop_at: u64) {
    let (_, tau) = sitting();
    let t = Transport::open(&TransportConfig::new("controller").with_prefix(prefix)).unwrap();
    let qos = aerobot_physics::run::qos();
    let mut sensor = t.subscriber::<SensorSample>(topics::SENSOR, &qos).unwrap();
    let mut command = t
        .publisher::<ActuatorCommand>(topics::COMMAND, &qos)
        .unwrap();
    loop {
        let Some(s) = sensor
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap()
        else {
            panic!("no sensor sample for 5 s");
        };
        if s.header.seq >= stop_at {
            return;
        }
        command.publish(&command_for(&s, tau)).unwrap();
    }
}

fn command_for(s: &SensorSample, tau: [f64; 6]) -> ActuatorCommand {
    command(s.header.seq, s.header.seq, tau)
}

#[test]
fn lockstep_steps_on_in_safe_mode_paced_by_the_wall_clock_when_the_controller_is_gone() {
    let prefix = unique_prefix("sm");
    let config = run_config(
        &prefix,
        &[
            "--clock",
            "lockstep",
            "--duration",
            "0.3",
            "--lockstep-wait-ms",
            "5000",
        ],
    );
    let p = prefix.clone();
    let controller = std::thread::spawn(move || controller_until(&p, 100));
    let start = Instant::now();
    let summary = run(&config).unwrap();
    let elapsed = start.elapsed();
    controller.join().unwrap();
    assert_eq!(summary.end, RunEnd::Duration);
    assert_eq!(summary.steps, 300);
    // Ticks 100..=300 had no answer: each waited about one period of wall time.
    assert!(
        (195..=205).contains(&summary.outage_ticks),
        "{} outage ticks",
        summary.outage_ticks
    );
    assert_eq!(summary.missed_commands, summary.outage_ticks);
    assert!(
        elapsed >= Duration::from_millis(180),
        "outage ticks follow the wall clock: {elapsed:?}"
    );
    assert!(
        elapsed < Duration::from_secs(4),
        "the controller's loss was noticed: {elapsed:?}"
    );
    assert_eq!(summary.safety.safe_mode_entries, 1);
    assert_eq!(summary.safety.safe_mode_steps, summary.outage_ticks - 5);
    assert_eq!(summary.safety.lift_offs, 0);
    assert!(summary.safety.min_wheel_normal > 20.0);
    let json = summary.to_json();
    assert_eq!(json["safe_mode_entries"], 1);
    assert_eq!(json["steps"], 300);
    finish(&prefix);
}

#[test]
fn lockstep_pauses_at_the_pause_points_until_resumed() {
    let prefix = unique_prefix("pz");
    let dir = std::env::temp_dir().join(format!("{prefix}pause"));
    std::fs::create_dir_all(&dir).unwrap();
    let summary_file = dir.join("summary.json");
    let config = run_config(
        &prefix,
        &[
            "--clock",
            "lockstep",
            "--duration",
            "0.1",
            "--pause-at",
            "0.05",
            "--pause-dir",
            dir.to_str().unwrap(),
            "--summary-file",
            summary_file.to_str().unwrap(),
        ],
    );
    let p = prefix.clone();
    let controller = std::thread::spawn(move || controller_until(&p, 101));
    let physics = std::thread::spawn(move || run(&config));
    let paused = dir.join("paused-0");
    let start = Instant::now();
    while !paused.exists() {
        assert!(start.elapsed() < Duration::from_secs(10), "never paused");
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(std::fs::read_to_string(&paused).unwrap().trim(), "50000000");
    std::thread::sleep(Duration::from_millis(100));
    assert!(!physics.is_finished(), "physics waits for the resume file");
    std::fs::write(dir.join("resume-0"), b"").unwrap();
    let summary = physics.join().unwrap().unwrap();
    controller.join().unwrap();
    assert_eq!(summary.steps, 100);
    assert_eq!(summary.missed_commands, 0);
    let text = std::fs::read_to_string(&summary_file).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["steps"], 100);
    assert_eq!(json["safe_mode_steps"], 0);
    std::fs::remove_dir_all(&dir).unwrap();
    finish(&prefix);
}
