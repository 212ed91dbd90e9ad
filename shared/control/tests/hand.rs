//! Small hand-made problems with known solutions, error cases and degenerate constraints,
//! run through both solvers via the `QpSolver` trait.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_control::solvers::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, DimsError, QpBlock, QpDims, QpError,
    QpProblem, QpSolver, QpStatus, SettingsError, WarmStartError,
};
use nalgebra::{DMatrix, DVector};

fn dims(n: usize, me: usize, mi: usize) -> QpDims {
    QpDims::new(n, me, mi).unwrap()
}

/// Both solvers for `d`, Clarabel with tight tolerances.
fn solvers(d: QpDims) -> Vec<Box<dyn QpSolver>> {
    let mut s = ClarabelSolver::default_settings();
    s.tol_gap_abs = 1e-10;
    s.tol_gap_rel = 1e-10;
    s.tol_feas = 1e-10;
    vec![
        Box::new(ActiveSetSolver::new(d)),
        Box::new(ClarabelSolver::with_settings(d, s).unwrap()),
    ]
}

fn assert_close(a: &DVector<f64>, b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * (1.0 + y.abs()),
            "{what}[{i}]: {x} vs {y}"
        );
    }
}

/// min 0.5 |x - p|^2 s.t. -1 <= x_i <= 1 (as four rows C x >= d).
fn box_problem(p: [f64; 2]) -> QpProblem {
    let mut q = QpProblem::new(dims(2, 0, 4));
    q.h = DMatrix::identity(2, 2);
    q.g = DVector::from_column_slice(&[-p[0], -p[1]]);
    q.c_ineq = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0]);
    q.d_ineq = DVector::from_element(4, -1.0);
    q
}

#[test]
fn box_constrained_2d() {
    // (target, expected x, expected multipliers, expected active rows)
    type Case = ([f64; 2], [f64; 2], [f64; 4], &'static [usize]);
    let cases: [Case; 4] = [
        ([2.0, 0.5], [1.0, 0.5], [0.0, 1.0, 0.0, 0.0], &[1]),
        ([0.3, -0.2], [0.3, -0.2], [0.0; 4], &[]),
        ([-3.0, 4.0], [-1.0, 1.0], [2.0, 0.0, 0.0, 3.0], &[0, 3]),
        ([1.5, -1.25], [1.0, -1.0], [0.0, 0.5, 0.25, 0.0], &[1, 2]),
    ];
    for (target, x, mult, active) in cases {
        let p = box_problem(target);
        for s in solvers(p.dims()).iter_mut() {
            let name = s.name();
            let sol = s.solve(&p).unwrap();
            assert_close(&sol.x, &x, 1e-7, name);
            assert_close(&sol.mult_ineq, &mult, 1e-6, name);
            assert_eq!(sol.active_set, active, "{name}");
            let expected_obj = 0.5 * ((x[0] - target[0]).powi(2) + (x[1] - target[1]).powi(2))
                - 0.5 * (target[0].powi(2) + target[1].powi(2));
            assert!((sol.objective - expected_obj).abs() < 1e-7, "{name}");
            assert_eq!(sol.status, QpStatus::Solved);
        }
    }
}

#[test]
fn equality_constrained_matches_closed_form_kkt() {
    let d = dims(4, 2, 0);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::from_row_slice(
        4,
        4,
        &[
            4.0, 1.0, 0.0, 0.5, 1.0, 3.0, 0.2, 0.0, 0.0, 0.2, 2.0, 0.3, 0.5, 0.0, 0.3, 1.0,
        ],
    );
    p.g = DVector::from_column_slice(&[1.0, -2.0, 0.5, 3.0]);
    p.a_eq = DMatrix::from_row_slice(2, 4, &[1.0, 1.0, 1.0, 1.0, 1.0, -1.0, 2.0, 0.0]);
    p.b_eq = DVector::from_column_slice(&[1.0, -0.5]);
    // KKT: [h -a^T; a 0] [x; y] = [-g; b]
    let mut k = DMatrix::zeros(6, 6);
    k.view_mut((0, 0), (4, 4)).copy_from(&p.h);
    k.view_mut((0, 4), (4, 2)).copy_from(&(-p.a_eq.transpose()));
    k.view_mut((4, 0), (2, 4)).copy_from(&p.a_eq);
    let mut rhs = DVector::zeros(6);
    rhs.rows_mut(0, 4).copy_from(&(-&p.g));
    rhs.rows_mut(4, 2).copy_from(&p.b_eq);
    let sol_kkt = k.lu().solve(&rhs).unwrap();
    for s in solvers(d).iter_mut() {
        let name = s.name();
        let sol = s.solve(&p).unwrap();
        assert_close(&sol.x, sol_kkt.rows(0, 4).as_slice(), 1e-8, name);
        assert_close(&sol.mult_eq, sol_kkt.rows(4, 2).as_slice(), 1e-7, name);
        assert!(p.kkt_residuals(sol).unwrap().max() < 1e-8, "{name}");
    }
}

#[test]
fn infeasible_problems_are_reported() {
    // x0 >= 1 and x0 <= 0.
    let mut a = QpProblem::new(dims(2, 0, 2));
    a.h = DMatrix::identity(2, 2);
    a.c_ineq = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 0.0]);
    a.d_ineq = DVector::from_column_slice(&[1.0, 0.0]);
    // x0 + x1 = 0, x0 >= 1, x1 >= 1 (infeasible only through the equality).
    let mut b = QpProblem::new(dims(2, 1, 2));
    b.h = DMatrix::identity(2, 2);
    b.a_eq = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    b.c_ineq = DMatrix::identity(2, 2);
    b.d_ineq = DVector::from_column_slice(&[1.0, 1.0]);
    // Three pairwise-feasible half-planes with empty intersection.
    let mut c = QpProblem::new(dims(2, 0, 3));
    c.h = DMatrix::identity(2, 2);
    c.c_ineq = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, -1.0, -1.0]);
    c.d_ineq = DVector::from_column_slice(&[0.0, 0.0, 0.5]);
    for p in [a, b, c] {
        for s in solvers(p.dims()).iter_mut() {
            assert_eq!(s.solve(&p).err(), Some(QpError::Infeasible), "{}", s.name());
        }
    }
}

