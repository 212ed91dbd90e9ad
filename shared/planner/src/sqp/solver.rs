//! The SQP iteration (see the module docs of [`super`] for the method).

use nalgebra::{DMatrix, DVector};

use super::settings::{HessianApprox, QpSolverKind, SqpSettings, SqpSettingsError};
use super::{EvalError, NlpDims, NlpProblem, SqpError, SqpReport, SqpSolution, SqpStatus};
use crate::qp::{DenseQp, QpOutcome, clarabel_settings};

/// Powell damping threshold: `s^T r >= 0.2 s^T B s`.
const POWELL_DAMPING: f64 = 0.2;
/// Elastic penalty growth factor.
const RHO_GROWTH: f64 = 10.0;
/// Penalty update safety factor on the multiplier norm.
const PENALTY_FACTOR: f64 = 1.1;

/// A reusable SQP solver. The workspace (problem-sized buffers and the clarabel QP solvers) is
/// allocated by the first [`SqpSolver::solve`] and reused by later solves of problems with
/// the same [`NlpDims`].
#[derive(Debug)]
pub struct SqpSolver {
    settings: SqpSettings,
    ws: Option<Workspace>,
}

/// One evaluated point.
#[derive(Debug)]
struct Point {
    x: DVector<f64>,
    f: f64,
    r: DVector<f64>,
    jr: DMatrix<f64>,
    grad: DVector<f64>,
    c: DVector<f64>,
    jc: DMatrix<f64>,
    g: DVector<f64>,
    jg: DMatrix<f64>,
    viol1: f64,
    viol_inf: f64,
}

impl Point {
    fn new(d: NlpDims) -> Self {
        Self {
            x: DVector::zeros(d.n),
            f: 0.0,
            r: DVector::zeros(d.n_res),
            jr: DMatrix::zeros(d.n_res, d.n),
            grad: DVector::zeros(d.n),
            c: DVector::zeros(d.n_eq),
            jc: DMatrix::zeros(d.n_eq, d.n),
            g: DVector::zeros(d.n_ineq),
            jg: DMatrix::zeros(d.n_ineq, d.n),
            viol1: 0.0,
            viol_inf: 0.0,
        }
    }

    /// Evaluates values (and Jacobians and the gradient if `with_jac`). Returns whether every
    /// computed quantity is finite.
    fn evaluate<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        with_jac: bool,
    ) -> Result<bool, EvalError> {
        self.r.fill(0.0);
        self.c.fill(0.0);
        self.g.fill(0.0);
        if with_jac {
            self.jr.fill(0.0);
            self.jc.fill(0.0);
            self.jg.fill(0.0);
            self.grad.fill(0.0);
            problem.residuals(&self.x, &mut self.r, Some(&mut self.jr))?;
            problem.equalities(&self.x, &mut self.c, Some(&mut self.jc))?;
            problem.inequalities(&self.x, &mut self.g, Some(&mut self.jg))?;
            let extra = problem.objective_extra(&self.x, Some(&mut self.grad))?;
            self.grad.gemv_tr(1.0, &self.jr, &self.r, 1.0);
            self.f = 0.5 * self.r.norm_squared() + extra;
        } else {
            problem.residuals(&self.x, &mut self.r, None)?;
            problem.equalities(&self.x, &mut self.c, None)?;
            problem.inequalities(&self.x, &mut self.g, None)?;
            let extra = problem.objective_extra(&self.x, None)?;
            self.f = 0.5 * self.r.norm_squared() + extra;
        }
        let mut viol1 = 0.0;
        let mut viol_inf: f64 = 0.0;
        for v in self.c.iter() {
            viol1 += v.abs();
            viol_inf = viol_inf.max(v.abs());
        }
        for v in self.g.iter() {
            let pos = v.max(0.0);
            viol1 += pos;
            viol_inf = viol_inf.max(pos);
        }
        self.viol1 = viol1;
        self.viol_inf = viol_inf;
        let mut finite =
            self.f.is_finite() && viol1.is_finite() && self.r.iter().all(|v| v.is_finite());
        if with_jac {
            finite = finite
                && all_finite(&self.grad)
                && all_finite(&self.jr)
                && all_finite(&self.jc)
                && all_finite(&self.jg);
        }
        Ok(finite)
    }
}

