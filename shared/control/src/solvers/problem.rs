//! Dense QP problem description with dimensions fixed at construction.

use nalgebra::{DMatrix, DVector};

use super::error::{DimsError, QpBlock, QpError};
use super::solution::QpSolution;

/// Relative tolerance of the symmetry check of `h` in [`QpProblem::validate`]:
/// `|h[(i, j)] - h[(j, i)]| <= SYMMETRY_TOL * max_i |h[(i, i)]|` (for a positive
/// semidefinite `h` the largest diagonal entry bounds every entry).
pub const SYMMETRY_TOL: f64 = 1e-10;

/// Dimensions of a dense QP, fixed when a problem or a solver is built.
///
/// * `n`: number of variables (TSID: `qdd` (9) + `tau` (6) + `lambda` (3) = 18),
/// * `m_eq`: number of equality rows (TSID: 9 dynamics + 3 contact = 12), `m_eq <= n`,
/// * `m_in`: number of inequality rows `C x >= d` (TSID: 16 to 28).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QpDims {
    n: usize,
    m_eq: usize,
    m_in: usize,
}

impl QpDims {
    /// Checks and stores the dimensions: `n >= 1` and `m_eq <= n` (more equality rows than
    /// variables can never have full row rank). `m_in` may be 0.
    pub const fn new(n: usize, m_eq: usize, m_in: usize) -> Result<Self, DimsError> {
        if n == 0 {
            return Err(DimsError::NoVariables);
        }
        if m_eq > n {
            return Err(DimsError::TooManyEqualities { m_eq, n });
        }
        Ok(Self { n, m_eq, m_in })
    }

    /// Number of variables `n`.
    pub const fn n(&self) -> usize {
        self.n
    }

    /// Number of equality rows `m_eq`.
    pub const fn m_eq(&self) -> usize {
        self.m_eq
    }

    /// Number of inequality rows `m_in`.
    pub const fn m_in(&self) -> usize {
        self.m_in
    }

    /// Dimension of the nullspace of a full-row-rank `a_eq`: `n - m_eq`.
    pub const fn nullspace_dim(&self) -> usize {
        self.n - self.m_eq
    }
}

/// A dense, strictly convex QP
///
/// ```text
///   minimise    0.5 x^T h x + g^T x
///   subject to  a_eq x  = b_eq      (m_eq rows)
///               c_ineq x >= d_ineq  (m_in rows, single-sided)
/// ```
///
/// Conventions:
/// * Inequalities are **single-sided lower bounds** `C x >= d`. A two-sided bound
///   `lo <= c^T x <= hi` is two rows: `c^T x >= lo` and `-c^T x >= -hi`; a one-sided upper
///   bound `c^T x <= hi` is the row `-c^T x >= -hi`. Every entry must be finite (no ±inf):
///   to disable a row, set it to zero with `d = -1` (a zero row with `d <= 0` is always
///   satisfied; with `d > 0` the problem is infeasible).
/// * `h` must be symmetric; both solvers read only its upper triangle (`i <= j`), and
///   [`validate`](Self::validate) rejects a lower triangle that does not mirror it.
///   Strict convexity is needed only on the nullspace of `a_eq`: `Z^T h Z` positive definite.
/// * `a_eq` must have full row rank (checked by the active-set solver).
/// * Multiplier signs (see [`QpSolution`]): `h x + g = a_eq^T mult_eq + c_ineq^T mult_ineq`,
///   `mult_ineq >= 0`.
///
/// The fields are public so a formulation layer can fill them in place every tick
/// (`problem.h.copy_from(..)`, `problem.g[i] = ..`); the storage is allocated once in
/// [`new`](Self::new). Replacing a field with a matrix of another shape is caught by
/// [`validate`](Self::validate) (and so by every `solve`) as
/// [`QpError::DimensionMismatch`].
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    dims: QpDims,
    /// Hessian `h`, n x n, symmetric (upper triangle read).
    pub h: DMatrix<f64>,
    /// Linear cost `g`, n.
    pub g: DVector<f64>,
    /// Equality matrix `a_eq`, m_eq x n, full row rank.
    pub a_eq: DMatrix<f64>,
    /// Equality right-hand side `b_eq`, m_eq.
    pub b_eq: DVector<f64>,
    /// Inequality matrix `c_ineq`, m_in x n.
    pub c_ineq: DMatrix<f64>,
    /// Inequality lower bounds `d_ineq`, m_in (`c_ineq x >= d_ineq`), finite.
    pub d_ineq: DVector<f64>,
}

