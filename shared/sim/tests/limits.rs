//! Acceptance test 6: actuator torques are clipped at the URDF efforts, and the joint-limit
//! stops hold a joint driven into its limit near the limit.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::{NU, SimConfig};
use common::*;

/// URDF efforts in actuated order: wheel, stabiliser, thigh, torso, shoulders.
const EFFORT: [f64; NU] = [60.0, 150.0, 250.0, 150.0, 30.0, 30.0];

#[test]
fn commands_above_the_effort_are_clipped() {
    let (q, tau_static, _) = sitting();
    let command = [1e3, -1e3, 400.0, -151.0, 30.0, -29.0];
    let expected = [60.0, -150.0, 250.0, -150.0, 30.0, -29.0];
    let mut sim = simulator(SimConfig::default(), &q);
    let out = sim.step(&command, &[]).unwrap();
    assert_eq!(out.tau_applied, expected);
    assert_eq!(out.saturated, [true, true, true, true, false, false]);
    for k in 0..NU {
        assert!(
            tau_static[k].abs() < EFFORT[k],
            "static torque {k} within the effort"
        );
    }
    // The clipped command acts exactly like the clipped value.
    let mut reference = simulator(SimConfig::default(), &q);
    let out_ref = reference.step(&expected, &[]).unwrap();
    assert_eq!(out.q, out_ref.q);
    assert_eq!(out.v, out_ref.v);
    // Without saturation the command passes through and the motion differs.
    let mut unclipped = simulator(
        SimConfig {
            torque_limits: false,
            ..SimConfig::default()
        },
        &q,
    );
    let out_raw = unclipped.step(&command, &[]).unwrap();
    assert_eq!(out_raw.tau_applied, command);
    assert!(out_raw.v != out.v);
}

/// URDF limits of the left shoulder (upper) and of the torso (lower), rad.
fn limits() -> (f64, f64) {
    let (model, _) = aerobot();
    (model.joints[7].limits.upper, model.joints[6].limits.lower)
}

/// Free robot (no gravity, no ground): the left shoulder is driven up into its upper limit
/// (3.14 rad) at its full effort and the torso down into its lower limit (−0.5 rad).
fn drive_into_limits(joint_limits: bool) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let config = SimConfig {
        gravity: false,
        contacts: false,
        joint_limits,
        ..SimConfig::default()
    };
    let (mut q, _, _) = sitting();
    q[7] = 3.0;
    q[6] = -0.3;
    let mut sim = simulator(config, &q);
    let tau = [0.0, 0.0, 0.0, -100.0, 30.0, 0.0];
    let mut extreme = [f64::NEG_INFINITY, f64::INFINITY];
    let mut limit_torque = [0.0; 2];
    for _ in 0..1000 {
        let out = sim.step(&tau, &[]).unwrap();
        extreme[0] = extreme[0].max(out.q[7]);
        extreme[1] = extreme[1].min(out.q[6]);
        limit_torque = [out.tau_limit[4], out.tau_limit[3]];
    }
    ([sim.q()[7], sim.q()[6]], extreme, limit_torque)
}

#[test]
fn joint_driven_into_its_limit_stops_near_it() {
    let (last, extreme, limit_torque) = drive_into_limits(true);
    let (upper, lower) = limits();
    let stiffness = SimConfig::default().limit_stiffness;
    // Shoulder: settles where the stop balances 30 N m, overshoots little.
    assert!(
        (last[0] - (upper + 30.0 / stiffness)).abs() < 1e-3,
        "shoulder at {}",
        last[0]
    );
    assert!(extreme[0] < upper + 0.02, "shoulder reached {}", extreme[0]);
    assert!(
        (limit_torque[0] + 30.0).abs() < 0.5,
        "stop torque {}",
        limit_torque[0]
    );
    // Torso at its lower limit.
    assert!(
        (last[1] - (lower - 100.0 / stiffness)).abs() < 1e-3,
        "torso at {}",
        last[1]
    );
    assert!(extreme[1] > lower - 0.03, "torso reached {}", extreme[1]);
    assert!(
        (limit_torque[1] - 100.0).abs() < 1.0,
        "stop torque {}",
        limit_torque[1]
    );
}

#[test]
fn without_stops_the_same_torques_drive_through_the_limits() {
    let (last, _, limit_torque) = drive_into_limits(false);
    let (upper, lower) = limits();
    assert!(last[0] > upper + 0.5, "shoulder at {}", last[0]);
    assert!(last[1] < lower - 0.5, "torso at {}", last[1]);
    assert_eq!(limit_torque, [0.0, 0.0]);
}
