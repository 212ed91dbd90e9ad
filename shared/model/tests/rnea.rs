#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::{Data, crba, generalized_gravity, nonlinear_effects, rnea};
use common::*;
use nalgebra::DVector;

#[test]
fn rnea_equals_mass_matrix_times_acceleration_plus_nonlinear_effects() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(10);
    for _ in 0..100 {
        let (q, v) = random_state(&mut r, &model);
        let a = random_vec(&mut r, model.nv(), 5.0);
        let tau = rnea(&model, &mut data, &q, &v, &a).clone();
        let m = crba(&model, &mut data, &q).clone();
        let h = nonlinear_effects(&model, &mut data, &q, &v).clone();
        let expected = m * DVector::from_column_slice(&a) + h;
        assert!(rel_err(tau.as_slice(), expected.as_slice()) < 1e-12);
    }
}

#[test]
fn nonlinear_effects_at_rest_are_gravity() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(11);
    let zero = vec![0.0; model.nv()];
    for _ in 0..50 {
        let (q, _) = random_state(&mut r, &model);
        let h = nonlinear_effects(&model, &mut data, &q, &zero).clone();
        let g = generalized_gravity(&model, &mut data, &q).clone();
        assert!((h - &g).norm() < 1e-12);
        // The vertical base force carries the whole weight.
        assert!((g[1] - 46.8 * 9.81).abs() < 1e-9);
        assert!(g[0].abs() < 1e-12);
    }
}

#[test]
fn coriolis_matrix_property_h_is_quadratic_in_velocity() {
    // h(q, s v) − g(q) = s² (h(q, v) − g(q)).
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(12);
    let (q, v) = random_state(&mut r, &model);
    let g = generalized_gravity(&model, &mut data, &q).clone();
    let c1 = nonlinear_effects(&model, &mut data, &q, &v) - &g;
    let v3: Vec<f64> = v.iter().map(|x| 3.0 * x).collect();
    let c3 = nonlinear_effects(&model, &mut data, &q, &v3) - &g;
    assert!(rel_err(c3.as_slice(), (c1 * 9.0).as_slice()) < 1e-12);
}