/// Largest violations of the KKT conditions of a [`QpProblem`] at a [`QpSolution`], all
/// infinity norms in the units of the respective rows. See [`QpProblem::kkt_residuals`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktResiduals {
    /// `|h x + g - a_eq^T mult_eq - c_ineq^T mult_ineq|_inf`.
    pub stationarity: f64,
    /// `|a_eq x - b_eq|_inf`.
    pub primal_eq: f64,
    /// `max_i max(0, d_i - c_i^T x)`.
    pub primal_ineq: f64,
    /// `max_i max(0, -mult_ineq_i)`.
    pub dual_ineq: f64,
    /// `max_i |mult_ineq_i * (c_i^T x - d_i)|`.
    pub complementarity: f64,
}

impl KktResiduals {
    /// The largest of the five residuals.
    pub fn max(&self) -> f64 {
        self.stationarity
            .max(self.primal_eq)
            .max(self.primal_ineq)
            .max(self.dual_ineq)
            .max(self.complementarity)
    }
}

impl QpProblem {
    /// Allocates a problem of the given dimensions with all data zero.
    ///
    /// (A zero `h` is not strictly convex: fill the data before solving.)
    pub fn new(dims: QpDims) -> Self {
        let (n, me, mi) = (dims.n, dims.m_eq, dims.m_in);
        Self {
            dims,
            h: DMatrix::zeros(n, n),
            g: DVector::zeros(n),
            a_eq: DMatrix::zeros(me, n),
            b_eq: DVector::zeros(me),
            c_ineq: DMatrix::zeros(mi, n),
            d_ineq: DVector::zeros(mi),
        }
    }

    /// The dimensions fixed at construction.
    pub fn dims(&self) -> QpDims {
        self.dims
    }

    /// Checks the shapes against [`dims`](Self::dims) only.
    ///
    /// Errors: [`QpError::DimensionMismatch`] naming the first wrong block.
    pub fn check_dims(&self) -> Result<(), QpError> {
        self.check_dims_against(self.dims)
    }

    /// Checks the shapes against `dims` (a solver's dimensions).
    fn check_dims_against(&self, dims: QpDims) -> Result<(), QpError> {
        let (n, me, mi) = (dims.n, dims.m_eq, dims.m_in);
        // (block, expected shape, actual shape)
        type ShapeCheck = (QpBlock, (usize, usize), (usize, usize));
        let checks: [ShapeCheck; 6] = [
            (QpBlock::Hessian, (n, n), self.h.shape()),
            (QpBlock::Gradient, (n, 1), self.g.shape()),
            (QpBlock::EqMatrix, (me, n), self.a_eq.shape()),
            (QpBlock::EqVector, (me, 1), self.b_eq.shape()),
            (QpBlock::IneqMatrix, (mi, n), self.c_ineq.shape()),
            (QpBlock::IneqVector, (mi, 1), self.d_ineq.shape()),
        ];
        for (block, expected, found) in checks {
            if expected != found {
                return Err(QpError::DimensionMismatch {
                    block,
                    expected_rows: expected.0,
                    expected_cols: expected.1,
                    rows: found.0,
                    cols: found.1,
                });
            }
        }
        Ok(())
    }

    /// Checks the problem data: shapes ([`QpError::DimensionMismatch`]), every entry finite
    /// ([`QpError::NonFinite`] naming the block and entry) and `h` symmetric within
    /// [`SYMMETRY_TOL`] ([`QpError::NotSymmetric`]). Allocation-free; every solver calls it.
    ///
    /// It does not check rank or convexity; the solvers report those.
    pub fn validate(&self) -> Result<(), QpError> {
        self.validate_against(self.dims)
    }

