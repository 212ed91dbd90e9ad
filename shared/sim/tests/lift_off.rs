//! Acceptance test 5: the castor can lift off (a forward push at the hip pitches the robot
//! onto its wheel) and lands again (re-contact) without deep penetration.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::{ExternalForce, SimConfig};
use common::*;

#[test]
fn forward_push_lifts_the_castor_and_it_lands_again() {
    let (q_ref, tau_ff, _) = sitting();
    // Quasi-statically the castor unloads at F = f_castor(0) / k ≈ 110 N.
    let l = statics_under_force(&q_ref, "torso", [200.0, 0.0]);
    assert!(
        l[2] < 0.0,
        "200 N forward cannot be held on both contacts: {l:?}"
    );
    let mut sim = simulator(SimConfig::default(), &q_ref);
    let hip = sim.frame_id("torso").unwrap();
    let push = [ExternalForce {
        frame: hip,
        point: [0.0, 0.0],
        force: [200.0, 0.0],
    }];
    let mut max_gap = 0.0f64;
    let mut lifted_at = None;
    let mut landed_at = None;
    let mut worst_penetration = 0.0f64;
    for k in 0..1500 {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        let external: &[ExternalForce] = if k < 200 { &push } else { &[] };
        let out = sim.step(&tau, external).unwrap();
        worst_penetration = worst_penetration.max(out.max_penetration);
        assert!(out.contact.wheel, "the wheel stays on the ground");
        if !out.contact.castor {
            assert_eq!(out.contact_force[2], 0.0, "a lifted castor carries nothing");
            assert!(out.castor_gap > -1e-9);
            max_gap = max_gap.max(out.castor_gap);
            lifted_at.get_or_insert(k);
        } else if lifted_at.is_some() && landed_at.is_none() && max_gap > 1e-3 {
            landed_at = Some(k);
        }
    }
    let lifted_at = lifted_at.expect("the castor never lifted off");
    assert!(
        lifted_at < 200,
        "lifted at step {lifted_at}, during the push"
    );
    assert!(max_gap > 0.01, "castor rose only {max_gap} m");
    let landed_at = landed_at.expect("the castor never came back down");
    assert!(landed_at > 200, "landed at {landed_at}");
    assert!(
        worst_penetration < 2e-3,
        "penetration {worst_penetration} m"
    );
    let out = sim.last_output();
    assert!(out.contact.castor && out.castor_gap.abs() < 1e-4);
}
