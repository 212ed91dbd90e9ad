//! The TO's SQP iterations allocate nothing after set-up: a plan stopped after 4 iterations
//! and one stopped after 6 make exactly as many allocations (set-up, the result, the dense
//! check), counted by a global allocator per thread. So a 1 kHz controller could run the
//! planner on a worker thread without the allocator disturbing its loop.

#![allow(clippy::unwrap_used)]

use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, model_from_str};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::sqp::HessianApprox;
use aerobot_planner::to::{ToObjective, ToRequest, ToSettings, plan_trajectory};
use aerobot_test_support::alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn sqp_iterations_of_the_to_allocate_nothing() {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let sit = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    let stand = optimise_final_pose(
        &model,
        &contacts,
        &sit,
        PoseTarget::Tallest,
        &FinalPoseSettings::default(),
    )
    .unwrap();
    let request = ToRequest::at_rest(sit, stand.q);
    // The default solver (Gauss-Newton + secant correction, adaptive Levenberg factor) and
    // the plain Gauss-Newton one. (4 iterations, not 3: the default path's third iterate is
    // not yet within the violation a stopped plan may have.)
    let solvers = [
        (
            ToSettings::default().sqp.hessian,
            ToSettings::default().sqp.levenberg_decrease,
        ),
        (HessianApprox::GaussNewton, 1.0),
    ];
    for (objective, (hessian, decrease)) in [ToObjective::Paper, ToObjective::PerLink]
        .into_iter()
        .flat_map(|o| solvers.map(|s| (o, s)))
    {
        let mut counts = Vec::new();
        for max_iter in [4, 6] {
            let mut settings = ToSettings {
                objective,
                ..ToSettings::default()
            };
            settings.sqp.hessian = hessian;
            settings.sqp.levenberg_decrease = decrease;
            settings.sqp.max_iter = max_iter;
            settings.sqp.tol_kkt = 1e-14; // never converged: every run takes max_iter
            let before = allocations();
            let result = plan_trajectory(&model, &contacts, &request, &settings);
            let n = allocations() - before;
            let iterations = match &result {
                Ok(s) => s.report.iterations,
                Err(e) => panic!("{objective:?}, {max_iter} iterations: {e}"),
            };
            assert_eq!(iterations, max_iter, "{objective:?} {hessian:?}");
            counts.push(n);
        }
        assert!(counts[0] > 0, "the counter sees the set-up");
        assert_eq!(
            counts[0],
            counts[1],
            "{objective:?} {hessian:?}: 2 more SQP iterations made {} more allocations",
            counts[1] as i64 - counts[0] as i64
        );
    }
}