    /// [`validate`](Self::validate) with the shapes checked against a solver's `dims`.
    pub(crate) fn validate_against(&self, dims: QpDims) -> Result<(), QpError> {
        self.check_dims_against(dims)?;
        check_finite(QpBlock::Hessian, &self.h)?;
        check_finite(QpBlock::Gradient, &self.g)?;
        check_finite(QpBlock::EqMatrix, &self.a_eq)?;
        check_finite(QpBlock::EqVector, &self.b_eq)?;
        check_finite(QpBlock::IneqMatrix, &self.c_ineq)?;
        check_finite(QpBlock::IneqVector, &self.d_ineq)?;
        let n = dims.n;
        let h = self.h.as_slice();
        let dmax = (0..n).fold(0.0_f64, |m, i| m.max(h[i * n + i].abs()));
        let tol = SYMMETRY_TOL * dmax;
        for j in 0..n {
            let col = &h[j * n..(j + 1) * n];
            for (i, &lower) in col.iter().enumerate().skip(j + 1) {
                // lower = h[(i, j)], mirrored entry h[(j, i)] in column i.
                if (lower - h[i * n + j]).abs() > tol {
                    return Err(QpError::NotSymmetric { row: i, col: j });
                }
            }
        }
        Ok(())
    }

    /// Objective `0.5 x^T h x + g^T x` (upper triangle of `h` read), `x` of length n.
    ///
    /// Errors: [`QpError::DimensionMismatch`] for a misshaped problem block or `x`
    /// ([`QpBlock::SolutionX`]).
    pub fn objective(&self, x: &DVector<f64>) -> Result<f64, QpError> {
        self.check_dims()?;
        let n = self.dims.n;
        check_len(QpBlock::SolutionX, n, x.len())?;
        let mut quad = 0.0;
        for j in 0..n {
            let mut col = 0.0;
            for i in 0..j {
                col += self.h[(i, j)] * x[i];
            }
            // off-diagonal terms twice, diagonal once
            quad += x[j] * (2.0 * col + self.h[(j, j)] * x[j]);
        }
        Ok(0.5 * quad + self.g.dot(x))
    }

    /// KKT residuals of `sol` for this problem (allocation-free).
    ///
    /// Errors: [`QpError::DimensionMismatch`] for a misshaped problem block or solution
    /// vector (the solvers' own solutions always match their dimensions).
    pub fn kkt_residuals(&self, sol: &QpSolution) -> Result<KktResiduals, QpError> {
        self.check_dims()?;
        let (n, me, mi) = (self.dims.n, self.dims.m_eq, self.dims.m_in);
        check_len(QpBlock::SolutionX, n, sol.x.len())?;
        check_len(QpBlock::SolutionMultEq, me, sol.mult_eq.len())?;
        check_len(QpBlock::SolutionMultIneq, mi, sol.mult_ineq.len())?;
        let x = &sol.x;
        let mut stationarity = 0.0_f64;
        for i in 0..n {
            let mut r = self.g[i];
            for j in 0..n {
                let hij = if i <= j {
                    self.h[(i, j)]
                } else {
                    self.h[(j, i)]
                };
                r += hij * x[j];
            }
            for k in 0..me {
                r -= self.a_eq[(k, i)] * sol.mult_eq[k];
            }
            for k in 0..mi {
                r -= self.c_ineq[(k, i)] * sol.mult_ineq[k];
            }
            stationarity = stationarity.max(r.abs());
        }
        let mut primal_eq = 0.0_f64;
        for k in 0..me {
            let mut r = -self.b_eq[k];
            for j in 0..n {
                r += self.a_eq[(k, j)] * x[j];
            }
            primal_eq = primal_eq.max(r.abs());
        }
        let (mut primal_ineq, mut dual_ineq, mut complementarity) = (0.0_f64, 0.0_f64, 0.0_f64);
        for k in 0..mi {
            let mut slack = -self.d_ineq[k];
            for j in 0..n {
                slack += self.c_ineq[(k, j)] * x[j];
            }
            let z = sol.mult_ineq[k];
            primal_ineq = primal_ineq.max(-slack);
            dual_ineq = dual_ineq.max(-z);
            complementarity = complementarity.max((z * slack).abs());
        }
        Ok(KktResiduals {
            stationarity,
            primal_eq,
            primal_ineq,
            dual_ineq,
            complementarity,
        })
    }
}

fn check_len(block: QpBlock, expected: usize, len: usize) -> Result<(), QpError> {
    if expected == len {
        Ok(())
    } else {
        Err(QpError::DimensionMismatch {
            block,
            expected_rows: expected,
            expected_cols: 1,
            rows: len,
            cols: 1,
        })
    }
}

