//! Sequential quadratic programming for least-squares objectives with nonlinear constraints.
//!
//! Solves
//!
//! ```text
//! min_x  f(x) = 0.5 ||r(x)||^2 + f_extra(x)
//! s.t.   c(x) = 0          (n_eq equalities)
//!        g(x) <= 0         (n_ineq inequalities)
//!        lower <= x <= upper  (optional simple bounds)
//! ```
//!
//! for a problem implementing [`NlpProblem`]. Each iteration solves the QP subproblem
//!
//! ```text
//! min_p  0.5 p^T H p + grad_f^T p
//! s.t.   c + J_c p = 0,   g + J_g p <= 0,
//!        max(-max_step, lower - x) <= p <= min(max_step, upper - x)
//! ```
//!
//! with clarabel. `H` is the Gauss-Newton matrix `J_r^T J_r + mu I` ([`HessianApprox::GaussNewton`],
//! the default; curvature of `f_extra` and of the constraints is ignored) or a Powell-damped
//! BFGS approximation of the Hessian of the Lagrangian ([`HessianApprox::DampedBfgs`], for
//! objectives that are not a pure sum of squares), or Gauss-Newton plus a structured secant
//! correction for the residual and constraint curvature ([`HessianApprox::GaussNewtonSecant`]).
//! With the active-set QP solver, each QP starts from the previous QP's active rows
//! ([`SqpSettings::qp_warm_start`]). The step box `max_step` only keeps every QP
//! bounded; it is not a trust region.
//!
//! # Globalisation
//!
//! An l1 exact-penalty merit function `phi(x) = f(x) + nu (||c||_1 + ||max(g, 0)||_1)` with an
//! Armijo backtracking line search on the predicted decrease of its linear model, and one
//! second-order-correction step (against the Maratos effect) when the full step is rejected.
//! The penalty `nu` only grows: `nu >= 1.1 ||z||_inf + penalty_floor` with the QP multipliers
//! `z`. Bounds are kept satisfied at every iterate (the initial guess is projected onto them).
//!
//! # Infeasible linearisations
//!
//! When clarabel certifies the QP infeasible the step comes from the elastic (Sl1QP) QP
//! `min 0.5 p^T H p + grad_f^T p + rho (sum(u + v) + sum(w))` with `c + J_c p = u - v`,
//! `g + J_g p <= w`, `u, v, w >= 0`, always feasible. `rho` starts at `nu` and is raised by 10x
//! while that lowers the linearised violation (up to `penalty_max`). If even then the linear
//! model cannot reduce the l1 violation of an infeasible point, the point is a stationary point
//! of the infeasibility and [`SqpError::LocallyInfeasible`] is returned.
//!
//! # Termination
//!
//! At every iterate the QP multipliers give `grad_L = grad_f + J_c^T lambda + J_g^T mu + nu_b`
//! (step-box multipliers excluded). The solver stops with [`SqpStatus::Converged`] when
//! `max|c|, max(g+) <= tol_constraint` and both `||grad_L||_inf` and the complementarity
//! `max_i mu_i |g_i|` are `<= tol_kkt * max(1, ||grad_f||_inf)`. If the line search cannot make
//! progress at a point that meets the looser `acceptable_*` tolerances the point is returned
//! with [`SqpStatus::Acceptable`]; otherwise an error is returned. A point that meets neither is
//! never returned as a solution.
//!
//! The crate measures no wall time; callers time [`SqpSolver::solve`] themselves.

mod settings;
mod solver;

#[cfg(test)]
mod tests;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

pub use clarabel::solver::SolverStatus as QpStatus;
pub use settings::{HessianApprox, QpSolverKind, SqpSettings, SqpSettingsError};
pub use solver::SqpSolver;

/// Problem dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NlpDims {
    /// Number of decision variables `n`.
    pub n: usize,
    /// Number of least-squares residuals (`r` has this length).
    pub n_res: usize,
    /// Number of equality constraints `c(x) = 0`.
    pub n_eq: usize,
    /// Number of inequality constraints `g(x) <= 0`.
    pub n_ineq: usize,
}