fn all_finite<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// Problem-sized buffers kept across iterations and solves.
#[derive(Debug)]
struct Workspace {
    dims: NlpDims,
    lower: DVector<f64>,
    upper: DVector<f64>,
    cur: Point,
    trial: Point,
    /// Hessian model (BFGS state, or Gauss-Newton scratch).
    h: DMatrix<f64>,
    bfgs_scaled: bool,
    grad_lag: DVector<f64>,
    grad_lag_new: DVector<f64>,
    s: DVector<f64>,
    y: DVector<f64>,
    bs: DVector<f64>,
    p: DVector<f64>,
    p_soc: DVector<f64>,
    lin_c: DVector<f64>,
    lin_g: DVector<f64>,
    lambda: DVector<f64>,
    mu: DVector<f64>,
    nu_b: DVector<f64>,
    /// Step-box rows: (lower, upper) of `p` and whether each is a variable bound.
    box_lo: DVector<f64>,
    box_hi: DVector<f64>,
    lo_is_bound: Vec<bool>,
    hi_is_bound: Vec<bool>,
    normal: DenseQp,
    elastic: Option<DenseQp>,
    /// [`HessianApprox::GaussNewtonSecant`]: the secant correction `A`, its secant `y#`, the
    /// scratch of `A s`, and the Cholesky scratch of the positive-definiteness test.
    corr: DMatrix<f64>,
    y_sharp: DVector<f64>,
    corr_s: DVector<f64>,
    chol: DMatrix<f64>,
}

impl Workspace {
    fn new(d: NlpDims, settings: &SqpSettings) -> Self {
        let n = d.n;
        let m_lin = d.n_eq + d.n_ineq;
        let mut normal = DenseQp::new(
            n,
            n,
            d.n_eq,
            d.n_ineq + 2 * n,
            |row, col| row < m_lin || (row - m_lin) / 2 == col,
            clarabel_settings(settings.qp_tol, settings.qp_max_iter),
            settings.reuse_qp_solver,
        );
        if settings.qp_solver == QpSolverKind::ActiveSet {
            normal = normal
                .with_active_set()
                .with_warm_start(settings.qp_warm_start);
        }
        for i in 0..n {
            normal.a[(m_lin + 2 * i, i)] = -1.0;
            normal.a[(m_lin + 2 * i + 1, i)] = 1.0;
        }
        Self {
            dims: d,
            lower: DVector::from_element(n, f64::NEG_INFINITY),
            upper: DVector::from_element(n, f64::INFINITY),
            cur: Point::new(d),
            trial: Point::new(d),
            h: DMatrix::identity(n, n),
            bfgs_scaled: false,
            grad_lag: DVector::zeros(n),
            grad_lag_new: DVector::zeros(n),
            s: DVector::zeros(n),
            y: DVector::zeros(n),
            bs: DVector::zeros(n),
            p: DVector::zeros(n),
            p_soc: DVector::zeros(n),
            lin_c: DVector::zeros(d.n_eq),
            lin_g: DVector::zeros(d.n_ineq),
            lambda: DVector::zeros(d.n_eq),
            mu: DVector::zeros(d.n_ineq),
            nu_b: DVector::zeros(n),
            box_lo: DVector::zeros(n),
            box_hi: DVector::zeros(n),
            lo_is_bound: vec![false; n],
            hi_is_bound: vec![false; n],
            normal,
            elastic: None,
            corr: DMatrix::zeros(n, n),
            y_sharp: DVector::zeros(n),
            corr_s: DVector::zeros(n),
            chol: DMatrix::zeros(n, n),
        }
    }

    fn qp_builds(&self) -> usize {
        self.normal.builds + self.elastic.as_ref().map_or(0, |q| q.builds)
    }
}

/// The elastic QP of `d`-sized problems, created on first use.
fn elastic_qp<'a>(
    slot: &'a mut Option<DenseQp>,
    d: NlpDims,
    settings: &SqpSettings,
) -> &'a mut DenseQp {
    {
        slot.get_or_insert_with(|| {
            let n = d.n;
            let (ne, ni) = (d.n_eq, d.n_ineq);
            let n_slack = 2 * ne + ni;
            let base_slack = ne + ni;
            let base_box = base_slack + n_slack;
            let pattern = move |row: usize, col: usize| {
                if row < ne {
                    col < n || col == n + row || col == n + ne + row
                } else if row < base_slack {
                    col < n || col == n + 2 * ne + (row - ne)
                } else if row < base_box {
                    col == n + (row - base_slack)
                } else {
                    col == (row - base_box) / 2
                }
            };
            let mut qp = DenseQp::new(
                n + n_slack,
                n,
                ne,
                ni + n_slack + 2 * n,
                pattern,
                clarabel_settings(settings.qp_tol, settings.qp_max_iter),
                settings.reuse_qp_solver,
            );
            for i in 0..ne {
                qp.a[(i, n + i)] = -1.0;
                qp.a[(i, n + ne + i)] = 1.0;
            }
            for k in 0..ni {
                qp.a[(ne + k, n + 2 * ne + k)] = -1.0;
            }
            for s in 0..n_slack {
                qp.a[(base_slack + s, n + s)] = -1.0;
            }
            for i in 0..n {
                qp.a[(base_box + 2 * i, i)] = -1.0;
                qp.a[(base_box + 2 * i + 1, i)] = 1.0;
            }
            qp
        })
    }
}

