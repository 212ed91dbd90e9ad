//! Dense quadratic-programming solvers for the 1 kHz TSID controller.
//!
//! The TSID problem built every tick (n = 18, m_eq = 12, m_in = 16..28):
//!
//! ```text
//!   x = (qdd [9], tau [6], lambda [3])
//!   minimise    0.5 |A x - b|^2 + reg |x|^2       h = A^T A + 2 reg I, g = -A^T b
//!   subject to  M qdd - S^T tau - Jc^T lambda = -h_nle      (9 rows)
//!               Jc qdd = -Jcdot v                           (3 rows)
//!               torque bounds, lambda_z >= 30 N, |f_x| <= mu f_z, joint-limit qdd bounds
//! ```
//!
//! * [`QpProblem`] / [`QpDims`]: the dense problem `min 0.5 x^T h x + g^T x`,
//!   `a_eq x = b_eq`, `c_ineq x >= d_ineq`, storage allocated once.
//! * [`ActiveSetSolver`] (default): nullspace elimination + Goldfarb–Idnani dual active
//!   set with warm start; allocation-free `solve`.
//! * [`ClarabelSolver`]: the same problem through Clarabel (interior point), the
//!   cross-check and fallback.
//! * [`QpSolver`]: the common interface.

mod active_set;
mod clarabel;
mod error;
mod linalg;
mod problem;
mod solution;

pub use active_set::{ActiveSetSettings, ActiveSetSolver, PD_TOL};
pub use clarabel::{ACTIVE_TOL, ClarabelSolver};
pub use error::{DimsError, QpBlock, QpError, SettingsError, WarmStartError};
pub use problem::{KktResiduals, QpDims, QpProblem, SYMMETRY_TOL};
pub use solution::{QpSolution, QpStatus};

/// A dense QP solver sized for fixed [`QpDims`].
pub trait QpSolver {
    /// Solves `problem`, overwriting the solver's preallocated solution and returning a
    /// reference to it. `problem` must have the solver's dimensions
    /// ([`QpError::DimensionMismatch`] otherwise).
    fn solve(&mut self, problem: &QpProblem) -> Result<&QpSolution, QpError>;

    /// Short, stable name of the solver ("active-set", "clarabel").
    fn name(&self) -> &'static str;

    /// The dimensions the solver was built for.
    fn dims(&self) -> QpDims;
}
