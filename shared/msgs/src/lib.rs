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

/// The coordinate layout ([`aerobot_joints`], the one table shared with the model):
/// `NQ`, `NV`, `NU`, `NC`, `ACTUATED_OFFSET` and the indices [`idx`].
pub use aerobot_joints::{ACTUATED_OFFSET, NC, NQ, NU, NV, idx};
