//! Acceptance test 1: without gravity, contacts, friction and joint stops, the free robot
//! conserves its kinetic energy (RK4 on the smooth dynamics).
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_model::{Data, Model, crba};
use aerobot_sim::{NQ, SimConfig};
use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn free_config() -> SimConfig {
    SimConfig {
        gravity: false,
        contacts: false,
        friction: false,
        joint_limits: false,
        ..SimConfig::default()
    }
}

/// `½ vᵀ M(q) v`, computed independently of the simulator.
fn kinetic_energy(model: &Model, data: &mut Data, q: &[f64; NQ], v: &[f64; NQ]) -> f64 {
    let m = crba(model, data, q);
    let v = nalgebra::DVector::from_column_slice(v);
    0.5 * v.dot(&(m * &v))
}

/// Worst relative energy error over `seconds` from a random velocity (seed `seed`).
fn worst_energy_drift(seed: u64, seconds: f64) -> f64 {
    let (q0, _, _) = sitting();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut v0 = [0.0; NQ];
    for x in v0.iter_mut() {
        *x = rng.random_range(-2.0..=2.0);
    }
    let mut sim = simulator(free_config(), &q0);
    sim.set_state(&q0, &v0).unwrap();
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let e0 = kinetic_energy(&model, &mut data, &q0, &v0);
    assert!((sim.energy().total() - e0).abs() < 1e-12 * e0);
    let steps = (seconds / sim.config().dt).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..steps {
        let out = sim.step(&[0.0; 6], &[]).unwrap();
        assert_eq!(
            out.free_substeps, 4,
            "contacts off: every substep is free flight"
        );
        if k % 50 == 49 {
            worst = worst.max((kinetic_energy(&model, &mut data, &out.q, &out.v) - e0).abs() / e0);
        }
    }
    // The robot really moved: the random velocity spins every joint through many radians.
    let moved = sim
        .q()
        .iter()
        .zip(q0.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1.0, "moved only {moved}");
    worst
}

#[test]
fn free_robot_conserves_energy_over_1_s() {
    let drift = worst_energy_drift(7, 1.0);
    assert!(drift < 1e-4, "relative energy drift {drift}");
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "10 s simulated with 4 ABA per substep takes ~10 s unoptimised: run with `cargo test --release`"
)]
fn free_robot_conserves_energy_over_10_s() {
    for seed in [1, 2] {
        let drift = worst_energy_drift(seed, 10.0);
        assert!(drift < 1e-4, "seed {seed}: relative energy drift {drift}");
    }
}
