//! Trajectory optimisation (the paper's eq. 5–12): one 7th-order polynomial per TO joint,
//! solved by SQP.
//!
//! # Formulation
//!
//! Joint `j` follows `q_j(t) = Ω(t) x_j` (normalised time, see [`crate::poly`]). The 6 boundary
//! conditions per joint (eq. 10: start and end position, velocity and acceleration) are linear,
//! so they are eliminated exactly: `x_j = p_j + N z_j`, where `p_j` is the minimum-jerk
//! polynomial meeting them ([`crate::poly::fit_boundary`]) and the two columns of `N` are
//! `64 s³(1−s)³` and `64 s⁴(1−s)³`, which vanish with their first two derivatives at both
//! ends (the 64 makes one unit of `z` about one radian at mid-horizon). The SQP therefore
//! works on `z` (2 per joint, 10 in all) with no equality constraint left, and every
//! boundary condition holds to rounding by construction.
//!
//! The wheel is held relative to the shank; the base follows from the closed contact chain
//! (wheel rolling without slip, castor on the ground), with velocities and accelerations
//! completed so that `J_c q̈ + J̇_c q̇ = 0` (the paper's contact equality) — see
//! [`crate::sample`].
//!
//! Objective (eq. 12), over the `n` waypoints `t_i = i h`, with `ξ_k = m_k / m` each link's
//! share of the mass and `ẍ_G ∈ ℝ^{n×c}` the link COM accelerations ([`ToObjective`]):
//! - [`ToObjective::Paper`] (the default, eq. 12 as written):
//!   `w_torso Σᵢ θ_torso,ᵢ² + w_x Σᵢ (Σₖ ξₖ ẍᵢₖ)² + w_z Σᵢ (Σₖ ξₖ z̈ᵢₖ)²` — the ξ-weighted **sum** of the link COM
//!   accelerations at each waypoint, squared, which is the whole-body COM acceleration (what
//!   moves the ZMP away from the COM);
//! - [`ToObjective::PerLink`] (the planner's objective before 2026-12-17): `… + w_x Σᵢ Σₖ
//!   (ξₖ ẍᵢₖ)² + w_z Σᵢ Σₖ (ξₖ z̈ᵢₖ)²`, each link's term squared on its own, which also
//!   penalises links accelerating against each other.
//!
//! Inequalities (eq. 11) at the waypoints **and** at `checks_per_interval` points inside each
//! interval (constraints held only at the waypoints are violated in between): the stability
//! quantity (COM x or the multibody ZMP) inside the support segment with a margin; joint
//! position and speed limits; contact-consistent inverse-dynamics torques within the URDF
//! efforts; both normal forces ≥ `min_normal_force`; wheel friction inside its cone. The
//! endpoints are excluded from the optimisation rows (they are fixed by the boundary
//! conditions) but included in the dense check ([`check_plan`]) that every plan passes before
//! it is returned.

pub use aerobot_plan::joint_plan::{JointPlan, PlanEvalError};

use crate::poly::{BoundaryState, FitKind, N_COEFF, PolyBasis, dot, fit_boundary};
use crate::rows::{ContactTorqueRows, OutputRow, support_rows};
use crate::sample::{
    NJ, NY, OUT_COM_X, OUT_LAMBDA, OUT_LINK_ACC, OUT_SUPPORT_MAX, OUT_SUPPORT_MIN, OUT_TAU,
    OUT_TORSO, OUT_ZMP, SampleEvaluator, TO_JOINTS, n_outputs,
};
use crate::sqp::{
    EvalError, HessianApprox, NlpDims, NlpProblem, SqpError, SqpReport, SqpSettings,
    SqpSettingsError, SqpSolver,
};
use aerobot_model::aerobot::NQ;
use aerobot_model::{ClosedChain, ClosureError, ContactModel, Model};
use nalgebra::{DMatrix, DVector};

/// Which quantity must stay inside the support segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StabilityMeasure {
    /// The COM's ground projection (the paper's offline choice).
    #[default]
    ComX,
    /// The multibody ZMP of eq. 1 (angular momentum neglected).
    Zmp,
}

