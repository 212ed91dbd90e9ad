//! Jacobians and their `J̇ q̇` terms against central finite differences.

#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::{
    ContactModel, Data, Model, center_of_mass, contact_jacobian, contact_points,
    forward_kinematics, forward_kinematics_with_velocity, frame_classical_acceleration_drift,
    frame_jacobian, jacobian_center_of_mass,
};
use common::*;
use nalgebra::{DMatrix, Vector2};

const H: f64 = 1e-6;

/// Central-difference Jacobian of `f: q -> R^m`.
fn fd_jacobian(
    model: &Model,
    q: &[f64],
    m: usize,
    mut f: impl FnMut(&[f64]) -> Vec<f64>,
) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(m, model.nv());
    for i in 0..model.nv() {
        let mut e = vec![0.0; model.nv()];
        e[i] = 1.0;
        let fp = f(&add(q, &e, H));
        let fm = f(&add(q, &e, -H));
        for r in 0..m {
            j[(r, i)] = (fp[r] - fm[r]) / (2.0 * H);
        }
    }
    j
}

fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, what: &str) {
    let err = (a - b).norm() / b.norm().max(1.0);
    assert!(err < 1e-6, "{what}: relative error {err:e}\n{a}\n{b}");
}

fn frame_point(
    model: &Model,
    data: &mut Data,
    frame: usize,
    local: Vector2<f64>,
    q: &[f64],
) -> Vec<f64> {
    forward_kinematics(model, data, q);
    let p = data.o_m_f[frame].act(local);
    vec![data.o_m_f[frame].angle, p.x, p.y]
}

#[test]
fn frame_jacobians_match_finite_differences() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(30);
    let local = Vector2::new(0.07, -0.12);
    for _ in 0..20 {
        let (q, _) = random_state(&mut r, &model);
        for frame in 0..model.frames.len() {
            forward_kinematics(&model, &mut data, &q);
            let mut j = DMatrix::zeros(3, model.nv());
            frame_jacobian(&model, &data, frame, local, &mut j);
            let fd = fd_jacobian(&model, &q, 3, |q| {
                frame_point(&model, &mut data, frame, local, q)
            });
            assert_close(&j, &fd, &model.frames[frame].name);
        }
    }
}

#[test]
fn frame_acceleration_drift_matches_finite_differences() {
    // J̇ q̇ = d/dt (J(q + t v) v) at t = 0.
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(31);
    let local = Vector2::new(-0.03, 0.2);
    for _ in 0..20 {
        let (q, v) = random_state(&mut r, &model);
        for frame in 0..model.frames.len() {
            let mut jv = |q: &[f64]| {
                forward_kinematics(&model, &mut data, q);
                let mut j = DMatrix::zeros(3, model.nv());
                frame_jacobian(&model, &data, frame, local, &mut j);
                j * nalgebra::DVector::from_column_slice(&v)
            };
            let fd = (jv(&add(&q, &v, H)) - jv(&add(&q, &v, -H))) / (2.0 * H);
            forward_kinematics_with_velocity(&model, &mut data, &q, &v);
            let (alpha, acc) = frame_classical_acceleration_drift(&model, &data, frame, local);
            let got = DMatrix::from_column_slice(3, 1, &[alpha, acc.x, acc.y]);
            assert_close(
                &got,
                &DMatrix::from_column_slice(3, 1, fd.as_slice()),
                &model.frames[frame].name,
            );
        }
    }
}

fn contact_coordinates(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    q: &[f64],
) -> Vec<f64> {
    forward_kinematics(model, data, q);
    let c = contact_points(contacts, data);
    vec![
        c.wheel_gap,
        c.wheel_centre.x - contacts.wheel_radius * c.wheel_angle,
        c.castor_gap,
    ]
}

#[test]
fn contact_jacobian_and_drift_match_finite_differences() {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(32);
    for _ in 0..50 {
        let (q, v) = random_state(&mut r, &model);
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        contact_jacobian(&model, &contacts, &mut data);
        let jc = data.jc.clone();
        let drift = data.jc_dot_v;
        let fd = fd_jacobian(&model, &q, 3, |q| {
            contact_coordinates(&model, &contacts, &mut data, q)
        });
        assert_close(&jc, &fd, "J_c");
        let mut jv = |q: &[f64]| {
            forward_kinematics(&model, &mut data, q);
            contact_jacobian(&model, &contacts, &mut data);
            &data.jc * nalgebra::DVector::from_column_slice(&v)
        };
        let fd_drift = (jv(&add(&q, &v, H)) - jv(&add(&q, &v, -H))) / (2.0 * H);
        assert_close(
            &DMatrix::from_column_slice(3, 1, drift.as_slice()),
            &DMatrix::from_column_slice(3, 1, fd_drift.as_slice()),
            "Jc_dot_v",
        );
    }
}

#[test]
fn com_jacobian_and_acceleration_match_finite_differences() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(33);
    for _ in 0..50 {
        let (q, v) = random_state(&mut r, &model);
        let a = random_vec(&mut r, model.nv(), 3.0);
        let j = jacobian_center_of_mass(&model, &mut data, &q).clone();
        let fd = fd_jacobian(&model, &q, 2, |q| {
            let c = aerobot_model::center_of_mass_position(&model, &mut data, q);
            vec![c.x, c.y]
        });
        assert_close(&j, &fd, "J_com");
        // COM velocity and acceleration: ċ = J v, c̈ = J a + d/dt(J) v.
        center_of_mass(&model, &mut data, &q, &v, &a);
        let [_, vel, acc] = data.com;
        let jv = &j * nalgebra::DVector::from_column_slice(&v);
        assert!((vel - Vector2::new(jv[0], jv[1])).norm() < 1e-12);
        let mut jdot_v = |q: &[f64]| {
            jacobian_center_of_mass(&model, &mut data, q) * nalgebra::DVector::from_column_slice(&v)
        };
        let drift = (jdot_v(&add(&q, &v, H)) - jdot_v(&add(&q, &v, -H))) / (2.0 * H);
        let expected = &j * nalgebra::DVector::from_column_slice(&a) + drift;
        let err = (acc - Vector2::new(expected[0], expected[1])).norm() / expected.norm().max(1.0);
        assert!(err < 1e-6, "COM acceleration error {err:e}");
    }
}
