//! The exact derivatives and the active-set QP solver reach the same optima as the planner of
//! 9e73a0d (central-difference Jacobians, clarabel QPs): the objectives below were measured
//! with that commit's planner on the same requests (the final pose to the tallest pose and to
//! a 0.75 m hip, the TO up, down, to 0.75 m, the `replan` experiment's re-plan 0.2 s into the
//! stand-up, and the stand-up with constraints every 5 ms); they must agree within 1e-6
//! (relative). 9e73a0d's objective was the per-link form ([`ToObjective::PerLink`]).

#![allow(clippy::unwrap_used)]

use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{ClosedChain, ContactModel, Data, LoadOptions, model_from_str};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::sqp::{QpSolverKind, SqpStatus};
use aerobot_planner::to::{ToObjective, ToRequest, ToSettings, plan_trajectory};

/// Measured at 9e73a0d (see the module docs).
const BASE_TALLEST_HIP: f64 = 0.870642857444;
const BASE_STAND: f64 = 3.806151109571283;
const BASE_SIT: f64 = 3.806151109571664;
const BASE_HEIGHT_075: f64 = 1.869220001841723;
const BASE_REPLAN: f64 = 1.434075916339457;
const BASE_STAND_DENSE: f64 = 3.806207682308061;

fn close(what: &str, value: f64, base: f64) {
    let rel = (value - base).abs() / base.abs();
    eprintln!("{what}: {value:.15e} (9e73a0d {base:.15e}, relative {rel:.1e})");
    assert!(
        rel <= 1e-6,
        "{what}: {value} vs 9e73a0d's {base} (relative {rel:.2e})"
    );
}

fn run(to: &ToSettings) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let sit = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    let fp = FinalPoseSettings::default();
    let stand = optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &fp).unwrap();
    close(
        "final pose (tallest) hip",
        stand.hip_height,
        BASE_TALLEST_HIP,
    );
    let up = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), to).unwrap();
    close("TO stand", up.report.objective, BASE_STAND);
    let down =
        plan_trajectory(&model, &contacts, &ToRequest::at_rest(up.plan.qn, sit), to).unwrap();
    close("TO sit", down.report.objective, BASE_SIT);
    let h = optimise_final_pose(&model, &contacts, &sit, PoseTarget::HipHeight(0.75), &fp).unwrap();
    let mid = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, h.q), to).unwrap();
    close("TO height 0.75 m", mid.report.objective, BASE_HEIGHT_075);
    let mut chain = ClosedChain::new(&model, &contacts, &up.plan.q0);
    let (mut q, mut v, mut a) = (up.plan.q0, [0.0; NQ], [0.0; NQ]);
    up.plan
        .full_state(&mut chain, &model, &contacts, 0.2, &mut q, &mut v, &mut a)
        .unwrap();
    let h2 = optimise_final_pose(&model, &contacts, &q, PoseTarget::HipHeight(0.75), &fp).unwrap();
    let request = ToRequest {
        q0: q,
        v0: v,
        a0: a,
        qn: h2.q,
    };
    let re = plan_trajectory(&model, &contacts, &request, to).unwrap();
    close(
        "re-plan from the moving state",
        re.report.objective,
        BASE_REPLAN,
    );
    let dense = ToSettings {
        checks_per_interval: 19,
        ..*to
    };
    let d = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), &dense).unwrap();
    close(
        "TO stand, constraints every 5 ms",
        d.report.objective,
        BASE_STAND_DENSE,
    );
}

#[test]
fn same_optima_as_the_finite_difference_planner() {
    run(&ToSettings {
        objective: ToObjective::PerLink,
        ..ToSettings::default()
    });
}

#[test]
fn same_optima_with_clarabel_qps() {
    let mut to = ToSettings {
        objective: ToObjective::PerLink,
        ..ToSettings::default()
    };
    to.sqp.qp_solver = QpSolverKind::Clarabel;
    run(&to);
}

/// Eq. 12 as written (the default) plans the stand-up and the sit-down, converged (not
/// stopped at the iteration limit), with a smaller ZMP-COM gap than the per-link plan's.
#[test]
fn the_papers_objective_plans_up_and_down() {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let sit = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    let fp = FinalPoseSettings::default();
    let stand = optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &fp).unwrap();
    let paper = ToSettings::default();
    assert_eq!(paper.objective, ToObjective::Paper);
    let per_link = ToSettings {
        objective: ToObjective::PerLink,
        ..paper
    };
    let up = plan_trajectory(&model, &contacts, &ToRequest::at_rest(sit, stand.q), &paper).unwrap();
    let down = plan_trajectory(
        &model,
        &contacts,
        &ToRequest::at_rest(up.plan.qn, sit),
        &paper,
    )
    .unwrap();
    let up_pl = plan_trajectory(
        &model,
        &contacts,
        &ToRequest::at_rest(sit, stand.q),
        &per_link,
    )
    .unwrap();
    for (what, sol) in [("up", &up), ("down", &down), ("per-link up", &up_pl)] {
        eprintln!(
            "{what}: objective {:.9} in {} iterations ({:?}), ZMP-COM gap {:.1} mm",
            sol.report.objective,
            sol.report.iterations,
            sol.report.status,
            1e3 * sol.check.max_zmp_com_gap
        );
        assert_eq!(
            sol.report.status,
            SqpStatus::Converged,
            "{what}: {:?}",
            sol.report
        );
    }
    assert!(up.check.max_zmp_com_gap < up_pl.check.max_zmp_com_gap);
}
