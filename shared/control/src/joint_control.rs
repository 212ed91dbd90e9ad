//! The joint-space controllers: `hold` (contact-consistent gravity compensation + joint PD,
//! wheel braked) and `track-to` (inverse dynamics + PD along a TO joint plan). Pure: time is
//! an argument; no allocation per tick.
//!
//! Both take the external generalized force the observer estimates (zeros: the paper's
//! dynamics) and a [`WheelCommand`]: the paper's wheel PD, a yielding wheel, or a wanted wheel
//! acceleration clamped to what the contacts allow (see [`crate::balance`]).

use crate::inverse_dynamics::{
    GainError, IdError, IdSolution, Mat3x9, Mat9, PdGains, Vec9, VecU, projected_inverse_dynamics,
};
use aerobot_model::aerobot::{NQ, NU, WHEEL};
use aerobot_model::{ClosedChain, ContactModel, Data, Model, compute_all_terms};
use aerobot_plan::joint_plan::{JointPlan, PlanEvalError};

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
    /// Period of the TO feed-forward (s); 0: recomputed every tick.
    ff_period: f64,
    /// The feed-forward held between updates and the plan time it was computed at.
    held_ff: Option<(f64, IdSolution)>,
}

/// Why a feed-forward period was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("feed-forward period {0} s: expected a finite time >= 0 s (0: every tick)")]
pub struct FeedForwardPeriodError(pub f64);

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
            ff_period: 0.0,
            held_ff: None,
        })
    }

    /// Updates the feed-forward of [`Self::track_with`] (the inverse dynamics of the plan's
    /// acceleration) only every `period` seconds of plan time and holds it in between, as the
    /// paper does at 500 Hz (`period` 0.002 s) inside its 1 kHz loop; the PD stays at the tick
    /// rate. 0 (the default) recomputes it every tick. The feed-forward is recomputed every
    /// tick whatever the period while the push response commands the wheel (its
    /// contact-feasible acceleration changes each tick).
    pub fn set_feedforward_period(&mut self, period: f64) -> Result<(), FeedForwardPeriodError> {
        if !(period.is_finite() && period >= 0.0) {
            return Err(FeedForwardPeriodError(period));
        }
        self.ff_period = period;
        self.held_ff = None;
        Ok(())
    }

    /// Anchors the plan's closed chain: call when a new plan starts.
    pub fn start_plan(&mut self, plan: &JointPlan) {
        self.held_ff = None;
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

    #[allow(clippy::too_many_arguments)]
    fn command(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        mut q_d: [f64; NQ],
        v_d: [f64; NQ],
        mut a_d: [f64; NQ],
        external: &[f64; NQ],
        wheel: WheelCommand,
        plan_t: Option<f64>,
    ) -> Result<JointCommand, JointControlError> {
        let (m, mut h, jc) = self.terms(q, v)?;
        // M q̈ + h = Sᵀ τ + J_cᵀ λ + τ_ext: the external force enters as −τ_ext in h.
        for (hi, e) in h.iter_mut().zip(external) {
            *hi -= e;
        }
        let mut gains = self.gains;
        match wheel {
            WheelCommand::Pd { shift } => q_d[WHEEL] += shift,
            WheelCommand::Yield => {
                gains.p[0] = 0.0;
                gains.d[0] = 0.0;
            }
            WheelCommand::Accel { accel, limits } => {
                gains.p[0] = 0.0;
                gains.d[0] = 0.0;
                a_d[WHEEL] = self.feasible_wheel_accel(&m, &h, &jc, a_d, accel, limits)?;
                self.close_base_acceleration(&jc, &mut a_d);
            }
        }
        // The held feed-forward (a period set, the wheel on its PD, within the period of the
        // plan time it was computed at), or a new one.
        let hold = match (plan_t, wheel) {
            (Some(t), WheelCommand::Pd { .. }) if self.ff_period > 0.0 => Some(t),
            _ => None,
        };
        let held = match (hold, self.held_ff) {
            (Some(t), Some((t0, ff))) if t >= t0 && t - t0 < self.ff_period - 1e-9 => Some(ff),
            _ => None,
        };
        let ff = match held {
            Some(ff) => ff,
            None => {
                let ff = projected_inverse_dynamics(&m, &h, &jc, &Vec9::from(a_d), &self.actuated)?;
                self.held_ff = hold.map(|t| (t, ff));
                ff
            }
        };
        let u: VecU = ff.tau + gains.feedback(&self.actuated, &q_d, q, &v_d, v);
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

    /// Sets the base accelerations of `a` from its joint accelerations so that the contacts
    /// stay closed: `J_b q̈_b = −(J̇_c q̇ + J_j q̈_j)` (`J_b`, the base columns of `J_c`, is
    /// invertible while both contacts are closed). Unchanged if it is singular.
    fn close_base_acceleration(&self, jc: &Mat3x9, a: &mut [f64; NQ]) {
        let jb = jc.fixed_columns::<3>(0).into_owned();
        let mut rhs = nalgebra::Vector3::zeros();
        for r in 0..3 {
            let mut s = self.data.jc_dot_v[r];
            for c in 3..NQ {
                s += jc[(r, c)] * a[c];
            }
            rhs[r] = -s;
        }
        if let Some(ab) = jb.lu().solve(&rhs) {
            for r in 0..3 {
                a[r] = ab[r];
            }
        }
    }

    /// The wheel acceleration nearest `wanted` (rad/s²) at which the contact forces the
    /// inverse dynamics implies keep `limits`. The forces are affine in the wheel acceleration
    /// (the other joints at `a_d`, the base closing the chain), so two inverse-dynamics
    /// solutions give every constraint's interval; when the intervals do not meet, the middle
    /// of the gap is taken (the least violation of the two binding limits).
    fn feasible_wheel_accel(
        &self,
        m: &Mat9,
        h: &Vec9,
        jc: &Mat3x9,
        a_d: [f64; NQ],
        wanted: f64,
        limits: ContactLimits,
    ) -> Result<f64, JointControlError> {
        let lambda_at = |aw: f64| -> Result<nalgebra::Vector3<f64>, JointControlError> {
            let mut a = a_d;
            a[WHEEL] = aw;
            self.close_base_acceleration(jc, &mut a);
            Ok(projected_inverse_dynamics(m, h, jc, &Vec9::from(a), &self.actuated)?.lambda)
        };
        let l0 = lambda_at(0.0)?;
        let slope = lambda_at(1.0)? - l0;
        let a = feasible_interval(&l0, &slope, wanted, limits);
        if a.is_finite() {
            Ok(a)
        } else {
            Err(JointControlError::Id(IdError::NonFinite(
                "wheel acceleration",
            )))
        }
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
        self.hold_with(q_hold, q, v, &[0.0; NQ], WheelCommand::Pd { shift: 0.0 })
    }

    /// [`Self::hold`] with the external generalized force `external` in the dynamics and the
    /// wheel commanded by `wheel`.
    pub fn hold_with(
        &mut self,
        q_hold: &[f64; NQ],
        q: &[f64; NQ],
        v: &[f64; NQ],
        external: &[f64; NQ],
        wheel: WheelCommand,
    ) -> Result<JointCommand, JointControlError> {
        self.command(q, v, *q_hold, [0.0; NQ], [0.0; NQ], external, wheel, None)
    }

    /// Follows the joint state `(q_d, v_d, a_d)` (its actuated entries; the base accelerations
    /// of `a_d` are set to close the contact chain), with the external generalized force and
    /// the wheel as in [`Self::hold_with`].
    #[allow(clippy::too_many_arguments)]
    pub fn follow(
        &mut self,
        q_d: &[f64; NQ],
        v_d: &[f64; NQ],
        a_d: &[f64; NQ],
        q: &[f64; NQ],
        v: &[f64; NQ],
        external: &[f64; NQ],
        wheel: WheelCommand,
    ) -> Result<JointCommand, JointControlError> {
        let (_, _, jc) = self.terms(q, v)?;
        let mut a = *a_d;
        self.close_base_acceleration(&jc, &mut a);
        self.command(q, v, *q_d, *v_d, a, external, wheel, None)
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
        self.track_with(plan, t, q, v, &[0.0; NQ], WheelCommand::Pd { shift: 0.0 })
    }

    /// [`Self::track`] with the external generalized force `external` in the dynamics and the
    /// wheel commanded by `wheel`.
    pub fn track_with(
        &mut self,
        plan: &JointPlan,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        external: &[f64; NQ],
        wheel: WheelCommand,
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
        self.command(q, v, q_d, v_d, a_d, external, wheel, Some(t))
    }
}

/// The value of `x` nearest `wanted` at which the contact forces `λ = l0 + x slope` keep both
/// normal forces ≥ `limits.min_normal_force` and the wheel force inside the friction cone;
/// the middle of the gap when the constraints' intervals do not meet (the least violation of
/// the two binding limits).
fn feasible_interval(
    l0: &nalgebra::Vector3<f64>,
    slope: &nalgebra::Vector3<f64>,
    wanted: f64,
    limits: ContactLimits,
) -> f64 {
    let (mu, fmin) = (limits.mu, limits.min_normal_force);
    // Constraints g0 + x gs >= 0.
    let rows = [
        (l0[0] - fmin, slope[0]),
        (l0[2] - fmin, slope[2]),
        (mu * l0[0] - l0[1], mu * slope[0] - slope[1]),
        (mu * l0[0] + l0[1], mu * slope[0] + slope[1]),
    ];
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (g0, gs) in rows {
        if gs.abs() < 1e-12 {
            continue;
        }
        let root = -g0 / gs;
        if gs > 0.0 {
            lo = lo.max(root);
        } else {
            hi = hi.min(root);
        }
    }
    if lo <= hi {
        wanted.clamp(lo, hi)
    } else {
        0.5 * (lo + hi)
    }
}

/// What the wheel does in a joint-space command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WheelCommand {
    /// The paper's wheel PD on the desired wheel angle shifted by `shift` (rad): the distance
    /// rolled in earlier pushes.
    Pd {
        /// Offset added to the desired wheel angle (rad).
        shift: f64,
    },
    /// No wheel feedback: the wheel yields to a push (the feed-forward torque only).
    Yield,
    /// The wheel acceleration nearest `accel` (rad/s²) at which both normal forces stay
    /// above `limits.min_normal_force` and the wheel force inside the friction cone, with the
    /// external force in the dynamics; the base accelerations close the contact chain.
    Accel {
        /// Wanted wheel acceleration (rad/s²).
        accel: f64,
        /// The contact limits kept.
        limits: ContactLimits,
    },
}

/// The contact limits a [`WheelCommand::Accel`] keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLimits {
    /// Minimum normal force at each contact (N).
    pub min_normal_force: f64,
    /// Friction coefficient of the wheel.
    pub mu: f64,
}
