//! Aerobot wire types: fixed-size, `#[repr(C)]`, zero-copy samples exchanged between the
//! Aerobot processes over iceoryx2 shared memory.
//!
//! Rules for everything in this crate:
//! * Only plain old data: `f64`/`u64`/`u32`/`u8` scalars and fixed-size arrays. No heap, no
//!   pointers, no nalgebra types (convert at the edge of each process).
//! * Every sample derives [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend) with an explicit
//!   `#[type_name("aerobot::...")]`, so iceoryx2 refuses to connect two processes whose type
//!   names, sizes or alignments differ.
//! * Padding is explicit (`_pad*` fields), so a zeroed sample has no uninitialised bytes and
//!   [`Default`] is all-zero bytes.
//! * Enumerations travel as `u32` (a bare Rust enum with an unknown discriminant would be
//!   undefined behaviour on the receiving side); decode them with the checked `TryFrom<u32>`.
//! * Any change to a field, its order or its type must bump [`LAYOUT_VERSION`]; the transport
//!   puts [`layout_hash()`] into every service's attributes, so a process built against an old
//!   layout fails to open the service instead of misreading memory.
//!
//! Robot vector layout (fixed, see [`idx`]):
//! `q = [base_x, base_z, base_pitch, wheel, stabiliser, thigh, torso, left_shoulder,
//! right_shoulder]`, `nq = nv = 9`, the first 3 unactuated. Units are SI (m, rad, N, N·m, s)
//! unless a field name says otherwise (`*_ns` = nanoseconds).

mod command;
mod controller_status;
mod disturbance;
mod error;
mod estimate;
mod header;
mod heartbeat;
mod layout;
mod plan;
mod sensor;
pub mod topics;

pub use command::{ActuatorCommand, ControlMode};
pub use controller_status::{
    ControllerStatus, JOINT_ERROR_JOINTS, controller_flags, disturbance_phase,
};
pub use disturbance::{
    Disturbance, DisturbanceProfile, IMPULSE_MAX_DURATION_NS, LINK_NAME_LEN, StartMode,
};
pub use error::{DisturbanceError, EnumValueError, MsgError};
pub use estimate::{StateEstimate, estimate_flags};
pub use header::Header;
pub use heartbeat::{Heartbeat, ProcessId, ProcessState};
pub use layout::{LAYOUT_VERSION, WireMessage, layout_hash};
pub use plan::{
    MotionCommand, MotionMethod, MotionTarget, PLAN_COEFFS, PLAN_JOINTS, PLAN_MAX_SEGMENTS,
    PLAN_MESSAGE_LEN, Plan, PlanKind, PlanRequest, PlanStatus, ProfileName,
};
pub use sensor::{AppliedDisturbance, SensorSample, contact_flags, sensor_status};

/// Number of generalised position coordinates (`q`).
pub const NQ: usize = 9;
/// Number of generalised velocity coordinates (`v`, `a`).
pub const NV: usize = 9;
/// Number of actuated joints (`tau`): wheel, stabiliser, thigh, torso, left/right shoulder.
pub const NU: usize = 6;
/// Number of contact force components: `[wheel f_z, wheel f_x, castor f_z]`.
pub const NC: usize = 3;
/// Index of the first actuated coordinate in `q`/`v` (the first 3 are the floating base).
pub const ACTUATED_OFFSET: usize = NV - NU;

/// Indices into `q`, `v`, `a` (generalised coordinates) and into contact-force arrays.
pub mod idx {
    /// Floating-base x position (m) / velocity (m/s).
    pub const BASE_X: usize = 0;
    /// Floating-base z position (m) / velocity (m/s).
    pub const BASE_Z: usize = 1;
    /// Floating-base pitch about +y (rad) / rate (rad/s).
    pub const BASE_PITCH: usize = 2;
    /// Drive wheel joint.
    pub const WHEEL: usize = 3;
    /// Stabiliser arm (carries the castor).
    pub const STABILISER: usize = 4;
    /// Thigh joint.
    pub const THIGH: usize = 5;
    /// Torso joint.
    pub const TORSO: usize = 6;
    /// Left shoulder joint.
    pub const LEFT_SHOULDER: usize = 7;
    /// Right shoulder joint.
    pub const RIGHT_SHOULDER: usize = 8;

    /// Index into a `[f64; NC]` contact-force array: wheel normal force (N).
    pub const WHEEL_FZ: usize = 0;
    /// Index into a `[f64; NC]` contact-force array: wheel tangential (friction) force (N).
    pub const WHEEL_FX: usize = 1;
    /// Index into a `[f64; NC]` contact-force array: castor normal force (N).
    pub const CASTOR_FZ: usize = 2;
}