/// Per-solve counters.
#[derive(Debug, Default)]
struct Counters {
    iterations: usize,
    qp_solves: usize,
    line_search_steps: usize,
    elastic_steps: usize,
    soc_steps: usize,
    evaluations: usize,
    qp_polished: usize,
    kkt: f64,
    comp: f64,
    penalty: f64,
}

/// Which QP produced the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StepKind {
    Normal,
    Elastic,
}

impl SqpSolver {
    /// A solver with validated settings.
    ///
    /// # Errors
    /// [`SqpSettingsError`] naming the first invalid field.
    pub fn new(settings: SqpSettings) -> Result<Self, SqpSettingsError> {
        settings.validate()?;
        Ok(Self { settings, ws: None })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// The last iterate of the most recent solve (also after an error), for diagnosis.
    #[must_use]
    pub fn last_iterate(&self) -> Option<&DVector<f64>> {
        self.ws.as_ref().map(|ws| &ws.cur.x)
    }

    /// Solves `problem` from the initial guess `x0` (length `n`; projected onto the bounds).
    ///
    /// # Errors
    /// See [`SqpError`]; a point that does not meet the acceptable tolerances is never returned.
    pub fn solve<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        x0: &DVector<f64>,
    ) -> Result<SqpSolution, SqpError> {
        let dims = problem.dims();
        if dims.n == 0 {
            return Err(SqpError::Dimension {
                what: "dims.n (number of variables, must be >= 1)",
                expected: 1,
                got: 0,
            });
        }
        if x0.len() != dims.n {
            return Err(SqpError::Dimension {
                what: "x0",
                expected: dims.n,
                got: x0.len(),
            });
        }
        if let Some((index, &value)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SqpError::NonFiniteInitialGuess { index, value });
        }
        if matches!(
            self.settings.hessian,
            HessianApprox::GaussNewton | HessianApprox::GaussNewtonSecant
        ) && dims.n_res == 0
        {
            return Err(SqpError::GaussNewtonWithoutResiduals);
        }
        let settings = self.settings;
        let ws = match self.ws.take() {
            Some(ws) if ws.dims == dims => self.ws.insert(ws),
            _ => self.ws.insert(Workspace::new(dims, &settings)),
        };
        // Fresh clarabel equilibration per solve; reuse happens across iterations.
        ws.normal.invalidate();
        if let Some(e) = ws.elastic.as_mut() {
            e.invalidate();
        }
        let builds_before = ws.qp_builds();
        let result = run(&settings, ws, problem, x0);
        // Report builds relative to this solve.
        let builds = ws.qp_builds() - builds_before;
        match result {
            Ok(mut sol) => {
                sol.report.qp_builds = builds;
                Ok(sol)
            }
            Err(mut err) => {
                if let SqpError::IterationLimit { report }
                | SqpError::LineSearchFailure { report }
                | SqpError::LocallyInfeasible { report } = &mut err
                {
                    report.qp_builds = builds;
                }
                Err(err)
            }
        }
    }
}

fn report(ws: &Workspace, k: &Counters, status: SqpStatus) -> SqpReport {
    SqpReport {
        iterations: k.iterations,
        objective: ws.cur.f,
        constraint_violation: ws.cur.viol_inf,
        kkt_residual: k.kkt,
        complementarity: k.comp,
        status,
        qp_solves: k.qp_solves,
        qp_builds: 0,
        qp_polished: k.qp_polished,
        line_search_steps: k.line_search_steps,
        elastic_steps: k.elastic_steps,
        soc_steps: k.soc_steps,
        penalty: k.penalty,
        evaluations: k.evaluations,
    }
}

