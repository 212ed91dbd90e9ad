//! Task-space inverse dynamics (TSID) control for Aerobot.
//!
//! Currently provides the dense quadratic-programming solvers ([`solvers`]) that the 1 kHz
//! TSID controller uses every tick.

pub mod inverse_dynamics;
pub mod joint_control;
pub mod solvers;
pub mod tsid;