#[test]
fn infeasible_constant_rows_are_reported_by_active_set() {
    // A zero row with d > 0, and a row constant on the equality manifold (x0 = 2 and
    // x0 >= 3).
    let mut z = QpProblem::new(dims(2, 0, 1));
    z.h = DMatrix::identity(2, 2);
    z.d_ineq[0] = 0.5;
    let mut e = QpProblem::new(dims(2, 1, 1));
    e.h = DMatrix::identity(2, 2);
    e.a_eq = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    e.b_eq[0] = 2.0;
    e.c_ineq = DMatrix::from_row_slice(1, 2, &[2.0, 0.0]);
    e.d_ineq[0] = 6.0 + 1e-3;
    for p in [z, e] {
        let mut s = ActiveSetSolver::new(p.dims());
        assert_eq!(s.solve(&p).err(), Some(QpError::Infeasible));
    }
}

#[test]
fn data_errors_are_typed() {
    let d = dims(3, 1, 1);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::identity(3, 3);
    p.a_eq[(0, 0)] = 1.0;
    for s in solvers(d).iter_mut() {
        let mut bad = p.clone();
        bad.g[1] = f64::NAN;
        assert_eq!(
            s.solve(&bad).err(),
            Some(QpError::NonFinite {
                block: QpBlock::Gradient,
                row: 1,
                col: 0
            })
        );
        let mut bad = p.clone();
        bad.a_eq = DMatrix::zeros(2, 3);
        assert!(matches!(
            s.solve(&bad).err(),
            Some(QpError::DimensionMismatch {
                block: QpBlock::EqMatrix,
                expected_rows: 1,
                rows: 2,
                ..
            })
        ));
        // A problem of other dimensions.
        let other = QpProblem::new(dims(3, 0, 1));
        assert!(matches!(
            s.solve(&other).err(),
            Some(QpError::DimensionMismatch { .. })
        ));
        assert!(s.solve(&p).is_ok(), "{}", s.name());
    }
}

#[test]
fn rank_deficient_equalities_are_rejected() {
    let d = dims(4, 3, 0);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::identity(4, 4);
    // Row 2 = row 0 - 2 row 1.
    p.a_eq = DMatrix::from_row_slice(
        3,
        4,
        &[1.0, 2.0, 0.0, 1.0, 0.5, -1.0, 1.0, 0.0, 0.0, 4.0, -2.0, 1.0],
    );
    let mut s = ActiveSetSolver::new(d);
    assert_eq!(
        s.solve(&p).err(),
        Some(QpError::RankDeficientEqualities { rank: 2, m_eq: 3 })
    );
    // A zero equality row.
    p.a_eq.row_mut(2).fill(0.0);
    assert_eq!(
        s.solve(&p).err(),
        Some(QpError::RankDeficientEqualities { rank: 2, m_eq: 3 })
    );
    // Badly scaled but independent rows are fine (rows are normalised first).
    p.a_eq = DMatrix::from_row_slice(
        3,
        4,
        &[1e-9, 0.0, 0.0, 0.0, 0.0, 1e6, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0],
    );
    assert!(s.solve(&p).is_ok());
}

