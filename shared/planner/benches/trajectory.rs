//! Criterion benches of the paper's planning problems on Aerobot: the final pose, the sit→stand
//! trajectory optimisation (10 waypoints, h = 0.1 s) and the COM profile from sitting.
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, center_of_mass_position, model_from_str};
use aerobot_planner::com_profile::{ComProfileConfig, ComProfileKind, ComProfileSolver};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::to::{ToRequest, ToSettings, plan_trajectory};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).expect("URDF");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let mut data = Data::new(&model);
    let sit = sitting_pose(&model, &contacts, &mut data).expect("pose");
    let settings = FinalPoseSettings::default();
    let stand = optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &settings)
        .expect("final pose");
    let mut g = c.benchmark_group("aerobot_planning");
    g.sample_size(10);
    g.bench_function("final_pose_tallest", |b| {
        b.iter(|| {
            black_box(
                optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &settings)
                    .expect("final pose")
                    .hip_height,
            )
        })
    });
    let to = ToSettings::default();
    g.bench_function("to_sit_to_stand_n10_h0.1", |b| {
        b.iter(|| {
            black_box(
                plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), &to)
                    .expect("TO")
                    .report
                    .iterations,
            )
        })
    });
    let c0 = center_of_mass_position(&model, &mut data, &sit);
    let c1 = center_of_mass_position(&model, &mut data, &stand.q);
    let mut solver = ComProfileSolver::new(ComProfileConfig::default()).expect("COM solver");
    g.bench_function("com_profile_fast_sit_to_stand", |b| {
        b.iter(|| {
            black_box(
                solver
                    .solve(ComProfileKind::Fast, c0.x, c0.y, c1.y)
                    .expect("profile")
                    .duration(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
