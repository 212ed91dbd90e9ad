//! After `Data::new`, the algorithms allocate nothing (counting global allocator).

#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::spatial::Force;
use aerobot_model::*;
use aerobot_test_support::alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn algorithms_do_not_allocate_after_data_is_built() {
    let (model, contacts) = common::aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let v = [0.1, -0.2, 0.3, 1.0, -0.5, 0.7, 0.2, -1.0, 0.4];
    let a = [0.5; 9];
    let tau = [1.0; 9];
    let fext = vec![Force::new(0.0, 300.0, 0.0); model.nv()];
    let mut jac = nalgebra::DMatrix::zeros(3, model.nv());

    let before = allocations();
    for _ in 0..100 {
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        forward_kinematics_with_acceleration(&model, &mut data, &q, &v, &a);
        crba(&model, &mut data, &q);
        rnea(&model, &mut data, &q, &v, &a);
        nonlinear_effects(&model, &mut data, &q, &v);
        generalized_gravity(&model, &mut data, &q);
        aba(&model, &mut data, &q, &v, &tau, Some(&fext));
        center_of_mass(&model, &mut data, &q, &v, &a);
        let _ = zmp(&model, &data);
        jacobian_center_of_mass(&model, &mut data, &q);
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        contact_jacobian(&model, &contacts, &mut data);
        let _ = contact_points(&contacts, &data).support_segment();
        frame_jacobian(
            &model,
            &data,
            contacts.castor_frame,
            nalgebra::Vector2::zeros(),
            &mut jac,
        );
        compute_all_terms(&model, &contacts, &mut data, &q, &v);
        let mut l = data.m.clone_owned();
        std::hint::black_box(&mut l);
    }
    let after = allocations();
    // The deliberate clone above allocates once per iteration: proves the counter works.
    assert_eq!(
        after - before,
        100,
        "the algorithms allocated {} times",
        after - before - 100
    );
}
