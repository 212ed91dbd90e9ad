//! The safe stop's balancing wheel (`shared/nodes/src/physics/support.rs`, issue 17): its geometry
//! shares the weight as the simulator does, its torque bounds follow the module's relation,
//! and a robot pushed toward the wheel while the drivers stop it keeps the castor at its
//! minimum load, where the merely damped wheel unloads it much further. On the core, no
//! processes.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_msgs::{Disturbance, DisturbanceProfile, StartMode};
use aerobot_physics::support::{Measured, SupportModel};
use aerobot_physics::{RampStop, SafeModeConfig};
use aerobot_sim::{SimConfig, Simulator};
use common::*;

const MIN_NORMAL: f64 = 25.0;

#[test]
fn the_wheel_bounds_follow_the_drivers_geometry_of_the_measured_pose() {
    let (model, contacts) = aerobot();
    let (q0, tau) = sitting();
    let mut sim =
        Simulator::new(model.clone(), contacts.clone(), SimConfig::default(), &q0).unwrap();
    for _ in 0..200 {
        sim.step(&tau, &[]).unwrap();
    }
    let out = *sim.last_output();
    assert!(out.contact.wheel && out.contact.castor);
    let mut support = SupportModel::new(model, contacts);
    let measured = Measured {
        q: sim.q(),
        contact_force: out.contact_force,
        both_closed: true,
    };
    // The drivers' geometry at the measured pose shares the weight as the simulator does at
    // rest (the signs and contact points of the law).
    let (z_c, l, r, ahead) = support.geometry(sim.q());
    let weight = support.weight();
    let [n_wheel, f_x, n_castor] = out.contact_force;
    assert!(z_c > 0.2 && l > 0.1 && r > 0.05, "{z_c} {l} {r}");
    assert!(((n_wheel + n_castor) / weight - 1.0).abs() < 0.01);
    assert!(
        (weight * ahead / l - n_wheel).abs() < 0.02 * weight,
        "static wheel load {} N, measured {n_wheel} N",
        weight * ahead / l
    );
    // Sitting, at rest: braking forward (a negative wheel torque) may spend the castor's load
    // down to the minimum, driving forward the wheel's: ΔN = (z_c / L) ΔF each.
    let b = support
        .wheel_bounds(&measured, MIN_NORMAL, f64::INFINITY, 0.0)
        .unwrap();
    let gain = z_c / l;
    assert!((b.lower - r * (f_x - (n_castor - MIN_NORMAL) / gain)).abs() < 1e-9);
    assert!((b.upper - r * (f_x + (n_wheel - MIN_NORMAL) / gain)).abs() < 1e-9);
    assert!(b.lower < -1.0 && b.upper > 1.0, "{b:?}");
    // With a ceiling of 1.4× each static load, braking may load the wheel only to 1.4× its
    // load: a narrower band.
    let c = support
        .wheel_bounds(&measured, MIN_NORMAL, 1.4, 0.0)
        .unwrap();
    assert!(
        (c.lower - r * (f_x - (1.4 * n_wheel - n_wheel) / gain)).abs() < 0.05 * r * n_wheel / gain
    );
    assert!(
        b.lower < c.lower && c.lower < 0.0 && c.upper <= b.upper,
        "{b:?} {c:?}"
    );
    // The ceiling never keeps a roll from being braked at the minimum deceleration: with a
    // ceiling at the static loads themselves (ratio 1), braking forward at 0.3 m/s² remains.
    let d = support
        .wheel_bounds(&measured, MIN_NORMAL, 1.0, 0.3)
        .unwrap();
    let mass = weight / 9.81;
    assert!(
        d.lower < r * f_x - 0.5 * r * mass * 0.3,
        "{d:?}: no room to brake"
    );
    // An open contact gives no bounds.
    let open = Measured {
        both_closed: false,
        ..measured
    };
    assert_eq!(support.wheel_bounds(&open, MIN_NORMAL, 1.4, 0.0), None);
}