/// The TO objective's COM-acceleration term (eq. 12; see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ToObjective {
    /// `(ẍ_G ξ)ᵀ w₂ (ẍ_G ξ)`: the mass-weighted sum of the link COM accelerations (the
    /// whole-body COM acceleration) squared, per waypoint — the paper's eq. 12 as written.
    #[default]
    Paper,
    /// `Σₖ (ξₖ ẍₖ)² w₂`: each link's mass-weighted COM acceleration squared on its own.
    PerLink,
}

impl ToObjective {
    /// The name used on command lines and in scenarios: `paper`, `per-link`.
    pub fn name(self) -> &'static str {
        match self {
            ToObjective::Paper => "paper",
            ToObjective::PerLink => "per-link",
        }
    }
}

/// Objective weights (eq. 12). Defaults: torso 10 (1/rad²), COM accelerations 1 (s⁴/m²) —
/// a 0.1 rad torso tilt then costs as much as a 0.3 m/s² mass-weighted COM acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToWeights {
    /// `w₁`, on the torso world angle squared.
    pub torso: f64,
    /// `w₂`, on the mass-weighted horizontal link COM accelerations squared.
    pub com_x: f64,
    /// `w₃`, on the mass-weighted vertical link COM accelerations squared.
    pub com_z: f64,
}

impl Default for ToWeights {
    fn default() -> Self {
        ToWeights {
            torso: 10.0,
            com_x: 1.0,
            com_z: 1.0,
        }
    }
}

/// Settings of [`plan_trajectory`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToSettings {
    /// Number of waypoints `n` (≥ 2). Default 10 (the paper).
    pub waypoints: usize,
    /// Waypoint spacing `h` (s). Default 0.1 s, so `T = (n − 1) h = 0.9 s`.
    pub h: f64,
    /// Extra constraint check points inside each interval. Default 4.
    pub checks_per_interval: usize,
    /// Stability quantity. Default [`StabilityMeasure::ComX`].
    pub stability: StabilityMeasure,
    /// Margin kept between the stability quantity and each end of the support segment (m).
    /// Default 0.03 m.
    pub support_margin: f64,
    /// Minimum normal force at each contact (N). Default 30 N (the paper).
    pub min_normal_force: f64,
    /// Objective form. Default [`ToObjective::Paper`].
    pub objective: ToObjective,
    /// Objective weights.
    pub weights: ToWeights,
    /// Dense-check step (s) and tolerance: a returned plan violates no bound by more than
    /// `check_tolerance` (relative) on a grid of `check_dt`. Defaults 1 ms and 2 %.
    pub check_dt: f64,
    /// See `check_dt`.
    pub check_tolerance: f64,
    /// SQP settings. Default: [`SqpSettings::default`] with `tol_kkt` 1e-5, `acceptable_kkt`
    /// 1e-3, at most 60 iterations, and the Hessian [`HessianApprox::GaussNewtonSecant`] with
    /// an adaptive Levenberg factor (`levenberg_decrease` 0.5 down to `levenberg_min` 1e-8,
    /// from [`PAPER_LEVENBERG`] with the paper's objective). The same optimum as the plain
    /// Gauss-Newton path (`hessian: HessianApprox::GaussNewton, levenberg_decrease: 1.0`,
    /// the default before 2026-12-17, still selectable) in fewer iterations: measured on the
    /// `replan` request with eq. 12, 11 SQP iterations instead of 29 (34 from the previous
    /// default's stand-up state); on the stand-up, 7 either way.
    pub sqp: SqpSettings,
}

impl Default for ToSettings {
    fn default() -> Self {
        ToSettings {
            waypoints: 10,
            h: 0.1,
            checks_per_interval: 4,
            stability: StabilityMeasure::ComX,
            support_margin: 0.03,
            min_normal_force: 30.0,
            objective: ToObjective::Paper,
            weights: ToWeights::default(),
            check_dt: 1e-3,
            check_tolerance: 0.02,
            sqp: SqpSettings {
                tol_kkt: 1e-5,
                acceptable_kkt: 1e-3,
                max_iter: 60,
                hessian: HessianApprox::GaussNewtonSecant,
                levenberg_decrease: 0.5,
                levenberg_min: 1e-8,
                ..SqpSettings::default()
            },
        }
    }
}

