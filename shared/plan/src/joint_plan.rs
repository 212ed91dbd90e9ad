//! A TO joint plan as the controller plays it back: one 7th-order polynomial per TO joint over
//! the horizon ([`JointPlan::joint_state`]), completed to the contact-consistent full state by
//! the closed chain ([`JointPlan::full_state`]). The trajectory optimisation that finds the
//! coefficients is `aerobot_planner::to`.

use crate::poly::{N_COEFF, PolyBasis, PolyError, dot};
use aerobot_model::aerobot::{BODY_JOINTS, NQ, WHEEL};
use aerobot_model::{ClosedChain, ClosureError, ContactModel, Model};

/// The joints the trajectory optimisation moves, in the layout `x = [a; b; c; d; e]`.
pub const TO_JOINTS: [usize; NJ] = BODY_JOINTS;
/// Number of TO joints.
pub const NJ: usize = 5;
/// Length of a joint state `y = (q_j, q̇_j, q̈_j)` of the TO joints.
pub const NY: usize = 3 * NJ;

/// A joint plan: the coefficients of the five TO joints' polynomials (normalised time) over
/// `[0, duration]`, the start configuration (which fixes the wheel angle and the rolling
/// reference of the closed chain) and the end configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPlan {
    /// Horizon `T` (s).
    pub duration: f64,
    /// `x = [a; b; c; d; e]`, 8 coefficients per joint (rad).
    pub coeffs: [[f64; N_COEFF]; NJ],
    /// Start configuration.
    pub q0: [f64; NQ],
    /// End configuration (closed chain).
    pub qn: [f64; NQ],
}

impl JointPlan {
    /// The TO joints' `(q, q̇, q̈)` at `t`, clamped to the horizon (the end pose is held).
    pub fn joint_state(&self, t: f64) -> Result<[f64; NY], PolyError> {
        let basis = PolyBasis::new(self.duration)?;
        let t = t.clamp(0.0, self.duration);
        let [b0, b1, b2] = basis.boundary_rows(t)?;
        let mut y = [0.0; NY];
        for j in 0..NJ {
            let c = &self.coeffs[j];
            y[j] = dot(c, &b0);
            y[NJ + j] = dot(c, &b1);
            y[2 * NJ + j] = dot(c, &b2);
        }
        Ok(y)
    }

    /// The full contact-consistent state `(q, v, a)` at `t` (base from `chain`, which must be
    /// anchored at `self.q0`). `q` carries the base guess in and the solution out.
    #[allow(clippy::too_many_arguments)]
    pub fn full_state(
        &self,
        chain: &mut ClosedChain,
        model: &Model,
        contacts: &ContactModel,
        t: f64,
        q: &mut [f64; NQ],
        v: &mut [f64; NQ],
        a: &mut [f64; NQ],
    ) -> Result<(), PlanEvalError> {
        let y = self.joint_state(t)?;
        q[WHEEL] = self.q0[WHEEL];
        *v = [0.0; NQ];
        *a = [0.0; NQ];
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            q[j] = y[k];
            v[j] = y[NJ + k];
            a[j] = y[2 * NJ + k];
        }
        chain.complete(model, contacts, q, v, a)?;
        Ok(())
    }
}

/// A plan could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlanEvalError {
    /// Bad time or duration.
    #[error(transparent)]
    Poly(#[from] PolyError),
    /// The contact chain could not be closed.
    #[error(transparent)]
    Closure(#[from] ClosureError),
}
