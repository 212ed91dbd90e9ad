//! Error types of the QP layer: one enum per operation.

use std::fmt;

/// A named data block of a [`QpProblem`](super::QpProblem) (or of a
/// [`QpSolution`](super::QpSolution) checked against one), used in error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QpBlock {
    /// Hessian `h` (n x n).
    Hessian,
    /// Linear cost `g` (n).
    Gradient,
    /// Equality matrix `a_eq` (m_eq x n).
    EqMatrix,
    /// Equality right-hand side `b_eq` (m_eq).
    EqVector,
    /// Inequality matrix `c_ineq` (m_in x n).
    IneqMatrix,
    /// Inequality lower bound `d_ineq` (m_in).
    IneqVector,
    /// Solution `x` (n).
    SolutionX,
    /// Solution `mult_eq` (m_eq).
    SolutionMultEq,
    /// Solution `mult_ineq` (m_in).
    SolutionMultIneq,
}

impl QpBlock {
    /// The field name of the block in [`QpProblem`](super::QpProblem) or
    /// [`QpSolution`](super::QpSolution).
    pub const fn field_name(self) -> &'static str {
        match self {
            Self::Hessian => "h",
            Self::Gradient => "g",
            Self::EqMatrix => "a_eq",
            Self::EqVector => "b_eq",
            Self::IneqMatrix => "c_ineq",
            Self::IneqVector => "d_ineq",
            Self::SolutionX => "x",
            Self::SolutionMultEq => "mult_eq",
            Self::SolutionMultIneq => "mult_ineq",
        }
    }
}

impl fmt::Display for QpBlock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.field_name())
    }
}

/// Error of [`QpDims::new`](super::QpDims::new).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DimsError {
    /// `n` was 0; a QP needs at least one variable.
    #[error("n (number of variables) must be >= 1, got 0")]
    NoVariables,
    /// More equality rows than variables: the equalities cannot have full row rank.
    #[error("m_eq (number of equality rows) must be <= n = {n}, got {m_eq}")]
    TooManyEqualities {
        /// Requested number of equality rows.
        m_eq: usize,
        /// Number of variables.
        n: usize,
    },
}

/// Error of [`QpProblem::validate`](super::QpProblem::validate) and of every
/// [`QpSolver::solve`](super::QpSolver::solve).
///
/// `Copy` and allocation-free, so the 1 kHz loop can match on it without touching the heap.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum QpError {
    /// A block of the problem does not have the shape fixed by the solver's [`QpDims`](super::QpDims).
    #[error(
        "dimension mismatch in `{block}`: expected {expected_rows}x{expected_cols}, got {rows}x{cols}"
    )]
    DimensionMismatch {
        /// The offending block.
        block: QpBlock,
        /// Expected number of rows.
        expected_rows: usize,
        /// Expected number of columns (1 for vectors).
        expected_cols: usize,
        /// Actual number of rows.
        rows: usize,
        /// Actual number of columns.
        cols: usize,
    },
    /// A NaN or infinity in the problem data (every entry must be finite).
    #[error("non-finite value in `{block}` at ({row}, {col}); all problem data must be finite")]
    NonFinite {
        /// The offending block.
        block: QpBlock,
        /// Row of the first non-finite entry.
        row: usize,
        /// Column of the first non-finite entry (0 for vectors).
        col: usize,
    },
    /// `h` is not symmetric: `|h[(row, col)] - h[(col, row)]| > 1e-10 * max_i |h[(i, i)]|`.
    #[error("`h` is not symmetric at ({row}, {col}): the lower triangle must mirror the upper")]
    NotSymmetric {
        /// Row of the first asymmetric entry (row > col).
        row: usize,
        /// Column of the first asymmetric entry.
        col: usize,
    },
    /// The equality rows `a_eq` are linearly dependent (numerical rank below `m_eq`).
    #[error("equality matrix `a_eq` is rank deficient: numerical rank {rank} < m_eq = {m_eq}")]
    RankDeficientEqualities {
        /// Numerical rank found by the column-pivoted QR of `a_eq^T`.
        rank: usize,
        /// Number of equality rows.
        m_eq: usize,
    },
    /// The Hessian restricted to the nullspace of `a_eq` is not positive definite, so the
    /// QP is not strictly convex (the active-set solver requires strict convexity).
    #[error("reduced Hessian Z^T h Z is not positive definite (Cholesky pivot {pivot} failed)")]
    NotPositiveDefinite {
        /// Index of the failing Cholesky pivot in the reduced space.
        pivot: usize,
    },
    /// No point satisfies all equality and inequality constraints.
    #[error("the QP is primal infeasible")]
    Infeasible,
    /// The objective is unbounded below (only reported by solvers that accept a merely
    /// positive semidefinite `h`, i.e. Clarabel).
    #[error("the QP is unbounded (dual infeasible)")]
    Unbounded,
    /// The iteration limit was reached before optimality.
    #[error("iteration limit reached after {iterations} iterations")]
    IterationLimit {
        /// Iterations performed.
        iterations: u32,
    },
    /// The back-end stopped for a numerical reason not covered above.
    #[error("solver `{solver}` failed: {reason}")]
    NumericalFailure {
        /// Name of the solver ([`QpSolver::name`](super::QpSolver::name)).
        solver: &'static str,
        /// What went wrong.
        reason: &'static str,
    },
}

/// Error of the solver constructors that take settings
/// ([`ActiveSetSolver::with_settings`](super::ActiveSetSolver::with_settings),
/// [`ClarabelSolver::with_settings`](super::ClarabelSolver::with_settings)).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A tolerance was not a finite number in the documented open range.
    #[error("setting `{field}` must be finite and in ({min}, {max}), got {value}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// Exclusive lower limit.
        min: f64,
        /// Exclusive upper limit.
        max: f64,
    },
    /// An iteration limit of zero.
    #[error("setting `{field}` must be >= 1")]
    ZeroIterations {
        /// Field name.
        field: &'static str,
    },
    /// Clarabel rejected its settings.
    #[error("clarabel rejected its settings: {reason}")]
    Clarabel {
        /// Clarabel's description (field name).
        reason: &'static str,
    },
}

/// Error of [`ActiveSetSolver::set_warm_start`](super::ActiveSetSolver::set_warm_start).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WarmStartError {
    /// An inequality index is not below `m_in`.
    #[error("warm-start index {index} out of range: must be < m_in = {m_in}")]
    IndexOutOfRange {
        /// The offending index.
        index: usize,
        /// Number of inequality rows.
        m_in: usize,
    },
    /// More indices than there are inequality rows.
    #[error("warm-start set has {len} indices, more than m_in = {m_in}")]
    TooMany {
        /// Length of the given set.
        len: usize,
        /// Number of inequality rows.
        m_in: usize,
    },
}