/// An invalid [`ToSettings`] field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToSettingsError {
    /// A numeric field out of range (NaN included).
    #[error("TO setting `{field}` = {value}: expected {expected}")]
    Field {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The SQP settings.
    #[error(transparent)]
    Sqp(#[from] SqpSettingsError),
}

impl ToSettings {
    /// The horizon `T = (n − 1) h` (s).
    pub fn duration(&self) -> f64 {
        (self.waypoints.max(1) - 1) as f64 * self.h
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), ToSettingsError> {
        let field = |ok: bool, field: &'static str, value: f64, expected: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(ToSettingsError::Field {
                    field,
                    value,
                    expected,
                })
            }
        };
        field(
            self.waypoints >= 2,
            "waypoints",
            self.waypoints as f64,
            "an integer >= 2",
        )?;
        field(
            self.h.is_finite() && self.h > 0.0,
            "h",
            self.h,
            "a finite duration > 0 s",
        )?;
        field(
            self.checks_per_interval <= 50,
            "checks_per_interval",
            self.checks_per_interval as f64,
            "an integer <= 50",
        )?;
        field(
            self.support_margin.is_finite() && self.support_margin >= 0.0,
            "support_margin",
            self.support_margin,
            "a finite margin >= 0 m",
        )?;
        field(
            self.min_normal_force.is_finite() && self.min_normal_force >= 0.0,
            "min_normal_force",
            self.min_normal_force,
            "a finite force >= 0 N",
        )?;
        for (name, w) in [
            ("weights.torso", self.weights.torso),
            ("weights.com_x", self.weights.com_x),
            ("weights.com_z", self.weights.com_z),
        ] {
            field(w.is_finite() && w >= 0.0, name, w, "a finite weight >= 0")?;
        }
        field(
            self.check_dt.is_finite() && self.check_dt > 0.0,
            "check_dt",
            self.check_dt,
            "a finite step > 0 s",
        )?;
        field(
            self.check_tolerance.is_finite() && self.check_tolerance >= 0.0,
            "check_tolerance",
            self.check_tolerance,
            "a finite fraction >= 0",
        )?;
        self.sqp.validate()?;
        Ok(())
    }
}

/// What to plan: from `q0` (moving with `v0`, `a0` — zeros for the paper's static start) to
/// the static pose `qn`. Only the TO joints of `v0`, `a0`, `qn` are used; the base follows from
/// the contacts and the wheel is held at `q0`'s angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToRequest {
    /// Start configuration (closed chain).
    pub q0: [f64; NQ],
    /// Start velocity.
    pub v0: [f64; NQ],
    /// Start acceleration.
    pub a0: [f64; NQ],
    /// Target configuration (its TO joints).
    pub qn: [f64; NQ],
}

impl ToRequest {
    /// A static start at `q0` toward `qn`.
    pub fn at_rest(q0: [f64; NQ], qn: [f64; NQ]) -> Self {
        ToRequest {
            q0,
            v0: [0.0; NQ],
            a0: [0.0; NQ],
            qn,
        }
    }
}

/// The worst values of a plan on a dense time grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanCheck {
    /// Grid points checked.
    pub samples: usize,
    /// `max |τ_i| / effort_i` (≤ 1 within limits).
    pub max_torque_ratio: f64,
    /// Minimum wheel normal force (N).
    pub min_wheel_normal: f64,
    /// Minimum castor normal force (N).
    pub min_castor_normal: f64,
    /// `max |f_x| / (μ f_z)` at the wheel (≤ 1 inside the cone).
    pub max_friction_ratio: f64,
    /// Minimum distance of the stability quantity inside the support segment (m; negative =
    /// outside).
    pub min_support_margin: f64,
    /// Minimum distance of the ZMP inside the support segment (m), whatever the measure.
    pub min_zmp_margin: f64,
    /// `max |ZMP − COM x|` (m).
    pub max_zmp_com_gap: f64,
    /// `max |torso world angle|` (rad).
    pub max_torso_tilt: f64,
    /// Largest excursion beyond a joint position limit (rad; 0 within limits).
    pub max_limit_excess: f64,
    /// `max |q̇_j| / v_max_j`.
    pub max_speed_ratio: f64,
    /// Largest contact-height error of the closed chain (m).
    pub max_contact_error: f64,
}

