//! Shared helpers of the model tests: the Aerobot model and random states.

#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use aerobot_model::{ContactModel, LoadOptions, Model, model_from_str};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const AEROBOT_URDF: &str = include_str!("../../../../launch/aerobot.urdf");

pub fn aerobot() -> (Model, ContactModel) {
    let model =
        model_from_str(AEROBOT_URDF, "launch/aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    (model, contacts)
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Random vector with entries in [-scale, scale].
pub fn random_vec(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..=scale)).collect()
}

/// A random state (q, v) of the model.
pub fn random_state(rng: &mut ChaCha8Rng, model: &Model) -> (Vec<f64>, Vec<f64>) {
    let q = random_vec(rng, model.nq(), 1.5);
    let v = random_vec(rng, model.nv(), 2.0);
    (q, v)
}

pub fn add(x: &[f64], d: &[f64], s: f64) -> Vec<f64> {
    x.iter().zip(d).map(|(a, b)| a + s * b).collect()
}

/// Relative error ‖a − b‖ / max(‖b‖, 1).
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    num / den.max(1.0)
}
