//! Acceptance test 4: a horizontal push at the hip above the friction limit `mu f_n` makes the
//! drive wheel slip; one well below it does not.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::{ExternalForce, SimConfig, Simulator};
use common::*;

const MU: f64 = 0.8;

/// The backward hip push `F < 0` at which the wheel friction needed to balance it reaches
/// `mu f_n`. The push unloads the wheel (its moment shifts weight onto the castor), so
/// `f_n(F) = f_n(0) + k F` and `|F| = mu f_n(F)` gives `F* = −mu f_n(0) / (1 + mu k)`.
fn backward_slip_threshold() -> f64 {
    let (q, _, lambda0) = sitting();
    let l = statics_under_force(&q, "torso", [-100.0, 0.0]);
    assert!(
        (l[1] - 100.0).abs() < 1e-9,
        "the wheel friction balances the push: {l:?}"
    );
    let k = (l[0] - lambda0[0]) / -100.0;
    -MU * lambda0[0] / (1.0 + MU * k)
}

struct PushResult {
    slipped_steps: usize,
    max_slip_speed: f64,
    /// Largest `|f_x| / (mu f_z)` seen.
    max_cone_ratio: f64,
    /// Smallest `| |f_x| − mu f_z | / f_z` over the slipping steps.
    closest_to_cone: f64,
}

fn push(sim: &mut Simulator, force_x: f64, steps: usize) -> PushResult {
    let (q_ref, tau_ff, _) = sitting();
    let hip = sim.frame_id("torso").unwrap();
    let push = [ExternalForce {
        frame: hip,
        point: [0.0, 0.0],
        force: [force_x, 0.0],
    }];
    let mut r = PushResult {
        slipped_steps: 0,
        max_slip_speed: 0.0,
        max_cone_ratio: 0.0,
        closest_to_cone: f64::INFINITY,
    };
    for _ in 0..steps {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        let out = sim.step(&tau, &push).unwrap();
        assert!(
            out.contact.wheel && out.contact.castor,
            "both contacts stay closed: {:?}",
            out.contact
        );
        let [fz, fx, _] = out.contact_force;
        r.max_cone_ratio = r.max_cone_ratio.max(fx.abs() / (MU * fz));
        r.max_slip_speed = r.max_slip_speed.max(out.wheel_slip_velocity.abs());
        if out.contact.wheel_slipping {
            r.slipped_steps += 1;
            r.closest_to_cone = r.closest_to_cone.min((fx.abs() - MU * fz).abs() / fz);
            // Friction opposes the sliding: pushed backward, the contact point slides backward.
            assert!(
                out.wheel_slip_velocity < 0.0 && fx > 0.0,
                "slip {} with f_x {fx}",
                out.wheel_slip_velocity
            );
        }
    }
    r
}

#[test]
fn push_above_the_friction_limit_makes_the_wheel_slip() {
    let threshold = backward_slip_threshold();
    assert!(
        (-130.0..-90.0).contains(&threshold),
        "threshold {threshold} N"
    );
    let mut sim = simulator(SimConfig::default(), &sitting().0);
    let r = push(&mut sim, 1.35 * threshold, 300);
    assert!(r.slipped_steps > 50, "slipped in {} steps", r.slipped_steps);
    assert!(
        r.max_slip_speed > 0.05,
        "contact point slid at up to {} m/s",
        r.max_slip_speed
    );
    assert!(
        r.max_cone_ratio <= 1.0 + 1e-9,
        "friction outside the cone: {}",
        r.max_cone_ratio
    );
    // On the cone boundary while sliding (a fully slipping step averages to exactly mu f_n).
    assert!(r.closest_to_cone < 1e-9, "{}", r.closest_to_cone);
    // The robot was pushed back.
    assert!(sim.q()[0] < -0.01, "base x {}", sim.q()[0]);
}

#[test]
fn push_well_below_the_friction_limit_does_not() {
    let threshold = backward_slip_threshold();
    let mut sim = simulator(SimConfig::default(), &sitting().0);
    let r = push(&mut sim, 0.25 * threshold, 300);
    assert_eq!(r.slipped_steps, 0);
    assert!(
        r.max_slip_speed < 1e-9,
        "contact point slid at {} m/s",
        r.max_slip_speed
    );
    assert!(r.max_cone_ratio < 0.5, "{}", r.max_cone_ratio);
}

#[test]
fn without_friction_even_a_small_push_slides_the_wheel() {
    let threshold = backward_slip_threshold();
    let config = SimConfig {
        friction: false,
        ..SimConfig::default()
    };
    let mut sim = simulator(config, &sitting().0);
    let (q_ref, tau_ff, _) = sitting();
    let hip = sim.frame_id("torso").unwrap();
    let push = [ExternalForce {
        frame: hip,
        point: [0.0, 0.0],
        force: [0.25 * threshold, 0.0],
    }];
    let mut slid = false;
    for _ in 0..100 {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        let out = sim.step(&tau, &push).unwrap();
        assert_eq!(out.contact_force[1], 0.0, "no friction force");
        slid |= out.contact.wheel_slipping && out.wheel_slip_velocity < -1e-3;
    }
    assert!(slid);
}
