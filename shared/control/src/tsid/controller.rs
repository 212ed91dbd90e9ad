//! The 1 kHz TSID controller: formulation + solvers + fallback, sized once.

use super::formulation::{TaskErrors, TsidFormulation, TsidReference, TsidSettings, dims};
use super::{X_LAMBDA, X_QDD, X_TAU};
use crate::inverse_dynamics::PdGains;
use crate::joint_control::JointController;
use crate::solvers::{ActiveSetSolver, ClarabelSolver, QpError};
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ContactModel, Data, Model, compute_all_terms};

/// Which path produced the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolvePath {
    /// The allocation-free active-set solver (the default).
    ActiveSet = 0,
    /// Clarabel, after the active-set solver failed.
    Clarabel = 1,
    /// Both failed: the last good command blended into `hold`.
    Fallback = 2,
}

/// Why a tick fell back.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TsidFault {
    /// The measured state contains NaN or infinity.
    #[error("non-finite measured state")]
    NonFiniteState,
    /// Both solvers failed; the active-set solver's error.
    #[error("QP failed: {0}")]
    Qp(QpError),
    /// The solution contains NaN or infinity.
    #[error("non-finite QP solution")]
    NonFiniteSolution,
}

/// One tick's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsidOutput {
    /// Torque command (N m), actuator order; always finite and within the efforts.
    pub tau: [f64; NU],
    /// Planned accelerations (zeros on the fallback path).
    pub qdd: [f64; NQ],
    /// Planned contact forces (N).
    pub lambda: [f64; 3],
    /// Path taken.
    pub path: SolvePath,
    /// Why the tick fell back, if it did.
    pub error: Option<TsidFault>,
    /// Solver iterations.
    pub iterations: u32,
    /// Active inequality rows (bitmask).
    pub active: u64,
    /// Task errors.
    pub errors: TaskErrors,
    /// Consecutive fallback ticks.
    pub fallback_ticks: u32,
}

/// TSID with its solvers and fallback.
#[derive(Debug)]
pub struct TsidController {
    model: Model,
    contacts: ContactModel,
    data: Data,
    formulation: TsidFormulation,
    active_set: ActiveSetSolver,
    clarabel: ClarabelSolver,
    hold: JointController,
    last_good: Option<[f64; NU]>,
    hold_pose: [f64; NQ],
    fallback_ticks: u32,
    effort: [f64; NU],
    /// Per-tick decay of the last good command in the fallback blend (0..1). Default 0.98:
    /// after 50 ms the command is ~36 % last good, 64 % hold.
    pub fallback_decay: f64,
}

impl TsidController {
    /// Builds the controller (all workspaces sized here).
    pub fn new(
        model: &Model,
        contacts: &ContactModel,
        q_ref: &[f64; NQ],
        settings: TsidSettings,
    ) -> Result<Self, super::constraints::ConstraintSettingsError> {
        let formulation = TsidFormulation::new(model, contacts, settings)?;
        let hold = match JointController::new(model, contacts, q_ref, PdGains::PAPER) {
            Ok(h) => h,
            Err(_) => unreachable!("the paper's gains are valid"),
        };
        let mut effort = [0.0; NU];
        for (k, &j) in model.actuated.iter().take(NU).enumerate() {
            effort[k] = model.joints[j].limits.effort;
        }
        Ok(TsidController {
            model: model.clone(),
            contacts: contacts.clone(),
            data: Data::new(model),
            formulation,
            active_set: ActiveSetSolver::new(dims()),
            clarabel: ClarabelSolver::new(dims()),
            hold,
            last_good: None,
            hold_pose: *q_ref,
            fallback_ticks: 0,
            effort,
            fallback_decay: 0.98,
        })
    }

    /// The formulation (and its QP of the last tick).
    pub fn formulation(&self) -> &TsidFormulation {
        &self.formulation
    }

    /// Mutable access for tests that perturb the QP (e.g. make it infeasible).
    pub fn formulation_mut(&mut self) -> &mut TsidFormulation {
        &mut self.formulation
    }

    /// Builds the QP for `(q, v)` at time `t` and returns its task errors (no solve).
    pub fn assemble(
        &mut self,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        reference: &TsidReference,
    ) -> TaskErrors {
        self.assemble_with(t, q, v, reference, &[0.0; NQ])
    }

