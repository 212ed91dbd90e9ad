//! One `Simulator::step` (1 ms, 4 substeps) at the sitting pose under its static torques: both
//! contacts active, the contact problem solved every substep. Also a free-flight step (RK4).
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, model_from_str, static_equilibrium};
use aerobot_sim::{NU, SimConfig, Simulator};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

const URDF: &str = include_str!("../../../launch/aerobot.urdf");

fn bench_step(c: &mut Criterion) {
    let model = model_from_str(URDF, "launch/aerobot.urdf", &LoadOptions::default()).expect("URDF");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).expect("sitting pose");
    let statics = static_equilibrium(&model, &contacts, &mut data, &q).expect("statics");
    let mut tau = [0.0; NU];
    tau.copy_from_slice(statics.tau.as_slice());

    let mut sim = Simulator::new(model.clone(), contacts.clone(), SimConfig::default(), &q)
        .expect("simulator");
    c.bench_function("step/sitting_two_contacts_4_substeps", |b| {
        b.iter(|| {
            // At rest the state stays put, so every iteration is the same contact step.
            black_box(sim.step(black_box(&tau), &[]).expect("step"));
        })
    });

    let mut lifted = q;
    lifted[1] += 1.0;
    let mut sim =
        Simulator::new(model, contacts, SimConfig::default(), &lifted).expect("simulator");
    c.bench_function("step/free_flight_rk4_4_substeps", |b| {
        b.iter(|| {
            if sim.q()[1] < 0.5 {
                sim.set_state(&lifted, &[0.0; 9]).expect("state");
            }
            black_box(sim.step(black_box(&[0.0; NU]), &[]).expect("step"));
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
