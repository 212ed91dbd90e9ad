use super::*;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn solver(settings: SqpSettings) -> SqpSolver {
    SqpSolver::new(settings).unwrap()
}

fn bfgs() -> SqpSettings {
    SqpSettings {
        hessian: HessianApprox::DampedBfgs,
        ..SqpSettings::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Equality-constrained linear least squares: closed form by a KKT linear solve.

struct EqLsq {
    a: DMatrix<f64>,
    b: DVector<f64>,
    c: DMatrix<f64>,
    d: DVector<f64>,
}

impl NlpProblem for EqLsq {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: self.a.ncols(),
            n_res: self.a.nrows(),
            n_eq: self.c.nrows(),
            n_ineq: 0,
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        r.copy_from(&(&self.a * x - &self.b));
        if let Some(j) = jac {
            j.copy_from(&self.a);
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        c.copy_from(&(&self.c * x - &self.d));
        if let Some(j) = jac {
            j.copy_from(&self.c);
        }
        Ok(())
    }
    fn inequalities(
        &mut self,
        _x: &DVector<f64>,
        _g: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
}

#[test]
fn equality_constrained_least_squares_matches_kkt_solve() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (n, m, p) = (5, 8, 2);
    let a = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
    let b = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
    let c = DMatrix::from_fn(p, n, |_, _| rng.random_range(-1.0..1.0));
    let d = DVector::from_fn(p, |_, _| rng.random_range(-1.0..1.0));
    // [A^T A  C^T; C 0] [x; l] = [A^T b; d]
    let mut kkt = DMatrix::zeros(n + p, n + p);
    kkt.view_mut((0, 0), (n, n))
        .copy_from(&(a.transpose() * &a));
    kkt.view_mut((0, n), (n, p)).copy_from(&c.transpose());
    kkt.view_mut((n, 0), (p, n)).copy_from(&c);
    let mut rhs = DVector::zeros(n + p);
    rhs.rows_mut(0, n).copy_from(&(a.transpose() * &b));
    rhs.rows_mut(n, p).copy_from(&d);
    let sol = kkt.lu().solve(&rhs).unwrap();
    let mut problem = EqLsq { a, b, c, d };
    let settings = SqpSettings {
        levenberg: 0.0,
        ..SqpSettings::default()
    };
    let out = solver(settings)
        .solve(&mut problem, &DVector::zeros(n))
        .unwrap();
    assert_eq!(out.report.status, SqpStatus::Converged);
    assert!(out.report.iterations <= 2, "{:?}", out.report);
    for i in 0..n {
        assert!(
            (out.x[i] - sol[i]).abs() < 1e-7,
            "x[{i}] {} vs {}",
            out.x[i],
            sol[i]
        );
    }
    for i in 0..p {
        assert!((out.lambda_eq[i] - sol[n + i]).abs() < 1e-6, "lambda[{i}]");
    }
}

// ---------------------------------------------------------------------------------------------
// Constrained Rosenbrock: min (1-x)^2 + 100 (y-x^2)^2  s.t.  x^2 + y^2 <= 1.5.

struct Rosenbrock;

impl NlpProblem for Rosenbrock {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 2,
            n_res: 2,
            n_eq: 0,
            n_ineq: 1,
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        // 0.5 ||r||^2 = (1-x)^2 + 100 (y-x^2)^2 with r = sqrt(2) [1-x, 10 (y-x^2)].
        let s = std::f64::consts::SQRT_2;
        r[0] = s * (1.0 - x[0]);
        r[1] = s * 10.0 * (x[1] - x[0] * x[0]);
        if let Some(j) = jac {
            j[(0, 0)] = -s;
            j[(1, 0)] = -s * 20.0 * x[0];
            j[(1, 1)] = s * 10.0;
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        _x: &DVector<f64>,
        _c: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        g[0] = x[0] * x[0] + x[1] * x[1] - 1.5;
        if let Some(j) = jac {
            j[(0, 0)] = 2.0 * x[0];
            j[(0, 1)] = 2.0 * x[1];
        }
        Ok(())
    }
}

/// Reference optimum: the unconstrained minimiser (1, 1) violates the constraint, so the
/// optimum lies on the circle of radius sqrt(1.5); minimise over the angle by a grid and a
/// golden-section refinement.
fn rosenbrock_reference() -> (f64, f64, f64) {
    let rad = 1.5f64.sqrt();
    let f = |th: f64| {
        let (x, y) = (rad * th.cos(), rad * th.sin());
        (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2)
    };
    let n = 20_000;
    let (mut best, mut best_th) = (f64::INFINITY, 0.0);
    for i in 0..n {
        let th = std::f64::consts::TAU * i as f64 / n as f64;
        if f(th) < best {
            best = f(th);
            best_th = th;
        }
    }
    let h = std::f64::consts::TAU / n as f64;
    let (mut lo, mut hi) = (best_th - h, best_th + h);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let a = hi - gr * (hi - lo);
        let b = lo + gr * (hi - lo);
        if f(a) < f(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let th = 0.5 * (lo + hi);
    (rad * th.cos(), rad * th.sin(), f(th))
}

#[test]
fn constrained_rosenbrock_matches_boundary_search() {
    let (xr, yr, fr) = rosenbrock_reference();
    let secant = SqpSettings {
        hessian: HessianApprox::GaussNewtonSecant,
        ..SqpSettings::default()
    };
    let cold = SqpSettings {
        qp_warm_start: false,
        ..SqpSettings::default()
    };
    for settings in [SqpSettings::default(), bfgs(), secant, cold] {
        let out = solver(settings)
            .solve(&mut Rosenbrock, &DVector::from_vec(vec![-1.2, 1.0]))
            .unwrap();
        assert_eq!(
            out.report.status,
            SqpStatus::Converged,
            "{:?} {:?}",
            settings.hessian,
            out.report
        );
        assert!((out.x[0] - xr).abs() < 1e-6, "x {} vs {xr}", out.x[0]);
        assert!((out.x[1] - yr).abs() < 1e-6, "y {} vs {yr}", out.x[1]);
        assert!((out.report.objective - fr).abs() < 1e-8);
        assert!(out.mu_ineq[0] > 0.0, "constraint must be active");
        assert!(out.report.constraint_violation <= 1e-8);
    }
}

#[test]
fn iteration_limit_is_an_error_with_report() {
    let settings = SqpSettings {
        max_iter: 1,
        ..SqpSettings::default()
    };
    let mut s = solver(settings);
    match s.solve(&mut Rosenbrock, &DVector::from_vec(vec![-1.2, 1.0])) {
        Err(SqpError::IterationLimit { report }) => {
            assert_eq!(report.iterations, 1);
            assert_eq!(report.status, SqpStatus::IterationLimit);
        }
        other => panic!("expected IterationLimit, got {other:?}"),
    }
    assert_eq!(s.last_iterate().map(|x| x.len()), Some(2));
}

// ---------------------------------------------------------------------------------------------
// Hock-Schittkowski 71: min x1 x4 (x1 + x2 + x3) + x3, x1 x2 x3 x4 >= 25, sum x^2 = 40,
// 1 <= x <= 5; f* = 17.0140173 at (1, 4.7429994, 3.8211503, 1.3794082).

struct Hs071;

impl NlpProblem for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 4,
            n_res: 0,
            n_eq: 1,
            n_ineq: 1,
        }
    }
    fn residuals(
        &mut self,
        _x: &DVector<f64>,
        _r: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
    fn objective_extra(
        &mut self,
        x: &DVector<f64>,
        grad: Option<&mut DVector<f64>>,
    ) -> Result<f64, EvalError> {
        let s = x[0] + x[1] + x[2];
        if let Some(g) = grad {
            g[0] = x[3] * s + x[0] * x[3];
            g[1] = x[0] * x[3];
            g[2] = x[0] * x[3] + 1.0;
            g[3] = x[0] * s;
        }
        Ok(x[0] * x[3] * s + x[2])
    }
    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        c[0] = x.norm_squared() - 40.0;
        if let Some(j) = jac {
            for i in 0..4 {
                j[(0, i)] = 2.0 * x[i];
            }
        }
        Ok(())
    }
    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        g[0] = 25.0 - x[0] * x[1] * x[2] * x[3];
        if let Some(j) = jac {
            j[(0, 0)] = -x[1] * x[2] * x[3];
            j[(0, 1)] = -x[0] * x[2] * x[3];
            j[(0, 2)] = -x[0] * x[1] * x[3];
            j[(0, 3)] = -x[0] * x[1] * x[2];
        }
        Ok(())
    }
    fn variable_bounds(&self, lower: &mut DVector<f64>, upper: &mut DVector<f64>) {
        lower.fill(1.0);
        upper.fill(5.0);
    }
}