/// Solves a QP; a failed solve of a reused solver is retried once with a fresh one.
fn solve_qp(
    qp: &mut DenseQp,
    iteration: usize,
    k: &mut Counters,
    polish: Option<f64>,
) -> Result<QpOutcome, SqpError> {
    let reused = qp.will_reuse();
    k.qp_solves += 1;
    let mut out = qp.solve().map_err(|e| SqpError::QpSetup {
        iteration,
        reason: e.0,
    })?;
    if reused && out != QpOutcome::Solved {
        qp.invalidate();
        k.qp_solves += 1;
        out = qp.solve().map_err(|e| SqpError::QpSetup {
            iteration,
            reason: e.0,
        })?;
    }
    if let (QpOutcome::Solved, Some(tol)) = (out, polish)
        && qp.polish(tol)
    {
        k.qp_polished += 1;
    }
    Ok(out)
}

fn run<P: NlpProblem + ?Sized>(
    st: &SqpSettings,
    ws: &mut Workspace,
    problem: &mut P,
    x0: &DVector<f64>,
) -> Result<SqpSolution, SqpError> {
    let d = ws.dims;
    let n = d.n;
    let m_lin = d.n_eq + d.n_ineq;
    let mut k = Counters {
        kkt: f64::INFINITY,
        comp: f64::INFINITY,
        penalty: st.penalty_initial,
        ..Counters::default()
    };

    // Bounds and projection of the initial guess.
    ws.lower.fill(f64::NEG_INFINITY);
    ws.upper.fill(f64::INFINITY);
    problem.variable_bounds(&mut ws.lower, &mut ws.upper);
    for i in 0..n {
        let (lo, hi) = (ws.lower[i], ws.upper[i]);
        if !(lo <= hi && lo < f64::INFINITY && hi > f64::NEG_INFINITY) {
            return Err(SqpError::InvalidBounds {
                index: i,
                lower: lo,
                upper: hi,
            });
        }
        ws.cur.x[i] = x0[i].clamp(lo, hi);
    }
    k.evaluations += 1;
    if !ws.cur.evaluate(problem, true)? {
        return Err(SqpError::NonFinite {
            what: "problem functions at the initial guess",
            iteration: 0,
        });
    }
    ws.h.fill_with_identity();
    ws.bfgs_scaled = false;
    ws.corr.fill(0.0);
    let mut nu = st.penalty_initial;
    // The Levenberg factor of this iteration (adapted when `levenberg_decrease < 1`).
    let mut lev = st.levenberg;
    let polish = st.qp_polish.then_some(st.qp_tol.sqrt().min(1e-6));

    loop {
        let iteration = k.iterations;
        // ---- Hessian model.
        if matches!(
            st.hessian,
            HessianApprox::GaussNewton | HessianApprox::GaussNewtonSecant
        ) {
            ws.h.gemm_tr(1.0, &ws.cur.jr, &ws.cur.jr, 0.0);
            // (not `diagonal()`, which allocates a vector)
            let max_diag = (0..n).map(|i| ws.h[(i, i)].abs()).fold(0.0, f64::max);
            let reg = lev * max_diag.max(1.0);
            for i in 0..n {
                ws.h[(i, i)] += reg;
            }
            if st.hessian == HessianApprox::GaussNewtonSecant {
                ws.chol.copy_from(&ws.h);
                ws.chol += &ws.corr;
                // Not positive definite: this step is the Gauss-Newton one.
                if aerobot_model::linalg::cholesky_in_place(&mut ws.chol).is_ok() {
                    ws.h += &ws.corr;
                }
            }
        }
        // ---- Step box (variable bounds and max_step).
        for i in 0..n {
            let dl = ws.lower[i] - ws.cur.x[i];
            let du = ws.upper[i] - ws.cur.x[i];
            ws.lo_is_bound[i] = dl >= -st.max_step;
            ws.hi_is_bound[i] = du <= st.max_step;
            ws.box_lo[i] = dl.max(-st.max_step).min(0.0);
            ws.box_hi[i] = du.min(st.max_step).max(0.0);
        }
        // ---- Normal QP.
        {
            let qp = &mut ws.normal;
            qp.p.copy_from(&ws.h);
            qp.q.copy_from_slice(ws.cur.grad.as_slice());
            qp.a.view_mut((0, 0), (d.n_eq, n)).copy_from(&ws.cur.jc);
            qp.a.view_mut((d.n_eq, 0), (d.n_ineq, n))
                .copy_from(&ws.cur.jg);
            for (b, c) in qp.b[..d.n_eq].iter_mut().zip(ws.cur.c.iter()) {
                *b = -c;
            }
            for (b, g) in qp.b[d.n_eq..m_lin].iter_mut().zip(ws.cur.g.iter()) {
                *b = -g;
            }
            for i in 0..n {
                qp.b[m_lin + 2 * i] = -ws.box_lo[i];
                qp.b[m_lin + 2 * i + 1] = ws.box_hi[i];
            }
        }
        let kind = match solve_qp(&mut ws.normal, iteration, &mut k, polish)? {
            QpOutcome::Solved => {
                let qp = &ws.normal;
                ws.p.copy_from_slice(&qp.x);
                ws.lambda.copy_from_slice(&qp.z[..d.n_eq]);
                ws.mu.copy_from_slice(&qp.z[d.n_eq..m_lin]);
                bound_multipliers(ws, m_lin, false);
                StepKind::Normal
            }
            QpOutcome::Infeasible => {
                elastic_step(st, ws, iteration, &mut k, &mut nu)?;
                StepKind::Elastic
            }
            QpOutcome::Failed(status) => {
                return Err(SqpError::QpFailure {
                    which: "normal",
                    status,
                    iteration,
                });
            }
        };
        // Linearised violation of the step.
        let lin_viol = linearised_violation(ws);

        // ---- KKT check at the current point with the QP multipliers.
        lagrangian_gradient(ws, false);
        let scale = ws.cur.grad.amax().max(1.0);
        for i in 0..n {
            ws.grad_lag[i] += ws.nu_b[i];
        }
        k.kkt = ws.grad_lag.amax() / scale;
        k.comp = complementarity(ws) / scale;
        k.penalty = nu;
        if kind == StepKind::Normal
            && ws.cur.viol_inf <= st.tol_constraint
            && k.kkt <= st.tol_kkt
            && k.comp <= st.tol_kkt
        {
            return Ok(solution(ws, &k, SqpStatus::Converged));
        }
        if kind == StepKind::Elastic {
            let reduction = ws.cur.viol1 - lin_viol;
            if ws.cur.viol_inf > st.tol_constraint && reduction <= 1e-10 * ws.cur.viol1.max(1.0) {
                return Err(SqpError::LocallyInfeasible {
                    report: report(ws, &k, SqpStatus::LocallyInfeasible),
                });
            }
        }
        if iteration >= st.max_iter {
            return Err(SqpError::IterationLimit {
                report: report(ws, &k, SqpStatus::IterationLimit),
            });
        }

        // ---- Penalty update and predicted decrease.
        let zmax = ws.lambda.amax().max(ws.mu.amax());
        nu = nu.max(PENALTY_FACTOR * zmax + st.penalty_floor);
        k.penalty = nu;
        let predicted = -ws.cur.grad.dot(&ws.p) + nu * (ws.cur.viol1 - lin_viol);
        let phi0 = ws.cur.f + nu * ws.cur.viol1;
        if predicted.is_nan() || predicted <= 1e-14 * phi0.abs().max(1.0) {
            return stalled(st, ws, &k);
        }

        // ---- Line search.
        // (the multipliers' Lagrangian gradient at the current point, for BFGS; without bounds)
        lagrangian_gradient(ws, false);
        // Rounding allowance of the merit comparison (as in IPOPT).
        let noise = 10.0 * f64::EPSILON * phi0.abs();
        let mut alpha = 1.0;
        let mut accepted = false;
        loop {
            set_trial(ws, alpha, false);
            k.evaluations += 1;
            let finite = ws.trial.evaluate(problem, false)?;
            let phi = ws.trial.f + nu * ws.trial.viol1;
            if finite && phi <= phi0 - st.armijo * alpha * predicted + noise {
                accepted = true;
                break;
            }
            if alpha == 1.0
                && finite
                && st.second_order_correction
                && kind == StepKind::Normal
                && m_lin > 0
                && soc_step(ws, iteration, &mut k, polish)?
            {
                set_trial(ws, 1.0, true);
                k.evaluations += 1;
                let finite = ws.trial.evaluate(problem, false)?;
                let phi = ws.trial.f + nu * ws.trial.viol1;
                if finite && phi <= phi0 - st.armijo * predicted + noise {
                    k.soc_steps += 1;
                    accepted = true;
                    break;
                }
            }
            alpha *= st.backtrack;
            k.line_search_steps += 1;
            if alpha < st.min_step_length {
                break;
            }
        }
        if !accepted {
            return stalled(st, ws, &k);
        }
        if st.levenberg_decrease < 1.0 {
            lev = if alpha == 1.0 {
                (lev * st.levenberg_decrease).max(st.levenberg_min.min(st.levenberg))
            } else {
                (lev / st.levenberg_decrease).min(st.levenberg)
            };
        }

        // ---- Accept: swap in the trial point and evaluate derivatives there.
        ws.s.copy_from(&ws.trial.x);
        ws.s -= &ws.cur.x;
        std::mem::swap(&mut ws.cur, &mut ws.trial);
        k.evaluations += 1;
        if !ws.cur.evaluate(problem, true)? {
            return Err(SqpError::NonFinite {
                what: "problem derivatives at an accepted iterate",
                iteration: iteration + 1,
            });
        }
        k.iterations += 1;
        if st.hessian == HessianApprox::DampedBfgs {
            lagrangian_gradient(ws, true);
            ws.y.copy_from(&ws.grad_lag_new);
            ws.y -= &ws.grad_lag;
            damped_bfgs_update(ws);
        }
        if st.hessian == HessianApprox::GaussNewtonSecant {
            // After the swap `trial` holds the previous point with its Jacobians.
            lagrangian_gradient(ws, true);
            ws.y.copy_from(&ws.grad_lag_new);
            ws.y -= &ws.grad_lag;
            let (cur, old) = (&ws.cur, &ws.trial);
            ws.y_sharp.gemv_tr(1.0, &cur.jr, &cur.r, 0.0);
            ws.y_sharp.gemv_tr(-1.0, &old.jr, &cur.r, 1.0);
            ws.y_sharp.gemv_tr(1.0, &cur.jc, &ws.lambda, 1.0);
            ws.y_sharp.gemv_tr(-1.0, &old.jc, &ws.lambda, 1.0);
            ws.y_sharp.gemv_tr(1.0, &cur.jg, &ws.mu, 1.0);
            ws.y_sharp.gemv_tr(-1.0, &old.jg, &ws.mu, 1.0);
            secant_update(ws);
        }
    }
}

