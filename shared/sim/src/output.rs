//! What goes into and comes out of one [`crate::Simulator::step`], and its errors.

use crate::{NC, NQ, NU};

/// A force applied to the robot during a step: a world-frame force on a point fixed to a link.
///
/// The point is given in the link frame's own coordinates (`[x, z]`, m), so it moves with the
/// link during the step; the force keeps its world direction and magnitude for the whole step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalForce {
    /// Frame (URDF link) index in `model.frames`; see [`crate::Simulator::frame_id`].
    pub frame: usize,
    /// Application point in the frame's coordinates `[x, z]` (m).
    pub point: [f64; 2],
    /// Force in the world frame `[f_x, f_z]` (N).
    pub force: [f64; 2],
}

/// Ground-contact state at the end of a step (of its last substep).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ContactFlags {
    /// The drive wheel carries a positive normal force.
    pub wheel: bool,
    /// The castor carries a positive normal force.
    pub castor: bool,
    /// The drive wheel's contact point slides: friction on the cone boundary (or, with
    /// friction switched off, any contact-point speed above 1 nm/s).
    pub wheel_slipping: bool,
}

/// The result of one [`crate::Simulator::step`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepOutput {
    /// Steps completed since construction (or the last [`crate::Simulator::set_state`]).
    pub step: u64,
    /// Simulated time at the end of the step, `step · dt` (s).
    pub time: f64,
    /// Configuration at the end of the step (nq = 9; m, rad).
    pub q: [f64; NQ],
    /// Velocity at the end of the step (nv = 9; m/s, rad/s).
    pub v: [f64; NQ],
    /// Mean acceleration over the step, `(v_end − v_start) / dt` (nv; m/s², rad/s²).
    pub a: [f64; NQ],
    /// Actuator torques applied, after saturation (nu = 6, actuated order; N m).
    pub tau_applied: [f64; NU],
    /// Which actuator torques were clipped at their effort limit.
    pub saturated: [bool; NU],
    /// Joint-limit stop torques, mean over the substeps (nu; N m).
    pub tau_limit: [f64; NU],
    /// Contact forces `[wheel f_z, wheel f_x, castor f_z]`, mean over the step: the contact
    /// impulses of the step divided by `dt` (N). Impacts show as large means.
    pub contact_force: [f64; NC],
    /// Contact state at the end of the step.
    pub contact: ContactFlags,
    /// Wheel-centre height above its rolling height at the end of the step (m; < 0 penetrates).
    pub wheel_gap: f64,
    /// Castor-centre height above its rolling height at the end of the step (m).
    pub castor_gap: f64,
    /// Horizontal velocity of the wheel's material contact point, `ẋ_axle − r ω_wheel`, at the
    /// end of the step (m/s): zero while rolling without slip.
    pub wheel_slip_velocity: f64,
    /// Largest penetration of either contact seen during the step (m, ≥ 0).
    pub max_penetration: f64,
    /// Substeps of this step whose contact problem had no exactly consistent mode (the least
    /// violating one was used); 0 in normal operation.
    pub contact_fallbacks: u32,
    /// Substeps of this step integrated as free flight (RK4, no contact near).
    pub free_substeps: u32,
}

/// Why [`crate::Simulator::step`] refused to step. The state is unchanged after an error.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A commanded torque is NaN or infinite.
    #[error("tau[{index}] = {value}: expected a finite torque (N m)")]
    NonFiniteTorque {
        /// Actuated index (0..6).
        index: usize,
        /// The value.
        value: f64,
    },
    /// An external force names a frame the model does not have.
    #[error("external[{index}].frame = {frame}: the model has {frames} frames")]
    UnknownFrame {
        /// Index in the `external` slice.
        index: usize,
        /// The frame index given.
        frame: usize,
        /// Number of frames of the model.
        frames: usize,
    },
    /// An external force acts on a frame welded to the world.
    #[error("external[{index}].frame = {frame} is fixed to the world: a force on it does nothing")]
    WorldFrame {
        /// Index in the `external` slice.
        index: usize,
        /// The frame index given.
        frame: usize,
    },
    /// An external force or point is NaN or infinite.
    #[error("external[{index}].{field} = {value}: expected a finite value")]
    NonFiniteExternal {
        /// Index in the `external` slice.
        index: usize,
        /// `point[0]`, `point[1]`, `force[0]` or `force[1]`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The joint-space inertia matrix is not positive definite (a massless chain).
    #[error("the joint-space inertia matrix M(q) is not positive definite at this configuration")]
    SingularMassMatrix,
    /// The step produced a non-finite state (the state was rolled back).
    #[error("the step diverged: coordinate {coordinate} became non-finite (state rolled back)")]
    Diverged {
        /// Index into `q`/`v`.
        coordinate: usize,
    },
}

/// Why [`crate::Simulator::set_state`] (or the initial `q0`) was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StateError {
    /// Wrong vector length.
    #[error("{what} has {found} entries: expected {expected}")]
    Length {
        /// `q` or `v`.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// A non-finite entry.
    #[error("{what}[{index}] = {value}: expected a finite value")]
    NonFinite {
        /// `q` or `v`.
        what: &'static str,
        /// Index.
        index: usize,
        /// Value.
        value: f64,
    },
}

/// Kinetic and potential energy of the current state (J).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// `½ vᵀ M(q) v` (J).
    pub kinetic: f64,
    /// `m g z_com` with the simulator's gravity (0 when gravity is off) (J).
    pub potential: f64,
}

impl Energy {
    /// Kinetic plus potential energy (J).
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}
