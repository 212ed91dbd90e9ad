//! TSID: the QP solution satisfies the constraints, gives the statics at rest, agrees between
//! the two solvers, and falls back safely when infeasible.

#![allow(clippy::unwrap_used)]

use aerobot_control::solvers::{ActiveSetSolver, ClarabelSolver};
use aerobot_control::tsid::constraints::rows;
use aerobot_control::tsid::controller::{SolvePath, TsidController, TsidFault};
use aerobot_control::tsid::formulation::{TsidReference, TsidSettings, dims};
use aerobot_control::tsid::tasks::ComReference;
use aerobot_control::tsid::{X_LAMBDA, X_TAU};
use aerobot_model::aerobot::{NQ, NU, sitting_pose};
use aerobot_model::{
    ClosedChain, ContactModel, Data, LoadOptions, Model, center_of_mass, model_from_str,
    static_equilibrium,
};
use rand::{Rng, SeedableRng};

fn aerobot() -> (Model, ContactModel, [f64; NQ]) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    (model, contacts, q0)
}

fn reference_at_rest(model: &Model, q: &[f64; NQ]) -> TsidReference {
    let c = center_of_mass(model, &mut Data::new(model), q, &[0.0; NQ], &[0.0; NQ]);
    TsidReference {
        com: ComReference {
            pos: [c.x, c.y],
            vel: [0.0; 2],
            acc: [0.0; 2],
        },
        torso_angle: 0.0,
        posture: *q,
    }
}

/// Random contact-consistent states around the sitting pose, with COM references nearby.
fn states(n: usize, seed: u64) -> Vec<([f64; NQ], [f64; NQ], TsidReference)> {
    let (model, contacts, q0) = aerobot();
    let mut chain = ClosedChain::new(&model, &contacts, &q0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let mut q = q0;
        let mut v = [0.0; NQ];
        let mut a = [0.0; NQ];
        let s: f64 = rng.random_range(0.0..1.0);
        // Along a stand-up: thigh and torso move toward upright.
        q[5] += s * 1.6 + rng.random_range(-0.05..0.05);
        q[6] -= s * 1.2 + rng.random_range(-0.05..0.05);
        q[4] += s * 0.3;
        for i in 3..NQ {
            v[i] = rng.random_range(-0.8..0.8);
        }
        if chain
            .complete(&model, &contacts, &mut q, &mut v, &mut a)
            .is_err()
        {
            continue;
        }
        let mut r = reference_at_rest(&model, &q);
        r.com.pos[0] += rng.random_range(-0.01..0.01);
        r.com.pos[1] += rng.random_range(-0.02..0.02);
        r.com.vel[1] = rng.random_range(-0.5..0.5);
        r.com.acc[1] = rng.random_range(-2.0..2.0);
        out.push((q, v, r));
    }
    out
}

#[test]
fn solution_satisfies_dynamics_contacts_and_inequalities() {
    let (model, contacts, q0) = aerobot();
    for settings in [TsidSettings::paper(), TsidSettings::improved()] {
        let mut ctl = TsidController::new(&model, &contacts, &q0, settings).unwrap();
        for (q, v, r) in states(300, 3) {
            let out = ctl.update(0.0, &q, &v, &r);
            assert_eq!(out.path, SolvePath::ActiveSet, "{:?}", out.error);
            let p = &ctl.formulation().problem;
            let mut x = nalgebra::DVector::zeros(18);
            for i in 0..NQ {
                x[i] = out.qdd[i];
            }
            for k in 0..NU {
                x[X_TAU + k] = out.tau[k];
            }
            for k in 0..3 {
                x[X_LAMBDA + k] = out.lambda[k];
            }
            let eq = (&p.a_eq * &x - &p.b_eq).amax();
            assert!(eq < 1e-8, "B x − C = {eq:e}");
            let ineq = (&p.c_ineq * &x - &p.d_ineq).min();
            assert!(ineq > -1e-8, "inequality violated by {ineq:e}");
            assert!(out.lambda[0] >= 30.0 - 1e-8 && out.lambda[2] >= 30.0 - 1e-8);
        }
    }
}

#[test]
fn standing_still_gives_the_static_torques() {
    let (model, contacts, q0) = aerobot();
    let statics = static_equilibrium(&model, &contacts, &mut Data::new(&model), &q0).unwrap();
    for settings in [TsidSettings::paper(), TsidSettings::improved()] {
        let mut ctl = TsidController::new(&model, &contacts, &q0, settings).unwrap();
        let out = ctl.update(0.0, &q0, &[0.0; NQ], &reference_at_rest(&model, &q0));
        for k in 0..NU {
            assert!(
                (out.tau[k] - statics.tau[k]).abs() < 1e-3,
                "actuator {k}: {} vs {}",
                out.tau[k],
                statics.tau[k]
            );
        }
        assert!(out.qdd.iter().all(|a| a.abs() < 1e-3), "{:?}", out.qdd);
    }
}

