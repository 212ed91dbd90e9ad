//! The safe stop on the realistic plant (issue 19), on the core, no processes: with the plant's
//! sensor and actuator delays and torque lag inside the brake's loop, a robot standing (or
//! sitting) when the commands stop is held at rest for seconds without an oscillation, both
//! contacts closed, and the ideal plant still holds it as before.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;

use aerobot_physics::{PhysicsCore, SafeModeConfig};
use aerobot_plant::{Actuators, Plant};
use aerobot_sim::{SimConfig, Simulator};
use common::*;

const REALISTIC: &str = include_str!("../../../launch/plants/realistic.toml");

/// The true state and applied torques 1 ms before the estimator was killed standing (TO
/// stand-up at 0.2 s) on the realistic plant, from a run's recording (2026-12-17).
const STANDING_Q: [f64; 9] = [
    -0.037_521_567_998_765_81,
    0.1,
    0.143_103_571_782_581_43,
    0.001_680_748_229_760_497_7,
    -0.461_269_903_014_295_43,
    -0.493_427_672_809_785_17,
    0.365_367_225_605_061_46,
    -0.000_482_629_006_899_404_8,
    -5.568_583_069_034_731_6e-6,
];
/// See [`STANDING_Q`].
const STANDING_TAU: [f64; 6] = [
    0.049_456_244_943_024_27,
    -17.145_404_575_854_116,
    38.704_416_532_688_28,
    -4.659_070_909_044_681,
    -0.293_968_438_894_457_45,
    0.360_728_525_680_040_4,
];

/// What a stop did (from the 50th tick on: the plant's actuators apply nothing in their first
/// tick, a start transient): smallest wheel and castor normal force, ticks with a contact open, the
/// castor's normal-force range over the last 0.5 s, the largest joint speed (without the
/// wheel) over the last 0.1 s.
#[derive(Debug)]
struct Outcome {
    min_wheel: f64,
    min_castor: f64,
    open: usize,
    castor_swing_end: f64,
    joint_speed_end: f64,
}

/// A core on `plant` at `q0`, the drivers' model the URDF's; `tau` commanded for 10 ticks, then
/// no command for `ticks` ticks (safe mode from the sixth missed tick on).
fn stop_on(plant: &Plant, q0: &[f64; 9], tau: [f64; 6], ticks: u64) -> Outcome {
    let (model, contacts) = aerobot();
    let p = plant.apply(&model, &contacts).unwrap();
    let config = SimConfig {
        dissipation: p.dissipation,
        ..SimConfig::default()
    };
    let sim = Simulator::new(p.model, p.contacts, config, q0).unwrap();
    let mut core = PhysicsCore::with_safe_mode(sim, 1_000_000, SafeModeConfig::default());
    core.set_actuators(Actuators::new(plant.actuators, 1e-3));
    let sensors = aerobot_physics::plant_sensors(plant, None, core.sim()).unwrap();
    core.set_sensors(sensors);
    core.set_drivers_model(model, contacts);
    let mut out = Outcome {
        min_wheel: f64::INFINITY,
        min_castor: f64::INFINITY,
        open: 0,
        castor_swing_end: 0.0,
        joint_speed_end: 0.0,
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..10 + ticks {
        let s = core.sensor_sample();
        core.sample_published();
        if k < 10 {
            core.offer_command(&command(s.header.seq, s.header.seq, tau))
                .unwrap();
        }
        core.step().unwrap();
        let s = core.sensor_sample();
        let [n_wheel, _, n_castor] = s.contact_force;
        if k < 50 {
            // The start: the plant's actuators apply nothing in their first tick.
            continue;
        }
        out.min_wheel = out.min_wheel.min(n_wheel);
        out.min_castor = out.min_castor.min(n_castor);
        if s.contact_flags & 0b11 != 0b11 {
            out.open += 1;
        }
        if k + 500 >= 10 + ticks {
            lo = lo.min(n_castor);
            hi = hi.max(n_castor);
        }
        if k + 100 >= 10 + ticks {
            let speed = s.v_true[4..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            out.joint_speed_end = out.joint_speed_end.max(speed);
        }
    }
    assert!(core.in_safe_mode(), "safe mode ended without a command");
    out.castor_swing_end = hi - lo;
    out
}

fn realistic() -> Plant {
    Plant::parse(REALISTIC, "realistic.toml").unwrap()
}

#[test]
fn the_stop_holds_a_standing_robot_at_rest_on_the_realistic_plant() {
    let got = stop_on(&realistic(), &STANDING_Q, STANDING_TAU, 3000);
    println!("standing, realistic plant, 3 s of safe mode: {got:?}");
    assert_eq!(got.open, 0, "{got:?}");
    assert!(got.min_wheel > 0.0 && got.min_castor > 0.0, "{got:?}");
    // At rest: no oscillation left (the castor's load varies by the sensors' noise only).
    assert!(got.castor_swing_end < 10.0, "{got:?}");
    assert!(got.joint_speed_end < 0.02, "{got:?}");
}

#[test]
fn the_stop_holds_a_sitting_robot_at_rest_on_the_realistic_plant() {
    let (q, tau) = sitting();
    let got = stop_on(&realistic(), &q, tau, 3000);
    println!("sitting, realistic plant, 3 s of safe mode: {got:?}");
    assert_eq!(got.open, 0, "{got:?}");
    assert!(got.min_wheel > 0.0 && got.min_castor > 0.0, "{got:?}");
    assert!(got.castor_swing_end < 10.0, "{got:?}");
    assert!(got.joint_speed_end < 0.02, "{got:?}");
}

/// The phase margin: two more ticks of actuator delay than the realistic plant's (about
/// 5.3 ms in the loop instead of 3.3 ms). Measured 2026-12-17: the brake's gains before (150 N
/// m s/rad on stabiliser and thigh) oscillated with the realistic plant's own delay (castor
/// swinging over 82 N after 3 s, the wheel down to 14 N); these hold the robot with a 9.5 N
/// swing (noise) at 5.3 ms and oscillate at 6.3 ms.
#[test]
fn the_stop_holds_a_standing_robot_with_two_more_ticks_of_actuator_delay() {
    let mut plant = realistic();
    plant.actuators.delay_ticks += 2;
    let got = stop_on(&plant, &STANDING_Q, STANDING_TAU, 3000);
    println!("standing, realistic plant + 2 ms actuator delay, 3 s of safe mode: {got:?}");
    assert_eq!(got.open, 0, "{got:?}");
    assert!(got.min_wheel > 0.0 && got.min_castor > 0.0, "{got:?}");
    assert!(got.castor_swing_end < 15.0, "{got:?}");
    assert!(got.joint_speed_end < 0.02, "{got:?}");
}

#[test]
fn the_stop_holds_a_standing_robot_at_rest_on_the_ideal_plant() {
    let got = stop_on(&Plant::default(), &STANDING_Q, STANDING_TAU, 3000);
    println!("standing, ideal plant, 3 s of safe mode: {got:?}");
    assert_eq!(got.open, 0, "{got:?}");
    assert!(got.castor_swing_end < 10.0, "{got:?}");
    assert!(got.joint_speed_end < 0.02, "{got:?}");
}
