//! The planning problems the planner's speed is measured on: the final pose, the TO stand-up
//! (final pose + SQP, at the paper's constraint density and every 5 ms, with either
//! objective), the `replan` experiment's re-plan from a moving state, and the fast COM
//! profile from sitting. Built once from a model ([`StandardProblems::new`]), solved on
//! demand ([`StandardProblems::solve`]), so the criterion bench (`benches/trajectory.rs`) and
//! `aerobot-planner bench` time the same requests. No clock: callers time `solve`.

use aerobot_model::aerobot::{CastorContactError, NQ, sitting_pose};
use aerobot_model::{ClosedChain, ContactModel, Data, Model, center_of_mass_position};
use thiserror::Error;

use crate::com_profile::{
    ComConfigError, ComProfileConfig, ComProfileKind, ComProfileSolver, ComQpMethod, ComSolveError,
};
use crate::final_pose::{FinalPoseError, FinalPoseSettings, PoseTarget, optimise_final_pose};
use crate::sqp::SqpSettings;
use crate::to::{PlanEvalError, ToError, ToObjective, ToRequest, ToSettings, plan_trajectory};

/// Time into the first stand-up at which the re-plan starts (s): the `replan` experiment's.
pub const REPLAN_AT: f64 = 0.2;
/// Hip height the re-plan goes to (m): the `replan` experiment's.
pub const REPLAN_HIP_HEIGHT: f64 = 0.75;
/// Constraint checks per waypoint interval that put them every 5 ms with 10 waypoints
/// (9 intervals × 20 + 1 = 181 check times).
pub const CHECKS_EVERY_5MS: usize = 19;

/// One of the measured problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// The tallest final pose from sitting.
    FinalPose,
    /// The stand-up from sitting: the final pose, then the TO.
    StandUp {
        /// The TO objective.
        objective: ToObjective,
        /// Constraint checks per waypoint interval (4: the default; [`CHECKS_EVERY_5MS`]).
        checks_per_interval: usize,
    },
    /// The re-plan from the first stand-up's state at [`REPLAN_AT`] to a
    /// [`REPLAN_HIP_HEIGHT`] hip: the final pose at that height, then the TO from the moving
    /// state.
    Replan {
        /// The TO objective.
        objective: ToObjective,
    },
    /// The fast vertical COM profile from sitting to the tallest pose (the COM solver alone).
    ComProfileFast {
        /// The QP method.
        method: ComQpMethod,
    },
}

impl Problem {
    /// The problems of the planner-speed table, in its order.
    pub const TABLE: [Problem; 8] = [
        Problem::StandUp {
            objective: ToObjective::Paper,
            checks_per_interval: 4,
        },
        Problem::StandUp {
            objective: ToObjective::PerLink,
            checks_per_interval: 4,
        },
        Problem::StandUp {
            objective: ToObjective::Paper,
            checks_per_interval: CHECKS_EVERY_5MS,
        },
        Problem::FinalPose,
        Problem::Replan {
            objective: ToObjective::Paper,
        },
        Problem::Replan {
            objective: ToObjective::PerLink,
        },
        Problem::ComProfileFast {
            method: ComQpMethod::ActiveSet,
        },
        Problem::ComProfileFast {
            method: ComQpMethod::Clarabel,
        },
    ];
}

