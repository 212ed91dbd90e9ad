//! `aerobot-disturb`: validated push requests ([`aerobot_msgs::Disturbance`]) to the physics
//! server, from the command line or a TOML schedule.
//!
//! * [`PushSpec`] — one push as the user writes it (`--link torso --point hip --fx 300
//!   --duration 0.2 [--at 2.5 | --delay 1.0] [--profile sine --frequency 2]`, or the same
//!   fields in a `[[push]]` table);
//! * [`build_disturbance`] — validation (finite numbers, times, profile rules, the force
//!   interlock, the link in the URDF, the point on the link) → the wire sample; errors name the
//!   argument (`--fx`) or the schedule field (`` field `fx` ``) and the expected range;
//! * [`parse_schedule`] / [`load_schedule`] — a schedule file, errors naming the file, the
//!   push and the field;
//! * [`send`] — waits for the physics server's subscription and publishes.

pub mod cli;
/// The push requests and their validation live in `aerobot-requests` (shared with
/// `aerobot-bridge`, which applies them to remote requests).
pub(crate) use aerobot_requests::push;
mod schedule;
mod send;

pub use push::{
    Arg, DEFAULT_INTERLOCK_N, Limits, MAX_TIME_S, PointParseError, PointSpec, Profile, PushError,
    PushSpec, Style, build_disturbance, describe, resolve_point,
};
pub use schedule::{ScheduleError, load_schedule, parse_schedule};
pub use send::{
    CONNECT_TIMEOUT, LINGER, PHYSICS_NODE, PUSH_SPACING, SENSOR_WAIT, SendError, SendOptions,
    SendOutcome, send,
};