#[test]
fn hs071_with_damped_bfgs() {
    let out = solver(bfgs())
        .solve(&mut Hs071, &DVector::from_vec(vec![1.0, 5.0, 5.0, 1.0]))
        .unwrap();
    assert_eq!(out.report.status, SqpStatus::Converged, "{:?}", out.report);
    assert!(
        (out.report.objective - 17.014_017_3).abs() < 1e-6,
        "{}",
        out.report.objective
    );
    let expected = [1.0, 4.742_999_4, 3.821_150_3, 1.379_408_2];
    for (i, e) in expected.iter().enumerate() {
        assert!((out.x[i] - e).abs() < 1e-5, "x[{i}] = {}", out.x[i]);
    }
    // x1 sits on its lower bound: negative bound multiplier.
    assert!(out.nu_bounds[0] < 0.0);
    assert!(out.mu_ineq[0] > 0.0);
}

#[test]
fn gauss_newton_without_residuals_is_rejected() {
    let err = solver(SqpSettings::default())
        .solve(&mut Hs071, &DVector::from_vec(vec![1.0, 5.0, 5.0, 1.0]))
        .unwrap_err();
    assert!(matches!(err, SqpError::GaussNewtonWithoutResiduals));
}

// ---------------------------------------------------------------------------------------------
// Infeasible: x <= -1 and x >= 1.

