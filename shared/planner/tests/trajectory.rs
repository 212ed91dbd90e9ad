//! The sit→stand and stand→sit plans of the paper, end to end: final pose, TO, dense check.

#![allow(clippy::unwrap_used)]

use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{ContactModel, Data, LoadOptions, Model, model_from_str};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::to::{ToRequest, ToSettings, plan_trajectory};

fn aerobot() -> (Model, ContactModel, [f64; NQ]) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    (model, contacts, q0)
}

#[test]
fn sit_to_stand_and_back() {
    let (model, contacts, sit) = aerobot();
    let t0 = std::time::Instant::now();
    let stand = optimise_final_pose(
        &model,
        &contacts,
        &sit,
        PoseTarget::Tallest,
        &FinalPoseSettings::default(),
    )
    .unwrap();
    eprintln!(
        "final pose {:?} in {:?}: hip {:.3} m, com {:?}, lambda {:?}, iters {}",
        stand.q,
        t0.elapsed(),
        stand.hip_height,
        stand.com,
        stand.lambda,
        stand.report.iterations
    );
    assert!(
        stand.hip_height > 0.75,
        "standing hip height {}",
        stand.hip_height
    );
    assert!(stand.lambda[2] >= 80.0 - 1e-6);
    let settings = ToSettings::default();
    for (name, from, to) in [("sit->stand", sit, stand.q), ("stand->sit", stand.q, sit)] {
        let t0 = std::time::Instant::now();
        let sol = plan_trajectory(&model, &contacts, &ToRequest::at_rest(from, to), &settings);
        let elapsed = t0.elapsed();
        let sol = match sol {
            Ok(s) => s,
            Err(e) => panic!("{name}: {e}"),
        };
        eprintln!(
            "{name}: {elapsed:?}, report {:?}\ncheck {:?}",
            sol.report, sol.check
        );
        assert!(sol.check.violation(&settings, 0.02).is_none());
        assert!(sol.check.max_contact_error < 1e-3);
    }
}

/// An SQP stopped by its iteration limit at a feasible iterate still gives a plan, when that
/// plan passes the dense check (what keeps an online re-plan from failing on a slow converger);
/// its report says it did not converge.
#[test]
fn a_feasible_unconverged_iterate_is_a_plan_when_the_dense_check_passes() {
    use aerobot_planner::sqp::SqpStatus;
    use aerobot_planner::to::ACCEPT_VIOLATION;
    let (model, contacts, sit) = aerobot();
    let stand = optimise_final_pose(
        &model,
        &contacts,
        &sit,
        PoseTarget::Tallest,
        &FinalPoseSettings::default(),
    )
    .unwrap();
    let req = ToRequest::at_rest(sit, stand.q);
    let full = plan_trajectory(&model, &contacts, &req, &ToSettings::default()).unwrap();
    assert_eq!(full.report.status, SqpStatus::Converged);
    let n = full.report.iterations;
    assert!(n >= 2, "converged in {n} iterations");
    let mut settings = ToSettings::default();
    settings.sqp.max_iter = n - 1;
    let sol = plan_trajectory(&model, &contacts, &req, &settings)
        .expect("the iterate before convergence is feasible and passes the dense check");
    assert_eq!(sol.report.status, SqpStatus::IterationLimit);
    assert!(sol.report.constraint_violation <= ACCEPT_VIOLATION);
    assert!(
        sol.check
            .violation(&settings, settings.check_tolerance)
            .is_none()
    );
    // Not the optimum: its objective is no better than the converged plan's.
    assert!(sol.report.objective >= full.report.objective - 1e-9);
}
