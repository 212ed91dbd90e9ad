#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::spatial::Force;
use aerobot_model::{Data, aba, forward_kinematics, point_jacobian, rnea};
use common::*;
use nalgebra::{DMatrix, Vector2};

#[test]
fn aba_inverts_rnea() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(20);
    for _ in 0..100 {
        let (q, v) = random_state(&mut r, &model);
        let tau = random_vec(&mut r, model.nv(), 50.0);
        let a = aba(&model, &mut data, &q, &v, &tau, None).clone();
        let back = rnea(&model, &mut data, &q, &v, a.as_slice()).clone();
        assert!(rel_err(back.as_slice(), &tau) < 1e-10);
    }
}

#[test]
fn aba_external_force_acts_through_the_point_jacobian_transpose() {
    // With a force F at world point p of body b: M a + h = τ + J_pᵀ F.
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(21);
    let (q, v) = random_state(&mut r, &model);
    let tau = random_vec(&mut r, model.nv(), 20.0);
    let body = model.joint_id("torso_joint").unwrap();
    forward_kinematics(&model, &mut data, &q);
    let p = data.o_m_i[body].act(Vector2::new(0.05, 0.3));
    let f = Vector2::new(300.0, -40.0);
    let mut fext = vec![Force::ZERO; model.nv()];
    fext[body] = Force::at_point(f, p);
    let a = aba(&model, &mut data, &q, &v, &tau, Some(&fext)).clone();
    let lhs = rnea(&model, &mut data, &q, &v, a.as_slice()).clone();
    let mut j = DMatrix::zeros(3, model.nv());
    point_jacobian(&model, &data, Some(body), p, &mut j);
    let jt_f = j.rows(1, 2).transpose() * f;
    let rhs: Vec<f64> = tau.iter().zip(jt_f.iter()).map(|(t, x)| t + x).collect();
    assert!(rel_err(lhs.as_slice(), &rhs) < 1e-10);
}
