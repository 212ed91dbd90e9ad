//! Acceptance test 3: dropped from 5 cm with its joints held, the robot lands without
//! penetrating more than 2 mm and comes to rest on both contacts.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::SimConfig;
use common::*;

#[test]
fn dropped_from_5_cm_lands_and_rests_on_both_contacts() {
    let (q_ref, tau_ff, lambda) = sitting();
    let mut q0 = q_ref;
    q0[1] += 0.05;
    let mut sim = simulator(SimConfig::default(), &q0);
    assert!((sim.last_output().wheel_gap - 0.05).abs() < 1e-12);
    let mut worst_penetration = 0.0f64;
    let mut first_touch = None;
    let mut peak_force = 0.0f64;
    for k in 0..3000 {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        let out = sim.step(&tau, &[]).unwrap();
        worst_penetration = worst_penetration.max(out.max_penetration);
        peak_force = peak_force.max(out.contact_force[0] + out.contact_force[2]);
        if first_touch.is_none() && (out.contact.wheel || out.contact.castor) {
            first_touch = Some(k);
        }
    }
    // Free fall of 5 cm takes sqrt(2 * 0.05 / 9.81) = 101 ms; the castor gets there first, the
    // static stabiliser torque swinging it down while nothing holds it up.
    let touch = first_touch.expect("never touched the ground");
    assert!((50..=105).contains(&touch), "first contact at step {touch}");
    assert!(
        worst_penetration < 2e-3,
        "penetration {worst_penetration} m"
    );
    assert!(
        peak_force > 2.0 * (lambda[0] + lambda[2]),
        "an impact shows as a force peak: {peak_force} N"
    );
    let out = *sim.last_output();
    assert!(out.contact.wheel && out.contact.castor, "{:?}", out.contact);
    let speed = out.v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(speed < 1e-3, "still moving: |v| = {speed}");
    for r in 0..3 {
        assert!(
            (out.contact_force[r] - lambda[r]).abs() < 1.0,
            "at rest the contact forces are the static ones: {:?} vs {lambda:?}",
            out.contact_force
        );
    }
    assert!(
        out.wheel_gap.abs() < 1e-4 && out.castor_gap.abs() < 1e-4,
        "gaps {} {}",
        out.wheel_gap,
        out.castor_gap
    );
}
