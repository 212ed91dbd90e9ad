//! Everything the planner needs to know about the robot at one instant of a joint trajectory.
//!
//! The planner's decision variables move the five TO joints (stabiliser, thigh, torso, both
//! shoulders); the wheel is held relative to the shank and the base follows from the closed
//! contact chain ([`ClosedChain`]). [`SampleEvaluator::eval`] turns the joints' position,
//! velocity and acceleration `y = (q_j, q̇_j, q̈_j)` (15 numbers) into a flat vector of outputs
//! (torso angle, link COM accelerations, COM and ZMP x, support segment, contact-consistent
//! torques and contact forces, hip height), and [`SampleEvaluator::eval_with_jacobian`] adds
//! their derivatives with respect to `y` by central differences. The derivatives with respect
//! to the spline coefficients follow exactly by the chain rule, since `y` is linear in them.

use aerobot_model::aerobot::{
    BASE_PITCH, HIP_FRAME, LEFT_SHOULDER, NQ, RIGHT_SHOULDER, STABILISER, THIGH, TORSO, WHEEL,
};
use aerobot_model::{
    ClosedChain, ClosureError, ContactModel, Data, Model, center_of_mass, contact_jacobian,
    contact_points, rnea, zmp,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// The joints the trajectory optimisation moves, in the layout `x = [a; b; c; d; e]`.
pub const TO_JOINTS: [usize; NJ] = [STABILISER, THIGH, TORSO, LEFT_SHOULDER, RIGHT_SHOULDER];
/// Number of TO joints.
pub const NJ: usize = 5;
/// Length of a sample input `y = (q_j, q̇_j, q̈_j)`.
pub const NY: usize = 3 * NJ;

/// Index of the torso's world pitch (rad, 0 = upright) in the output vector.
pub const OUT_TORSO: usize = 0;
/// Index of the COM x (m).
pub const OUT_COM_X: usize = 1;
/// Index of the multibody ZMP x (m).
pub const OUT_ZMP: usize = 2;
/// Index of the support segment's rear end (castor contact x, m).
pub const OUT_SUPPORT_MIN: usize = 3;
/// Index of the support segment's front end (wheel contact x, m).
pub const OUT_SUPPORT_MAX: usize = 4;
/// First of the 6 actuator torques (N m), in `model.actuated` order.
pub const OUT_TAU: usize = 5;
/// First of the 3 contact forces `[wheel f_z, wheel f_x, castor f_z]` (N).
pub const OUT_LAMBDA: usize = 11;
/// Index of the hip (torso joint origin) height (m).
pub const OUT_HIP_Z: usize = 14;
/// Index of the COM z (m).
pub const OUT_COM_Z: usize = 15;
/// First of the link COM accelerations: `[ẍ_0, z̈_0, ẍ_1, z̈_1, ...]` over the model's frames.
pub const OUT_LINK_ACC: usize = 16;

/// Length of the output vector for `model`.
pub fn n_outputs(model: &Model) -> usize {
    OUT_LINK_ACC + 2 * model.frames.len()
}

/// Evaluates a sample; owns its workspaces (no allocation per call).
#[derive(Debug, Clone)]
pub struct SampleEvaluator {
    model: Model,
    contacts: ContactModel,
    data: Data,
    chain: ClosedChain,
    wheel: f64,
    base_guess: [f64; 3],
    hip_frame: usize,
    q: [f64; NQ],
    v: [f64; NQ],
    a: [f64; NQ],
    plus: Vec<f64>,
    minus: Vec<f64>,
    /// Central-difference step on `y` (rad, rad/s, rad/s²). Default 1e-5.
    pub fd_step: f64,
}

impl SampleEvaluator {
    /// An evaluator anchored at `q0`: the wheel is held at `q0[WHEEL]`, the rolling reference
    /// and the first base guess are `q0`'s.
    pub fn new(model: &Model, contacts: &ContactModel, q0: &[f64; NQ]) -> Self {
        let mut chain = ClosedChain::new(model, contacts, q0);
        chain.tolerance = 1e-14;
        chain.max_iterations = 30;
        let n = n_outputs(model);
        SampleEvaluator {
            model: model.clone(),
            contacts: contacts.clone(),
            data: Data::new(model),
            chain,
            wheel: q0[WHEEL],
            base_guess: [q0[0], q0[1], q0[2]],
            hip_frame: model.frame_id(HIP_FRAME).unwrap_or(0),
            q: *q0,
            v: [0.0; NQ],
            a: [0.0; NQ],
            plus: vec![0.0; n],
            minus: vec![0.0; n],
            fd_step: 1e-5,
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contacts.
    pub fn contacts(&self) -> &ContactModel {
        &self.contacts
    }

    /// The full state `(q, v, a)` of the last evaluation.
    pub fn state(&self) -> (&[f64; NQ], &[f64; NQ], &[f64; NQ]) {
        (&self.q, &self.v, &self.a)
    }

    /// Closes the chain for `y` and writes the outputs (length [`n_outputs`]).
    pub fn eval(&mut self, y: &[f64; NY], out: &mut [f64]) -> Result<(), ClosureError> {
        let (model, contacts) = (&self.model, &self.contacts);
        self.q[..3].copy_from_slice(&self.base_guess);
        self.q[WHEEL] = self.wheel;
        self.v = [0.0; NQ];
        self.a = [0.0; NQ];
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            self.q[j] = y[k];
            self.v[j] = y[NJ + k];
            self.a[j] = y[2 * NJ + k];
        }
        self.chain
            .complete(model, contacts, &mut self.q, &mut self.v, &mut self.a)?;
        self.base_guess.copy_from_slice(&self.q[..3]);

        // Contact-consistent inverse dynamics: S^T τ + J_c^T λ = M a + h, split into the
        // unactuated base rows (which give λ) and the actuated rows (which give τ).
        let b = rnea(model, &mut self.data, &self.q, &self.v, &self.a).clone_owned_fixed();
        contact_jacobian(model, contacts, &mut self.data);
        let jb_t = Matrix3::from_fn(|r, c| self.data.jc[(c, r)]);
        let lambda = jb_t
            .lu()
            .solve(&Vector3::new(b[0], b[1], b[2]))
            .ok_or(ClosureError::Singular)?;
        for (k, &j) in model.actuated.iter().enumerate() {
            let mut t = b[j];
            for r in 0..3 {
                t -= self.data.jc[(r, j)] * lambda[r];
            }
            out[OUT_TAU + k] = t;
        }
        out[OUT_LAMBDA..OUT_LAMBDA + 3].copy_from_slice(lambda.as_slice());

        let com = center_of_mass(model, &mut self.data, &self.q, &self.v, &self.a);
        out[OUT_COM_X] = com.x;
        out[OUT_COM_Z] = com.y;
        out[OUT_ZMP] = zmp(model, &self.data).unwrap_or(f64::NAN);
        let support = contact_points(contacts, &self.data).support_segment();
        out[OUT_SUPPORT_MIN] = support[0];
        out[OUT_SUPPORT_MAX] = support[1];
        out[OUT_TORSO] = self.q[BASE_PITCH] + self.q[THIGH] + self.q[TORSO];
        out[OUT_HIP_Z] = self.data.o_m_f[self.hip_frame].translation.y;
        for k in 0..model.frames.len() {
            let acc = self.data.link_com[k][2];
            out[OUT_LINK_ACC + 2 * k] = acc.x;
            out[OUT_LINK_ACC + 2 * k + 1] = acc.y;
        }
        Ok(())
    }

    /// [`Self::eval`] plus `jac = d out / d y` (`n_outputs × 15`) by central differences.
    pub fn eval_with_jacobian(
        &mut self,
        y: &[f64; NY],
        out: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ClosureError> {
        let mut yy = *y;
        let mut plus = std::mem::take(&mut self.plus);
        let mut minus = std::mem::take(&mut self.minus);
        let result = (|| {
            for i in 0..NY {
                let h = self.fd_step;
                yy[i] = y[i] + h;
                self.eval(&yy, &mut plus)?;
                yy[i] = y[i] - h;
                self.eval(&yy, &mut minus)?;
                yy[i] = y[i];
                for r in 0..out.len() {
                    jac[(r, i)] = (plus[r] - minus[r]) / (2.0 * h);
                }
            }
            self.eval(y, out)
        })();
        self.plus = plus;
        self.minus = minus;
        result
    }
}

/// `rnea` returns a borrowed `DVector`; copy it into a stack array.
trait CloneFixed {
    fn clone_owned_fixed(&self) -> [f64; NQ];
}

impl CloneFixed for nalgebra::DVector<f64> {
    fn clone_owned_fixed(&self) -> [f64; NQ] {
        let mut out = [0.0; NQ];
        out.copy_from_slice(self.as_slice());
        out
    }
}
