//! Requests as a person writes them → validated wire samples, shared by the local tools
//! (`aerobot-disturb`, `aerobot-ctl`) and the Zenoh bridge (`aerobot-bridge`), so a remote
//! request passes exactly the checks of a local one.
//!
//! * [`push`] — a [`push::PushSpec`] (command line, `[[push]]` table, remote JSON) →
//!   [`push::build_disturbance`]: finite numbers, times, profile rules, the force interlock,
//!   the link in the URDF, the point on the link.
//! * [`motion`] — a [`motion::MotionSpec`] → [`motion::motion_command`].
//! * [`remote`] — the JSON envelope of a remote request (origin, sequence number, request).

pub mod motion;
pub mod push;
pub mod remote;

pub use push::*;
