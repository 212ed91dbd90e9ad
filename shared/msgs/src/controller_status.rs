use iceoryx2::prelude::ZeroCopySend;

use crate::Header;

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

/// Published by the controller once per tick for monitoring/recording. 152 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::ControllerStatus")]
pub struct ControllerStatus {
    /// Common header; `source_seq` = seq of the estimate the controller answered.
    pub header: Header,
    /// [`crate::ControlMode`] as `u32`.
    pub mode: u32,
    /// QP solver status code (controller-defined; 0 = solved).
    pub qp_status: u32,
    /// QP solve wall time, ns.
    pub solve_time_ns: u64,
    /// QP solver iterations.
    pub iterations: u32,
    /// Number of active inequality constraints at the solution.
    pub active_set_size: u32,
    /// Per-task error norms (controller-defined order; unused entries 0).
    pub task_errors: [f64; 8],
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

/// Values of [`ControllerStatus::disturbance`].
pub mod disturbance_phase {
    /// No push (or the push response is off).
    pub const NOMINAL: u32 = 0;
    /// A push is acting: the wheel yields.
    pub const PUSHED: u32 = 1;
    /// The push has ended: the base is braked to rest.
    pub const BRAKING: u32 = 2;
}