/// Elastic (Sl1QP) step with penalty steering; fills `p`, `lambda`, `mu`, `nu_b`.
fn elastic_step(
    st: &SqpSettings,
    ws: &mut Workspace,
    iteration: usize,
    k: &mut Counters,
    nu: &mut f64,
) -> Result<(), SqpError> {
    let d = ws.dims;
    let n = d.n;
    let (ne, ni) = (d.n_eq, d.n_ineq);
    let n_slack = 2 * ne + ni;
    let base_box = ne + ni + n_slack;
    k.elastic_steps += 1;
    let qp = elastic_qp(&mut ws.elastic, d, st);
    qp.p.copy_from(&ws.h);
    qp.q[..n].copy_from_slice(ws.cur.grad.as_slice());
    qp.a.view_mut((0, 0), (ne, n)).copy_from(&ws.cur.jc);
    qp.a.view_mut((ne, 0), (ni, n)).copy_from(&ws.cur.jg);
    for i in 0..ne {
        qp.b[i] = -ws.cur.c[i];
    }
    for j in 0..ni {
        qp.b[ne + j] = -ws.cur.g[j];
    }
    for s in 0..n_slack {
        qp.b[ne + ni + s] = 0.0;
    }
    for i in 0..n {
        qp.b[base_box + 2 * i] = -ws.box_lo[i];
        qp.b[base_box + 2 * i + 1] = ws.box_hi[i];
    }
    let mut rho = nu.max(st.penalty_initial);
    loop {
        let qp = elastic_qp(&mut ws.elastic, d, st);
        for v in &mut qp.q[n..] {
            *v = rho;
        }
        match solve_qp(qp, iteration, k, None)? {
            QpOutcome::Solved => {}
            QpOutcome::Infeasible => {
                return Err(SqpError::QpFailure {
                    which: "elastic",
                    status: super::QpStatus::PrimalInfeasible,
                    iteration,
                });
            }
            QpOutcome::Failed(status) => {
                return Err(SqpError::QpFailure {
                    which: "elastic",
                    status,
                    iteration,
                });
            }
        }
        let qp = elastic_qp(&mut ws.elastic, d, st);
        ws.p.copy_from_slice(&qp.x[..n]);
        ws.lambda.copy_from_slice(&qp.z[..ne]);
        ws.mu.copy_from_slice(&qp.z[ne..ne + ni]);
        bound_multipliers(ws, base_box, true);
        let lin = linearised_violation(ws);
        let reduction = ws.cur.viol1 - lin;
        if reduction > 0.1 * ws.cur.viol1 || lin <= 0.1 * st.tol_constraint || rho >= st.penalty_max
        {
            break;
        }
        rho = (rho * RHO_GROWTH).min(st.penalty_max);
    }
    *nu = nu.max(rho);
    Ok(())
}

