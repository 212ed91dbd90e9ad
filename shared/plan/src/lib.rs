//! Plans as the 1 kHz controllers execute them, apart from the optimisers that make them
//! (`aerobot-planner`): the controllers, the wire conversion and the analysis depend on this
//! small crate only.
//!
//! - [`poly`]: the 7th-order joint polynomials (coefficient layout, basis `Omega(t)` and
//!   derivatives in normalised time, boundary-condition rows, minimum-jerk fits).
//! - [`joint_plan`]: a TO joint plan and its evaluation, joint state and full closed-chain state.
//! - [`com_profile`]: a vertical COM profile (piecewise-constant snap) and its evaluation.
//!
//! No I/O, no clock; evaluation allocates nothing.

#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod com_profile;
pub mod joint_plan;
pub mod poly;