/// A failure inside a problem's evaluation (e.g. a model error), propagated unchanged as
/// [`SqpError::Eval`].
#[derive(Debug, Error)]
pub enum EvalError {
    /// A failure described by the problem.
    #[error("evaluation of {what} failed: {reason}")]
    Failed {
        /// Which function (e.g. `"inequalities"`).
        what: &'static str,
        /// Why.
        reason: String,
    },
    /// A failure carrying the underlying error.
    #[error("evaluation of {what} failed")]
    Source {
        /// Which function.
        what: &'static str,
        /// The underlying error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

impl EvalError {
    /// A failure with a message.
    pub fn failed(what: &'static str, reason: impl Into<String>) -> Self {
        Self::Failed {
            what,
            reason: reason.into(),
        }
    }

    /// A failure wrapping another error.
    pub fn source(
        what: &'static str,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self::Source {
            what,
            source: Box::new(source),
        }
    }
}

/// A nonlinear program with least-squares objective (see the module docs).
///
/// Every output buffer passed in is correctly sized (from [`NlpProblem::dims`]) and **zeroed
/// before the call**, so implementations may accumulate into it. Jacobians are row-per-function:
/// `jac[(i, k)] = d f_i / d x_k`. A `None` Jacobian means only values are needed (line-search
/// trial points). Non-finite outputs are rejected by the solver (at a line-search trial point
/// they shorten the step; elsewhere they are an error).
pub trait NlpProblem {
    /// Dimensions; must not change during a solve.
    fn dims(&self) -> NlpDims;

    /// Residuals `r(x)` (length `n_res`) and optionally their Jacobian (`n_res x n`).
    ///
    /// # Errors
    /// Any evaluation failure.
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError>;

    /// Equalities `c(x) = 0` (length `n_eq`) and optionally their Jacobian (`n_eq x n`).
    ///
    /// # Errors
    /// Any evaluation failure.
    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError>;

    /// Inequalities `g(x) <= 0` (length `n_ineq`) and optionally their Jacobian (`n_ineq x n`).
    ///
    /// # Errors
    /// Any evaluation failure.
    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError>;

    /// Optional extra objective term `f_extra(x)` (returned) and its gradient (added into the
    /// zeroed `grad`, length `n`). Its curvature is only seen by [`HessianApprox::DampedBfgs`].
    /// Default: none.
    ///
    /// # Errors
    /// Any evaluation failure.
    fn objective_extra(
        &mut self,
        _x: &DVector<f64>,
        _grad: Option<&mut DVector<f64>>,
    ) -> Result<f64, EvalError> {
        Ok(0.0)
    }

    /// Optional simple bounds: write into `lower`/`upper` (length `n`, pre-filled with
    /// `-inf`/`+inf`). Default: unbounded.
    fn variable_bounds(&self, _lower: &mut DVector<f64>, _upper: &mut DVector<f64>) {}
}

/// How a successful solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SqpStatus {
    /// Not finished (only seen in reports of errors raised before the first KKT check).
    Running,
    /// Met `tol_constraint` and `tol_kkt`.
    Converged,
    /// No further progress possible, but met `acceptable_constraint` and `acceptable_kkt`.
    Acceptable,
    /// Stopped at `max_iter` (error).
    IterationLimit,
    /// The line search could not decrease the merit function (error).
    LineSearchFailure,
    /// Stationary point of the constraint violation that is not feasible (error).
    LocallyInfeasible,
}