/// Evaluates `plan` every `dt` seconds (endpoints included).
pub fn check_plan(
    model: &Model,
    contacts: &ContactModel,
    plan: &JointPlan,
    settings: &ToSettings,
    dt: f64,
) -> Result<PlanCheck, PlanEvalError> {
    let mut ev = SampleEvaluator::<0>::new(model, contacts, &plan.q0);
    let mut out = vec![0.0; n_outputs(model)];
    let steps = (plan.duration / dt).ceil() as usize;
    let mut c = PlanCheck {
        samples: 0,
        max_torque_ratio: 0.0,
        min_wheel_normal: f64::INFINITY,
        min_castor_normal: f64::INFINITY,
        max_friction_ratio: 0.0,
        min_support_margin: f64::INFINITY,
        min_zmp_margin: f64::INFINITY,
        max_zmp_com_gap: 0.0,
        max_torso_tilt: 0.0,
        max_limit_excess: 0.0,
        max_speed_ratio: 0.0,
        max_contact_error: 0.0,
    };
    for i in 0..=steps {
        let t = (i as f64 * dt).min(plan.duration);
        let y = plan.joint_state(t)?;
        ev.eval(&y, &mut out)?;
        c.samples += 1;
        for (k, &j) in model.actuated.iter().enumerate() {
            c.max_torque_ratio = c
                .max_torque_ratio
                .max(out[OUT_TAU + k].abs() / model.joints[j].limits.effort);
        }
        let [fz, fx, fc] = [out[OUT_LAMBDA], out[OUT_LAMBDA + 1], out[OUT_LAMBDA + 2]];
        c.min_wheel_normal = c.min_wheel_normal.min(fz);
        c.min_castor_normal = c.min_castor_normal.min(fc);
        c.max_friction_ratio = c
            .max_friction_ratio
            .max(fx.abs() / (contacts.mu * fz.max(1e-9)));
        let (lo, hi) = (out[OUT_SUPPORT_MIN], out[OUT_SUPPORT_MAX]);
        let xs = match settings.stability {
            StabilityMeasure::ComX => out[OUT_COM_X],
            StabilityMeasure::Zmp => out[OUT_ZMP],
        };
        c.min_support_margin = c.min_support_margin.min((xs - lo).min(hi - xs));
        c.min_zmp_margin = c
            .min_zmp_margin
            .min((out[OUT_ZMP] - lo).min(hi - out[OUT_ZMP]));
        c.max_zmp_com_gap = c.max_zmp_com_gap.max((out[OUT_ZMP] - out[OUT_COM_X]).abs());
        c.max_torso_tilt = c.max_torso_tilt.max(out[OUT_TORSO].abs());
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            let l = model.joints[j].limits;
            c.max_limit_excess = c.max_limit_excess.max(y[k] - l.upper).max(l.lower - y[k]);
            c.max_speed_ratio = c.max_speed_ratio.max(y[NJ + k].abs() / l.velocity);
        }
        let res = ev.contact_residual();
        c.max_contact_error = c.max_contact_error.max(res[0].abs()).max(res[2].abs());
        ev.predict_base(((i + 1) as f64 * dt).min(plan.duration) - t);
    }
    Ok(c)
}

impl PlanCheck {
    /// The first bound violated by more than `tol` (relative), as a message.
    pub fn violation(&self, settings: &ToSettings, tol: f64) -> Option<String> {
        let f = settings.min_normal_force;
        if self.max_torque_ratio > 1.0 + tol {
            return Some(format!(
                "torque at {:.1} % of the effort limit",
                100.0 * self.max_torque_ratio
            ));
        }
        if self.min_wheel_normal < f * (1.0 - tol) || self.min_castor_normal < f * (1.0 - tol) {
            return Some(format!(
                "normal force down to {:.1} N (wheel) / {:.1} N (castor), minimum {f} N",
                self.min_wheel_normal, self.min_castor_normal
            ));
        }
        if self.max_friction_ratio > 1.0 + tol {
            return Some(format!(
                "wheel friction at {:.1} % of the cone",
                100.0 * self.max_friction_ratio
            ));
        }
        if self.min_support_margin < settings.support_margin * (1.0 - tol) - 1e-9 {
            return Some(format!(
                "support margin down to {:.4} m, required {} m",
                self.min_support_margin, settings.support_margin
            ));
        }
        if self.max_speed_ratio > 1.0 + tol {
            return Some(format!(
                "joint speed at {:.1} % of its limit",
                100.0 * self.max_speed_ratio
            ));
        }
        if self.max_limit_excess > tol * 0.05 {
            return Some(format!(
                "joint position {:.4} rad beyond its limit",
                self.max_limit_excess
            ));
        }
        if self.max_contact_error > 1e-3 {
            return Some(format!(
                "contact height error {:.2e} m",
                self.max_contact_error
            ));
        }
        None
    }
}

