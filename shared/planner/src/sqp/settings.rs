//! SQP settings with documented defaults and validation.

use thiserror::Error;

/// Hessian model of the QP subproblem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianApprox {
    /// `H = J_r^T J_r + mu I`, `mu = levenberg * max(1, max_i (J_r^T J_r)_ii)`. Cheap and
    /// robust for sum-of-squares objectives; ignores the curvature of `f_extra` and of the
    /// constraints. Needs `n_res > 0`.
    #[default]
    GaussNewton,
    /// Powell-damped BFGS approximation of the Hessian of the Lagrangian (start `I`, scaled by
    /// `y^T y / s^T y` after the first step; damping keeps it positive definite). For objectives
    /// that are not a pure sum of squares.
    DampedBfgs,
    /// Gauss-Newton plus a structured secant correction: `H = J_r^T J_r + A + mu I`, where `A`
    /// approximates the curvature Gauss-Newton leaves out, `sum_i r_i ∇²r_i + sum_j z_j
    /// ∇²(c, g)_j` (residual and constraint curvature), from the change of the Jacobians along
    /// each accepted step: `A s ≈ y# = (J_r⁺ − J_r)^T r⁺ + (J_c⁺ − J_c)^T lambda + (J_g⁺ −
    /// J_g)^T mu` (the Dennis–Gay–Welsch update of NL2SOL, with its sizing; `A` starts at 0,
    /// so the first step is the Gauss-Newton one). When `J_r^T J_r + A + mu I` is not positive
    /// definite the step falls back to Gauss-Newton. Needs `n_res > 0`. The TO's default
    /// (with an adaptive Levenberg factor, see [`SqpSettings::levenberg_decrease`]).
    GaussNewtonSecant,
}

impl HessianApprox {
    /// The name used on command lines: `gauss-newton`, `damped-bfgs`, `gauss-newton-secant`.
    pub fn name(self) -> &'static str {
        match self {
            HessianApprox::GaussNewton => "gauss-newton",
            HessianApprox::DampedBfgs => "damped-bfgs",
            HessianApprox::GaussNewtonSecant => "gauss-newton-secant",
        }
    }
}

/// Solver of the normal (and second-order-correction) QP subproblems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpSolverKind {
    /// The dense dual active-set method of Goldfarb and Idnani (exact active set, no
    /// allocation), falling back to clarabel when it fails or finds the QP infeasible (clarabel
    /// then certifies the infeasibility that switches the SQP to its elastic mode). Far faster
    /// for few variables and many rows (the TO: 10 × ~1700). The default.
    #[default]
    ActiveSet,
    /// Clarabel's interior-point method for every QP (the planner's solver before
    /// 2026-12-17; the elastic QPs always use it).
    Clarabel,
}

