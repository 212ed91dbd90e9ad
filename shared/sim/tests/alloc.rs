//! `Simulator::step` allocates nothing after construction: a counting global allocator checks
//! it over contact, slip, lift-off, flight and error paths.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::{ExternalForce, SimConfig};
use aerobot_test_support::alloc::{Counting, allocations};
use common::*;

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_does_not_allocate() {
    let (q_ref, tau_ff, _) = sitting();
    let mut lifted = q_ref;
    lifted[1] += 0.02;
    // With joint friction and rolling resistance on: their terms are in the hot path too.
    let config = SimConfig {
        dissipation: aerobot_sim::Dissipation {
            viscous: [0.2; 6],
            coulomb: [0.5; 6],
            rolling_resistance: 0.01,
        },
        ..SimConfig::default()
    };
    let mut sim = simulator(config, &lifted);
    let hip = sim.frame_id("torso").unwrap();
    let before = allocations();
    let (mut flight, mut contact, mut slipped, mut castor_off) = (0, 0, false, false);
    for k in 0..900 {
        let tau = pd(&tau_ff, &q_ref, sim.q(), sim.v());
        // Drop, rest, a backward push that slips the wheel, a forward one that lifts the castor.
        let force = match k {
            300..450 => [-160.0, 0.0],
            600..750 => [220.0, 0.0],
            _ => [0.0, 0.0],
        };
        let push = [ExternalForce {
            frame: hip,
            point: [0.05, 0.1],
            force,
        }];
        let out = sim.step(&tau, &push).unwrap();
        flight += out.free_substeps;
        contact += 4 - out.free_substeps;
        slipped |= out.contact.wheel_slipping;
        castor_off |= out.contact.wheel && !out.contact.castor;
        let _ = sim.frame_point(hip, [0.05, 0.1]);
    }
    assert!(sim.step(&[f64::NAN; 6], &[]).is_err());
    let bad = [ExternalForce {
        frame: 999,
        ..ExternalForce::default()
    }];
    assert!(sim.step(&tau_ff, &bad).is_err());
    let allocated = allocations() - before;
    assert_eq!(allocated, 0, "step allocated {allocated} times");
    // The counter does see allocations.
    let probe: Vec<u8> = Vec::with_capacity(8);
    drop(std::hint::black_box(probe));
    assert_eq!(allocations() - before, 1);
    assert!(
        flight > 100 && contact > 1000 && slipped && castor_off,
        "{flight} {contact} {slipped} {castor_off}"
    );
}
