//! A persistent clarabel QP with a fixed sparsity pattern, filled from dense buffers.
//!
//! Problem form (clarabel's): `min 0.5 x^T P x + q^T x  s.t.  A x + s = b`, with
//! `s in {0}^n_eq x R_+^n_ineq` (equality rows first). `P` is given as a dense symmetric
//! `n_hess x n_hess` block in the top-left corner (only its upper triangle is read); `A` as a
//! dense `m x n_var` matrix of which only the entries of a pattern fixed at construction are
//! read. Structural zeros are kept so the pattern never changes, which lets the clarabel
//! solver be kept across solves and refilled with `update_P/q/A/b` (clarabel 0.11 allows this
//! only with presolve off and without dropped zeros; both are set here). Note that the
//! equilibration clarabel computed for the first data set is then re-applied to later data.

use crate::active_set::{ActiveSetOutcome, ActiveSetQp};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::DMatrix;

/// Outcome of one QP solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpOutcome {
    /// `Solved` or `AlmostSolved`: `x` and `z` hold the primal and dual solution.
    Solved,
    /// Clarabel certified primal infeasibility (possibly at reduced accuracy).
    Infeasible,
    /// Any other terminal status.
    Failed(SolverStatus),
}

/// Setup failure of the clarabel solver (dimension or settings errors).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct QpSetupError(pub String);

pub(crate) struct DenseQp {
    n_var: usize,
    n_hess: usize,
    n_eq: usize,
    m: usize,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    nz_p: Vec<f64>,
    nz_a: Vec<f64>,
    /// Dense Hessian block (`n_hess x n_hess`, symmetric; upper triangle read).
    pub p: DMatrix<f64>,
    /// Linear cost (`n_var`).
    pub q: Vec<f64>,
    /// Dense constraint matrix (`m x n_var`; entries outside the pattern are ignored).
    pub a: DMatrix<f64>,
    /// Right-hand side (`m`).
    pub b: Vec<f64>,
    /// Primal solution after [`Self::solve`] returned `Solved`.
    pub x: Vec<f64>,
    /// Dual solution (`m`), `z >= 0` on the inequality rows.
    pub z: Vec<f64>,
    /// Primal slacks `s = b - A x` (`m`).
    s: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    settings: DefaultSettings<f64>,
    reuse: bool,
    solver: Option<DefaultSolver<f64>>,
    /// Number of times a clarabel solver was constructed.
    pub builds: usize,
    /// The dense active-set solver tried first (QPs whose Hessian covers every variable).
    active_set: Option<ActiveSetQp>,
    /// Whether the last solution came from the active-set solver (exact: nothing to polish).
    last_exact: bool,
    /// Solves answered by the active-set solver.
    pub active_set_solves: usize,
}

impl core::fmt::Debug for DenseQp {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DenseQp")
            .field("n_var", &self.n_var)
            .field("n_hess", &self.n_hess)
            .field("n_eq", &self.n_eq)
            .field("m", &self.m)
            .field("nnz_a", &self.a_rowval.len())
            .field("reuse", &self.reuse)
            .field("builds", &self.builds)
            .finish_non_exhaustive()
    }
}

impl DenseQp {
    /// `pattern(row, col)` says which entries of `A` are structurally nonzero.
    pub(crate) fn new(
        n_var: usize,
        n_hess: usize,
        n_eq: usize,
        n_ineq: usize,
        pattern: impl Fn(usize, usize) -> bool,
        settings: DefaultSettings<f64>,
        reuse: bool,
    ) -> Self {
        let m = n_eq + n_ineq;
        let mut p_colptr = Vec::with_capacity(n_var + 1);
        let mut p_rowval = Vec::new();
        p_colptr.push(0);
        for col in 0..n_var {
            if col < n_hess {
                p_rowval.extend(0..=col);
            }
            p_colptr.push(p_rowval.len());
        }
        let mut a_colptr = Vec::with_capacity(n_var + 1);
        let mut a_rowval = Vec::new();
        a_colptr.push(0);
        for col in 0..n_var {
            a_rowval.extend((0..m).filter(|&row| pattern(row, col)));
            a_colptr.push(a_rowval.len());
        }
        let mut cones = Vec::with_capacity(2);
        if n_eq > 0 {
            cones.push(ZeroConeT(n_eq));
        }
        if n_ineq > 0 {
            cones.push(NonnegativeConeT(n_ineq));
        }
        Self {
            n_var,
            n_hess,
            n_eq,
            m,
            nz_p: vec![0.0; p_rowval.len()],
            nz_a: vec![0.0; a_rowval.len()],
            p_colptr,
            p_rowval,
            a_colptr,
            a_rowval,
            p: DMatrix::zeros(n_hess, n_hess),
            q: vec![0.0; n_var],
            a: DMatrix::zeros(m, n_var),
            b: vec![0.0; m],
            x: vec![0.0; n_var],
            z: vec![0.0; m],
            s: vec![0.0; m],
            cones,
            settings,
            reuse,
            solver: None,
            builds: 0,
            active_set: None,
            last_exact: false,
            active_set_solves: 0,
        }
    }

