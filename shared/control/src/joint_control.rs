//! The joint-space controllers: `hold` (contact-consistent gravity compensation + joint PD,
//! wheel braked) and `track-to` (inverse dynamics + PD along a TO joint plan). Pure: time is
//! an argument; no allocation per tick.

use crate::inverse_dynamics::{
    GainError, IdError, IdSolution, Mat3x9, Mat9, PdGains, Vec9, VecU, projected_inverse_dynamics,
};
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ClosedChain, ContactModel, Data, Model, compute_all_terms};
use aerobot_planner::to::{JointPlan, PlanEvalError};

/// Why a joint controller produced no command.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum JointControlError {
    /// The measured state contains NaN or infinity.
    #[error("non-finite measured {0}")]
    NonFiniteState(&'static str),
    /// The inverse dynamics failed.
    #[error(transparent)]
    Id(#[from] IdError),
    /// The plan could not be evaluated.
    #[error(transparent)]
    Plan(#[from] PlanEvalError),
}

/// One tick's command and what it was computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCommand {
    /// Torque command (N m), actuator order, saturated at the efforts.
    pub tau: [f64; NU],
    /// Feed-forward torque and the contact forces it implies.
    pub feed_forward: IdSolution,
    /// Desired configuration, velocity, acceleration.
    pub q_d: [f64; NQ],
    /// Desired velocity.
    pub v_d: [f64; NQ],
    /// Desired acceleration.
    pub a_d: [f64; NQ],
}

/// Inverse dynamics + PD on the joints; sized once for the model.
#[derive(Debug, Clone)]
pub struct JointController {
    model: Model,
    contacts: ContactModel,
    data: Data,
    chain: ClosedChain,
    gains: PdGains,
    actuated: [usize; NU],
    effort: [f64; NU],
}

impl JointController {
    /// A controller for Aerobot's `model` (nu = 6) with `gains`.
    pub fn new(
        model: &Model,
        contacts: &ContactModel,
        q_ref: &[f64; NQ],
        gains: PdGains,
    ) -> Result<Self, GainError> {
        gains.validate()?;
        let mut actuated = [0; NU];
        let mut effort = [0.0; NU];
        for (k, &j) in model.actuated.iter().take(NU).enumerate() {
            actuated[k] = j;
            effort[k] = model.joints[j].limits.effort;
        }
        Ok(JointController {
            model: model.clone(),
            contacts: contacts.clone(),
            data: Data::new(model),
            chain: ClosedChain::new(model, contacts, q_ref),
            gains,
            actuated,
            effort,
        })
    }

    /// Anchors the plan's closed chain: call when a new plan starts.
    pub fn start_plan(&mut self, plan: &JointPlan) {
        self.chain
            .set_rolling_reference(&self.model, &self.contacts, &plan.q0);
    }

    fn terms(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
    ) -> Result<(Mat9, Vec9, Mat3x9), JointControlError> {
        if !q.iter().all(|x| x.is_finite()) {
            return Err(JointControlError::NonFiniteState("q"));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(JointControlError::NonFiniteState("v"));
        }
        compute_all_terms(&self.model, &self.contacts, &mut self.data, q, v);
        let m = Mat9::from_fn(|r, c| self.data.m[(r, c)]);
        let h = Vec9::from_fn(|r, _| self.data.nle[r]);
        let jc = Mat3x9::from_fn(|r, c| self.data.jc[(r, c)]);
        Ok((m, h, jc))
    }

    fn command(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        q_d: [f64; NQ],
        v_d: [f64; NQ],
        a_d: [f64; NQ],
    ) -> Result<JointCommand, JointControlError> {
        let (m, h, jc) = self.terms(q, v)?;
        let ff = projected_inverse_dynamics(&m, &h, &jc, &Vec9::from(a_d), &self.actuated)?;
        let u: VecU = ff.tau + self.gains.feedback(&self.actuated, &q_d, q, &v_d, v);
        let mut tau = [0.0; NU];
        for k in 0..NU {
            tau[k] = u[k].clamp(-self.effort[k], self.effort[k]);
        }
        Ok(JointCommand {
            tau,
            feed_forward: ff,
            q_d,
            v_d,
            a_d,
        })
    }

    /// `hold`: keeps the joints at `q_hold` with zero velocity (the wheel braked at its held
    /// angle), with the contact-consistent torques of `q̈_d = 0` as feed-forward (gravity and
    /// velocity terms compensated).
    pub fn hold(
        &mut self,
        q_hold: &[f64; NQ],
        q: &[f64; NQ],
        v: &[f64; NQ],
    ) -> Result<JointCommand, JointControlError> {
        self.command(q, v, *q_hold, [0.0; NQ], [0.0; NQ])
    }

    /// `track-to`: follows `plan` at `t` seconds after its start (held at its end pose after
    /// the horizon); the desired base follows from the closed chain.
    pub fn track(
        &mut self,
        plan: &JointPlan,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
    ) -> Result<JointCommand, JointControlError> {
        let mut q_d = *q;
        let (mut v_d, mut a_d) = ([0.0; NQ], [0.0; NQ]);
        plan.full_state(
            &mut self.chain,
            &self.model,
            &self.contacts,
            t,
            &mut q_d,
            &mut v_d,
            &mut a_d,
        )?;
        self.command(q, v, q_d, v_d, a_d)
    }
}