/// A solved plan with its solver report and dense check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToSolution {
    /// The plan.
    pub plan: JointPlan,
    /// SQP statistics.
    pub report: SqpReport,
    /// Worst values on the dense grid.
    pub check: PlanCheck,
}

/// Why no plan was returned.
#[derive(Debug, thiserror::Error)]
pub enum ToError {
    /// Invalid settings.
    #[error(transparent)]
    Settings(#[from] ToSettingsError),
    /// The request is malformed.
    #[error("TO request: {0}")]
    Request(String),
    /// The start or end configuration cannot keep both contacts on the ground.
    #[error("TO request: the {which} pose cannot keep both contacts on the ground: {source}")]
    Pose {
        /// `start` or `end`.
        which: &'static str,
        /// Why.
        source: ClosureError,
    },
    /// The SQP failed (infeasible, iteration limit, QP failure, ...).
    #[error("trajectory optimisation failed: {0}")]
    Sqp(#[from] SqpError),
    /// The solved plan violates a bound on the dense check.
    #[error("trajectory optimisation converged but the plan fails the dense check: {what}")]
    DenseCheck {
        /// What is violated.
        what: String,
        /// The worst values.
        check: Box<PlanCheck>,
    },
    /// Evaluating the plan failed.
    #[error(transparent)]
    Eval(#[from] PlanEvalError),
}

/// Null-space basis of the boundary conditions, in normalised time: `64 s³(1−s)³` and
/// `64 s⁴(1−s)³`.
const NULL_BASIS: [[f64; N_COEFF]; 2] = [
    [0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0],
];
/// Free variables per joint.
const NZ_PER_JOINT: usize = 2;
/// Number of SQP variables.
pub const NZ: usize = NJ * NZ_PER_JOINT;
/// Inequality rows per check time.
const ROWS_PER_TIME: usize = 38;

/// The TO as an [`NlpProblem`] over the null-space coordinates `z`.
struct ToProblem<'a> {
    ev: SampleEvaluator<NZ>,
    settings: &'a ToSettings,
    particular: [[f64; N_COEFF]; NJ],
    /// Per time: t, is it a waypoint, is it an inequality time, `dΩ⁽ᵈ⁾·N` (3 × 2), `Ω⁽ᵈ⁾` rows.
    times: Vec<TimePoint>,
    n_res: usize,
    n_ineq: usize,
    xi: Vec<f64>,
    limits: [(f64, f64, f64, f64); NJ],
    /// The `z` the outputs were last evaluated at (valid when `cache_valid`).
    cache_z: DVector<f64>,
    cache_valid: bool,
    cache_jac: bool,
    /// The stability rows, then the contact and torque rows (written torques first).
    support: [OutputRow; 2],
    rows: ContactTorqueRows,
    outs: Vec<Vec<f64>>,
    jacs: Vec<DMatrix<f64>>,
}

#[derive(Debug, Clone)]
struct TimePoint {
    waypoint: bool,
    inequality: bool,
    rows: [[f64; N_COEFF]; 3],
    /// `g[d][k] = Ω⁽ᵈ⁾(t) · N_k`.
    g: [[f64; NZ_PER_JOINT]; 3],
    /// `dy/dz` (the seed of the sample's derivatives): `seed[d·NJ + j][2j + k] = g[d][k]`.
    seed: [[f64; NZ]; NY],
}

impl<'a> ToProblem<'a> {
    fn new(
        model: &Model,
        contacts: &ContactModel,
        request: &ToRequest,
        settings: &'a ToSettings,
    ) -> Result<Self, ToError> {
        let duration = settings.duration();
        let basis = PolyBasis::new(duration).map_err(PlanEvalError::from)?;
        let mut particular = [[0.0; N_COEFF]; NJ];
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            let start = BoundaryState {
                q: request.q0[j],
                qd: request.v0[j],
                qdd: request.a0[j],
            };
            particular[k] = fit_boundary(
                &basis,
                start,
                BoundaryState::at_rest(request.qn[j]),
                FitKind::MinJerk,
            )
            .map_err(|e| ToError::Request(e.to_string()))?;
        }
        let per = settings.checks_per_interval + 1;
        let n_times = (settings.waypoints - 1) * per + 1;
        let mut times = Vec::with_capacity(n_times);
        for i in 0..n_times {
            let t = duration * i as f64 / (n_times - 1) as f64;
            let rows = basis.boundary_rows(t).map_err(PlanEvalError::from)?;
            let mut g = [[0.0; NZ_PER_JOINT]; 3];
            for d in 0..3 {
                for k in 0..NZ_PER_JOINT {
                    g[d][k] = dot(&rows[d], &NULL_BASIS[k]);
                }
            }
            let mut seed = [[0.0; NZ]; NY];
            for j in 0..NJ {
                for d in 0..3 {
                    for k in 0..NZ_PER_JOINT {
                        seed[d * NJ + j][NZ_PER_JOINT * j + k] = g[d][k];
                    }
                }
            }
            times.push(TimePoint {
                waypoint: i % per == 0,
                inequality: i != 0 && i != n_times - 1,
                rows,
                g,
                seed,
            });
        }
        let nf = model.frames.len();
        let n_res = settings.waypoints
            * match settings.objective {
                ToObjective::Paper => 3,
                ToObjective::PerLink => 1 + 2 * nf,
            };
        let n_ineq = times.iter().filter(|t| t.inequality).count() * ROWS_PER_TIME;
        let total = model.total_mass();
        let xi = model
            .frames
            .iter()
            .map(|f| f.inertia.mass / total)
            .collect();
        let mut limits = [(0.0, 0.0, 0.0, 0.0); NJ];
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            let l = model.joints[j].limits;
            limits[k] = (l.lower, l.upper, l.velocity, l.effort);
        }
        let n_out = n_outputs(model);
        Ok(ToProblem {
            ev: SampleEvaluator::new(model, contacts, &request.q0),
            settings,
            particular,
            outs: vec![vec![0.0; n_out]; times.len()],
            jacs: vec![DMatrix::zeros(n_out, NZ); times.len()],
            times,
            n_res,
            n_ineq,
            xi,
            limits,
            cache_z: DVector::zeros(NZ),
            cache_valid: false,
            cache_jac: false,
            support: support_rows(
                match settings.stability {
                    StabilityMeasure::ComX => OUT_COM_X,
                    StabilityMeasure::Zmp => OUT_ZMP,
                },
                settings.support_margin,
            ),
            rows: ContactTorqueRows::new(
                model,
                contacts,
                settings.min_normal_force,
                settings.min_normal_force,
                1.0,
            ),
        })
    }