    /// Tries the dense active-set solver ([`crate::active_set`]) before clarabel on every
    /// solve. Needs `n_hess == n_var` (a positive definite Hessian on every variable).
    pub(crate) fn with_active_set(mut self) -> Self {
        if self.n_hess == self.n_var {
            self.active_set = Some(ActiveSetQp::new(self.n_var, self.m));
        }
        self
    }

    /// Drops the persistent solver so that the next solve rebuilds it (fresh equilibration).
    pub(crate) fn invalidate(&mut self) {
        self.solver = None;
        if let Some(qp) = self.active_set.as_mut() {
            qp.clear_hint();
        }
    }

    /// Warm-starts the active-set solver from the last solve's active rows
    /// ([`ActiveSetQp::set_warm_start`]); no effect without [`Self::with_active_set`].
    pub(crate) fn with_warm_start(mut self, on: bool) -> Self {
        if let Some(qp) = self.active_set.as_mut() {
            qp.set_warm_start(on);
        }
        self
    }

    /// Whether the next solve would reuse an existing clarabel solver.
    pub(crate) fn will_reuse(&self) -> bool {
        self.reuse && self.solver.is_some()
    }

    fn gather(&mut self) {
        for col in 0..self.n_var {
            for idx in self.p_colptr[col]..self.p_colptr[col + 1] {
                self.nz_p[idx] = self.p[(self.p_rowval[idx], col)];
            }
            for idx in self.a_colptr[col]..self.a_colptr[col + 1] {
                self.nz_a[idx] = self.a[(self.a_rowval[idx], col)];
            }
        }
    }

    /// Solves the QP with the current `p, q, a, b`.
    pub(crate) fn solve(&mut self) -> Result<QpOutcome, QpSetupError> {
        self.last_exact = false;
        if let Some(qp) = self.active_set.as_mut()
            && qp.solve(
                &self.p,
                &self.q,
                &self.a,
                &self.b,
                self.n_eq,
                &mut self.x,
                &mut self.z,
            ) == ActiveSetOutcome::Solved
        {
            self.last_exact = true;
            self.active_set_solves += 1;
            return Ok(QpOutcome::Solved);
        }
        self.gather();
        let mut solver = match self.solver.take() {
            Some(mut solver) if self.reuse => {
                let updated = solver
                    .update_P(&self.nz_p)
                    .and_then(|()| solver.update_q(&self.q))
                    .and_then(|()| solver.update_A(&self.nz_a))
                    .and_then(|()| solver.update_b(&self.b));
                match updated {
                    Ok(()) => solver,
                    Err(e) => return Err(QpSetupError(format!("clarabel data update: {e}"))),
                }
            }
            _ => self.build()?,
        };
        solver.solve();
        let status = solver.solution.status;
        let outcome = match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.x.copy_from_slice(&solver.solution.x);
                self.z.copy_from_slice(&solver.solution.z);
                self.s.copy_from_slice(&solver.solution.s);
                if self.x.iter().chain(&self.z).all(|v| v.is_finite()) {
                    QpOutcome::Solved
                } else {
                    QpOutcome::Failed(SolverStatus::NumericalError)
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpOutcome::Infeasible
            }
            other => QpOutcome::Failed(other),
        };
        if self.reuse {
            self.solver = Some(solver);
        }
        Ok(outcome)
    }

    /// Active-set polish of a solved QP (as in OSQP): takes the rows with `z_i > s_i` (and all
    /// equality rows) as active, solves the equality-constrained KKT system
    /// `[P A_a^T; A_a 0] [x; z_a] = [-q; b_a]` by LU with a tiny regularisation and two steps of
    /// iterative refinement, and keeps the result if it is primal feasible (all rows within
    /// `tol (1 + |b_i|)`) and dual feasible (`z_a >= -tol`). Returns whether `x`, `z` were
    /// replaced. Interior-point solutions satisfy the active constraints only to the solver's
    /// tolerance; the polished one satisfies them to rounding, which keeps the SQP merit
    /// function free of QP noise near convergence.
    pub(crate) fn polish(&mut self, tol: f64) -> bool {
        const DELTA: f64 = 1e-11;
        if self.last_exact {
            return false;
        }
        let n = self.n_var;
        let mut active_index = vec![usize::MAX; self.m];
        let mut n_act = 0;
        for (row, slot) in active_index.iter_mut().enumerate() {
            if row < self.n_eq || self.z[row] > self.s[row] {
                *slot = n_act;
                n_act += 1;
            }
        }
        let dim = n + n_act;
        let mut k = DMatrix::zeros(dim, dim);
        k.view_mut((0, 0), (self.n_hess, self.n_hess))
            .copy_from(&self.p);
        for col in 0..n {
            for idx in self.a_colptr[col]..self.a_colptr[col + 1] {
                let row = self.a_rowval[idx];
                let ai = active_index[row];
                if ai != usize::MAX {
                    let v = self.a[(row, col)];
                    k[(n + ai, col)] = v;
                    k[(col, n + ai)] = v;
                }
            }
        }
        let mut rhs = nalgebra::DVector::zeros(dim);
        for i in 0..n {
            rhs[i] = -self.q[i];
        }
        for (row, &ai) in active_index.iter().enumerate() {
            if ai != usize::MAX {
                rhs[n + ai] = self.b[row];
            }
        }
        let mut kreg = k.clone();
        for i in 0..dim {
            kreg[(i, i)] += if i < n { DELTA } else { -DELTA };
        }
        let lu = kreg.lu();
        let Some(mut sol) = lu.solve(&rhs) else {
            return false;
        };
        for _ in 0..2 {
            let res = &rhs - &k * &sol;
            match lu.solve(&res) {
                Some(d) => sol += d,
                None => return false,
            }
        }
        if !sol.iter().all(|v| v.is_finite()) {
            return false;
        }
        // Feasibility of every row and sign of the active inequality multipliers.
        let mut ax = vec![0.0; self.m];
        for col in 0..n {
            for idx in self.a_colptr[col]..self.a_colptr[col + 1] {
                let row = self.a_rowval[idx];
                ax[row] += self.a[(row, col)] * sol[col];
            }
        }
        for row in self.n_eq..self.m {
            if ax[row] > self.b[row] + tol * (1.0 + self.b[row].abs()) {
                return false;
            }
            let ai = active_index[row];
            if ai != usize::MAX && sol[n + ai] < -tol {
                return false;
            }
        }
        for i in 0..n {
            self.x[i] = sol[i];
        }
        for (row, &ai) in active_index.iter().enumerate() {
            self.z[row] = if ai == usize::MAX {
                0.0
            } else if row < self.n_eq {
                sol[n + ai]
            } else {
                sol[n + ai].max(0.0)
            };
        }
        true
    }

    fn build(&mut self) -> Result<DefaultSolver<f64>, QpSetupError> {
        let p = CscMatrix::new(
            self.n_var,
            self.n_var,
            self.p_colptr.clone(),
            self.p_rowval.clone(),
            self.nz_p.clone(),
        );
        let a = CscMatrix::new(
            self.m,
            self.n_var,
            self.a_colptr.clone(),
            self.a_rowval.clone(),
            self.nz_a.clone(),
        );
        self.builds += 1;
        DefaultSolver::new(&p, &self.q, &a, &self.b, &self.cones, self.settings.clone())
            .map_err(|e| QpSetupError(format!("clarabel setup: {e}")))
    }
}