/// Second-order correction: re-solve the normal QP with constraint values shifted to the
/// trial point, `c(x + p) - J_c p + J_c p_soc = 0` (same for `g`). Fills `p_soc`.
fn soc_step(
    ws: &mut Workspace,
    iteration: usize,
    k: &mut Counters,
    polish: Option<f64>,
) -> Result<bool, SqpError> {
    let d = ws.dims;
    ws.lin_c.copy_from(&ws.trial.c);
    ws.lin_c.gemv(-1.0, &ws.cur.jc, &ws.p, 1.0);
    ws.lin_g.copy_from(&ws.trial.g);
    ws.lin_g.gemv(-1.0, &ws.cur.jg, &ws.p, 1.0);
    let qp = &mut ws.normal;
    for i in 0..d.n_eq {
        qp.b[i] = -ws.lin_c[i];
    }
    for j in 0..d.n_ineq {
        qp.b[d.n_eq + j] = -ws.lin_g[j];
    }
    match solve_qp(qp, iteration, k, polish)? {
        QpOutcome::Solved => {
            ws.p_soc.copy_from_slice(&ws.normal.x);
            Ok(true)
        }
        _ => Ok(false),
    }
}

/// Trial point `clamp(x + alpha p)` (or `clamp(x + p_soc)`).
fn set_trial(ws: &mut Workspace, alpha: f64, soc: bool) {
    let step = if soc { &ws.p_soc } else { &ws.p };
    for i in 0..ws.dims.n {
        ws.trial.x[i] = (ws.cur.x[i] + alpha * step[i]).clamp(ws.lower[i], ws.upper[i]);
    }
}