#[test]
fn non_convex_reduced_hessian_is_rejected() {
    // h is indefinite but positive definite on the nullspace of a_eq: accepted.
    let d = dims(2, 1, 0);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    p.a_eq = DMatrix::from_row_slice(1, 2, &[0.0, 1.0]);
    p.b_eq[0] = 2.0;
    p.g[0] = -1.0;
    let mut s = ActiveSetSolver::new(d);
    let sol = s.solve(&p).unwrap();
    assert_close(&sol.x, &[1.0, 2.0], 1e-12, "indefinite h, PD on nullspace");
    // Negative curvature on the nullspace: rejected.
    p.a_eq = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    assert_eq!(
        s.solve(&p).err(),
        Some(QpError::NotPositiveDefinite { pivot: 0 })
    );
}

#[test]
fn degenerate_constraints() {
    // min 0.5 |x - (2, 2, 0)|^2 with x0 <= 1 given four times (duplicate, scaled
    // parallel x2), a zero row, a weakly active row (x1 <= 2) and the redundant
    // x0 + x1 <= 3 (active, dependent on x0 <= 1 and x1 <= 2, zero multiplier is valid).
    let d = dims(3, 0, 8);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::identity(3, 3);
    p.g = DVector::from_column_slice(&[-2.0, -2.0, 0.0]);
    p.c_ineq = DMatrix::from_row_slice(
        8,
        3,
        &[
            -1.0, 0.0, 0.0, // x0 <= 1
            -1.0, 0.0, 0.0, // duplicate
            -2.0, 0.0, 0.0, // parallel, scaled
            0.0, 0.0, 0.0, // zero row
            0.0, -1.0, 0.0, // x1 <= 2 (weakly active at the optimum)
            -1.0, -1.0, 0.0, // x0 + x1 <= 3 (active, redundant)
            0.0, 0.0, 1.0, // x2 >= -1 (inactive)
            -1e-3, 0.0, 0.0, // x0 <= 1, tiny scale
        ],
    );
    p.d_ineq = DVector::from_column_slice(&[-1.0, -1.0, -2.0, -1.0, -2.0, -3.0, -1.0, -1e-3]);
    for s in solvers(d).iter_mut() {
        let name = s.name();
        // An interior-point method approaches a weakly active row (zero slack and zero
        // multiplier) only like sqrt(gap): Clarabel is ~1e-5 off in x1 here.
        let (tol_x, tol_kkt) = if name == "clarabel" {
            (1e-4, 1e-5)
        } else {
            (1e-12, 1e-12)
        };
        let sol = s.solve(&p).unwrap();
        assert_close(&sol.x, &[1.0, 2.0, 0.0], tol_x, name);
        let r = p.kkt_residuals(sol).unwrap();
        assert!(r.max() < tol_kkt, "{name}: {r:?}");
        // Total force on x0 <= 1 (any split among the copies) is 1.
        let m = &sol.mult_ineq;
        let x0_force = m[0] + m[1] + 2.0 * m[2] + m[5] + 1e-3 * m[7];
        assert!((x0_force - 1.0).abs() < 1e-6, "{name}: {x0_force}");
    }
    // The active-set working set holds only independent rows.
    let mut s = ActiveSetSolver::new(d);
    let sol = s.solve(&p).unwrap();
    assert!(sol.active_set.len() <= 2, "{:?}", sol.active_set);
}

#[test]
fn nearly_parallel_but_feasible_rows_are_solved() {
    // x0 >= 0 and x0 + 1e-3 x1 >= 1 with a nearly flat h in x1: both active at
    // (0, 1000), nearly dependent normals.
    let d = dims(2, 0, 2);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-8]);
    p.c_ineq = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1e-3]);
    p.d_ineq = DVector::from_column_slice(&[0.0, 1.0]);
    p.g = DVector::from_column_slice(&[2.0, 0.0]);
    for s in solvers(d).iter_mut() {
        let name = s.name();
        let sol = s.solve(&p).unwrap();
        let r = p.kkt_residuals(sol).unwrap();
        assert!(r.primal_ineq < 1e-7 && r.dual_ineq < 1e-9, "{name}: {r:?}");
        assert!(r.stationarity < 1e-7, "{name}: {r:?}");
    }
}

