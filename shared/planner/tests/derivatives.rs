//! The planner's exact derivatives (forward-mode AD over the model, `eval_with_derivatives`)
//! against central differences (`eval_with_jacobian_fd`, the oracle) at random states: along
//! every coordinate of `y`, along random seeds of the TO's 10 directions, and along the final
//! pose's 5 joint angles. Relative error ≤ 1e-6 on every output.

#![allow(clippy::unwrap_used)]

use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{ContactModel, Data, LoadOptions, Model, model_from_str};
use aerobot_planner::sample::{IDENTITY_SEED, NJ, NY, SampleEvaluator, TO_JOINTS, n_outputs};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn aerobot() -> (Model, ContactModel, [f64; NQ]) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    (model, contacts, q0)
}

/// A random joint state between the sitting pose and a standing one, moving.
fn random_y(rng: &mut ChaCha8Rng, sit: &[f64; NQ]) -> [f64; NY] {
    // Standing joints (stabiliser, thigh, torso, shoulders), roughly the final pose's.
    let stand = [-0.2, -0.9, 0.6, 0.0, 0.0];
    let mut y = [0.0; NY];
    let s: f64 = rng.random();
    for (k, &j) in TO_JOINTS.iter().enumerate() {
        y[k] = sit[j] + s * (stand[k] - sit[j]) + rng.random_range(-0.05..0.05);
        y[NJ + k] = rng.random_range(-1.5..1.5);
        y[2 * NJ + k] = rng.random_range(-8.0..8.0);
    }
    y
}

/// `max |exact − fd|` over each output row, relative to the row's largest derivative (floor
/// 1e-3, below which an output's derivatives are rounding noise of a constant).
fn check(exact: &DMatrix<f64>, fd: &DMatrix<f64>, what: &str) -> f64 {
    let mut worst: f64 = 0.0;
    for r in 0..exact.nrows() {
        let scale = fd.row(r).amax().max(1e-3);
        let err = (exact.row(r) - fd.row(r)).amax() / scale;
        assert!(
            err <= 1e-6,
            "{what}: output {r}: relative error {err:.2e}\nexact {}\nfd    {}",
            exact.row(r),
            fd.row(r)
        );
        worst = worst.max(err);
    }
    worst
}

#[test]
fn sample_jacobian_matches_central_differences_at_random_states() {
    let (model, contacts, sit) = aerobot();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let n = n_outputs(&model);
    let mut ev = SampleEvaluator::<NY>::new(&model, &contacts, &sit);
    let (mut out, mut out_fd, mut value) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut jac, mut jac_fd) = (DMatrix::zeros(n, NY), DMatrix::zeros(n, NY));
    let mut worst: f64 = 0.0;
    let mut states = 0;
    while states < 40 {
        let y = random_y(&mut rng, &sit);
        if ev.eval(&y, &mut value).is_err() {
            continue;
        }
        ev.eval_with_jacobian(&y, &mut out, &mut jac).unwrap();
        ev.eval_with_jacobian_fd(&y, &IDENTITY_SEED, &mut out_fd, &mut jac_fd)
            .unwrap();
        for r in 0..n {
            assert!(
                (out[r] - value[r]).abs() <= 1e-9 * (1.0 + value[r].abs()),
                "output {r}: dual value {} vs f64 {}",
                out[r],
                value[r]
            );
        }
        worst = worst.max(check(&jac, &jac_fd, "d out / d y"));
        states += 1;
    }
    eprintln!("worst relative error over {states} states: {worst:.2e}");
}

#[test]
fn seeded_derivatives_match_central_differences_along_the_same_directions() {
    let (model, contacts, sit) = aerobot();
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let n = n_outputs(&model);
    // The TO's 10 directions (random seeds of dy/dz) and the final pose's 5 (dq_j only).
    let mut to = SampleEvaluator::<10>::new(&model, &contacts, &sit);
    let mut pose = SampleEvaluator::<5>::new(&model, &contacts, &sit);
    let (mut out, mut out_fd) = (vec![0.0; n], vec![0.0; n]);
    let (mut j10, mut f10) = (DMatrix::zeros(n, 10), DMatrix::zeros(n, 10));
    let (mut j5, mut f5) = (DMatrix::zeros(n, 5), DMatrix::zeros(n, 5));
    let mut states = 0;
    while states < 20 {
        let y = random_y(&mut rng, &sit);
        if to.eval(&y, &mut out).is_err() {
            continue;
        }
        let mut seed = [[0.0; 10]; NY];
        for row in &mut seed {
            for x in row.iter_mut() {
                *x = rng.random_range(-1.0..1.0);
            }
        }
        to.eval_with_derivatives(&y, &seed, &mut out, &mut j10)
            .unwrap();
        to.eval_with_jacobian_fd(&y, &seed, &mut out_fd, &mut f10)
            .unwrap();
        check(&j10, &f10, "TO seeds");
        let mut static_y = y;
        static_y[NJ..].fill(0.0);
        let mut seed5 = [[0.0; 5]; NY];
        for (k, row) in seed5.iter_mut().enumerate().take(NJ) {
            row[k] = 1.0;
        }
        pose.eval_with_derivatives(&static_y, &seed5, &mut out, &mut j5)
            .unwrap();
        pose.eval_with_jacobian_fd(&static_y, &seed5, &mut out_fd, &mut f5)
            .unwrap();
        check(&j5, &f5, "final-pose seeds");
        states += 1;
    }
}
