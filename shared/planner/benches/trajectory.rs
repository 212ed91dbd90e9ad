//! Criterion benches of the paper's planning problems on Aerobot: the final pose, the sit→stand
//! trajectory optimisation (10 waypoints, h = 0.1 s; with 4 checks per interval and densely,
//! every 5 ms; eq. 12 as written and the per-link objective), a re-plan from a moving state
//! (the `replan` experiment's request), the COM profile from sitting, and one sample
//! evaluation with and without its Jacobian (the names of 9e73a0d's bench are kept, so the two
//! can be run side by side).
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, model_from_str};
use aerobot_planner::com_profile::ComQpMethod;
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::problems::{CHECKS_EVERY_5MS, Problem, StandardProblems};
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
    let stand = optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &settings)
        .expect("final pose");
    let mut g = c.benchmark_group("aerobot_planning");
    g.sample_size(10);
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
    // The problems of the planner-speed table (`aerobot-planner bench` times the same ones):
    // the "TO stand-up" is the final pose, then the SQP (what `solve --target stand`
    // runs), with 4 checks per interval (today's settings) and with constraints every 5 ms;
    // eq. 12 as written (`paper`, the default) and `per-link`; the `replan` experiment's
    // request; the fast COM profile from sitting.
    let mut problems =
        StandardProblems::new(model.clone(), contacts.clone()).expect("the standard problems");
    let stand_up = |objective, checks_per_interval| Problem::StandUp {
        objective,
        checks_per_interval,
    };
    for (name, problem) in [
        ("final_pose_tallest", Problem::FinalPose),
        (
            "to_standup_final_pose_plus_sqp_n10_c4",
            stand_up(ToObjective::Paper, 4),
        ),
        (
            "to_standup_final_pose_plus_sqp_n10_c4_per_link",
            stand_up(ToObjective::PerLink, 4),
        ),
        (
            "to_standup_final_pose_plus_sqp_n10_every5ms_181pts",
            stand_up(ToObjective::Paper, CHECKS_EVERY_5MS),
        ),
        (
            "to_standup_final_pose_plus_sqp_n10_every5ms_181pts_per_link",
            stand_up(ToObjective::PerLink, CHECKS_EVERY_5MS),
        ),
        (
            "replan_moving_t0.2_to_hip0.75",
            Problem::Replan {
                objective: ToObjective::Paper,
            },
        ),
        (
            "replan_moving_t0.2_to_hip0.75_per_link",
            Problem::Replan {
                objective: ToObjective::PerLink,
            },
        ),
        (
            "com_profile_fast_sit_to_stand",
            Problem::ComProfileFast {
                method: ComQpMethod::ActiveSet,
            },
        ),
        (
            "com_profile_fast_sit_to_stand_clarabel",
            Problem::ComProfileFast {
                method: ComQpMethod::Clarabel,
            },
        ),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(problems.solve(problem).expect(name)))
        });
    }
    g.finish();
    let first = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), &to)
        .expect("TO")
        .plan;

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