fn check_finite<R, C, S>(block: QpBlock, m: &nalgebra::Matrix<f64, R, C, S>) -> Result<(), QpError>
where
    R: nalgebra::Dim,
    C: nalgebra::Dim,
    S: nalgebra::RawStorage<f64, R, C> + nalgebra::IsContiguous,
{
    let rows = m.nrows();
    // Column-major contiguous storage: a branch-free scan first, the position only on error.
    let data = m.as_slice();
    // A branch-free OR-reduction vectorises, unlike an early-exit `all`.
    let bad = data.iter().fold(false, |acc, v| acc | !v.is_finite());
    if !bad {
        return Ok(());
    }
    let k = data.iter().position(|v| !v.is_finite()).unwrap_or(0);
    Err(QpError::NonFinite {
        block,
        row: k % rows.max(1),
        col: k / rows.max(1),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn dims() -> QpDims {
        QpDims::new(3, 1, 2).unwrap()
    }

    fn good() -> QpProblem {
        let mut p = QpProblem::new(dims());
        p.h = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, 0.5, 3.0, 0.1, 0.0, 0.1, 1.0]);
        p.a_eq[(0, 0)] = 1.0;
        p.c_ineq[(0, 1)] = 1.0;
        p.c_ineq[(1, 2)] = -1.0;
        p
    }

    #[test]
    fn dims_are_checked() {
        assert_eq!(QpDims::new(0, 0, 0), Err(DimsError::NoVariables));
        assert_eq!(
            QpDims::new(3, 4, 0),
            Err(DimsError::TooManyEqualities { m_eq: 4, n: 3 })
        );
        let d = QpDims::new(18, 12, 24).unwrap();
        assert_eq!(
            (d.n(), d.m_eq(), d.m_in(), d.nullspace_dim()),
            (18, 12, 24, 6)
        );
    }

    #[test]
    fn validate_accepts_good_data() {
        assert_eq!(good().validate(), Ok(()));
    }

    #[test]
    fn validate_names_the_non_finite_block() {
        type Poison = fn(&mut QpProblem);
        let cases: [(QpBlock, Poison); 6] = [
            (QpBlock::Hessian, |p| p.h[(1, 2)] = f64::NAN),
            (QpBlock::Gradient, |p| p.g[2] = f64::INFINITY),
            (QpBlock::EqMatrix, |p| p.a_eq[(0, 1)] = f64::NEG_INFINITY),
            (QpBlock::EqVector, |p| p.b_eq[0] = f64::NAN),
            (QpBlock::IneqMatrix, |p| p.c_ineq[(1, 0)] = f64::NAN),
            (QpBlock::IneqVector, |p| p.d_ineq[1] = f64::NEG_INFINITY),
        ];
        for (block, poison) in cases {
            let mut p = good();
            poison(&mut p);
            match p.validate() {
                Err(QpError::NonFinite { block: b, .. }) => assert_eq!(b, block),
                other => panic!("expected NonFinite in {block}, got {other:?}"),
            }
        }
        let mut p = good();
        p.c_ineq[(1, 0)] = f64::NAN;
        assert_eq!(
            p.validate(),
            Err(QpError::NonFinite {
                block: QpBlock::IneqMatrix,
                row: 1,
                col: 0
            })
        );
    }

    #[test]
    fn validate_rejects_asymmetric_and_misshaped_data() {
        let mut p = good();
        p.h[(2, 0)] = 1.0;
        assert_eq!(p.validate(), Err(QpError::NotSymmetric { row: 2, col: 0 }));
        let mut p = good();
        p.d_ineq = DVector::zeros(3);
        assert_eq!(
            p.validate(),
            Err(QpError::DimensionMismatch {
                block: QpBlock::IneqVector,
                expected_rows: 2,
                expected_cols: 1,
                rows: 3,
                cols: 1
            })
        );
    }

    #[test]
    fn objective_reads_upper_triangle() {
        let mut p = good();
        p.g = DVector::from_vec(vec![1.0, -1.0, 0.5]);
        let x = DVector::from_vec(vec![0.3, -0.7, 1.1]);
        let full = 0.5 * (x.transpose() * &p.h * &x)[(0, 0)] + p.g.dot(&x);
        assert!((p.objective(&x).unwrap() - full).abs() < 1e-14);
        // Garbage in the strict lower triangle does not change the objective.
        p.h[(1, 0)] = 100.0;
        assert!((p.objective(&x).unwrap() - full).abs() < 1e-14);
        assert!(matches!(
            p.objective(&DVector::zeros(2)),
            Err(QpError::DimensionMismatch {
                block: QpBlock::SolutionX,
                ..
            })
        ));
    }
}