    /// The coefficients for `z`.
    fn coeffs(&self, z: &[f64]) -> [[f64; N_COEFF]; NJ] {
        let mut c = self.particular;
        for j in 0..NJ {
            for k in 0..NZ_PER_JOINT {
                for p in 0..N_COEFF {
                    c[j][p] += z[NZ_PER_JOINT * j + k] * NULL_BASIS[k][p];
                }
            }
        }
        c
    }

    fn y_at(&self, coeffs: &[[f64; N_COEFF]; NJ], tp: &TimePoint) -> [f64; NY] {
        let mut y = [0.0; NY];
        for j in 0..NJ {
            for d in 0..3 {
                y[d * NJ + j] = dot(&coeffs[j], &tp.rows[d]);
            }
        }
        y
    }

    /// Evaluates every time point at `z` (and the Jacobians w.r.t. `z` if asked), cached.
    fn ensure(&mut self, z: &DVector<f64>, with_jac: bool) -> Result<(), EvalError> {
        if self.cache_valid && self.cache_z == *z && (self.cache_jac || !with_jac) {
            return Ok(());
        }
        self.cache_valid = false;
        let coeffs = self.coeffs(z.as_slice());
        for i in 0..self.times.len() {
            let y = self.y_at(&coeffs, &self.times[i]);
            let out = &mut self.outs[i];
            if with_jac {
                self.ev
                    .eval_with_derivatives(&y, &self.times[i].seed, out, &mut self.jacs[i])
                    .map_err(|e| EvalError::source("sample", e))?;
            } else {
                self.ev
                    .eval(&y, out)
                    .map_err(|e| EvalError::source("sample", e))?;
            }
        }
        self.cache_z.copy_from(z);
        self.cache_valid = true;
        self.cache_jac = with_jac;
        Ok(())
    }
}

