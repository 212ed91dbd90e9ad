//! Aerobot's 1 kHz controllers, pure (no I/O, no clock: time is an argument):
//!
//! - [`inverse_dynamics`]: QR-projected inverse dynamics (paper eq. 13–14) and joint PD;
//! - [`joint_control`]: `hold` and `track-to` (following a TO joint plan);
//! - [`tsid`]: task-space inverse dynamics (paper eq. 15–17) — tasks, constraints,
//!   formulation, controller;
//! - [`solvers`]: the dense QP solvers TSID uses (active set, clarabel);
//! - [`supervisor`]: the modes with bumpless switching;
//! - [`balance`]: the push response (observer feed-forward, a yielding and braking wheel);
//! - [`noise_floor`]: the observer's noise floor, which sets the push detector's thresholds.

pub mod balance;
pub mod inverse_dynamics;
pub mod joint_control;
pub mod noise_floor;
pub mod solvers;
pub mod supervisor;
pub mod tsid;
