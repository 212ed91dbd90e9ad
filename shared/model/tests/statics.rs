#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::aerobot::{STABILISER, THIGH, sitting_pose};
use aerobot_model::{Data, center_of_mass_position, static_equilibrium};
use common::*;

#[test]
fn sitting_pose_statics() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    assert!(
        (q[STABILISER] + 0.82).abs() < 0.01,
        "stabiliser {}",
        q[STABILISER]
    );
    let com = center_of_mass_position(&model, &mut data, &q);
    assert!(
        (com.x + 0.11).abs() < 0.01 && (com.y - 0.53).abs() < 0.01,
        "COM {com}"
    );
    let s = static_equilibrium(&model, &contacts, &mut data, &q).unwrap();
    let weight = model.total_mass() * model.gravity;
    assert!(
        (s.lambda[0] + s.lambda[2] - weight).abs() < 1e-9,
        "normal forces carry the weight"
    );
    assert!(
        (s.lambda[0] - 300.0).abs() < 6.0,
        "wheel normal {}",
        s.lambda[0]
    );
    assert!(
        (s.lambda[2] - 160.0).abs() < 6.0,
        "castor normal {}",
        s.lambda[2]
    );
    let thigh = model.actuated.iter().position(|&j| j == THIGH).unwrap();
    assert!(
        (s.tau[thigh].abs() - 119.0).abs() < 3.0,
        "thigh torque {}",
        s.tau[thigh]
    );
    // The equilibrium really holds: g = Sᵀτ + J_cᵀλ.
    let g = aerobot_model::generalized_gravity(&model, &mut data, &q).clone();
    aerobot_model::contact_jacobian(&model, &contacts, &mut data);
    let mut rhs = data.jc.transpose() * s.lambda;
    for (k, &j) in model.actuated.iter().enumerate() {
        rhs[j] += s.tau[k];
    }
    assert!((g - rhs).norm() < 1e-9);
}