struct Infeasible;

impl NlpProblem for Infeasible {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 1,
            n_res: 1,
            n_eq: 0,
            n_ineq: 2,
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        r[0] = x[0];
        if let Some(j) = jac {
            j[(0, 0)] = 1.0;
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        _x: &DVector<f64>,
        _c: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        g[0] = x[0] + 1.0;
        g[1] = 1.0 - x[0];
        if let Some(j) = jac {
            j[(0, 0)] = 1.0;
            j[(1, 0)] = -1.0;
        }
        Ok(())
    }
}

#[test]
fn infeasible_problem_is_reported() {
    for x0 in [0.0, 3.0, -7.0] {
        let err = solver(SqpSettings::default())
            .solve(&mut Infeasible, &DVector::from_vec(vec![x0]))
            .unwrap_err();
        match err {
            SqpError::LocallyInfeasible { report } => {
                assert!(report.constraint_violation >= 1.0 - 1e-9, "{report:?}");
                assert!(report.elastic_steps >= 1);
            }
            other => panic!("expected LocallyInfeasible from x0 = {x0}, got {other:?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Non-finite handling and evaluation errors.

/// min 0.5 ln(x)^2: the Gauss-Newton step from x = 3 overshoots to x < 0 (NaN).
struct LogResidual {
    fail: bool,
}

impl NlpProblem for LogResidual {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 1,
            n_res: 1,
            n_eq: 0,
            n_ineq: 0,
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        if self.fail {
            return Err(EvalError::failed("residuals", "model refused"));
        }
        r[0] = x[0].ln();
        if let Some(j) = jac {
            j[(0, 0)] = 1.0 / x[0];
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        _x: &DVector<f64>,
        _c: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
    fn inequalities(
        &mut self,
        _x: &DVector<f64>,
        _g: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
}

#[test]
fn nan_at_trial_point_shortens_the_step() {
    let out = solver(SqpSettings::default())
        .solve(
            &mut LogResidual { fail: false },
            &DVector::from_vec(vec![3.0]),
        )
        .unwrap();
    assert!((out.x[0] - 1.0).abs() < 1e-6);
    assert!(out.report.line_search_steps >= 1);
}

#[test]
fn nan_initial_point_and_eval_errors_are_errors() {
    let mut s = solver(SqpSettings::default());
    assert!(matches!(
        s.solve(
            &mut LogResidual { fail: false },
            &DVector::from_vec(vec![-1.0])
        ),
        Err(SqpError::NonFinite { iteration: 0, .. })
    ));
    assert!(matches!(
        s.solve(
            &mut LogResidual { fail: false },
            &DVector::from_vec(vec![f64::NAN])
        ),
        Err(SqpError::NonFiniteInitialGuess { index: 0, .. })
    ));
    assert!(matches!(
        s.solve(
            &mut LogResidual { fail: false },
            &DVector::from_vec(vec![1.0, 2.0])
        ),
        Err(SqpError::Dimension {
            what: "x0",
            expected: 1,
            got: 2
        })
    ));
    let err = s
        .solve(
            &mut LogResidual { fail: true },
            &DVector::from_vec(vec![2.0]),
        )
        .unwrap_err();
    assert!(matches!(
        err,
        SqpError::Eval(EvalError::Failed {
            what: "residuals",
            ..
        })
    ));
    assert!(err.to_string().contains("model refused"));
}

// ---------------------------------------------------------------------------------------------
// Elastic mode on a feasible problem: min (x - 0.5)^2 s.t. x^2 = 1 from x0 = 1e-3, where the
// linearisation 2 x0 p = 1 - x0^2 needs p ~ 500, outside the step box: the normal QP is
// infeasible and the elastic QP must still make progress.

struct Circle1d;

impl NlpProblem for Circle1d {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: 1,
            n_res: 1,
            n_eq: 1,
            n_ineq: 0,
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        r[0] = x[0] - 0.5;
        if let Some(j) = jac {
            j[(0, 0)] = 1.0;
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        c[0] = x[0] * x[0] - 1.0;
        if let Some(j) = jac {
            j[(0, 0)] = 2.0 * x[0];
        }
        Ok(())
    }
    fn inequalities(
        &mut self,
        _x: &DVector<f64>,
        _g: &mut DVector<f64>,
        _jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        Ok(())
    }
}

#[test]
fn elastic_mode_recovers_from_an_inconsistent_linearisation() {
    let out = solver(SqpSettings::default())
        .solve(&mut Circle1d, &DVector::from_vec(vec![1e-3]))
        .unwrap();
    assert_eq!(out.report.status, SqpStatus::Converged, "{:?}", out.report);
    assert!(out.report.elastic_steps >= 1, "{:?}", out.report);
    assert!((out.x[0] - 1.0).abs() < 1e-8, "x = {}", out.x[0]);
    // Multiplier: d/dx [0.5 (x-0.5)^2 + l (x^2 - 1)] = 0 at x = 1 -> l = -0.25.
    assert!((out.lambda_eq[0] + 0.25).abs() < 1e-6);
    // At exactly x0 = 0 the violation is stationary: that is reported, not hidden.
    assert!(matches!(
        solver(SqpSettings::default()).solve(&mut Circle1d, &DVector::from_vec(vec![0.0])),
        Err(SqpError::LocallyInfeasible { .. })
    ));
}