/// Clarabel settings used for all QPs of this crate: quiet, presolve off (required for data
/// updates), structural zeros kept, the given tolerance for gap and feasibility.
pub(crate) fn clarabel_settings(tol: f64, max_iter: u32) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol,
        ..DefaultSettings::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min 0.5 (3 x0^2 + 2 x1^2) - x0 - x1  s.t.  x0 + x1 = 1, x0 <= 0.3.
    /// KKT: with x0 = 0.3 active: x1 = 0.7; stationarity 3 x0 - 1 + l + mu = 0,
    /// 2 x1 - 1 + l = 0 -> l = -0.4, mu = 1 - 0.9 + 0.4 = 0.5.
    fn fill(qp: &mut DenseQp) {
        qp.p[(0, 0)] = 3.0;
        qp.p[(1, 1)] = 2.0;
        qp.q.copy_from_slice(&[-1.0, -1.0]);
        qp.a[(0, 0)] = 1.0;
        qp.a[(0, 1)] = 1.0;
        qp.a[(1, 0)] = 1.0;
        qp.b[..2].copy_from_slice(&[1.0, 0.3]);
    }

    #[test]
    fn solves_small_qp_and_reuses_solver() {
        let pattern = |row: usize, col: usize| row == 0 || col == 0;
        let mut qp = DenseQp::new(2, 2, 1, 1, pattern, clarabel_settings(1e-10, 100), true);
        fill(&mut qp);
        assert_eq!(qp.solve().unwrap(), QpOutcome::Solved);
        assert!((qp.x[0] - 0.3).abs() < 1e-7 && (qp.x[1] - 0.7).abs() < 1e-7);
        assert!((qp.z[0] + 0.4).abs() < 1e-6 && (qp.z[1] - 0.5).abs() < 1e-6);
        // Polish makes the active constraints exact.
        assert!(qp.polish(1e-9));
        assert!((qp.x[0] - 0.3).abs() < 1e-14 && (qp.x[1] - 0.7).abs() < 1e-14);
        assert!((qp.z[0] + 0.4).abs() < 1e-12 && (qp.z[1] - 0.5).abs() < 1e-12);
        // New data, same pattern: bound moves to 0.2 -> x = (0.2, 0.8).
        qp.b[1] = 0.2;
        assert!(qp.will_reuse());
        assert_eq!(qp.solve().unwrap(), QpOutcome::Solved);
        assert_eq!(qp.builds, 1);
        assert!((qp.x[0] - 0.2).abs() < 1e-7 && (qp.x[1] - 0.8).abs() < 1e-7);
        // Infeasible: x0 + x1 = 1 with x0 <= 0.3 and x1 <= 0.
        let mut bad = DenseQp::new(2, 2, 1, 2, |_, _| true, clarabel_settings(1e-8, 100), false);
        fill(&mut bad);
        bad.a[(2, 1)] = 1.0;
        assert_eq!(bad.solve().unwrap(), QpOutcome::Infeasible);
    }

    /// The active-set solver against clarabel on random strictly convex QPs of the TO's
    /// shape (few variables, many rows, some equalities, many active inequalities).
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn active_set_matches_clarabel_on_random_qps() {
        use crate::active_set::{ActiveSetOutcome, ActiveSetQp};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut solved = 0;
        for trial in 0..60 {
            let n = 2 + trial % 9;
            let n_eq = trial % 3;
            let n_in = 5 + 37 * (trial % 5);
            let mut ip = DenseQp::new(
                n,
                n,
                n_eq,
                n_in,
                |_, _| true,
                clarabel_settings(1e-10, 200),
                false,
            );
            let g = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
            ip.p = &g * g.transpose() + DMatrix::identity(n, n) * 0.1;
            for v in &mut ip.q {
                *v = rng.random_range(-3.0..3.0);
            }
            ip.a = DMatrix::from_fn(n_eq + n_in, n, |_, _| rng.random_range(-1.0..1.0));
            // Feasible by construction: b = A x_f (+ slack on the inequality rows).
            let xf: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
            for r in 0..n_eq + n_in {
                let ax: f64 = (0..n).map(|c| ip.a[(r, c)] * xf[c]).sum();
                ip.b[r] = ax
                    + if r < n_eq {
                        0.0
                    } else {
                        rng.random_range(0.0..0.3)
                    };
            }
            assert_eq!(ip.solve().unwrap(), QpOutcome::Solved, "trial {trial}");
            let mut asq = ActiveSetQp::new(n, n_eq + n_in);
            let (mut x, mut z) = (vec![0.0; n], vec![0.0; n_eq + n_in]);
            let out = asq.solve(&ip.p, &ip.q, &ip.a, &ip.b, n_eq, &mut x, &mut z);
            assert_eq!(out, ActiveSetOutcome::Solved, "trial {trial}");
            for c in 0..n {
                assert!(
                    (x[c] - ip.x[c]).abs() < 1e-6,
                    "trial {trial}: x[{c}] {} vs clarabel {}",
                    x[c],
                    ip.x[c]
                );
            }
            for r in 0..n_eq + n_in {
                assert!(
                    (z[r] - ip.z[r]).abs() < 1e-5 * (1.0 + ip.z[r].abs()),
                    "trial {trial}: z[{r}] {} vs clarabel {}",
                    z[r],
                    ip.z[r]
                );
            }
            solved += 1;
        }
        assert_eq!(solved, 60);
        // Infeasible: x0 + x1 = 1 with x0 <= 0.3 and x1 <= 0.
        let mut bad = DenseQp::new(2, 2, 1, 2, |_, _| true, clarabel_settings(1e-8, 100), false);
        fill(&mut bad);
        bad.a[(2, 1)] = 1.0;
        let mut asq = ActiveSetQp::new(2, 3);
        let (mut x, mut z) = (vec![0.0; 2], vec![0.0; 3]);
        assert_eq!(
            asq.solve(&bad.p, &bad.q, &bad.a, &bad.b, 1, &mut x, &mut z),
            ActiveSetOutcome::Infeasible
        );
        // Through DenseQp: the active-set answer of the small QP above, exact.
        let mut qp = DenseQp::new(2, 2, 1, 1, |_, _| true, clarabel_settings(1e-10, 100), true)
            .with_active_set();
        fill(&mut qp);
        assert_eq!(qp.solve().unwrap(), QpOutcome::Solved);
        assert_eq!(qp.active_set_solves, 1);
        assert!((qp.x[0] - 0.3).abs() < 1e-14 && (qp.x[1] - 0.7).abs() < 1e-14);
        assert!((qp.z[0] + 0.4).abs() < 1e-12 && (qp.z[1] - 0.5).abs() < 1e-12);
    }
}
