//! The pure planning function: a [`PlanRequest`] in, a [`Plan`] out. No clock, no I/O; the
//! service layer stamps the header's `seq`, `wall_ns` and the plan's `solve_time_ns`.

use aerobot_model::aerobot::{BASE_PITCH, BASE_Z, HIP_FRAME, NQ, WHEEL, sitting_pose};
use aerobot_model::{
    ClosedChain, ClosureError, ContactModel, Data, Model, center_of_mass_position,
    forward_kinematics,
};
use aerobot_msgs::{
    EnumValueError, MotionMethod, MotionTarget, Plan, PlanRequest, PlanStatus, ProfileName,
};
use aerobot_plan_codec::{encode_com_profile, encode_joint_plan, profile_kind};
use aerobot_planner::com_profile::{
    ComConfigError, ComProfile, ComProfileConfig, ComProfileSolver, ComSolveError,
};
use aerobot_planner::final_pose::{
    FinalPoseError, FinalPoseSettings, PoseTarget, optimise_final_pose,
};
use aerobot_planner::sample::TO_JOINTS;
use aerobot_planner::sqp::SqpError;
use aerobot_planner::to::{ToError, ToRequest, ToSettings, ToSettingsError, plan_trajectory};

/// Settings of every solver the planner runs (defaults: each solver's documented defaults).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlannerSettings {
    /// Final-pose optimiser (targets `Stand` and `Height`).
    pub final_pose: FinalPoseSettings,
    /// Trajectory optimisation (method `To`).
    pub to: ToSettings,
    /// COM profile solver (methods `Tsid`, `TsidImproved`).
    pub com: ComProfileConfig,
}