#[test]
fn edge_dimensions() {
    // m_eq = n: the equalities fix x; inequalities are only checked.
    let d = dims(2, 2, 1);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::identity(2, 2);
    p.a_eq = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, -1.0]);
    p.b_eq = DVector::from_column_slice(&[2.0, 0.0]);
    p.c_ineq = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    p.d_ineq[0] = 0.5;
    let mut s = ActiveSetSolver::new(d);
    let sol = s.solve(&p).unwrap();
    assert_close(&sol.x, &[1.0, 1.0], 1e-12, "m_eq = n");
    assert!(p.kkt_residuals(sol).unwrap().max() < 1e-12);
    p.d_ineq[0] = 1.5;
    assert_eq!(s.solve(&p).err(), Some(QpError::Infeasible));

    // No constraints at all.
    let d = dims(3, 0, 0);
    let mut p = QpProblem::new(d);
    p.h = DMatrix::from_diagonal(&DVector::from_column_slice(&[1.0, 2.0, 4.0]));
    p.g = DVector::from_column_slice(&[1.0, 2.0, 4.0]);
    for s in solvers(d).iter_mut() {
        let name = s.name();
        let sol = s.solve(&p).unwrap();
        assert_close(&sol.x, &[-1.0, -1.0, -1.0], 1e-8, name);
    }
}

#[test]
fn repeated_solve_is_warm_and_needs_no_iterations() {
    let p = box_problem([-3.0, 4.0]);
    let mut s = ActiveSetSolver::new(p.dims());
    let first = s.solve(&p).unwrap().clone();
    assert!(!first.warm_started);
    assert_eq!(first.iterations, 2);
    let second = s.solve(&p).unwrap();
    assert!(second.warm_started);
    assert_eq!(second.iterations, 0);
    assert_eq!(second.x, first.x);
    assert_eq!(second.active_set, first.active_set);

    // A stale warm start with a wrong sign is repaired (dropped then the right row added).
    let p2 = box_problem([3.0, 4.0]);
    let sol = s.solve(&p2).unwrap();
    assert!(sol.warm_started);
    assert_close(&sol.x, &[1.0, 1.0], 1e-12, "after stale warm start");
    assert_eq!(sol.active_set, vec![1, 3]);

    // Seeding and clearing.
    assert_eq!(
        s.set_warm_start(&[4]),
        Err(WarmStartError::IndexOutOfRange { index: 4, m_in: 4 })
    );
    assert_eq!(
        s.set_warm_start(&[0, 1, 2, 3, 0]),
        Err(WarmStartError::TooMany { len: 5, m_in: 4 })
    );
    s.set_warm_start(&[0, 0, 3]).unwrap();
    let sol = s.solve(&box_problem([-3.0, 4.0])).unwrap();
    assert!(sol.warm_started);
    assert_eq!(sol.iterations, 0);
    s.clear_warm_start();
    assert!(!s.solve(&p).unwrap().warm_started);
}

#[test]
fn settings_and_dims_are_validated() {
    assert_eq!(QpDims::new(0, 0, 3), Err(DimsError::NoVariables));
    let d = dims(2, 0, 1);
    let bad = ActiveSetSettings {
        feasibility_tol: f64::NAN,
        ..ActiveSetSettings::default()
    };
    assert!(matches!(
        ActiveSetSolver::with_settings(d, bad),
        Err(SettingsError::OutOfRange {
            field: "feasibility_tol",
            ..
        })
    ));
    let bad = ActiveSetSettings {
        max_iterations: 0,
        ..ActiveSetSettings::default()
    };
    assert_eq!(
        ActiveSetSolver::with_settings(d, bad).err(),
        Some(SettingsError::ZeroIterations {
            field: "max_iterations"
        })
    );
    let mut cs = ClarabelSolver::default_settings();
    cs.direct_solve_method = "no-such-solver".to_string();
    assert!(matches!(
        ClarabelSolver::with_settings(d, cs),
        Err(SettingsError::Clarabel { .. })
    ));
    let mut c = ClarabelSolver::new(d);
    assert!(c.set_active_tol(-1.0).is_err());
    assert!(c.set_active_tol(1e-6).is_ok());
}

#[test]
fn iteration_limit_is_reported() {
    let settings = ActiveSetSettings {
        max_iterations: 1,
        ..ActiveSetSettings::default()
    };
    let p = box_problem([-3.0, 4.0]); // needs two additions
    let mut s = ActiveSetSolver::with_settings(p.dims(), settings).unwrap();
    assert_eq!(
        s.solve(&p).err(),
        Some(QpError::IterationLimit { iterations: 2 })
    );
}