/// SQP settings. Build with `SqpSettings::default()` and struct update syntax; checked by
/// [`super::SqpSolver::new`] (and [`SqpSettings::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// Maximum SQP iterations. Default 100 (the TO converges in ~10-30).
    pub max_iter: usize,
    /// Max-norm constraint violation tolerance (units of `c`, `g`). Default 1e-8.
    pub tol_constraint: f64,
    /// Scaled stationarity and complementarity tolerance. Default 1e-6.
    pub tol_kkt: f64,
    /// Violation tolerance accepted when no further progress is possible. Default 1e-6.
    pub acceptable_constraint: f64,
    /// KKT tolerance accepted when no further progress is possible. Default 1e-4.
    pub acceptable_kkt: f64,
    /// Hessian model. Default [`HessianApprox::GaussNewton`].
    pub hessian: HessianApprox,
    /// Relative Levenberg regularisation of the Gauss-Newton Hessian (see
    /// [`HessianApprox::GaussNewton`]); `>= 0`. Default 1e-8.
    pub levenberg: f64,
    /// Adaptive Levenberg factor (Gauss-Newton Hessians): after each step accepted at full
    /// length the factor is multiplied by `levenberg_decrease` (down to `levenberg_min`),
    /// after a shortened step divided by it (up to `levenberg`). In `(0, 1]`; default 1 (the
    /// factor stays `levenberg`, the solver before 2026-12-17).
    pub levenberg_decrease: f64,
    /// Smallest adapted Levenberg factor (`>= 0`; see `levenberg_decrease`). Default 1e-8.
    pub levenberg_min: f64,
    /// Step box `||p||_inf <= max_step` (units of `x`); keeps QPs bounded. Default 10.
    pub max_step: f64,
    /// Armijo sufficient-decrease fraction in `(0, 0.5)`. Default 1e-4.
    pub armijo: f64,
    /// Backtracking factor in `(0, 1)`. Default 0.5.
    pub backtrack: f64,
    /// Smallest step length before the line search fails, in `(0, 1)`. Default 1e-10.
    pub min_step_length: f64,
    /// Try one second-order-correction step when the full step is rejected. Default true.
    pub second_order_correction: bool,
    /// Initial l1 penalty `nu` (> 0). Default 1.
    pub penalty_initial: f64,
    /// Additive floor of the penalty update `nu >= 1.1 ||z||_inf + penalty_floor` (> 0).
    /// Default 1e-2.
    pub penalty_floor: f64,
    /// Largest elastic penalty `rho` tried before declaring local infeasibility (> penalty
    /// initial). Default 1e8.
    pub penalty_max: f64,
    /// Keep one clarabel solver per QP shape and refill it with `update_P/q/A/b` instead of
    /// rebuilding every iteration (the pattern is dense and fixed). A failed reused solve is
    /// retried once with a fresh solver. Default true.
    pub reuse_qp_solver: bool,
    /// Polish each normal/second-order-correction QP solution on its active set (exact KKT
    /// solve, kept only if primal and dual feasible within `min(sqrt(qp_tol), 1e-6)`), so that
    /// linearised constraints hold to rounding rather than to the interior-point tolerance.
    /// Default true.
    pub qp_polish: bool,
    /// Solver of the normal QPs. Default [`QpSolverKind::ActiveSet`].
    pub qp_solver: QpSolverKind,
    /// With [`QpSolverKind::ActiveSet`]: each normal QP of a solve first adds the rows active
    /// in the previous one (while they are violated), then the most violated row, instead of
    /// always the most violated row (`false`, the solver before 2026-12-17). The QP optimum
    /// is the same (to rounding); the active-set work per QP falls (measured on the TO
    /// stand-up: from 18–22 additions and drops per QP to a few). Default true.
    pub qp_warm_start: bool,
    /// Clarabel iteration limit per QP. Default 200.
    pub qp_max_iter: u32,
    /// Clarabel gap and feasibility tolerance (`tol_gap_abs`, `tol_gap_rel`, `tol_feas`) in
    /// `(0, 1e-3]`. Default 1e-9.
    pub qp_tol: f64,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_constraint: 1e-8,
            tol_kkt: 1e-6,
            acceptable_constraint: 1e-6,
            acceptable_kkt: 1e-4,
            hessian: HessianApprox::GaussNewton,
            levenberg: 1e-8,
            levenberg_decrease: 1.0,
            levenberg_min: 1e-8,
            max_step: 10.0,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step_length: 1e-10,
            second_order_correction: true,
            penalty_initial: 1.0,
            penalty_floor: 1e-2,
            penalty_max: 1e8,
            reuse_qp_solver: true,
            qp_polish: true,
            qp_solver: QpSolverKind::ActiveSet,
            qp_warm_start: true,
            qp_max_iter: 200,
            qp_tol: 1e-9,
        }
    }
}