    /// [`Self::assemble`] with the external generalized force `external` in the dynamics.
    pub fn assemble_with(
        &mut self,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        reference: &TsidReference,
        external: &[f64; NQ],
    ) -> TaskErrors {
        compute_all_terms(&self.model, &self.contacts, &mut self.data, q, v);
        self.formulation
            .update(t, &self.data, q, v, reference, external)
    }

    /// One tick: assemble, solve, fall back if needed.
    pub fn update(
        &mut self,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        reference: &TsidReference,
    ) -> TsidOutput {
        self.update_with(t, q, v, reference, &[0.0; NQ])
    }

    /// [`Self::update`] with the external generalized force `external` (N, N m; the observer's
    /// estimate) in the dynamics, so that the contact constraints hold for the pushed robot.
    pub fn update_with(
        &mut self,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        reference: &TsidReference,
        external: &[f64; NQ],
    ) -> TsidOutput {
        let finite = q.iter().chain(v.iter()).chain(external.iter());
        if !finite.into_iter().all(|x| x.is_finite()) {
            return self.fallback(q, v, Some(TsidFault::NonFiniteState), TaskErrors::default());
        }
        let errors = self.assemble_with(t, q, v, reference, external);
        self.solve_assembled(q, v, errors)
    }

    /// Solves the QP currently in the formulation (after [`Self::assemble`]).
    pub fn solve_assembled(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        errors: TaskErrors,
    ) -> TsidOutput {
        let problem = &self.formulation.problem;
        let (result, path) = match self.active_set.solve(problem) {
            Ok(sol) => (Ok(sol), SolvePath::ActiveSet),
            Err(first) => match self.clarabel.solve(problem) {
                Ok(sol) => (Ok(sol), SolvePath::Clarabel),
                Err(_) => (Err(first), SolvePath::Fallback),
            },
        };
        let sol = match result {
            Ok(sol) => sol,
            Err(e) => return self.fallback(q, v, Some(TsidFault::Qp(e)), errors),
        };
        let mut out = TsidOutput {
            tau: [0.0; NU],
            qdd: [0.0; NQ],
            lambda: [0.0; 3],
            path,
            error: None,
            iterations: sol.iterations,
            active: sol.active_mask().unwrap_or(u64::MAX),
            errors,
            fallback_ticks: 0,
        };
        for k in 0..NU {
            out.tau[k] = sol.x[X_TAU + k];
        }
        for i in 0..NQ {
            out.qdd[i] = sol.x[X_QDD + i];
        }
        for k in 0..3 {
            out.lambda[k] = sol.x[X_LAMBDA + k];
        }
        if !out.tau.iter().all(|x| x.is_finite()) {
            return self.fallback(q, v, Some(TsidFault::NonFiniteSolution), errors);
        }
        for k in 0..NU {
            out.tau[k] = out.tau[k].clamp(-self.effort[k], self.effort[k]);
        }
        self.last_good = Some(out.tau);
        self.hold_pose = *q;
        self.fallback_ticks = 0;
        out
    }

    /// The last good command blended into `hold` at the pose of the last good tick; finite
    /// whatever the state.
    fn fallback(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        error: Option<TsidFault>,
        errors: TaskErrors,
    ) -> TsidOutput {
        self.fallback_ticks = self.fallback_ticks.saturating_add(1);
        let hold = self.hold.hold(&self.hold_pose, q, v).map(|c| c.tau).ok();
        let alpha = self.fallback_decay.powi(self.fallback_ticks as i32);
        let mut tau = [0.0; NU];
        for k in 0..NU {
            let h = hold.map_or(0.0, |h| h[k]);
            let l = self.last_good.map_or(h, |l| l[k]);
            let u = alpha * l + (1.0 - alpha) * h;
            tau[k] = if u.is_finite() {
                u.clamp(-self.effort[k], self.effort[k])
            } else {
                0.0
            };
        }
        TsidOutput {
            tau,
            qdd: [0.0; NQ],
            lambda: [0.0; 3],
            path: SolvePath::Fallback,
            error,
            iterations: 0,
            active: 0,
            errors,
            fallback_ticks: self.fallback_ticks,
        }
    }
}