/// Bound multipliers `nu_b = z_hi - z_lo` from the step-box rows starting at `base`, counting
/// only rows where the variable bound (not `max_step`) is binding.
fn bound_multipliers(ws: &mut Workspace, base: usize, elastic: bool) {
    let z = if elastic {
        match ws.elastic.as_ref() {
            Some(qp) => &qp.z,
            None => return,
        }
    } else {
        &ws.normal.z
    };
    for i in 0..ws.dims.n {
        let zl = if ws.lo_is_bound[i] {
            z[base + 2 * i]
        } else {
            0.0
        };
        let zh = if ws.hi_is_bound[i] {
            z[base + 2 * i + 1]
        } else {
            0.0
        };
        ws.nu_b[i] = zh - zl;
    }
}

/// `||c + J_c p||_1 + ||max(g + J_g p, 0)||_1`.
fn linearised_violation(ws: &mut Workspace) -> f64 {
    let p = &ws.p;
    ws.lin_c.copy_from(&ws.cur.c);
    ws.lin_c.gemv(1.0, &ws.cur.jc, p, 1.0);
    ws.lin_g.copy_from(&ws.cur.g);
    ws.lin_g.gemv(1.0, &ws.cur.jg, p, 1.0);
    ws.lin_c.iter().map(|v| v.abs()).sum::<f64>() + ws.lin_g.iter().map(|v| v.max(0.0)).sum::<f64>()
}

/// `grad_f + J_c^T lambda + J_g^T mu` at the current point into `grad_lag` (or
/// `grad_lag_new` if `new`, evaluated at the current point after a step).
fn lagrangian_gradient(ws: &mut Workspace, new: bool) {
    let out = if new {
        &mut ws.grad_lag_new
    } else {
        &mut ws.grad_lag
    };
    out.copy_from(&ws.cur.grad);
    out.gemv_tr(1.0, &ws.cur.jc, &ws.lambda, 1.0);
    out.gemv_tr(1.0, &ws.cur.jg, &ws.mu, 1.0);
}

/// `max(max_i mu_i |g_i|, max_i |nu_b_i| * distance to its bound)`.
fn complementarity(ws: &Workspace) -> f64 {
    let mut comp: f64 = 0.0;
    for (m, g) in ws.mu.iter().zip(ws.cur.g.iter()) {
        comp = comp.max(m.max(0.0) * g.abs());
    }
    for i in 0..ws.dims.n {
        let nb = ws.nu_b[i];
        let dist = if nb > 0.0 {
            ws.upper[i] - ws.cur.x[i]
        } else {
            ws.cur.x[i] - ws.lower[i]
        };
        if nb != 0.0 {
            comp = comp.max(nb.abs() * dist.abs());
        }
    }
    comp
}

