use iceoryx2::prelude::ZeroCopySend;

use crate::{Header, NC, NQ, NV};

/// Bits of [`StateEstimate::flags`].
pub mod estimate_flags {
    /// The estimate is valid (filters initialised, inputs finite).
    pub const VALID: u32 = 1 << 0;
    /// The ZMP lies inside the support interval.
    pub const ZMP_INSIDE_SUPPORT: u32 = 1 << 1;
    /// The estimator extrapolated (sensor sample missing this tick).
    pub const EXTRAPOLATED: u32 = 1 << 2;
    /// `external_force` and `push_estimate` hold an observer estimate.
    pub const OBSERVER_VALID: u32 = 1 << 3;
    /// The sensor sample was stepped in the physics' safe mode (its `SAFE_MODE` status bit):
    /// the drivers are stopping the robot and ignore commands; the controller holds the pose
    /// it is in, so that it takes over at rest where the stop ended.
    pub const PHYSICS_SAFE_MODE: u32 = 1 << 4;
}

/// Published by the estimator for every sensor sample. 440 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::StateEstimate")]
pub struct StateEstimate {
    /// Common header; `source_seq` = seq of the [`crate::SensorSample`] it was computed from.
    pub header: Header,
    /// Estimated generalised positions, `[NQ]`, m / rad.
    pub q: [f64; NQ],
    /// Estimated generalised velocities, `[NV]`, m/s / rad/s.
    pub v: [f64; NV],
    /// Estimated generalised accelerations, `[NV]`, m/s² / rad/s².
    pub a: [f64; NV],
    /// Whole-body centre of mass in the world frame `[x, z]`, m.
    pub com: [f64; 2],
    /// CoM velocity `[x, z]`, m/s.
    pub com_vel: [f64; 2],
    /// CoM acceleration `[x, z]`, m/s².
    pub com_acc: [f64; 2],
    /// Zero-moment point on the ground (z = 0), world x, m.
    pub zmp_x: f64,
    /// Support interval on the ground `[x_min (castor), x_max (wheel)]`, world x, m.
    pub support: [f64; 2],
    /// Estimated contact forces `[wheel f_z, wheel f_x, castor f_z]`, N.
    pub contact_force: [f64; NC],
    /// Contact state bits, see [`crate::contact_flags`].
    pub contact_flags: u32,
    /// Estimate bits, see [`estimate_flags`].
    pub flags: u32,
    /// The external-force observer's estimate of the unmodelled generalized force, `[NV]`
    /// (N, N m; the base-x entry is the horizontal force): De Luca and Mattone's momentum
    /// residual from `q`, `q̇`, the applied torques and the measured contact forces. Valid when
    /// [`estimate_flags::OBSERVER_VALID`] is set.
    pub external_force: [f64; NV],
    /// The same as a world-frame force `[f_x, f_z]` at the hip (torso joint origin), N (least
    /// squares on the hip's Jacobian), to compare with the push physics applied.
    pub push_estimate: [f64; 2],
}
