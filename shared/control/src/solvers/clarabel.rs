//! The same QP through the Clarabel interior-point solver: cross-check and fallback.
//!
//! Mapping to Clarabel's standard form `min 0.5 x^T P x + q^T x` s.t. `A x + s = b`,
//! `s in K`:
//!
//! ```text
//!   P = triu(h)   q = g   A = [ a_eq ; -c_ineq ]   b = [ b_eq ; -d_ineq ]
//!   K = ZeroCone(m_eq) x NonnegativeCone(m_in)
//! ```
//!
//! Clarabel's duals `z` satisfy `P x + q + A^T z = 0`, hence `mult_eq = -z_eq` and
//! `mult_ineq = z_in` in this crate's sign convention.
//!
//! `P` and `A` use a fully dense sparsity pattern so their values can be overwritten in
//! place every solve with `update_P` / `update_q` / `update_A` / `update_b`. Clarabel only
//! accepts such updates when presolve is off and no structural zeros were dropped
//! (`presolve_enable = false`, `input_sparse_dropzeros = false`; chordal decomposition only
//! exists with the `sdp` feature and never applies to these cones), which
//! [`ClarabelSolver::with_settings`] forces. Equilibration stays on: its scaling is
//! computed once, from the data of the first solve (the Clarabel object is built lazily
//! then), and Clarabel re-applies that scaling to every update. Call
//! [`ClarabelSolver::rebuild`] to re-equilibrate on the next solve.

use clarabel::algebra::CscMatrix;
use clarabel::solver::traits::Settings as _;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver as _, SolverStatus, SupportedConeT,
};

use super::QpSolver;
use super::error::{QpError, SettingsError};
use super::problem::{QpDims, QpProblem};
use super::solution::{QpSolution, QpStatus};

/// Default activity tolerance: an inequality with slack `<= ACTIVE_TOL * (1 + |d_i|)` is
/// reported in [`QpSolution::active_set`].
pub const ACTIVE_TOL: f64 = 1e-7;

/// Dense QP solved by Clarabel with in-place data updates (see the module docs).
///
/// Unlike [`ActiveSetSolver`](super::ActiveSetSolver), only `h` positive semidefinite is
/// needed (an unbounded QP is reported as [`QpError::Unbounded`]), and rank-deficient
/// equalities are not rejected up front.
pub struct ClarabelSolver {
    dims: QpDims,
    settings: DefaultSettings<f64>,
    active_tol: f64,
    solver: Option<DefaultSolver<f64>>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    p_nz: Vec<f64>,
    q: Vec<f64>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    solution: QpSolution,
}

impl std::fmt::Debug for ClarabelSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelSolver")
            .field("dims", &self.dims)
            .field("built", &self.solver.is_some())
            .field("active_tol", &self.active_tol)
            .finish_non_exhaustive()
    }
}

impl ClarabelSolver {
    /// Clarabel's default settings with the fields this wrapper needs (`verbose = false`,
    /// `presolve_enable = false`, `input_sparse_dropzeros = false`) and tighter
    /// termination tolerances `tol_gap_abs = tol_gap_rel = tol_feas = 1e-10` (Clarabel's
    /// 1e-8 defaults left up to 3.5e-3 relative error in `x` on random TSID-shaped
    /// problems; 1e-10 costs about one more iteration, ~10 instead of ~9).
    pub fn default_settings() -> DefaultSettings<f64> {
        DefaultSettings::<f64> {
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        }
    }

    /// A solver for `dims` with [`default_settings`](Self::default_settings).
    pub fn new(dims: QpDims) -> Self {
        Self::build(dims, Self::default_settings())
    }

