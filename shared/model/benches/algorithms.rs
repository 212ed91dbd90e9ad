//! Criterion benches of the model algorithms at Aerobot's sitting pose (nv = 9).
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).expect("URDF");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).expect("pose");
    let v = [0.05, -0.1, 0.3, 1.0, -0.5, 0.7, 0.2, -1.0, 0.4];
    let a = [0.5; 9];
    let tau = [1.0; 9];
    let mut g = c.benchmark_group("aerobot_nv9_sitting");
    g.bench_function("crba", |b| {
        b.iter(|| black_box(crba(&model, &mut data, black_box(&q))[(0, 0)]))
    });
    g.bench_function("rnea", |b| {
        b.iter(|| black_box(rnea(&model, &mut data, black_box(&q), &v, &a)[0]))
    });
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| black_box(nonlinear_effects(&model, &mut data, black_box(&q), &v)[0]))
    });
    g.bench_function("aba", |b| {
        b.iter(|| black_box(aba(&model, &mut data, black_box(&q), &v, &tau, None)[0]))
    });
    g.bench_function("contact_jacobian", |b| {
        b.iter(|| {
            forward_kinematics_with_velocity(&model, &mut data, black_box(&q), &v);
            contact_jacobian(&model, &contacts, &mut data);
            black_box(data.jc_dot_v[0])
        })
    });
    g.bench_function("center_of_mass", |b| {
        b.iter(|| black_box(center_of_mass(&model, &mut data, black_box(&q), &v, &a).x))
    });
    g.bench_function("compute_all_terms", |b| {
        b.iter(|| {
            compute_all_terms(&model, &contacts, &mut data, black_box(&q), &v);
            black_box(data.m[(0, 0)])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
