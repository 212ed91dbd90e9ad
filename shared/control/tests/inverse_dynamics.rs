//! The QR-projected inverse dynamics reproduces the desired accelerations with the contacts
//! satisfied, and gives the static torques at rest.

#![allow(clippy::unwrap_used)]

use aerobot_control::inverse_dynamics::{Mat3x9, Mat9, PdGains, Vec9, projected_inverse_dynamics};
use aerobot_control::joint_control::JointController;
use aerobot_model::aerobot::{NQ, NU, sitting_pose};
use aerobot_model::{
    ClosedChain, ContactModel, Data, LoadOptions, Model, compute_all_terms, model_from_str,
    static_equilibrium,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};

fn aerobot() -> (Model, ContactModel, [f64; NQ]) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    (model, contacts, q0)
}

fn actuated(model: &Model) -> [usize; NU] {
    let mut a = [0; NU];
    a.copy_from_slice(&model.actuated);
    a
}

#[test]
fn projected_torques_reproduce_the_desired_acceleration_under_contact() {
    let (model, contacts, q0) = aerobot();
    let mut data = Data::new(&model);
    let mut chain = ClosedChain::new(&model, &contacts, &q0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        // A random contact-consistent state near the sitting pose.
        let mut q = q0;
        let mut v = [0.0; NQ];
        let mut a = [0.0; NQ];
        for i in 3..NQ {
            q[i] += rng.random_range(-0.4..0.4);
            v[i] = rng.random_range(-1.5..1.5);
            a[i] = rng.random_range(-5.0..5.0);
        }
        chain
            .complete(&model, &contacts, &mut q, &mut v, &mut a)
            .unwrap();
        compute_all_terms(&model, &contacts, &mut data, &q, &v);
        let m = Mat9::from_fn(|r, c| data.m[(r, c)]);
        let h = Vec9::from_fn(|r, _| data.nle[r]);
        let jc = Mat3x9::from_fn(|r, c| data.jc[(r, c)]);
        let sol =
            projected_inverse_dynamics(&m, &h, &jc, &Vec9::from(a), &actuated(&model)).unwrap();
        // Forward dynamics with (bilateral) contacts: [M −J_cᵀ; J_c 0] [q̈; λ] = [Sᵀτ − h; −J̇_c v].
        let mut kkt = DMatrix::zeros(12, 12);
        let mut rhs = DVector::zeros(12);
        for r in 0..9 {
            for c in 0..9 {
                kkt[(r, c)] = m[(r, c)];
            }
            for k in 0..3 {
                kkt[(r, 9 + k)] = -jc[(k, r)];
                kkt[(9 + k, r)] = jc[(k, r)];
            }
            rhs[r] = -h[r];
        }
        for (k, &j) in model.actuated.iter().enumerate() {
            rhs[j] += sol.tau[k];
        }
        for k in 0..3 {
            rhs[9 + k] = -data.jc_dot_v[k];
        }
        let x = kkt.lu().solve(&rhs).unwrap();
        let err = (0..9).map(|i| (x[i] - a[i]).abs()).fold(0.0, f64::max);
        assert!(err < 1e-8, "acceleration residual {err:e}");
        let lerr = (0..3)
            .map(|k| (x[9 + k] - sol.lambda[k]).abs())
            .fold(0.0, f64::max);
        assert!(lerr < 1e-7, "contact force residual {lerr:e}");
    }
}

#[test]
fn at_rest_the_feed_forward_is_the_static_equilibrium() {
    let (model, contacts, q0) = aerobot();
    let mut data = Data::new(&model);
    let statics = static_equilibrium(&model, &contacts, &mut data, &q0).unwrap();
    let mut ctl = JointController::new(&model, &contacts, &q0, PdGains::PAPER).unwrap();
    let cmd = ctl.hold(&q0, &q0, &[0.0; NQ]).unwrap();
    for k in 0..NU {
        assert!(
            (cmd.tau[k] - statics.tau[k]).abs() < 1e-9,
            "actuator {k}: {} vs {}",
            cmd.tau[k],
            statics.tau[k]
        );
    }
    for k in 0..3 {
        assert!((cmd.feed_forward.lambda[k] - statics.lambda[k]).abs() < 1e-9);
    }
}

#[test]
fn pd_pulls_toward_the_hold_pose_and_saturates() {
    let (model, contacts, q0) = aerobot();
    let mut ctl = JointController::new(&model, &contacts, &q0, PdGains::PAPER).unwrap();
    let base = ctl.hold(&q0, &q0, &[0.0; NQ]).unwrap();
    let mut q = q0;
    q[6] += 0.1; // torso too far forward → the torso torque decreases by P·0.1
    let cmd = ctl.hold(&q0, &q, &[0.0; NQ]).unwrap();
    let k = model.actuated.iter().position(|&j| j == 6).unwrap();
    assert!(cmd.tau[k] < base.tau[k]);
    let far = {
        let mut q = q0;
        q[7] += 3.0;
        q
    };
    let sat = ctl.hold(&q0, &far, &[0.0; NQ]).unwrap();
    let k = model.actuated.iter().position(|&j| j == 7).unwrap();
    assert_eq!(sat.tau[k].abs(), model.joints[7].limits.effort);
    let mut nan = q0;
    nan[2] = f64::NAN;
    assert!(ctl.hold(&q0, &nan, &[0.0; NQ]).is_err());
    assert!(
        JointController::new(
            &model,
            &contacts,
            &q0,
            PdGains {
                p: [f64::NAN; NU],
                d: [0.0; NU]
            }
        )
        .is_err()
    );
}
