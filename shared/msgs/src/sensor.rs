use iceoryx2::prelude::ZeroCopySend;

use crate::{Header, NC, NQ, NU, NV};

/// Bits of [`SensorSample::contact_flags`] and [`crate::StateEstimate::contact_flags`].
pub mod contact_flags {
    /// The drive wheel touches the ground.
    pub const WHEEL_IN_CONTACT: u32 = 1 << 0;
    /// The castor touches the ground.
    pub const CASTOR_IN_CONTACT: u32 = 1 << 1;
    /// The wheel contact is sliding (friction force on the Coulomb cone boundary).
    pub const WHEEL_SLIPPING: u32 = 1 << 2;
}

/// Bits of [`SensorSample::status_flags`].
pub mod sensor_status {
    /// Physics applies the safe-mode torques (no valid command for too long).
    pub const SAFE_MODE: u32 = 1 << 0;
    /// No command answered the previous sensor sample in time for this tick.
    pub const COMMAND_MISSING: u32 = 1 << 1;
    /// The latest command was rejected (non-finite, wrong mode, stale).
    pub const COMMAND_REJECTED: u32 = 1 << 2;
    /// The base is measured by an IMU on the shank (issue 19): `q[2]`, `v[2]` are its pitch
    /// and pitch rate (with its noise and bias), `q[0..2]`, `v[0..2]` are not measured (0).
    pub const IMU_BASE: u32 = 1 << 3;
}

/// The external disturbance physics actually applied during the tick. 40 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::AppliedDisturbance")]
pub struct AppliedDisturbance {
    /// Applied force in the world frame `[f_x, f_z]`, N.
    pub force: [f64; 2],
    /// Application point in the world frame `[x, z]`, m.
    pub point: [f64; 2],
    /// 1 while a disturbance is being applied, 0 otherwise.
    pub active: u32,
    /// `id` of the [`crate::Disturbance`] request being applied (0 if none).
    pub id: u32,
}

/// Published by physics every tick: the measured robot state (and the truth, for the recorder).
/// 488 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::SensorSample")]
pub struct SensorSample {
    /// Common header; `source_seq` = seq of the command applied during this tick.
    pub header: Header,
    /// Generalised positions, `[NQ]`, m / rad (layout in [`crate::idx`]).
    pub q: [f64; NQ],
    /// Generalised velocities, `[NV]`, m/s / rad/s.
    pub v: [f64; NV],
    /// Joint torques actually applied after saturation, `[NU]` (actuated order), N·m.
    pub tau_applied: [f64; NU],
    /// Contact forces `[wheel f_z, wheel f_x, castor f_z]`, N.
    pub contact_force: [f64; NC],
    /// Contact state bits, see [`contact_flags`].
    pub contact_flags: u32,
    /// Explicit padding (keep zero).
    pub _pad0: u32,
    /// Disturbance applied during this tick.
    pub disturbance: AppliedDisturbance,
    /// Status bits, see [`sensor_status`].
    pub status_flags: u32,
    /// Explicit padding (keep zero).
    pub _pad1: u32,
    /// Number of ticks since start without a fresh command.
    pub missed_commands: u64,
    /// Number of commands rejected since start.
    pub rejected_commands: u64,
    /// Ground truth, not a measurement: the simulated robot's generalised positions, `[NQ]`.
    /// `q` is what its sensors read (equal to this on the ideal plant). For the recorder and
    /// the analysis only: no estimator or controller reads it (`tests/ground_truth.rs`).
    pub q_true: [f64; NQ],
    /// Ground truth: generalised velocities, `[NV]` (see `q_true`).
    pub v_true: [f64; NV],
    /// Ground truth: the simulated robot's centre of mass `[x, z]` (its own masses, not the
    /// URDF's), m (see `q_true`).
    pub com_true: [f64; 2],
    /// Ground truth: the zero-moment point, the centre of pressure of the tick's contact forces
    /// on the ground (x, m; NaN without normal force) (see `q_true`).
    pub zmp_true: f64,
}
