//! A fixed-base two-link pendulum against its closed-form M, h and g.

#![allow(clippy::unwrap_used)]

use aerobot_model::{
    Data, LoadOptions, RootJoint, crba, generalized_gravity, model_from_str, nonlinear_effects,
};

const M1: f64 = 1.3;
const M2: f64 = 0.8;
const L1: f64 = 0.6;
const C1: f64 = 0.25;
const C2: f64 = 0.3;
const I1: f64 = 0.02;
const I2: f64 = 0.011;
const G: f64 = 9.81;

fn urdf() -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 -{C1}"/><mass value="{M1}"/><inertia ixx="0" ixy="0" ixz="0" iyy="{I1}" iyz="0" izz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0 -{C2}"/><mass value="{M2}"/><inertia ixx="0" ixy="0" ixz="0" iyy="{I2}" iyz="0" izz="0"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="link1"/><axis xyz="0 1 0"/><limit effort="10" velocity="10"/></joint>
  <joint name="j2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0 0 -{L1}"/><axis xyz="0 1 0"/><limit effort="10" velocity="10"/></joint>
</robot>"#
    )
}

#[test]
fn two_link_pendulum_matches_closed_form() {
    let options = LoadOptions {
        root: RootJoint::Fixed,
        gravity: G,
    };
    let model = model_from_str(&urdf(), "pendulum", &options).unwrap();
    assert_eq!(model.nv(), 2);
    let mut data = Data::new(&model);
    for &(t1, t2, w1, w2) in &[
        (0.3, -0.7, 1.2, -0.4),
        (-1.1, 2.0, -0.3, 2.5),
        (2.5, 0.1, 0.0, 0.0),
    ] {
        let q = [t1, t2];
        let v = [w1, w2];
        let (s2, c2) = f64::sin_cos(t2);
        let m11 = I1 + I2 + M1 * C1 * C1 + M2 * (L1 * L1 + C2 * C2 + 2.0 * L1 * C2 * c2);
        let m12 = I2 + M2 * (C2 * C2 + L1 * C2 * c2);
        let m22 = I2 + M2 * C2 * C2;
        let m = crba(&model, &mut data, &q);
        assert!((m[(0, 0)] - m11).abs() < 1e-12);
        assert!((m[(0, 1)] - m12).abs() < 1e-12);
        assert!((m[(1, 1)] - m22).abs() < 1e-12);
        let g1 = M1 * G * C1 * t1.sin() + M2 * G * (L1 * t1.sin() + C2 * (t1 + t2).sin());
        let g2 = M2 * G * C2 * (t1 + t2).sin();
        let g = generalized_gravity(&model, &mut data, &q);
        assert!((g[0] - g1).abs() < 1e-12 && (g[1] - g2).abs() < 1e-12);
        let h1 = -M2 * L1 * C2 * s2 * (2.0 * w1 * w2 + w2 * w2) + g1;
        let h2 = M2 * L1 * C2 * s2 * w1 * w1 + g2;
        let h = nonlinear_effects(&model, &mut data, &q, &v);
        assert!(
            (h[0] - h1).abs() < 1e-12 && (h[1] - h2).abs() < 1e-12,
            "{h} vs {h1} {h2}"
        );
    }
}

#[test]
fn negative_axis_reverses_the_joint() {
    let options = LoadOptions {
        root: RootJoint::Fixed,
        gravity: G,
    };
    let flipped = urdf().replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 -1 0"/>"#, 1);
    let a = model_from_str(&urdf(), "pendulum", &options).unwrap();
    let b = model_from_str(&flipped, "pendulum", &options).unwrap();
    let (mut da, mut db) = (Data::new(&a), Data::new(&b));
    let ga = generalized_gravity(&a, &mut da, &[0.4, 0.2]).clone();
    let gb = generalized_gravity(&b, &mut db, &[-0.4, 0.2]).clone();
    assert!((ga[0] + gb[0]).abs() < 1e-12 && (ga[1] - gb[1]).abs() < 1e-12);
}