/// Statistics of one solve (also carried by the errors that end a solve).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpReport {
    /// SQP iterations (accepted steps).
    pub iterations: usize,
    /// Objective `f(x)` at the last iterate.
    pub objective: f64,
    /// Max-norm constraint violation `max(|c|_inf, max(g, 0))` at the last iterate.
    pub constraint_violation: f64,
    /// Scaled stationarity `||grad_L||_inf / max(1, ||grad_f||_inf)` at the last KKT check.
    pub kkt_residual: f64,
    /// Scaled complementarity `max_i mu_i |g_i| / max(1, ||grad_f||_inf)` (incl. bounds).
    pub complementarity: f64,
    /// How the solve ended.
    pub status: SqpStatus,
    /// QP subproblems solved (normal, elastic and second-order correction).
    pub qp_solves: usize,
    /// Clarabel solver constructions (1 per QP shape when the solver is reused).
    pub qp_builds: usize,
    /// QP solutions replaced by their active-set polish (see [`SqpSettings::qp_polish`]).
    pub qp_polished: usize,
    /// Backtracking steps taken in all line searches.
    pub line_search_steps: usize,
    /// Iterations whose step came from the elastic QP.
    pub elastic_steps: usize,
    /// Accepted second-order-correction steps.
    pub soc_steps: usize,
    /// Final l1 penalty parameter `nu`.
    pub penalty: f64,
    /// Problem evaluations (calls of `residuals`; the other functions are called as often).
    pub evaluations: usize,
}

/// A solution returned by [`SqpSolver::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct SqpSolution {
    /// The solution `x` (length `n`).
    pub x: DVector<f64>,
    /// Equality multipliers `lambda` (length `n_eq`), Lagrangian `f + lambda^T c + ...`.
    pub lambda_eq: DVector<f64>,
    /// Inequality multipliers `mu >= 0` (length `n_ineq`).
    pub mu_ineq: DVector<f64>,
    /// Bound multipliers (length `n`): `> 0` at an active upper bound, `< 0` at a lower one.
    pub nu_bounds: DVector<f64>,
    /// Statistics.
    pub report: SqpReport,
}

/// Why a solve failed. No variant carries a solution; the last iterate of a failed solve is
/// available from [`SqpSolver::last_iterate`] for diagnosis.
#[derive(Debug, Error)]
pub enum SqpError {
    /// An argument had the wrong size.
    #[error("`{what}` has wrong size: expected {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// The initial guess contains a NaN or infinity.
    #[error("initial guess x0[{index}] must be finite, got {value}")]
    NonFiniteInitialGuess {
        /// Index into `x0`.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The problem's bounds are inconsistent or NaN.
    #[error(
        "variable bounds at index {index}: expected lower <= upper (no NaN), got [{lower}, {upper}]"
    )]
    InvalidBounds {
        /// Variable index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// [`HessianApprox::GaussNewton`] needs least-squares residuals.
    #[error("hessian = GaussNewton needs n_res > 0; use DampedBfgs for problems without residuals")]
    GaussNewtonWithoutResiduals,
    /// A problem function returned NaN or infinity where a value is required.
    #[error("non-finite value in {what} at iteration {iteration}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// SQP iteration.
        iteration: usize,
    },
    /// A problem evaluation failed.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// Clarabel ended a QP subproblem without a solution (after one retry with a fresh solver).
    #[error(
        "QP subproblem ({which}) failed at iteration {iteration} with clarabel status {status:?}"
    )]
    QpFailure {
        /// `"normal"`, `"elastic"`.
        which: &'static str,
        /// Clarabel's status.
        status: QpStatus,
        /// SQP iteration.
        iteration: usize,
    },
    /// Clarabel rejected the QP data (should not happen; indicates a bug).
    #[error("QP setup failed at iteration {iteration}: {reason}")]
    QpSetup {
        /// SQP iteration.
        iteration: usize,
        /// Clarabel's message.
        reason: String,
    },
    /// The constraints could not be satisfied: stationary point of the violation.
    #[error("locally infeasible: constraint violation {:.3e} cannot be reduced", report.constraint_violation)]
    LocallyInfeasible {
        /// Statistics at the last iterate.
        report: SqpReport,
    },
    /// `max_iter` reached before convergence.
    #[error("iteration limit reached: violation {:.3e}, kkt {:.3e}", report.constraint_violation, report.kkt_residual)]
    IterationLimit {
        /// Statistics at the last iterate.
        report: SqpReport,
    },
    /// The line search failed at a point that is not acceptable.
    #[error("line search failed: violation {:.3e}, kkt {:.3e}", report.constraint_violation, report.kkt_residual)]
    LineSearchFailure {
        /// Statistics at the last iterate.
        report: SqpReport,
    },
}
