//! The closed chain keeps both contacts on the ground and the wheel rolling.

#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ClosedChain, Data, contact_jacobian, forward_kinematics_with_velocity};
use common::*;
use nalgebra::DVector;

#[test]
fn closing_the_chain_along_a_joint_motion_keeps_contacts_and_rolling() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q0 = sitting_pose(&model, &contacts, &mut data).unwrap();
    let mut chain = ClosedChain::new(&model, &contacts, &q0);
    let mut r = rng(60);
    let dv = random_vec(&mut r, 9, 1.0);
    let da = random_vec(&mut r, 9, 3.0);
    let h = 1e-6;
    let mut q = q0;
    for step in 0..50 {
        // Move the joints along a path; the base follows.
        let s = step as f64 * 0.01;
        for i in 3..9 {
            q[i] = q0[i] + s * dv[i] * 0.3;
        }
        chain.solve_position(&model, &contacts, &mut q).unwrap();
        let res = chain.residual(&model, &contacts, &q);
        assert!(res.amax() < 1e-12, "residual {res}");
        let mut v = dv.clone();
        let mut a = da.clone();
        chain.solve_velocity(&model, &contacts, &q, &mut v).unwrap();
        chain
            .solve_acceleration(&model, &contacts, &q, &v, &mut a)
            .unwrap();
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        contact_jacobian(&model, &contacts, &mut data);
        let jv = &data.jc * DVector::from_column_slice(&v);
        let ja = &data.jc * DVector::from_column_slice(&a) + data.jc_dot_v;
        assert!(
            jv.amax() < 1e-12 && ja.amax() < 1e-10,
            "J v {jv}, J a + Jdot v {ja}"
        );
        // The base velocity is the derivative of the closed base position.
        let mut qp = q;
        let mut qm = q;
        for i in 3..9 {
            qp[i] += h * v[i];
            qm[i] -= h * v[i];
        }
        chain.solve_position(&model, &contacts, &mut qp).unwrap();
        chain.solve_position(&model, &contacts, &mut qm).unwrap();
        for k in 0..3 {
            let fd = (qp[k] - qm[k]) / (2.0 * h);
            assert!(
                (fd - v[k]).abs() < 1e-6 * v[k].abs().max(1.0),
                "base {k}: {fd} vs {}",
                v[k]
            );
        }
    }
}

#[test]
fn unreachable_joints_fail_with_a_typed_error() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q0 = sitting_pose(&model, &contacts, &mut data).unwrap();
    let mut chain = ClosedChain::new(&model, &contacts, &q0);
    // Far from the solution with a single Newton step allowed: no convergence, reported.
    chain.max_iterations = 1;
    let mut q = q0;
    q[4] += 1.0;
    assert!(matches!(
        chain.solve_position(&model, &contacts, &mut q),
        Err(aerobot_model::ClosureError::NoConvergence { iterations: 1, .. })
    ));
    chain.max_iterations = 20;
    let mut q = q0;
    q[5] = f64::NAN;
    assert_eq!(
        chain.solve_position(&model, &contacts, &mut q),
        Err(aerobot_model::ClosureError::NonFinite("q"))
    );
}