/// An invalid [`SqpSettings`] field.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("sqp setting `{field}` = {value}: expected {expected}")]
pub struct SqpSettingsError {
    /// The field name.
    pub field: &'static str,
    /// The rejected value (as f64).
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

fn check(
    ok: bool,
    field: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), SqpSettingsError> {
    if ok {
        Ok(())
    } else {
        Err(SqpSettingsError {
            field,
            value,
            expected,
        })
    }
}

impl SqpSettings {
    /// Checks every field; comparisons are written so that NaN fails.
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), SqpSettingsError> {
        let pos = |v: f64| v > 0.0 && v.is_finite();
        check(self.max_iter >= 1, "max_iter", self.max_iter as f64, ">= 1")?;
        check(
            pos(self.tol_constraint),
            "tol_constraint",
            self.tol_constraint,
            "finite > 0",
        )?;
        check(pos(self.tol_kkt), "tol_kkt", self.tol_kkt, "finite > 0")?;
        check(
            pos(self.acceptable_constraint) && self.acceptable_constraint >= self.tol_constraint,
            "acceptable_constraint",
            self.acceptable_constraint,
            "finite >= tol_constraint",
        )?;
        check(
            pos(self.acceptable_kkt) && self.acceptable_kkt >= self.tol_kkt,
            "acceptable_kkt",
            self.acceptable_kkt,
            "finite >= tol_kkt",
        )?;
        check(
            self.levenberg >= 0.0 && self.levenberg.is_finite(),
            "levenberg",
            self.levenberg,
            "finite >= 0",
        )?;
        check(
            self.levenberg_decrease > 0.0 && self.levenberg_decrease <= 1.0,
            "levenberg_decrease",
            self.levenberg_decrease,
            "in (0, 1]",
        )?;
        check(
            self.levenberg_min >= 0.0 && self.levenberg_min.is_finite(),
            "levenberg_min",
            self.levenberg_min,
            "finite >= 0",
        )?;
        check(pos(self.max_step), "max_step", self.max_step, "finite > 0")?;
        check(
            self.armijo > 0.0 && self.armijo < 0.5,
            "armijo",
            self.armijo,
            "in (0, 0.5)",
        )?;
        check(
            self.backtrack > 0.0 && self.backtrack < 1.0,
            "backtrack",
            self.backtrack,
            "in (0, 1)",
        )?;
        check(
            self.min_step_length > 0.0 && self.min_step_length < 1.0,
            "min_step_length",
            self.min_step_length,
            "in (0, 1)",
        )?;
        check(
            pos(self.penalty_initial),
            "penalty_initial",
            self.penalty_initial,
            "finite > 0",
        )?;
        check(
            pos(self.penalty_floor),
            "penalty_floor",
            self.penalty_floor,
            "finite > 0",
        )?;
        check(
            pos(self.penalty_max) && self.penalty_max > self.penalty_initial,
            "penalty_max",
            self.penalty_max,
            "finite > penalty_initial",
        )?;
        check(
            self.qp_max_iter >= 1,
            "qp_max_iter",
            f64::from(self.qp_max_iter),
            ">= 1",
        )?;
        check(
            self.qp_tol > 0.0 && self.qp_tol <= 1e-3,
            "qp_tol",
            self.qp_tol,
            "in (0, 1e-3]",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(SqpSettings::default().validate(), Ok(()));
    }

    #[test]
    fn nan_and_out_of_range_fields_are_named() {
        let base = SqpSettings::default();
        let cases: [(SqpSettings, &str); 8] = [
            (
                SqpSettings {
                    tol_kkt: f64::NAN,
                    ..base
                },
                "tol_kkt",
            ),
            (
                SqpSettings {
                    tol_constraint: 0.0,
                    ..base
                },
                "tol_constraint",
            ),
            (
                SqpSettings {
                    levenberg: f64::NAN,
                    ..base
                },
                "levenberg",
            ),
            (
                SqpSettings {
                    armijo: 0.7,
                    ..base
                },
                "armijo",
            ),
            (
                SqpSettings {
                    backtrack: f64::NAN,
                    ..base
                },
                "backtrack",
            ),
            (
                SqpSettings {
                    max_step: f64::INFINITY,
                    ..base
                },
                "max_step",
            ),
            (
                SqpSettings {
                    acceptable_kkt: 1e-9,
                    ..base
                },
                "acceptable_kkt",
            ),
            (
                SqpSettings {
                    max_iter: 0,
                    ..base
                },
                "max_iter",
            ),
        ];
        for (settings, field) in cases {
            let err = settings.validate().unwrap_err();
            assert_eq!(err.field, field);
            assert!(err.to_string().contains(field));
        }
    }
}
