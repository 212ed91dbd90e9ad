#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{Data, center_of_mass, forward_kinematics, zmp};
use common::*;
use nalgebra::Vector2;

#[test]
fn com_is_the_mass_weighted_mean_of_link_coms() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(40);
    for _ in 0..50 {
        let (q, v) = random_state(&mut r, &model);
        let a = random_vec(&mut r, model.nv(), 3.0);
        let com = center_of_mass(&model, &mut data, &q, &v, &a);
        forward_kinematics(&model, &mut data, &q);
        let mut sum = Vector2::zeros();
        let mut mass = 0.0;
        for (k, f) in model.frames.iter().enumerate() {
            sum += f.inertia.mass * data.o_m_f[k].act(f.inertia.com);
            mass += f.inertia.mass;
        }
        assert!((com - sum / mass).norm() < 1e-14);
        assert!((mass - 46.8).abs() < 1e-12);
    }
}

#[test]
fn zmp_of_a_static_pose_is_its_com_x() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(41);
    let zero = vec![0.0; model.nv()];
    for _ in 0..20 {
        let (q, _) = random_state(&mut r, &model);
        let com = center_of_mass(&model, &mut data, &q, &zero, &zero);
        assert!((zmp(&model, &data).unwrap() - com.x).abs() < 1e-12);
    }
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let com = center_of_mass(&model, &mut data, &q, &zero, &zero);
    assert!((zmp(&model, &data).unwrap() - com.x).abs() < 1e-12);
}

#[test]
fn zmp_moves_against_horizontal_com_acceleration() {
    // Accelerating the whole robot forward (base_x) moves the ZMP backward by z_c ẍ / g.
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let zero = vec![0.0; model.nv()];
    let mut a = zero.clone();
    a[0] = 1.0;
    let com = center_of_mass(&model, &mut data, &q, &zero, &a);
    let expected = com.x - com.y * 1.0 / model.gravity;
    assert!((zmp(&model, &data).unwrap() - expected).abs() < 1e-12);
}

#[test]
fn zmp_is_undefined_in_free_fall() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let zero = vec![0.0; model.nv()];
    let mut a = zero.clone();
    a[1] = -model.gravity;
    center_of_mass(&model, &mut data, &q, &zero, &a);
    assert_eq!(zmp(&model, &data), None);
}
