//! Criterion benches of the paper's planning problems on Aerobot: the final pose, the sit→stand
//! trajectory optimisation (10 waypoints, h = 0.1 s; with 4 checks per interval and densely,
//! every 5 ms; eq. 12 as written and the per-link objective), a re-plan from a moving state
//! (the `replan` experiment's request), the COM profile from sitting, and one sample
//! evaluation with and without its Jacobian (the names of 9e73a0d's bench are kept, so the two
//! can be run side by side).
use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{
    ClosedChain, ContactModel, Data, LoadOptions, center_of_mass_position, model_from_str,
};
use aerobot_planner::com_profile::{
    ComProfileConfig, ComProfileKind, ComProfileSolver, ComQpMethod,
};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::sample::{NY, SampleEvaluator, n_outputs};
use aerobot_planner::to::{ToObjective, ToRequest, ToSettings, plan_trajectory};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).expect("URDF");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let mut data = Data::new(&model);
    let sit = sitting_pose(&model, &contacts, &mut data).expect("pose");
    let settings = FinalPoseSettings::default();
    let settings_fp = settings;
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
    // The "TO stand-up": the final pose, then the SQP (what `solve --target stand` runs),
    // with 4 checks per interval (today's settings) and with constraints every 5 ms (9 intervals
    // × 20 + 1 = 181 check times); eq. 12 as written (`paper`, the default) and `per-link`.
    let per_link = ToSettings {
        objective: ToObjective::PerLink,
        ..ToSettings::default()
    };
    for (name, settings) in [
        ("to_standup_final_pose_plus_sqp_n10_c4", to),
        ("to_standup_final_pose_plus_sqp_n10_c4_per_link", per_link),
        (
            "to_standup_final_pose_plus_sqp_n10_every5ms_181pts",
            ToSettings {
                checks_per_interval: 19,
                ..to
            },
        ),
        (
            "to_standup_final_pose_plus_sqp_n10_every5ms_181pts_per_link",
            ToSettings {
                checks_per_interval: 19,
                ..per_link
            },
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let pose =
                    optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &settings_fp)
                        .expect("final pose");
                black_box(
                    plan_trajectory(
                        &model,
                        &contacts,
                        &ToRequest::at_rest(sit, pose.q),
                        &settings,
                    )
                    .expect("TO")
                    .report
                    .iterations,
                )
            })
        });
    }
    // The `replan` experiment's request: 0.2 s into the stand-up, re-planned to a 0.75 m hip
    // height from the moving state (final pose + SQP).
    let first = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), &to)
        .expect("TO")
        .plan;
    let mut chain = ClosedChain::new(&model, &contacts, &first.q0);
    let (mut q, mut v, mut a) = (first.q0, [0.0; NQ], [0.0; NQ]);
    first
        .full_state(&mut chain, &model, &contacts, 0.2, &mut q, &mut v, &mut a)
        .expect("state at 0.2 s");
    for (name, settings_to) in [
        ("replan_moving_t0.2_to_hip0.75", to),
        ("replan_moving_t0.2_to_hip0.75_per_link", per_link),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let pose = optimise_final_pose(
                    &model,
                    &contacts,
                    &q,
                    PoseTarget::HipHeight(0.75),
                    &settings,
                )
                .expect("re-plan final pose");
                let request = ToRequest {
                    q0: q,
                    v0: v,
                    a0: a,
                    qn: pose.q,
                };
                black_box(
                    plan_trajectory(&model, &contacts, &request, &settings_to)
                        .expect("re-plan TO")
                        .report
                        .iterations,
                )
            })
        });
    }
    let c0 = center_of_mass_position(&model, &mut data, &sit);
    let c1 = center_of_mass_position(&model, &mut data, &stand.q);
    let mut solver = ComProfileSolver::new(ComProfileConfig::default()).expect("COM solver");
    for (name, method) in [
        ("com_profile_fast_sit_to_stand", ComQpMethod::ActiveSet),
        (
            "com_profile_fast_sit_to_stand_clarabel",
            ComQpMethod::Clarabel,
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    solver
                        .solve_with(ComProfileKind::Fast, c0.x, c0.y, c1.y, method)
                        .expect("profile")
                        .duration(),
                )
            })
        });
    }
    g.finish();

    // Where the time goes: one sample (mid stand-up) with and without its Jacobian.
    let mut s = c.benchmark_group("aerobot_sample");
    let y = first.joint_state(0.45).expect("y");
    let mut ev = SampleEvaluator::<NY>::new(&model, &contacts, &first.q0);
    let mut out = vec![0.0; n_outputs(&model)];
    let mut jac = DMatrix::zeros(n_outputs(&model), NY);
    s.bench_function("eval", |b| {
        b.iter(|| ev.eval(black_box(&y), &mut out).expect("eval"))
    });
    s.bench_function("eval_with_jacobian", |b| {
        b.iter(|| {
            ev.eval_with_jacobian(black_box(&y), &mut out, &mut jac)
                .expect("eval")
        })
    });
    // The TO's seeds: 10 directions (exact; the baseline had no such entry point).
    let mut ev10 = SampleEvaluator::<10>::new(&model, &contacts, &first.q0);
    let seed = [[0.5; 10]; NY];
    let mut jac10 = DMatrix::zeros(n_outputs(&model), 10);
    s.bench_function("eval_with_derivatives_10_directions", |b| {
        b.iter(|| {
            ev10.eval_with_derivatives(black_box(&y), &seed, &mut out, &mut jac10)
                .expect("eval")
        })
    });
    s.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