/// Why [`StandardProblems::new`] or [`StandardProblems::solve`] failed.
#[derive(Debug, Error)]
pub enum ProblemError {
    /// The sitting pose (the start of every problem) could not be found.
    #[error("sitting pose: {0}")]
    Sitting(#[from] CastorContactError),
    /// A final pose failed.
    #[error("final pose: {0}")]
    FinalPose(#[from] FinalPoseError),
    /// A TO failed.
    #[error("trajectory optimisation: {0}")]
    To(#[from] ToError),
    /// The first stand-up's state at [`REPLAN_AT`] could not be evaluated.
    #[error("state of the first stand-up at {REPLAN_AT} s: {0}")]
    State(#[from] PlanEvalError),
    /// The COM solver could not be set up.
    #[error(transparent)]
    ComConfig(#[from] ComConfigError),
    /// The COM profile failed.
    #[error("COM profile: {0}")]
    Com(#[from] ComSolveError),
}

/// The problems' inputs, computed once.
#[derive(Debug)]
pub struct StandardProblems {
    model: Model,
    contacts: ContactModel,
    sit: [f64; NQ],
    final_pose: FinalPoseSettings,
    /// `(q, v, a)` of the first stand-up at [`REPLAN_AT`].
    replan_state: ([f64; NQ], [f64; NQ], [f64; NQ]),
    /// COM `(x, z)` sitting and standing.
    com: (f64, f64, f64),
    com_solver: ComProfileSolver,
    /// The SQP settings of the timed TOs ([`Self::set_sqp`]).
    sqp: SqpSettings,
}

impl StandardProblems {
    /// Sets the problems up on `model` with the default settings (one stand-up is solved to
    /// find the re-plan's start state).
    ///
    /// # Errors
    /// [`ProblemError`] if the sitting pose, the final pose, the first TO or the COM solver
    /// fails.
    pub fn new(model: Model, contacts: ContactModel) -> Result<Self, ProblemError> {
        let mut data = Data::new(&model);
        let sit = sitting_pose(&model, &contacts, &mut data)?;
        let final_pose = FinalPoseSettings::default();
        let stand = optimise_final_pose(&model, &contacts, &sit, PoseTarget::Tallest, &final_pose)?;
        let first = plan_trajectory(
            &model,
            &contacts,
            &ToRequest::at_rest(sit, stand.q),
            &ToSettings::default(),
        )?
        .plan;
        let mut chain = ClosedChain::new(&model, &contacts, &first.q0);
        let (mut q, mut v, mut a) = (first.q0, [0.0; NQ], [0.0; NQ]);
        first.full_state(
            &mut chain, &model, &contacts, REPLAN_AT, &mut q, &mut v, &mut a,
        )?;
        let c0 = center_of_mass_position(&model, &mut data, &sit);
        let c1 = center_of_mass_position(&model, &mut data, &stand.q);
        let com_solver = ComProfileSolver::new(ComProfileConfig::default())?;
        Ok(Self {
            model,
            contacts,
            sit,
            final_pose,
            replan_state: (q, v, a),
            com: (c0.x, c0.y, c1.y),
            com_solver,
            sqp: ToSettings::default().sqp,
        })
    }

    /// The SQP settings of the timed TOs (stand-ups and re-plan), e.g. another
    /// [`crate::sqp::HessianApprox`]. Default: [`ToSettings::default`]'s. The re-plan's start
    /// state stays that of the default stand-up, so every setting times the same request.
    pub fn set_sqp(&mut self, sqp: SqpSettings) {
        self.sqp = sqp;
    }

    /// Solves `problem` once; returns the SQP iterations of its TO (0 for the final pose and
    /// the COM profile).
    ///
    /// # Errors
    /// [`ProblemError`] naming the stage that failed.
    pub fn solve(&mut self, problem: Problem) -> Result<usize, ProblemError> {
        let (model, contacts) = (&self.model, &self.contacts);
        match problem {
            Problem::FinalPose => {
                optimise_final_pose(
                    model,
                    contacts,
                    &self.sit,
                    PoseTarget::Tallest,
                    &self.final_pose,
                )?;
                Ok(0)
            }
            Problem::StandUp {
                objective,
                checks_per_interval,
            } => {
                let pose = optimise_final_pose(
                    model,
                    contacts,
                    &self.sit,
                    PoseTarget::Tallest,
                    &self.final_pose,
                )?;
                let settings = ToSettings {
                    objective,
                    checks_per_interval,
                    sqp: self.sqp,
                    ..ToSettings::default()
                };
                let solution = plan_trajectory(
                    model,
                    contacts,
                    &ToRequest::at_rest(self.sit, pose.q),
                    &settings,
                )?;
                Ok(solution.report.iterations)
            }
            Problem::Replan { objective } => {
                let (q0, v0, a0) = self.replan_state;
                let pose = optimise_final_pose(
                    model,
                    contacts,
                    &q0,
                    PoseTarget::HipHeight(REPLAN_HIP_HEIGHT),
                    &self.final_pose,
                )?;
                let request = ToRequest {
                    q0,
                    v0,
                    a0,
                    qn: pose.q,
                };
                let settings = ToSettings {
                    objective,
                    sqp: self.sqp,
                    ..ToSettings::default()
                };
                Ok(plan_trajectory(model, contacts, &request, &settings)?
                    .report
                    .iterations)
            }
            Problem::ComProfileFast { method } => {
                let (x0, z0, z1) = self.com;
                self.com_solver
                    .solve_with(ComProfileKind::Fast, x0, z0, z1, method)?;
                Ok(0)
            }
        }
    }
}
