use iceoryx2::prelude::ZeroCopySend;

use crate::{Header, NQ};

/// Bits of [`ControllerStatus::flags`].
pub mod controller_flags {
    /// The fallback controller produced the command.
    pub const FALLBACK: u32 = 1 << 0;
    /// A non-finite input or solution was rejected.
    pub const NON_FINITE_REJECTED: u32 = 1 << 1;
    /// The tick overran its time budget.
    pub const OVERRUN: u32 = 1 << 2;
    /// A TSID motion interrupted by a push was re-planned from the measured state this tick.
    pub const REPLANNED: u32 = 1 << 3;
}

/// Published by the controller once per tick for monitoring/recording. 264 bytes.
///
/// Every field has a name: the references the controller tracked this tick sit beside its
/// errors, so a recording plots reference against measurement without knowing the
/// controller's internals.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::ControllerStatus")]
pub struct ControllerStatus {
    /// Common header; `source_seq` = seq of the estimate the controller answered.
    pub header: Header,
    /// [`crate::ControlMode`] as `u32`: the active controller mode.
    pub mode: u32,
    /// QP solver status code (controller-defined; 0 = solved).
    pub qp_status: u32,
    /// QP solve wall time, ns.
    pub solve_time_ns: u64,
    /// QP solver iterations.
    pub iterations: u32,
    /// Number of active inequality constraints at the solution.
    pub active_set_size: u32,
    /// Desired COM position `[x, z]` (m): TSID's reference on `track-com` ticks, the COM of
    /// [`Self::q_desired`] otherwise.
    pub com_desired: [f64; 2],
    /// Desired COM velocity `[x, z]` (m/s): TSID's reference on `track-com` ticks, the COM
    /// velocity of the desired joint motion otherwise.
    pub com_velocity_desired: [f64; 2],
    /// TSID's COM error `[x, z]` (m, reference − the COM of the answered estimate); 0 on other
    /// ticks.
    pub com_error: [f64; 2],
    /// TSID's torso-angle error (rad); 0 on other ticks.
    pub torso_error: f64,
    /// TSID's largest posture error (rad); 0 on other ticks.
    pub posture_error: f64,
    /// TSID's wheel-angle error (rad); 0 on other ticks.
    pub wheel_error: f64,
    /// Progress of the current motion in [0, 1] (1 when holding).
    pub progress: f64,
    /// Desired configuration `[NQ]` this tick (hold pose, plan state, or TSID's posture
    /// reference), with the push response's shift; layout in [`crate::idx`].
    pub q_desired: [f64; NQ],
    /// `q_desired − q` of the stabiliser, thigh and torso joints (rad).
    pub joint_error: [f64; 3],
    /// Bitmask of active constraints (controller-defined bit order).
    pub active_constraints: u64,
    /// Status bits, see [`controller_flags`].
    pub flags: u32,
    /// Explicit padding (keep zero).
    pub _pad: u32,
    /// Phase of the push response, see [`disturbance_phase`].
    pub disturbance: u32,
    /// Pushes the controller has detected since it started.
    pub pushes: u32,
    /// How far pushes have rolled the robot since the current motion or hold began (m).
    pub shift_x: f64,
}

/// Indices into [`ControllerStatus::q_desired`] of the joints in
/// [`ControllerStatus::joint_error`]: stabiliser, thigh, torso.
pub const JOINT_ERROR_JOINTS: [usize; 3] =
    [crate::idx::STABILISER, crate::idx::THIGH, crate::idx::TORSO];

/// Values of [`ControllerStatus::disturbance`].
pub mod disturbance_phase {
    /// No push (or the push response is off).
    pub const NOMINAL: u32 = 0;
    /// A push is acting: the wheel yields.
    pub const PUSHED: u32 = 1;
    /// The push has ended: the base is braked to rest.
    pub const BRAKING: u32 = 2;
}