    /// A solver for `dims` with the given Clarabel settings. `verbose`, `presolve_enable`
    /// and `input_sparse_dropzeros` are overridden to `false` (needed for in-place data
    /// updates and a silent 1 kHz loop); the rest is validated by Clarabel
    /// ([`SettingsError::Clarabel`]).
    pub fn with_settings(
        dims: QpDims,
        mut settings: DefaultSettings<f64>,
    ) -> Result<Self, SettingsError> {
        settings.verbose = false;
        settings.presolve_enable = false;
        settings.input_sparse_dropzeros = false;
        // Clarabel's own validation only checks the string/boolean selectors of the linear
        // solver (its error type is not nameable outside the crate).
        settings.validate().map_err(|_| SettingsError::Clarabel {
            reason: "invalid `direct_kkt_solver` / `direct_solve_method`",
        })?;
        Ok(Self::build(dims, settings))
    }

    fn build(dims: QpDims, settings: DefaultSettings<f64>) -> Self {
        let (n, me, mi) = (dims.n(), dims.m_eq(), dims.m_in());
        let m = me + mi;
        // Dense upper-triangular pattern of P (column j: rows 0..=j).
        let mut p_colptr = Vec::with_capacity(n + 1);
        let mut p_rowval = Vec::with_capacity(n * (n + 1) / 2);
        p_colptr.push(0);
        for j in 0..n {
            p_rowval.extend(0..=j);
            p_colptr.push(p_rowval.len());
        }
        // Dense pattern of A (column j: rows 0..m).
        let mut a_colptr = Vec::with_capacity(n + 1);
        let mut a_rowval = Vec::with_capacity(n * m);
        a_colptr.push(0);
        for _ in 0..n {
            a_rowval.extend(0..m);
            a_colptr.push(a_rowval.len());
        }
        let mut cones = Vec::with_capacity(2);
        if me > 0 {
            cones.push(SupportedConeT::ZeroConeT(me));
        }
        if mi > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(mi));
        }
        Self {
            dims,
            settings,
            active_tol: ACTIVE_TOL,
            solver: None,
            p_nz: vec![0.0; p_rowval.len()],
            p_colptr,
            p_rowval,
            q: vec![0.0; n],
            a_nz: vec![0.0; a_rowval.len()],
            a_colptr,
            a_rowval,
            b: vec![0.0; m],
            cones,
            solution: QpSolution::new(dims),
        }
    }

    /// Sets the activity tolerance used to fill [`QpSolution::active_set`]
    /// (default [`ACTIVE_TOL`]); must be finite and `> 0`.
    pub fn set_active_tol(&mut self, tol: f64) -> Result<(), SettingsError> {
        if !(tol > 0.0 && tol.is_finite()) {
            return Err(SettingsError::OutOfRange {
                field: "active_tol",
                value: tol,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        self.active_tol = tol;
        Ok(())
    }

    /// Drops the Clarabel object so the next solve rebuilds it (and recomputes the
    /// equilibration scaling) from that solve's data.
    pub fn rebuild(&mut self) {
        self.solver = None;
    }

    /// The solution of the last successful solve (zeros before the first).
    pub fn solution(&self) -> &QpSolution {
        &self.solution
    }

    /// Solves `problem` with Clarabel.
    ///
    /// The first call builds the Clarabel solver (allocates); later calls update its data
    /// in place. Errors: data errors as [`QpProblem::validate`]; `PrimalInfeasible` ->
    /// [`QpError::Infeasible`], `DualInfeasible` -> [`QpError::Unbounded`],
    /// `MaxIterations` -> [`QpError::IterationLimit`], other failures ->
    /// [`QpError::NumericalFailure`]. `AlmostSolved` is returned as `Ok` with
    /// [`QpStatus::AlmostSolved`].
    pub fn solve(&mut self, problem: &QpProblem) -> Result<&QpSolution, QpError> {
        problem.validate_against(self.dims)?;
        self.fill(problem);
        let solver = match self.solver.as_mut() {
            Some(s) => {
                s.update_P(&self.p_nz).map_err(update_failed)?;
                s.update_q(&self.q).map_err(update_failed)?;
                s.update_A(&self.a_nz).map_err(update_failed)?;
                s.update_b(&self.b).map_err(update_failed)?;
                s
            }
            None => {
                let n = self.dims.n();
                let m = self.b.len();
                let p = CscMatrix::new(
                    n,
                    n,
                    self.p_colptr.clone(),
                    self.p_rowval.clone(),
                    self.p_nz.clone(),
                );
                let a = CscMatrix::new(
                    m,
                    n,
                    self.a_colptr.clone(),
                    self.a_rowval.clone(),
                    self.a_nz.clone(),
                );
                let s = DefaultSolver::new(
                    &p,
                    &self.q,
                    &a,
                    &self.b,
                    &self.cones,
                    self.settings.clone(),
                )
                .map_err(|_| QpError::NumericalFailure {
                    solver: "clarabel",
                    reason: "clarabel rejected the problem data at setup",
                })?;
                if !s.is_data_update_allowed() {
                    return Err(QpError::NumericalFailure {
                        solver: "clarabel",
                        reason: "clarabel modified the problem structure; in-place updates impossible",
                    });
                }
                self.solver.insert(s)
            }
        };
        solver.solve();
        let cs = &solver.solution;
        let status = match cs.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Err(QpError::Infeasible);
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                return Err(QpError::Unbounded);
            }
            SolverStatus::MaxIterations => {
                return Err(QpError::IterationLimit {
                    iterations: cs.iterations,
                });
            }
            other => {
                return Err(QpError::NumericalFailure {
                    solver: "clarabel",
                    reason: status_reason(other),
                });
            }
        };
        let (me, mi) = (self.dims.m_eq(), self.dims.m_in());
        let sol = &mut self.solution;
        sol.x.as_mut_slice().copy_from_slice(&cs.x);
        for k in 0..me {
            sol.mult_eq[k] = -cs.z[k];
        }
        sol.active_set.clear();
        for k in 0..mi {
            sol.mult_ineq[k] = cs.z[me + k];
            if cs.s[me + k] <= self.active_tol * (1.0 + problem.d_ineq[k].abs()) {
                sol.active_set.push(k);
            }
        }
        sol.iterations = cs.iterations;
        sol.objective = cs.obj_val;
        sol.status = status;
        sol.warm_started = false;
        Ok(&self.solution)
    }

    /// Copies the problem into Clarabel's value arrays (dense patterns, column-major).
    fn fill(&mut self, p: &QpProblem) {
        let (n, me, mi) = (self.dims.n(), self.dims.m_eq(), self.dims.m_in());
        let h = p.h.as_slice();
        let mut t = 0;
        for j in 0..n {
            self.p_nz[t..t + j + 1].copy_from_slice(&h[j * n..j * n + j + 1]);
            t += j + 1;
        }
        self.q.copy_from_slice(p.g.as_slice());
        let m = me + mi;
        let aeq = p.a_eq.as_slice();
        let c = p.c_ineq.as_slice();
        for j in 0..n {
            let col = &mut self.a_nz[j * m..(j + 1) * m];
            col[..me].copy_from_slice(&aeq[j * me..(j + 1) * me]);
            for (dst, src) in col[me..].iter_mut().zip(&c[j * mi..(j + 1) * mi]) {
                *dst = -src;
            }
        }
        self.b[..me].copy_from_slice(p.b_eq.as_slice());
        for (dst, src) in self.b[me..].iter_mut().zip(p.d_ineq.iter()) {
            *dst = -src;
        }
    }
}

fn update_failed(_: clarabel::solver::DataUpdateError) -> QpError {
    QpError::NumericalFailure {
        solver: "clarabel",
        reason: "clarabel refused the in-place data update",
    }
}

fn status_reason(status: SolverStatus) -> &'static str {
    match status {
        SolverStatus::Unsolved => "not solved",
        SolverStatus::MaxTime => "time limit reached",
        SolverStatus::NumericalError => "numerical error",
        SolverStatus::InsufficientProgress => "insufficient progress",
        SolverStatus::CallbackTerminated => "terminated by callback",
        _ => "unexpected status",
    }
}

impl QpSolver for ClarabelSolver {
    fn solve(&mut self, problem: &QpProblem) -> Result<&QpSolution, QpError> {
        ClarabelSolver::solve(self, problem)
    }

    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn dims(&self) -> QpDims {
        self.dims
    }
}
