//! The SQP on a problem of the trajectory optimisation's size: 40 variables, 10 equalities,
//! 400 inequalities.

#![allow(clippy::unwrap_used)]

mod common;

use aerobot_planner::sqp::{NlpProblem, QpSolverKind, SqpSettings, SqpSolver, SqpStatus};
use common::random_nlp::RandomNlp;
use nalgebra::{DMatrix, DVector};

fn fd_check(problem: &mut RandomNlp, x: &DVector<f64>) {
    let d = problem.dims();
    let eps = 1e-6;
    let mut jr = DMatrix::zeros(d.n_res, d.n);
    let mut jc = DMatrix::zeros(d.n_eq, d.n);
    let mut jg = DMatrix::zeros(d.n_ineq, d.n);
    let mut r = DVector::zeros(d.n_res);
    let mut c = DVector::zeros(d.n_eq);
    let mut g = DVector::zeros(d.n_ineq);
    problem.residuals(x, &mut r, Some(&mut jr)).unwrap();
    problem.equalities(x, &mut c, Some(&mut jc)).unwrap();
    problem.inequalities(x, &mut g, Some(&mut jg)).unwrap();
    for k in [0, 7, x.len() - 1] {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[k] += eps;
        xm[k] -= eps;
        let (mut rp, mut rm) = (r.clone(), r.clone());
        let (mut cp, mut cm) = (c.clone(), c.clone());
        let (mut gp, mut gm) = (g.clone(), g.clone());
        problem.residuals(&xp, &mut rp, None).unwrap();
        problem.residuals(&xm, &mut rm, None).unwrap();
        problem.equalities(&xp, &mut cp, None).unwrap();
        problem.equalities(&xm, &mut cm, None).unwrap();
        problem.inequalities(&xp, &mut gp, None).unwrap();
        problem.inequalities(&xm, &mut gm, None).unwrap();
        let check = |fp: &DVector<f64>, fm: &DVector<f64>, j: &DMatrix<f64>| {
            for i in 0..fp.len() {
                let fd = (fp[i] - fm[i]) / (2.0 * eps);
                assert!((fd - j[(i, k)]).abs() < 1e-6, "row {i} col {k}");
            }
        };
        check(&rp, &rm, &jr);
        check(&cp, &cm, &jc);
        check(&gp, &gm, &jg);
    }
}

/// Solves and verifies the KKT conditions independently with the returned multipliers.
fn solve_and_verify(
    problem: &mut RandomNlp,
    solver: &mut SqpSolver,
) -> aerobot_planner::sqp::SqpSolution {
    let d = problem.dims();
    let x0 = DVector::zeros(d.n);
    let out = solver.solve(problem, &x0).unwrap();
    assert_eq!(out.report.status, SqpStatus::Converged, "{:?}", out.report);
    let (mut r, mut c, mut g) = (
        DVector::zeros(d.n_res),
        DVector::zeros(d.n_eq),
        DVector::zeros(d.n_ineq),
    );
    let (mut jr, mut jc, mut jg) = (
        DMatrix::zeros(d.n_res, d.n),
        DMatrix::zeros(d.n_eq, d.n),
        DMatrix::zeros(d.n_ineq, d.n),
    );
    problem.residuals(&out.x, &mut r, Some(&mut jr)).unwrap();
    problem.equalities(&out.x, &mut c, Some(&mut jc)).unwrap();
    problem.inequalities(&out.x, &mut g, Some(&mut jg)).unwrap();
    assert!(c.amax() < 1e-8);
    assert!(g.max() < 1e-8);
    assert!(out.mu_ineq.min() > -1e-9);
    let grad = jr.transpose() * &r;
    let grad_l = &grad + jc.transpose() * &out.lambda_eq + jg.transpose() * &out.mu_ineq;
    assert!(
        grad_l.amax() < 1e-5 * grad.amax().max(1.0),
        "stationarity {}",
        grad_l.amax()
    );
    let active = out.mu_ineq.iter().filter(|&&m| m > 1e-6).count();
    assert!(
        active >= 3,
        "only {active} active inequalities: test not constrained enough"
    );
    out
}

#[test]
fn to_sized_random_problem_converges_to_a_kkt_point() {
    let mut problem = RandomNlp::new(42, 40, 60, 10, 400);
    fd_check(&mut problem, &DVector::zeros(40));
    let mut s = SqpSolver::new(SqpSettings::default()).unwrap();
    let out = solve_and_verify(&mut problem, &mut s);
    // Persistent QP: one clarabel build per QP shape used.
    assert!(out.report.qp_builds <= 2, "{:?}", out.report);
}

#[test]
fn persistent_and_rebuilt_qp_solvers_agree() {
    // A smaller instance (debug builds run clarabel unoptimised).
    let mut problem = RandomNlp::new(7, 12, 20, 3, 60);
    let clarabel = SqpSettings {
        qp_solver: QpSolverKind::Clarabel,
        ..SqpSettings::default()
    };
    let mut reuse = SqpSolver::new(clarabel).unwrap();
    let out = solve_and_verify(&mut problem, &mut reuse);
    let mut rebuild = SqpSolver::new(SqpSettings {
        reuse_qp_solver: false,
        ..clarabel
    })
    .unwrap();
    let out2 = solve_and_verify(&mut problem, &mut rebuild);
    assert!((&out2.x - &out.x).amax() < 1e-6);
    assert_eq!(out2.report.qp_builds, out2.report.qp_solves);
    // A second solve on the same workspace reproduces the first.
    let out3 = reuse.solve(&mut problem, &DVector::zeros(12)).unwrap();
    assert!((&out3.x - &out.x).amax() < 1e-12);
    // The dense active-set QP solver (the default) reaches the same KKT point, and answers
    // every normal QP without a clarabel build.
    let mut active = SqpSolver::new(SqpSettings::default()).unwrap();
    let out4 = solve_and_verify(&mut problem, &mut active);
    assert!((&out4.x - &out.x).amax() < 1e-6, "{:?}", out4.report);
    assert_eq!(out4.report.qp_builds, 0, "{:?}", out4.report);
}