/// Sits on the statics for 0.2 s, then the commands stop and a 300 N × 0.1 s push at the hip
/// toward the wheel starts 20 ms later; runs 2 s. Returns the smallest castor and wheel normal
/// forces from the push on, the ticks with a contact open, and whether it still is in safe mode.
fn pushed_in_safe_mode(ramp: RampStop) -> (f64, f64, usize, bool) {
    let (_, tau) = sitting();
    let mut core = core_with(SafeModeConfig {
        ramp,
        ..SafeModeConfig::default()
    });
    for _ in 0..200 {
        let s = core.sensor_sample();
        core.sample_published();
        core.offer_command(&command(s.header.seq, s.header.seq, tau))
            .unwrap();
        core.step().unwrap();
    }
    let mut push = Disturbance {
        id: 1,
        profile: DisturbanceProfile::Step.into(),
        force: [300.0, 0.0],
        start: StartMode::AfterReceipt.into(),
        start_ns: 20_000_000,
        duration_ns: 100_000_000,
        ..Disturbance::default()
    };
    push.set_link_name("torso").unwrap();
    core.offer_disturbance(&push).unwrap();
    let (mut min_castor, mut min_wheel, mut open) = (f64::INFINITY, f64::INFINITY, 0);
    for k in 0..2000 {
        let s = core.sensor_sample();
        core.sample_published();
        core.step().unwrap();
        if k >= 20 {
            min_wheel = min_wheel.min(s.contact_force[0]);
            min_castor = min_castor.min(s.contact_force[2]);
            if s.contact_flags & 0b11 != 0b11 {
                open += 1;
            }
        }
    }
    (min_castor, min_wheel, open, core.in_safe_mode())
}

#[test]
fn a_push_toward_the_wheel_in_safe_mode_keeps_both_contacts_with_the_balancing_wheel() {
    let (castor, wheel, open, still_safe) = pushed_in_safe_mode(RampStop::default());
    println!(
        "balancing wheel: min castor {castor:.1} N, min wheel {wheel:.1} N, {open} ticks open"
    );
    assert_eq!(open, 0, "a contact opened for {open} ticks");
    // The law keeps the castor at about its minimum (the relation is quasi-static).
    assert!(castor > 0.9 * MIN_NORMAL, "castor down to {castor:.1} N");
    assert!(wheel > MIN_NORMAL, "wheel down to {wheel:.1} N");
    assert!(
        still_safe,
        "no command came: the drivers keep the robot stopped"
    );
    // The wheel only damped (the stop before): the castor is unloaded much further.
    let old = RampStop {
        balance_wheel: false,
        ..RampStop::default()
    };
    let (castor_old, _, open_old, _) = pushed_in_safe_mode(old);
    println!("damped wheel: min castor {castor_old:.1} N, {open_old} ticks open");
    assert!(
        castor_old < 0.6 * MIN_NORMAL || open_old > 0,
        "the damped wheel kept the castor at {castor_old:.1} N"
    );
}

#[test]
fn the_static_torques_are_the_models_static_equilibrium_with_the_inertia_of_an_acceleration() {
    let (model, contacts) = aerobot();
    let (q, tau) = sitting();
    let mut support = SupportModel::new(model.clone(), contacts.clone());
    // At rest: `static_equilibrium`'s torques (the sitting helper's), the wheel's zero.
    let at_rest = support.static_torques(&q, 0.0).unwrap();
    for k in 0..6 {
        assert!(
            (at_rest[k] - tau[k]).abs() < 1e-6,
            "joint {k}: {at_rest:?} {tau:?}"
        );
    }
    // Accelerating at a_x as one rigid body: the torques and contact forces of
    // `Sᵀ τ + J_cᵀ λ = g + M e_x a_x`, which hold the joints still (their rows of M q̈ + h − Sᵀ τ
    // − J_cᵀ λ vanish with q̈ = e_x a_x).
    let a_x = 0.3;
    let braking = support.static_torques(&q, a_x).unwrap();
    let mut data = aerobot_model::Data::new(&model);
    let m = aerobot_model::crba(&model, &mut data, &q).clone();
    let g = aerobot_model::generalized_gravity(&model, &mut data, &q).clone();
    aerobot_model::contact_jacobian(&model, &contacts, &mut data);
    let jc = data.jc.clone();
    // λ from the base rows, as the drivers solve them; then every row must balance.
    let base = [0usize, 1, 2];
    let a = nalgebra::Matrix3::from_fn(|i, r| jc[(r, base[i])]);
    let b = nalgebra::Vector3::from_fn(|i, _| g[base[i]] + m[(base[i], 0)] * a_x);
    let lambda = a.lu().solve(&b).unwrap();
    for (k, &j) in aerobot_model::aerobot::ACTUATED.iter().enumerate() {
        let contact: f64 = (0..3).map(|r| jc[(r, j)] * lambda[r]).sum();
        let residual = m[(j, 0)] * a_x + g[j] - braking[k] - contact;
        assert!(residual.abs() < 1e-6, "joint {k}: {residual}");
    }
    // The braking changes the torques (the contact forces move to the castor), and a
    // non-finite input gives none.
    assert!(
        (braking[1] - at_rest[1]).abs() > 0.1,
        "{braking:?} {at_rest:?}"
    );
    assert!(support.static_torques(&q, f64::NAN).is_none());
    let mut bad = q;
    bad[2] = f64::INFINITY;
    assert!(support.static_torques(&bad, 0.0).is_none());
}
