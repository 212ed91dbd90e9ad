//! Solution returned by every [`QpSolver`](super::QpSolver).

use nalgebra::DVector;

use super::problem::QpDims;

/// Quality of a returned solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QpStatus {
    /// Optimal to the solver's tolerances.
    Solved,
    /// Optimal to reduced tolerances (Clarabel's `AlmostSolved`); usable as a fallback.
    AlmostSolved,
}

/// Primal-dual solution of a [`QpProblem`](super::QpProblem), preallocated by the solver
/// and overwritten by each `solve`.
///
/// KKT conditions with these multipliers:
/// `h x + g = a_eq^T mult_eq + c_ineq^T mult_ineq`, `a_eq x = b_eq`, `c_ineq x >= d_ineq`,
/// `mult_ineq >= 0`, `mult_ineq_i (c_i^T x - d_i) = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// Primal solution `x`, n (TSID: `[qdd; tau; lambda]`, in the units of the problem).
    pub x: DVector<f64>,
    /// Equality multipliers, m_eq (sign convention above).
    pub mult_eq: DVector<f64>,
    /// Inequality multipliers, m_in, `>= 0`, zero for inactive rows.
    pub mult_ineq: DVector<f64>,
    /// Active inequality rows at the solution, sorted ascending. For the active-set solver
    /// this is the final working set (rows held as equalities, at most `n - m_eq` of them,
    /// linearly independent); for Clarabel the rows whose slack is below its activity
    /// tolerance. Capacity `m_in` is reserved once, so filling it never allocates.
    pub active_set: Vec<usize>,
    /// Iterations: add/drop steps of the dual active-set method, or interior-point
    /// iterations for Clarabel.
    pub iterations: u32,
    /// Objective value `0.5 x^T h x + g^T x`.
    pub objective: f64,
    /// Solution quality.
    pub status: QpStatus,
    /// `true` when the active-set solver started from the previous solve's (or a
    /// user-provided) non-empty active set and did not have to restart cold.
    pub warm_started: bool,
}

impl QpSolution {
    /// Allocates a zero solution for the given dimensions.
    pub fn new(dims: QpDims) -> Self {
        Self {
            x: DVector::zeros(dims.n()),
            mult_eq: DVector::zeros(dims.m_eq()),
            mult_ineq: DVector::zeros(dims.m_in()),
            active_set: Vec::with_capacity(dims.m_in()),
            iterations: 0,
            objective: 0.0,
            status: QpStatus::Solved,
            warm_started: false,
        }
    }

    /// The active set as a bitmask (bit `i` set when row `i` is active), if `m_in <= 64`.
    pub fn active_mask(&self) -> Option<u64> {
        if self.mult_ineq.len() > 64 {
            return None;
        }
        Some(self.active_set.iter().fold(0_u64, |m, &i| m | (1_u64 << i)))
    }
}