#[test]
fn active_set_matches_clarabel_on_thousands_of_states() {
    let (model, contacts, q0) = aerobot();
    let mut ctl = TsidController::new(&model, &contacts, &q0, TsidSettings::improved()).unwrap();
    let mut active = ActiveSetSolver::new(dims());
    // The cross-check runs clarabel as tight as it converges (its 1e-10 default leaves ~1e-6).
    let tight = clarabel::solver::DefaultSettings::<f64> {
        tol_gap_abs: 1e-13,
        tol_gap_rel: 1e-13,
        tol_feas: 1e-13,
        max_iter: 100,
        ..ClarabelSolver::default_settings()
    };
    let mut clarabel = ClarabelSolver::with_settings(dims(), tight).unwrap();
    let mut changes = 0;
    let mut last_mask = None;
    let mut degenerate = 0;
    let mut unconverged = 0;
    for (q, v, mut r) in states(2000, 11) {
        // Push some references hard so that torque / force bounds become active.
        r.com.acc[1] *= 8.0;
        ctl.assemble(0.0, &q, &v, &r);
        let p = &ctl.formulation().problem;
        let a = active.solve(p).unwrap().clone();
        let c = clarabel.solve(p).unwrap();
        let scale = a.x.rows(X_TAU, NU).amax().max(1.0);
        let diff = (a.x.rows(X_TAU, NU) - c.x.rows(X_TAU, NU)).amax() / scale;
        let ka = p.kkt_residuals(&a).unwrap();
        let kc = p.kkt_residuals(c).unwrap();
        // The active-set solution is exact: it satisfies the KKT conditions to rounding.
        for (what, r) in [
            ("stationarity", ka.stationarity),
            ("primal_eq", ka.primal_eq),
            ("primal_ineq", ka.primal_ineq),
            ("dual_ineq", ka.dual_ineq),
            ("complementarity", ka.complementarity),
        ] {
            assert!(r < 1e-8, "active-set KKT {what} {r:e}");
        }
        if kc.complementarity < 1e-8 {
            assert!(diff < 1e-6, "torques differ by {diff:e} (relative)");
        } else {
            // Clarabel stopped short of convergence (interior point: complementarity left);
            // the exact solution must then be at least as good as its answer.
            let obj = |x: &nalgebra::DVector<f64>| 0.5 * x.dot(&(&p.h * x)) + p.g.dot(x);
            let (oa, oc) = (obj(&a.x), obj(&c.x));
            assert!(
                oa <= oc + 1e-9 * oc.abs().max(1.0),
                "active set objective {oa} above clarabel's {oc}"
            );
            unconverged += 1;
        }
        let mask = a.active_mask();
        if last_mask.is_some() && mask != last_mask {
            changes += 1;
        }
        if a.active_set.iter().any(|&i| a.mult_ineq[i].abs() < 1e-9) {
            degenerate += 1;
        }
        last_mask = mask;
    }
    eprintln!(
        "active-set changes: {changes}, degenerate active rows: {degenerate}, clarabel \
         unconverged: {unconverged}"
    );
    assert!(
        unconverged < 20,
        "clarabel failed to converge on {unconverged} of 2000 states"
    );
    assert!(changes > 10, "the sample must exercise active-set changes");
}

#[test]
fn an_infeasible_qp_falls_back_and_flags_it() {
    let (model, contacts, q0) = aerobot();
    let mut ctl = TsidController::new(&model, &contacts, &q0, TsidSettings::paper()).unwrap();
    let r = reference_at_rest(&model, &q0);
    let good = ctl.update(0.0, &q0, &[0.0; NQ], &r);
    assert_eq!(good.path, SolvePath::ActiveSet);
    let errors = ctl.assemble(0.001, &q0, &[0.0; NQ], &r);
    // Ask for more normal force than the robot weighs: infeasible.
    ctl.formulation_mut().problem.d_ineq[rows::WHEEL_NORMAL] = 1e5;
    let out = ctl.solve_assembled(&q0, &[0.0; NQ], errors);
    assert_eq!(out.path, SolvePath::Fallback);
    assert!(matches!(out.error, Some(TsidFault::Qp(_))));
    assert!(out.tau.iter().all(|t| t.is_finite()));
    // The first fallback tick is almost the last good command.
    for k in 0..NU {
        assert!((out.tau[k] - good.tau[k]).abs() < 0.05 * good.tau[k].abs().max(1.0));
    }
    let mut nan = q0;
    nan[0] = f64::NAN;
    let out = ctl.update(0.002, &nan, &[0.0; NQ], &r);
    assert_eq!(out.error, Some(TsidFault::NonFiniteState));
    assert!(out.tau.iter().all(|t| t.is_finite()));
}