fn stalled(st: &SqpSettings, ws: &Workspace, k: &Counters) -> Result<SqpSolution, SqpError> {
    if ws.cur.viol_inf <= st.acceptable_constraint
        && k.kkt <= st.acceptable_kkt
        && k.comp <= st.acceptable_kkt
    {
        Ok(solution(ws, k, SqpStatus::Acceptable))
    } else {
        Err(SqpError::LineSearchFailure {
            report: report(ws, k, SqpStatus::LineSearchFailure),
        })
    }
}

fn solution(ws: &Workspace, k: &Counters, status: SqpStatus) -> SqpSolution {
    SqpSolution {
        x: ws.cur.x.clone(),
        lambda_eq: ws.lambda.clone(),
        mu_ineq: ws.mu.clone(),
        nu_bounds: ws.nu_b.clone(),
        report: report(ws, k, status),
    }
}

/// The Dennis–Gay–Welsch update of the secant correction `ws.corr` (`A`) with the step
/// `ws.s`, the structured secant `ws.y_sharp` (`y#`) and the Lagrangian-gradient change `ws.y`
/// (`y`): first the sizing `A ← min(1, |sᵀy#| / |sᵀAs|) A`, then
/// `A⁺ = A + (w yᵀ + y wᵀ)/(yᵀs) − (wᵀs) y yᵀ/(yᵀs)²` with `w = y# − A s`, which makes
/// `A⁺ s = y#`. Skipped when `yᵀs` is not safely positive.
fn secant_update(ws: &mut Workspace) {
    let ys = ws.y.dot(&ws.s);
    let ss = ws.s.norm_squared();
    let yy = ws.y.norm_squared();
    if !(ys.is_finite() && ys > 1e-12 * (ss * yy).sqrt() && all_finite(&ws.y_sharp)) {
        return;
    }
    ws.corr_s.gemv(1.0, &ws.corr, &ws.s, 0.0);
    let sas = ws.s.dot(&ws.corr_s);
    let sys = ws.s.dot(&ws.y_sharp);
    if sas != 0.0 && sas.is_finite() {
        let tau = (sys.abs() / sas.abs()).min(1.0);
        ws.corr *= tau;
        ws.corr_s *= tau;
    }
    // w = y# − A s, kept in corr_s.
    ws.corr_s *= -1.0;
    ws.corr_s += &ws.y_sharp;
    let ws_dot = ws.corr_s.dot(&ws.s);
    ws.corr.ger(1.0 / ys, &ws.corr_s, &ws.y, 1.0);
    ws.corr.ger(1.0 / ys, &ws.y, &ws.corr_s, 1.0);
    ws.corr.ger(-ws_dot / (ys * ys), &ws.y, &ws.y, 1.0);
    if !all_finite(&ws.corr) {
        ws.corr.fill(0.0);
    }
}

/// Powell-damped BFGS update of `ws.h` with `ws.s`, `ws.y`.
fn damped_bfgs_update(ws: &mut Workspace) {
    let ss = ws.s.norm_squared();
    if ss.is_nan() || ss <= 0.0 {
        return;
    }
    let mut sy = ws.s.dot(&ws.y);
    if !ws.bfgs_scaled && sy > 0.0 {
        let scale = (ws.y.norm_squared() / sy).clamp(1e-8, 1e8);
        ws.h.fill_with_identity();
        ws.h *= scale;
        ws.bfgs_scaled = true;
    }
    ws.bs.gemv(1.0, &ws.h, &ws.s, 0.0);
    let sbs = ws.s.dot(&ws.bs);
    if sbs.is_nan() || sbs <= 0.0 || !sbs.is_finite() || !sy.is_finite() {
        ws.h.fill_with_identity();
        ws.bfgs_scaled = false;
        return;
    }
    let theta = if sy >= POWELL_DAMPING * sbs {
        1.0
    } else {
        (1.0 - POWELL_DAMPING) * sbs / (sbs - sy)
    };
    // r = theta y + (1 - theta) B s, stored in y.
    ws.y *= theta;
    ws.y.axpy(1.0 - theta, &ws.bs, 1.0);
    sy = ws.s.dot(&ws.y);
    ws.h.ger(-1.0 / sbs, &ws.bs, &ws.bs, 1.0);
    ws.h.ger(1.0 / sy, &ws.y, &ws.y, 1.0);
    // Keep exact symmetry.
    let n = ws.dims.n;
    for i in 0..n {
        for j in (i + 1)..n {
            let v = 0.5 * (ws.h[(i, j)] + ws.h[(j, i)]);
            ws.h[(i, j)] = v;
            ws.h[(j, i)] = v;
        }
    }
}
