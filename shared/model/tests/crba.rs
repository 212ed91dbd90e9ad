#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::{Data, crba, linalg::cholesky_in_place, rnea};
use common::*;

#[test]
fn mass_matrix_is_symmetric_positive_definite_on_random_states() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(1);
    for _ in 0..200 {
        let (q, _) = random_state(&mut r, &model);
        let m = crba(&model, &mut data, &q).clone();
        assert!((&m - m.transpose()).norm() < 1e-12);
        let mut l = m.clone();
        cholesky_in_place(&mut l).expect("M must be positive definite");
        let eig = m.symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0, "min eigenvalue {}", eig.min());
    }
}

#[test]
fn mass_matrix_columns_match_rnea_differences() {
    // M e_i = rnea(q, 0, e_i) − rnea(q, 0, 0)
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(2);
    let (q, _) = random_state(&mut r, &model);
    let zero = vec![0.0; model.nv()];
    let g = rnea(&model, &mut data, &q, &zero, &zero).clone();
    let m = crba(&model, &mut data, &q).clone();
    for i in 0..model.nv() {
        let mut e = zero.clone();
        e[i] = 1.0;
        let col = rnea(&model, &mut data, &q, &zero, &e) - &g;
        assert!((col - m.column(i)).norm() < 1e-10, "column {i}");
    }
}

#[test]
fn total_mass_is_the_base_translation_block() {
    let (model, _) = aerobot();
    let mut data = Data::new(&model);
    let mut r = rng(3);
    let (q, _) = random_state(&mut r, &model);
    let m = crba(&model, &mut data, &q);
    assert!((m[(0, 0)] - 46.8).abs() < 1e-12 && (m[(1, 1)] - 46.8).abs() < 1e-12);
    assert!(m[(0, 1)].abs() < 1e-12);
    assert!((model.total_mass() - 46.8).abs() < 1e-12);
}