impl NlpProblem for ToProblem<'_> {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: NZ,
            n_res: self.n_res,
            n_eq: 0,
            n_ineq: self.n_ineq,
        }
    }

    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        self.ensure(x, jac.is_some())?;
        let w = self.settings.weights;
        let (wt, wx, wz) = (w.torso.sqrt(), w.com_x.sqrt(), w.com_z.sqrt());
        let nf = self.xi.len();
        let mut row = 0;
        for (i, tp) in self.times.iter().enumerate() {
            if !tp.waypoint {
                continue;
            }
            let out = &self.outs[i];
            let put = |row: usize,
                       scale: f64,
                       idx: usize,
                       r: &mut DVector<f64>,
                       jac: &mut Option<&mut DMatrix<f64>>| {
                r[row] = scale * out[idx];
                if let Some(j) = jac.as_deref_mut() {
                    for c in 0..NZ {
                        j[(row, c)] = scale * self.jacs[i][(idx, c)];
                    }
                }
            };
            put(row, wt, OUT_TORSO, r, &mut jac);
            row += 1;
            if self.settings.objective == ToObjective::Paper {
                // (ẍ_G ξ): the mass-weighted sum over the links, x and z.
                for (axis, scale) in [(0, wx), (1, wz)] {
                    let mut v = 0.0;
                    for k in 0..nf {
                        v += self.xi[k] * out[OUT_LINK_ACC + 2 * k + axis];
                    }
                    r[row] = scale * v;
                    if let Some(j) = jac.as_deref_mut() {
                        for c in 0..NZ {
                            let mut d = 0.0;
                            for k in 0..nf {
                                d += self.xi[k] * self.jacs[i][(OUT_LINK_ACC + 2 * k + axis, c)];
                            }
                            j[(row, c)] = scale * d;
                        }
                    }
                    row += 1;
                }
                continue;
            }
            for k in 0..nf {
                put(row, wx * self.xi[k], OUT_LINK_ACC + 2 * k, r, &mut jac);
                put(
                    row + 1,
                    wz * self.xi[k],
                    OUT_LINK_ACC + 2 * k + 1,
                    r,
                    &mut jac,
                );
                row += 2;
            }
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
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        self.ensure(x, jac.is_some())?;
        let coeffs = self.coeffs(x.as_slice());
        let mut row = 0;
        for (i, tp) in self.times.iter().enumerate() {
            if !tp.inequality {
                continue;
            }
            let (out, oj) = (&self.outs[i], &self.jacs[i]);
            let rows = self
                .support
                .iter()
                .chain(&self.rows.torque)
                .chain(&self.rows.contact);
            for r in rows {
                r.write(out, oj, NZ, row, g, &mut jac);
                row += 1;
            }
            // Joint position and speed limits: linear in z, exact.
            let y = self.y_at(&coeffs, tp);
            for j in 0..NJ {
                let (lo, hi, vmax, _) = self.limits[j];
                for (d, value, scale, bound) in [
                    (0, y[j], 1.0, hi),
                    (0, y[j], -1.0, -lo),
                    (1, y[NJ + j], 1.0 / vmax, 1.0),
                    (1, y[NJ + j], -1.0 / vmax, 1.0),
                ] {
                    g[row] = scale * value - bound;
                    if let Some(jm) = jac.as_deref_mut() {
                        for k in 0..NZ_PER_JOINT {
                            jm[(row, NZ_PER_JOINT * j + k)] = scale * tp.g[d][k];
                        }
                    }
                    row += 1;
                }
            }
        }
        debug_assert_eq!(row, self.n_ineq);
        Ok(())
    }
}

