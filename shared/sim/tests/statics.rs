//! Acceptance test 2: the sitting pose under its static torques is an equilibrium of the
//! simulator, and a joint PD on top holds it.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::SimConfig;
use common::*;

#[test]
fn static_torques_give_the_static_contact_forces_and_no_acceleration() {
    let (q, tau, lambda) = sitting();
    let mut sim = simulator(SimConfig::default(), &q);
    let out = sim.step(&tau, &[]).unwrap();
    for (r, (sim_f, statics_f)) in out.contact_force.iter().zip(lambda).enumerate() {
        assert!(
            (sim_f - statics_f).abs() < 1e-6,
            "lambda[{r}]: simulated {sim_f} vs statics {statics_f}"
        );
    }
    for (i, a) in out.a.iter().enumerate() {
        assert!(a.abs() < 1e-6, "a[{i}] = {a}");
    }
    assert!(out.contact.wheel && out.contact.castor && !out.contact.wheel_slipping);
    assert_eq!(out.free_substeps, 0);
    assert_eq!(out.tau_applied, tau, "static torques are below the efforts");
}

/// Runs the sitting pose under static torques + PD for `seconds`; returns the worst position
/// error (m) of the base translation and the worst angle error (rad) of every angle.
fn hold(seconds: f64) -> (f64, f64) {
    let (q_ref, tau_ff, _) = sitting();
    let mut sim = simulator(SimConfig::default(), &q_ref);
    let steps = (seconds / sim.config().dt).round() as usize;
    let (mut worst_pos, mut worst_angle) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        let out = sim.step(&tau, &[]).unwrap();
        assert!(
            out.contact.wheel && out.contact.castor && !out.contact.wheel_slipping,
            "{:?}",
            out.contact
        );
        for (i, (q, q_ref)) in out.q.iter().zip(q_ref).enumerate() {
            let e = (q - q_ref).abs();
            if i < 2 {
                worst_pos = worst_pos.max(e);
            } else {
                worst_angle = worst_angle.max(e);
            }
        }
    }
    (worst_pos, worst_angle)
}

#[test]
fn pd_holds_the_sitting_pose_for_10_s() {
    let (pos, angle) = hold(10.0);
    assert!(
        pos < 1e-3 && angle < 0.1f64.to_radians(),
        "pos {pos} m, angle {angle} rad"
    );
}