/// Why a [`Planner`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PlannerError {
    /// The TO settings are out of range.
    #[error("planner settings: {0}")]
    ToSettings(#[from] ToSettingsError),
    /// The COM profile settings are out of range.
    #[error("planner settings: {0}")]
    ComSettings(#[from] ComConfigError),
    /// The model's sitting pose (target `Sit`) cannot be computed.
    #[error("planner: the model's sitting pose cannot be computed: {0}")]
    SittingPose(String),
}

/// A malformed [`PlanRequest`]: names the field and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// An enum field holds an unknown value.
    #[error("request field `{field}`: {source}")]
    Enum {
        /// `target`, `method` or `profile`.
        field: &'static str,
        /// The value and the valid range.
        source: EnumValueError,
    },
    /// A state entry is NaN or infinite.
    #[error("request field `{field}[{index}]` = {value}: expected a finite number")]
    NonFinite {
        /// `q0`, `v0` or `a0`.
        field: &'static str,
        /// Index into the 9-vector.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The hip height of a `Height` target is not finite and positive.
    #[error("request field `height` = {0}: expected a finite hip height > 0 m")]
    Height(f64),
}

/// Why a request produced no plan. [`PlanError::status`] gives the wire status.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The request is malformed.
    #[error("invalid request: {0}")]
    Request(#[from] RequestError),
    /// The final-pose optimiser failed (targets `Stand`, `Height`).
    #[error(transparent)]
    FinalPose(#[from] FinalPoseError),
    /// The sitting joints cannot be closed from the current wheel and base (target `Sit`).
    #[error("sit target: the sitting joints cannot keep both contacts on the ground: {0}")]
    SitClosure(ClosureError),
    /// The trajectory optimisation failed (method `To`).
    #[error(transparent)]
    To(#[from] ToError),
    /// The COM profile solver failed (methods `Tsid`, `TsidImproved`).
    #[error("COM profile: {0}")]
    Com(#[from] ComSolveError),
}

impl PlanError {
    /// The wire status of this failure: `InvalidRequest` for malformed requests,
    /// `Infeasible` when no plan meets the constraints (final pose not found, target pose not
    /// closable, TO locally infeasible or failing the dense check, COM profile out of reach),
    /// `SolverFailure` otherwise (iteration limits, QP failures, bad settings).
    pub fn status(&self) -> PlanStatus {
        match self {
            PlanError::Request(_) => PlanStatus::InvalidRequest,
            PlanError::FinalPose(FinalPoseError::Sqp(_) | FinalPoseError::Start(_)) => {
                PlanStatus::Infeasible
            }
            PlanError::FinalPose(
                FinalPoseError::Settings { .. } | FinalPoseError::SqpSettings(_),
            ) => PlanStatus::SolverFailure,
            PlanError::SitClosure(_) => PlanStatus::Infeasible,
            PlanError::To(e) => match e {
                ToError::Sqp(SqpError::LocallyInfeasible { .. })
                | ToError::DenseCheck { .. }
                | ToError::Pose { .. } => PlanStatus::Infeasible,
                ToError::Request(_) => PlanStatus::InvalidRequest,
                ToError::Sqp(_) | ToError::Settings(_) | ToError::Eval(_) => {
                    PlanStatus::SolverFailure
                }
            },
            PlanError::Com(e) => match e {
                ComSolveError::Infeasible { .. } => PlanStatus::Infeasible,
                ComSolveError::NonFinite { .. } => PlanStatus::InvalidRequest,
                _ => PlanStatus::SolverFailure,
            },
        }
    }
}

/// What a plan's summary numbers are made of (for logs and the CLI; not on the wire).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanDetails {
    /// Hip (torso joint origin) height of the target pose (m), once it was computed.
    pub target_hip_height: Option<f64>,
    /// SQP iterations of the final-pose optimiser (0 for `Sit`, which needs none).
    pub final_pose_iterations: usize,
    /// The ratios `worst_ratio` is the maximum of, by name (each ≤ 1 within its bound):
    /// TO: `torque` (|τ|/effort), `speed` (|q̇|/v_max), `friction` (|f_x|/(μ f_z)), `normal`
    /// (minimum normal force / lowest normal force); COM: `accel` (peak |z̈| / bound),
    /// `liftoff` (most negative z̈ / lift-off bound).
    pub ratios: Vec<(&'static str, f64)>,
}

/// The planner: the robot model, the target poses' workspaces and the COM solver, built once.
#[derive(Debug)]
pub struct Planner {
    model: Model,
    contacts: ContactModel,
    data: Data,
    settings: PlannerSettings,
    com: ComProfileSolver,
    sitting: [f64; NQ],
    hip_frame: Option<usize>,
}

impl Planner {
    /// Validates the settings, sets up the COM solver and computes the sitting pose.
    pub fn new(
        model: Model,
        contacts: ContactModel,
        settings: PlannerSettings,
    ) -> Result<Self, PlannerError> {
        settings.to.validate()?;
        let com = ComProfileSolver::new(settings.com)?;
        let mut data = Data::new(&model);
        let sitting = sitting_pose(&model, &contacts, &mut data)
            .map_err(|e| PlannerError::SittingPose(e.to_string()))?;
        Ok(Planner {
            hip_frame: model.frame_id(HIP_FRAME),
            model,
            contacts,
            data,
            settings,
            com,
            sitting,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The sitting pose (closed chain, wheel at the origin), the usual start of a plan.
    pub fn sitting_pose(&self) -> [f64; NQ] {
        self.sitting
    }

    /// The settings.
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// Plans `request`; never panics. On failure the plan carries the status
    /// ([`PlanError::status`]) and the error text in `message`. `id`, `method` and
    /// `header.source_seq` (= the request's `header.seq`) are always filled; the rest of the
    /// header and `solve_time_ns` are left at 0 for the caller.
    pub fn plan(&mut self, request: &PlanRequest) -> Plan {
        self.plan_with_details(request).0
    }

    /// [`Self::plan`] plus the numbers behind its summary.
    pub fn plan_with_details(&mut self, request: &PlanRequest) -> (Plan, PlanDetails) {
        let mut details = PlanDetails::default();
        let mut plan = match self.try_plan(request, &mut details) {
            Ok(plan) => plan,
            Err(e) => {
                let mut p = Plan {
                    status: e.status().into(),
                    ..Plan::default()
                };
                p.set_message(&e.to_string());
                p
            }
        };
        plan.id = request.id;
        plan.method = request.method;
        plan.header.source_seq = request.header.seq;
        (plan, details)
    }

    fn try_plan(
        &mut self,
        request: &PlanRequest,
        details: &mut PlanDetails,
    ) -> Result<Plan, PlanError> {
        let parsed = validate(request)?;
        let q0 = request.q0;
        let qn = self.target_pose(&q0, parsed.target, request, details)?;
        details.target_hip_height = self.hip_height(&qn);
        let mut plan = Plan {
            status: PlanStatus::Ok.into(),
            ..Plan::default()
        };
        match parsed.method {
            MotionMethod::To => {
                let to_request = ToRequest {
                    q0,
                    v0: request.v0,
                    a0: request.a0,
                    qn,
                };
                let sol =
                    plan_trajectory(&self.model, &self.contacts, &to_request, &self.settings.to)?;
                encode_joint_plan(&sol.plan, &mut plan);
                plan.iterations = u32::try_from(sol.report.iterations).unwrap_or(u32::MAX);
                plan.objective = sol.report.objective;
                let c = &sol.check;
                let min_normal = c.min_wheel_normal.min(c.min_castor_normal);
                let normal = if min_normal > 0.0 {
                    self.settings.to.min_normal_force / min_normal
                } else {
                    f64::INFINITY
                };
                details.ratios = vec![
                    ("torque", c.max_torque_ratio),
                    ("speed", c.max_speed_ratio),
                    ("friction", c.max_friction_ratio),
                    ("normal", normal),
                ];
            }
            MotionMethod::Tsid | MotionMethod::TsidImproved => {
                let start = center_of_mass_position(&self.model, &mut self.data, &q0);
                let (x0, z0) = (start.x, start.y);
                let z1 = center_of_mass_position(&self.model, &mut self.data, &qn).y;
                let kind = profile_kind(parsed.profile);
                let profile = self.com.solve(kind, x0, z0, z1)?;
                encode_com_profile(&profile, &mut plan);
                plan.q0 = q0;
                plan.qn = qn;
                // The COM QP reports no iteration count; the objective is ∫ z̈² dt.
                plan.iterations = 0;
                plan.objective = accel_integral(&profile);
                let limits = self.com.config().limits(kind);
                let cfg = self.com.config();
                let lower = (-cfg.gravity + cfg.liftoff_margin).max(-limits.accel_max);
                let (zdd_min, _) = profile.accel_range();
                details.ratios = vec![
                    ("accel", profile.peak_abs_accel() / limits.accel_max),
                    ("liftoff", (zdd_min / lower).max(0.0)),
                ];
            }
        }
        plan.worst_ratio = details.ratios.iter().map(|r| r.1).fold(0.0, f64::max);
        Ok(plan)
    }

    /// The static pose the motion ends in (closed chain, wheel at `q0`'s angle).
    fn target_pose(
        &mut self,
        q0: &[f64; NQ],
        target: MotionTarget,
        request: &PlanRequest,
        details: &mut PlanDetails,
    ) -> Result<[f64; NQ], PlanError> {
        let pose_target = match target {
            MotionTarget::Sit => return self.posture_target(q0, &self.sitting),
            MotionTarget::Pose => return self.posture_target(q0, &request.qn),
            MotionTarget::Stand => PoseTarget::Tallest,
            MotionTarget::Height => PoseTarget::HipHeight(request.height),
        };
        let pose = optimise_final_pose(
            &self.model,
            &self.contacts,
            q0,
            pose_target,
            &self.settings.final_pose,
        )?;
        details.final_pose_iterations = pose.report.iterations;
        Ok(pose.q)
    }

    /// `q0` with the TO joints of `pose` (the sitting pose, or a request's end pose), the base
    /// re-closed from `q0`'s wheel and base (`pose`'s base height and pitch as Newton's start).
    fn posture_target(&self, q0: &[f64; NQ], pose: &[f64; NQ]) -> Result<[f64; NQ], PlanError> {
        let mut qn = *q0;
        for &j in &TO_JOINTS {
            qn[j] = pose[j];
        }
        qn[WHEEL] = q0[WHEEL];
        qn[BASE_Z] = pose[BASE_Z];
        qn[BASE_PITCH] = pose[BASE_PITCH];
        let mut chain = ClosedChain::new(&self.model, &self.contacts, q0);
        chain
            .solve_position(&self.model, &self.contacts, &mut qn)
            .map_err(PlanError::SitClosure)?;
        Ok(qn)
    }

    fn hip_height(&mut self, q: &[f64; NQ]) -> Option<f64> {
        let k = self.hip_frame?;
        forward_kinematics(&self.model, &mut self.data, q);
        Some(self.data.o_m_f[k].translation.y)
    }
}

/// The request's enums, decoded.
struct ParsedRequest {
    target: MotionTarget,
    method: MotionMethod,
    profile: ProfileName,
}

/// Checks every field of `request` (enums known, state finite, height for `Height`).
pub fn validate_request(request: &PlanRequest) -> Result<(), RequestError> {
    validate(request).map(|_| ())
}

fn validate(r: &PlanRequest) -> Result<ParsedRequest, RequestError> {
    let target = MotionTarget::try_from(r.target).map_err(|source| RequestError::Enum {
        field: "target",
        source,
    })?;
    let method = MotionMethod::try_from(r.method).map_err(|source| RequestError::Enum {
        field: "method",
        source,
    })?;
    let profile = ProfileName::try_from(r.profile).map_err(|source| RequestError::Enum {
        field: "profile",
        source,
    })?;
    for (field, v) in [("q0", &r.q0), ("v0", &r.v0), ("a0", &r.a0), ("qn", &r.qn)] {
        if let Some(index) = v.iter().position(|x| !x.is_finite()) {
            return Err(RequestError::NonFinite {
                field,
                index,
                value: v[index],
            });
        }
    }
    if target == MotionTarget::Height && !(r.height.is_finite() && r.height > 0.0) {
        return Err(RequestError::Height(r.height));
    }
    Ok(ParsedRequest {
        target,
        method,
        profile,
    })
}

/// `∫₀ᵀ z̈² dt` (m²/s³), exact: `z̈` is quadratic on each segment and the 3-point
/// Gauss–Legendre rule integrates the quartic `z̈²` exactly.
pub fn accel_integral(profile: &ComProfile) -> f64 {
    const NODES: [(f64, f64); 3] = [
        (-0.774_596_669_241_483_4, 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        (0.774_596_669_241_483_4, 5.0 / 9.0),
    ];
    let h = profile.segment_duration();
    let mut sum = 0.0;
    for k in 0..profile.n_segments() {
        let mid = (k as f64 + 0.5) * h;
        for (x, w) in NODES {
            let zdd = profile.eval(mid + 0.5 * h * x).map_or(0.0, |r| r.zdd);
            sum += w * zdd * zdd;
        }
    }
    0.5 * h * sum
}