/// Floor of the Gauss-Newton Levenberg regularisation ([`SqpSettings::levenberg`]) with
/// [`ToObjective::Paper`]. The paper's objective has two COM residuals per waypoint, so joint
/// motions that leave the whole-body COM acceleration unchanged are nearly free in the
/// Gauss-Newton model, and its steps along them are rejected by the nonlinear constraints:
/// measured on the stand-up, 60 iterations without converging at the SQP's default 1e-8,
/// 7 at 1e-5 (same optimum as damped BFGS to 1e-10). The regularisation changes the steps,
/// not the KKT conditions of the optimum. The per-link objective keeps the SQP's setting.
/// With an adaptive factor ([`SqpSettings::levenberg_decrease`] < 1, the default) this is the
/// factor of the first iteration, halved after every full step down to
/// [`SqpSettings::levenberg_min`]: a fixed 1e-5 over-damps the directions the paper's
/// objective barely sees, and the re-plan then converged linearly (34 iterations).
pub const PAPER_LEVENBERG: f64 = 1e-5;

/// Largest constraint violation (the SQP's max-norm, in the constraints' own units: N, rad,
/// rad/s, m) of an unconverged SQP iterate that [`plan_trajectory`] still turns into a plan,
/// subject to the dense check.
pub const ACCEPT_VIOLATION: f64 = 1e-6;

/// Plans a trajectory from `request.q0` to `request.qn` (the TO of eq. 5–12) and checks it
/// densely. The start and end configurations must have both contacts on the ground (their base
/// coordinates are re-solved from their joints).
pub fn plan_trajectory(
    model: &Model,
    contacts: &ContactModel,
    request: &ToRequest,
    settings: &ToSettings,
) -> Result<ToSolution, ToError> {
    settings.validate()?;
    for (name, v) in [
        ("q0", &request.q0),
        ("v0", &request.v0),
        ("a0", &request.a0),
        ("qn", &request.qn),
    ] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(ToError::Request(format!(
                "{name}[{i}] = {} is not finite",
                v[i]
            )));
        }
    }
    let mut chain = ClosedChain::new(model, contacts, &request.q0);
    let mut q0 = request.q0;
    chain
        .solve_position(model, contacts, &mut q0)
        .map_err(|source| ToError::Pose {
            which: "start",
            source,
        })?;
    let mut qn = request.qn;
    qn[aerobot_model::aerobot::WHEEL] = q0[aerobot_model::aerobot::WHEEL];
    chain
        .solve_position(model, contacts, &mut qn)
        .map_err(|source| ToError::Pose {
            which: "end",
            source,
        })?;
    let req = ToRequest { q0, qn, ..*request };
    let mut problem = ToProblem::new(model, contacts, &req, settings)?;
    let mut sqp = settings.sqp;
    if settings.objective == ToObjective::Paper {
        sqp.levenberg = sqp.levenberg.max(PAPER_LEVENBERG);
    }
    let mut solver = SqpSolver::new(sqp).map_err(ToSettingsError::from)?;
    let z0 = DVector::zeros(NZ);
    // A feasible iterate that merely stopped short of optimality (iteration limit or a stalled
    // line search) is still a plan that keeps every constraint: for a re-plan from a moving
    // state a feasible, slightly suboptimal plan beats none. It is accepted only below
    // [`ACCEPT_VIOLATION`] and only if the dense check below passes; its report says how it
    // ended.
    let (x, report) = match solver.solve(&mut problem, &z0) {
        Ok(solution) => (solution.x, solution.report),
        Err(e) => match (&e, solver.last_iterate()) {
            (
                SqpError::IterationLimit { report } | SqpError::LineSearchFailure { report },
                Some(x),
            ) if report.constraint_violation <= ACCEPT_VIOLATION => (x.clone(), *report),
            _ => return Err(e.into()),
        },
    };
    let plan = JointPlan {
        duration: settings.duration(),
        coeffs: problem.coeffs(x.as_slice()),
        q0,
        qn,
    };
    let check = check_plan(model, contacts, &plan, settings, settings.check_dt)?;
    if let Some(what) = check.violation(settings, settings.check_tolerance) {
        return Err(ToError::DenseCheck {
            what,
            check: Box::new(check),
        });
    }
    Ok(ToSolution {
        plan,
        report,
        check,
    })
}
