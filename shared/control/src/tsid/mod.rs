//! Task-space inverse dynamics (the paper's eq. 15–17), split as the stack-of-tasks TSID
//! library splits it:
//!
//! - [`tasks`]: what to track — the COM (x and z, the paper's tasks), and beyond the paper the
//!   torso orientation and a joint posture (the paper's own remedy for a torso that "struggled
//!   to maintain an upright configuration"). Each task's `compute(t, …)` fills rows `A q̈ ≈ b`
//!   it owns.
//! - [`constraints`]: what must hold — the floating-base dynamics and the contact condition
//!   (equalities), torque limits, contact normal forces ≥ 30 N, the wheel friction cone and
//!   joint-position limits through acceleration bounds over a horizon δt (inequalities).
//! - [`formulation`]: assembles tasks and constraints into one dense QP over
//!   `x = (q̈ [9], τ [6], λ [3])`, in place, every tick.
//! - [`controller`]: sizes everything once, solves with the allocation-free active-set solver
//!   (clarabel as the fallback), and falls back to the last good command blended into `hold`
//!   when both fail.

pub mod constraints;
pub mod controller;
pub mod formulation;
pub mod tasks;

/// Number of QP variables: `q̈` (9), `τ` (6), `λ` (3).
pub const NX: usize = 18;
/// Offset of `q̈` in `x`.
pub const X_QDD: usize = 0;
/// Offset of `τ` in `x`.
pub const X_TAU: usize = 9;
/// Offset of `λ` in `x`.
pub const X_LAMBDA: usize = 15;
