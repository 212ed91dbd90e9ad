//! Offline planner numerics for Aerobot's fast height variation.
//!
//! Model-independent building blocks of the offline planner:
//!
//! - [`poly`] (re-exported from `aerobot-plan`, where the plan types live apart from their
//!   optimisers): the 7th-order joint polynomials of the trajectory optimisation.
//! - [`sqp`]: a reusable SQP solver for least-squares objectives with nonlinear equality and
//!   inequality constraints; QP subproblems are solved by a dense dual active-set method, with
//!   clarabel as the fallback.
//! - [`com_profile`]: the optimal vertical centre-of-mass profile (the "COM solver").
//! - [`final_pose`], [`to`]: the final-pose optimiser and the trajectory optimisation on the
//!   model; [`problems`]: the planning problems their speed is measured on.
//!
//! The crate does no I/O and reads no clock; wall time is measured by callers.

#![cfg_attr(test, allow(clippy::unwrap_used))]

mod active_set;
pub mod com_profile;
pub mod final_pose;
pub use aerobot_plan::poly;
pub mod problems;
mod qp;
mod rows;
pub mod sample;
pub mod sqp;
pub mod to;
