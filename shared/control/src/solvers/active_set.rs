//! Nullspace elimination + Goldfarb–Idnani dual active-set QP solver.
//!
//! Algorithm (implemented from D. Goldfarb and A. Idnani, "A numerically stable dual
//! method for solving strictly convex quadratic programs", Math. Programming 27, 1983):
//!
//! 1. **Equalities.** Each row of `a_eq` is scaled to unit norm, then `a_eq^T P = Q R`
//!    (column-pivoted Householder QR). `|R_kk| <= rank_tol |R_00|` means the equalities
//!    are rank deficient ([`QpError::RankDeficientEqualities`]). With `Q = [Q1 Z]`,
//!    `x = x_p + Z y`, `x_p = Q1 R^{-T} P^T b_eq`, and `Z` (n x (n - m_eq)) is an
//!    orthonormal nullspace basis.
//! 2. **Reduced QP.** `min 0.5 y^T Hr y + gr^T y` s.t. `n_i^T y >= b_i`, with
//!    `Hr = Z^T h Z`, `gr = Z^T (h x_p + g)`, `n_i = Z^T c_i`, `b_i = d_i - c_i^T x_p`.
//!    Rows are normalised (`|n_i| = 1`) so the feasibility tolerance is a distance. A row
//!    with `|n_i| <= dependency_tol |c_i|` is constant on the equality manifold: it is
//!    checked once at `x_p` (infeasible if violated) and left out of the iteration.
//! 3. **Dual active set.** `Hr = L L^T`; `J = L^{-T} Q_A` with `J^T N_A = [R_A; 0]`
//!    (`R_A` upper triangular) is kept up to date with Givens rotations when a
//!    constraint is added or dropped. Starting from the unconstrained minimum (cold) or
//!    from the previous active set (warm, see below), the most violated constraint is
//!    added; the primal step `z = J2 J2^T n_p` and dual step `r = R^{-1} J1^T n_p` give
//!    the full step `t2 = -s_p / |J2^T n_p|^2` and partial step `t1 = min u_k / r_k`
//!    (`r_k > 0`). `|J2^T n_p| <= dependency_tol |J^T n_p|` means `n_p` is (numerically)
//!    a combination of the active normals: no primal step is taken (no division by ~0),
//!    only a dual step with a drop, and if no `r_k > 0` exists the QP is infeasible.
//! 4. **Warm start.** The previous active set is re-added (dependent rows skipped), the
//!    equality-constrained QP on it is solved in closed form, constraints with negative
//!    multipliers are dropped one at a time (most negative first) until all multipliers
//!    are `>= 0`. That point is optimal for a relaxation, i.e. a valid Goldfarb–Idnani
//!    starting pair, so the iteration simply continues from it; when the previous active
//!    set is still optimal, it finishes with zero iterations. Any failure on the warm path
//!    falls back to a cold start.
//!
//! Everything is sized in [`ActiveSetSolver::new`]; `solve` allocates nothing.

use nalgebra::DMatrix;

use super::QpSolver;
use super::error::{QpError, SettingsError, WarmStartError};
use super::linalg::{
    apply_q, apply_qt, axpy, cholesky_lower, dot, givens, inverse_transpose_lower, qr_colpiv,
    rotate_columns,
};
use super::problem::{QpDims, QpProblem};
use super::solution::{QpSolution, QpStatus};

/// Relative pivot threshold of the reduced-Hessian Cholesky factorisation: a pivot
/// `<= PD_TOL * max_i (Z^T h Z)_ii` is reported as [`QpError::NotPositiveDefinite`].
pub const PD_TOL: f64 = 1e-13;

/// Dual step entries `r_k <= DUAL_STEP_TOL` are treated as non-positive in the ratio test
/// (`r` is dimensionless: a ratio of multiplier changes).
const DUAL_STEP_TOL: f64 = 1e-12;

/// Tolerances and limits of [`ActiveSetSolver`]. All tolerances are dimensionless or, where
/// stated, in the units of the (row-normalised) constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSettings {
    /// A constraint counts as violated when its normalised residual (a distance in `x`
    /// space, along the equality manifold) is below `-feasibility_tol * (1 + |b_i|)`.
    /// Default `1e-9`.
    pub feasibility_tol: f64,
    /// Sine-like threshold for linear dependence: a constraint normal whose component
    /// outside the span of the active normals (in the `Hr^{-1}` metric) is below
    /// `dependency_tol` times its norm is treated as dependent. Default `1e-10`.
    pub dependency_tol: f64,
    /// Relative threshold on the diagonal of the pivoted QR of the row-normalised `a_eq^T`
    /// for rank deficiency. Default `1e-10`.
    pub rank_tol: f64,
    /// Maximum number of add/drop steps per solve (each of the warm and the cold attempt).
    /// Default 200.
    pub max_iterations: u32,
    /// Start from the previous solve's active set. Default `true`.
    pub warm_start: bool,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            feasibility_tol: 1e-9,
            dependency_tol: 1e-10,
            rank_tol: 1e-10,
            max_iterations: 200,
            warm_start: true,
        }
    }
}

impl ActiveSetSettings {
    /// Checks every tolerance is finite and in `(0, 1)` (NaN fails) and
    /// `max_iterations >= 1`.
    pub fn validate(&self) -> Result<(), SettingsError> {
        for (field, value) in [
            ("feasibility_tol", self.feasibility_tol),
            ("dependency_tol", self.dependency_tol),
            ("rank_tol", self.rank_tol),
        ] {
            if !(value > 0.0 && value < 1.0) {
                return Err(SettingsError::OutOfRange {
                    field,
                    value,
                    min: 0.0,
                    max: 1.0,
                });
            }
        }
        if self.max_iterations == 0 {
            return Err(SettingsError::ZeroIterations {
                field: "max_iterations",
            });
        }
        Ok(())
    }
}

/// Dense strictly convex QP solver: nullspace elimination of the equalities followed by the
/// Goldfarb–Idnani dual active-set method with warm start (see the module docs).
///
/// Sized once for a [`QpDims`]; [`solve`](Self::solve) is allocation-free.
#[derive(Debug, Clone)]
pub struct ActiveSetSolver {
    dims: QpDims,
    settings: ActiveSetSettings,
    /// Nullspace dimension `n - m_eq`.
    nr: usize,

    // --- equality elimination (n x m_eq etc.) ---
    /// `a_eq^T` (row-normalised), overwritten by its QR factors. n x m_eq.
    qr: DMatrix<f64>,
    qr_tau: Vec<f64>,
    qr_perm: Vec<usize>,
    qr_colnorm: Vec<f64>,
    /// `1 / |a_eq row k|`.
    eq_scale: Vec<f64>,
    /// Nullspace basis Z, n x nr.
    z: DMatrix<f64>,
    /// Particular solution x_p, n.
    xp: Vec<f64>,
    /// Symmetric copy of h (from its upper triangle), n x n.
    hs: DMatrix<f64>,
    /// h Z, n x nr.
    hz: DMatrix<f64>,
    /// Scratch, n.
    tmp_n: Vec<f64>,

    // --- reduced problem ---
    /// Z^T h Z, then its Cholesky factor L (lower), nr x nr.
    hr: DMatrix<f64>,
    /// L^{-T}, nr x nr.
    j_init: DMatrix<f64>,
    /// Reduced gradient, nr.
    gr: Vec<f64>,
    /// Normalised reduced inequality rows n_i^T, m_in x nr.
    cz: DMatrix<f64>,
    /// The same rows as columns n_i, nr x m_in.
    nmat: DMatrix<f64>,
    /// Normalised reduced right-hand sides b_i, m_in.
    bred: Vec<f64>,
    /// |Z^T c_i| (0 for rows left out of the iteration), m_in.
    row_scale: Vec<f64>,
    /// Row takes part in the active-set iteration, m_in.
    usable: Vec<bool>,
    /// Scratch, m_in.
    tmp_m: Vec<f64>,
    /// Squared row norms of c_ineq, m_in.
    cnorm2: Vec<f64>,

    // --- Goldfarb–Idnani state ---
    /// J = L^{-T} Q, nr x nr.
    jm: DMatrix<f64>,
    /// R (upper triangular, first |A| columns used), nr x nr.
    rm: DMatrix<f64>,
    /// Reduced primal iterate, nr.
    y: Vec<f64>,
    /// Multipliers of the active constraints (normalised rows), nr.
    u: Vec<f64>,
    /// Active constraints in factorisation order, capacity nr.
    active: Vec<usize>,
    /// Membership flags, m_in.
    is_active: Vec<bool>,
    /// J^T n_p, nr.
    dv: Vec<f64>,
    /// Primal step direction, nr.
    zv: Vec<f64>,
    /// Dual step direction / scratch, nr.
    rv: Vec<f64>,
    /// J^T gr scratch, nr.
    wv: Vec<f64>,

    /// Active set of the last successful solve (factorisation order), capacity m_in.
    prev_active: Vec<usize>,
    solution: QpSolution,
}

impl ActiveSetSolver {
    /// Allocates every workspace for `dims`, with [`ActiveSetSettings::default`].
    pub fn new(dims: QpDims) -> Self {
        Self::build(dims, ActiveSetSettings::default())
    }

    /// Allocates every workspace for `dims` with the given settings (validated with
    /// [`ActiveSetSettings::validate`]).
    pub fn with_settings(dims: QpDims, settings: ActiveSetSettings) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self::build(dims, settings))
    }

    fn build(dims: QpDims, settings: ActiveSetSettings) -> Self {
        let (n, me, mi) = (dims.n(), dims.m_eq(), dims.m_in());
        let nr = dims.nullspace_dim();
        Self {
            dims,
            settings,
            nr,
            qr: DMatrix::zeros(n, me),
            qr_tau: vec![0.0; me],
            qr_perm: vec![0; me],
            qr_colnorm: vec![0.0; me],
            eq_scale: vec![0.0; me],
            z: DMatrix::zeros(n, nr),
            xp: vec![0.0; n],
            hs: DMatrix::zeros(n, n),
            hz: DMatrix::zeros(n, nr),
            tmp_n: vec![0.0; n],
            hr: DMatrix::zeros(nr, nr),
            j_init: DMatrix::zeros(nr, nr),
            gr: vec![0.0; nr],
            cz: DMatrix::zeros(mi, nr),
            nmat: DMatrix::zeros(nr, mi),
            bred: vec![0.0; mi],
            row_scale: vec![0.0; mi],
            usable: vec![false; mi],
            tmp_m: vec![0.0; mi],
            cnorm2: vec![0.0; mi],
            jm: DMatrix::zeros(nr, nr),
            rm: DMatrix::zeros(nr, nr),
            y: vec![0.0; nr],
            u: vec![0.0; nr],
            active: Vec::with_capacity(nr),
            is_active: vec![false; mi],
            dv: vec![0.0; nr],
            zv: vec![0.0; nr],
            rv: vec![0.0; nr],
            wv: vec![0.0; nr],
            prev_active: Vec::with_capacity(mi),
            solution: QpSolution::new(dims),
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// The solution of the last successful solve (zeros before the first).
    pub fn solution(&self) -> &QpSolution {
        &self.solution
    }

    /// Forgets the remembered active set: the next solve starts cold.
    pub fn clear_warm_start(&mut self) {
        self.prev_active.clear();
    }

    /// Seeds the next solve with an active set guess (inequality row indices, e.g. from
    /// [`ClarabelSolver`](super::ClarabelSolver) after a fallback). Duplicates and rows that
    /// turn out dependent are skipped at solve time. Allocation-free.
    pub fn set_warm_start(&mut self, active: &[usize]) -> Result<(), WarmStartError> {
        let m_in = self.dims.m_in();
        if active.len() > m_in {
            return Err(WarmStartError::TooMany {
                len: active.len(),
                m_in,
            });
        }
        if let Some(&index) = active.iter().find(|&&i| i >= m_in) {
            return Err(WarmStartError::IndexOutOfRange { index, m_in });
        }
        self.prev_active.clear();
        self.prev_active.extend_from_slice(active);
        Ok(())
    }

    /// Solves `problem` (see [`QpProblem`] for the form and sign conventions).
    ///
    /// Errors: [`QpError::DimensionMismatch`] / [`QpError::NonFinite`] /
    /// [`QpError::NotSymmetric`] for bad data, [`QpError::RankDeficientEqualities`],
    /// [`QpError::NotPositiveDefinite`] (`Z^T h Z` not PD), [`QpError::Infeasible`],
    /// [`QpError::IterationLimit`]. Allocation-free.
    pub fn solve(&mut self, problem: &QpProblem) -> Result<&QpSolution, QpError> {
        problem.validate_against(self.dims)?;
        self.eliminate_equalities(problem)?;
        self.reduce(problem)?;

        let mut iterations = 0_u32;
        let mut warm = false;
        if self.settings.warm_start && !self.prev_active.is_empty() {
            warm = self
                .warm_start(&mut iterations)
                .and_then(|()| self.iterate(&mut iterations))
                .is_ok();
        }
        if !warm {
            iterations = 0;
            self.cold_start();
            self.iterate(&mut iterations)?;
        }
        self.finish(problem, iterations, warm);
        Ok(&self.solution)
    }

    /// Step 1: QR of the row-normalised `a_eq^T`, rank check, x_p and Z.
    fn eliminate_equalities(&mut self, p: &QpProblem) -> Result<(), QpError> {
        let (n, me) = (self.dims.n(), self.dims.m_eq());
        let nr = self.nr;
        {
            let w = self.qr.as_mut_slice();
            let a = p.a_eq.as_slice();
            for i in 0..n {
                for k in 0..me {
                    w[k * n + i] = a[i * me + k];
                }
            }
            for k in 0..me {
                let col = &mut w[k * n..(k + 1) * n];
                let s = dot(col, col);
                let scale = if s > 0.0 { 1.0 / s.sqrt() } else { 1.0 };
                self.eq_scale[k] = scale;
                for v in col.iter_mut() {
                    *v *= scale;
                }
            }
            qr_colpiv(
                w,
                n,
                me,
                &mut self.qr_tau,
                &mut self.qr_perm,
                &mut self.qr_colnorm,
            );
            if me > 0 {
                let r00 = w[0].abs();
                for k in 0..me {
                    let rkk = w[k * n + k].abs();
                    if r00 == 0.0 || rkk <= self.settings.rank_tol * r00 {
                        return Err(QpError::RankDeficientEqualities { rank: k, m_eq: me });
                    }
                }
            }
            // x_p = Q [R^{-T} P^T D b; 0]
            let xp = &mut self.xp;
            xp.fill(0.0);
            for k in 0..me {
                let orig = self.qr_perm[k];
                let mut s = p.b_eq[orig] * self.eq_scale[orig];
                for i in 0..k {
                    s -= w[k * n + i] * xp[i];
                }
                xp[k] = s / w[k * n + k];
            }
            apply_q(w, n, me, &self.qr_tau, xp);
        }
        // Z = Q [0; I]
        let w = self.qr.as_slice();
        let zs = self.z.as_mut_slice();
        zs.fill(0.0);
        for c in 0..nr {
            let col = &mut zs[c * n..(c + 1) * n];
            col[me + c] = 1.0;
            apply_q(w, n, me, &self.qr_tau, col);
        }
        Ok(())
    }

    /// Step 2: reduced Hessian and its factor, reduced gradient and inequality rows.
    fn reduce(&mut self, p: &QpProblem) -> Result<(), QpError> {
        let (n, mi) = (self.dims.n(), self.dims.m_in());
        let nr = self.nr;
        let tol_dep = self.settings.dependency_tol;
        let tol_feas = self.settings.feasibility_tol;

        // hs = h with the lower triangle mirrored from the upper one.
        {
            let hsrc = p.h.as_slice();
            let hs = self.hs.as_mut_slice();
            for j in 0..n {
                for i in 0..=j {
                    let v = hsrc[j * n + i];
                    hs[j * n + i] = v;
                    hs[i * n + j] = v;
                }
            }
        }
        let hs = self.hs.as_slice();
        let zs = self.z.as_slice();
        // hz = hs Z
        {
            let hz = self.hz.as_mut_slice();
            hz.fill(0.0);
            for c in 0..nr {
                let out = &mut hz[c * n..(c + 1) * n];
                for k in 0..n {
                    let zkc = zs[c * n + k];
                    if zkc != 0.0 {
                        axpy(zkc, &hs[k * n..(k + 1) * n], out);
                    }
                }
            }
        }
        // Hr = Z^T hz (lower triangle; Cholesky reads it)
        {
            let hz = self.hz.as_slice();
            let hr = self.hr.as_mut_slice();
            for c in 0..nr {
                for r in c..nr {
                    hr[c * nr + r] = dot(&zs[r * n..(r + 1) * n], &hz[c * n..(c + 1) * n]);
                }
            }
        }
        // gr = Z^T (hs x_p + g)
        {
            let t = &mut self.tmp_n;
            t.copy_from_slice(p.g.as_slice());
            for k in 0..n {
                let xk = self.xp[k];
                if xk != 0.0 {
                    axpy(xk, &hs[k * n..(k + 1) * n], t);
                }
            }
            for c in 0..nr {
                self.gr[c] = dot(&zs[c * n..(c + 1) * n], t);
            }
        }
        cholesky_lower(self.hr.as_mut_slice(), nr, PD_TOL)
            .map_err(|pivot| QpError::NotPositiveDefinite { pivot })?;
        inverse_transpose_lower(self.hr.as_slice(), nr, self.j_init.as_mut_slice());

        // Inequalities: cz = C Z, c x_p (into tmp_m), row norms.
        let cs = p.c_ineq.as_slice();
        {
            let cz = self.cz.as_mut_slice();
            cz.fill(0.0);
            for c in 0..nr {
                let out = &mut cz[c * mi..(c + 1) * mi];
                for k in 0..n {
                    let zkc = zs[c * n + k];
                    if zkc != 0.0 {
                        axpy(zkc, &cs[k * mi..(k + 1) * mi], out);
                    }
                }
            }
            let cxp = &mut self.tmp_m;
            cxp.fill(0.0);
            for k in 0..n {
                let xk = self.xp[k];
                if xk != 0.0 {
                    axpy(xk, &cs[k * mi..(k + 1) * mi], cxp);
                }
            }
        }
        let cz = self.cz.as_mut_slice();
        let nmat = self.nmat.as_mut_slice();
        // Squared row norms of C (into cnorm2) and of C Z (into row_scale), accumulated
        // column by column so the rows form independent chains.
        self.cnorm2.fill(0.0);
        for k in 0..n {
            for (acc, v) in self.cnorm2.iter_mut().zip(&cs[k * mi..(k + 1) * mi]) {
                *acc += v * v;
            }
        }
        self.row_scale.fill(0.0);
        for c in 0..nr {
            for (acc, v) in self.row_scale.iter_mut().zip(&cz[c * mi..(c + 1) * mi]) {
                *acc += v * v;
            }
        }
        for i in 0..mi {
            let (cnorm, rnorm) = (self.cnorm2[i].sqrt(), self.row_scale[i].sqrt());
            let d = p.d_ineq[i];
            let b = d - self.tmp_m[i];
            if rnorm == 0.0 || rnorm <= tol_dep * cnorm {
                // Constant on the equality manifold (incl. zero rows): check once.
                self.usable[i] = false;
                self.row_scale[i] = 0.0;
                let violated = if cnorm > 0.0 {
                    b / cnorm > tol_feas * (1.0 + d.abs() / cnorm)
                } else {
                    d > tol_feas
                };
                if violated {
                    return Err(QpError::Infeasible);
                }
                for c in 0..nr {
                    cz[c * mi + i] = 0.0;
                    nmat[i * nr + c] = 0.0;
                }
                self.bred[i] = 0.0;
            } else {
                self.usable[i] = true;
                self.row_scale[i] = rnorm;
                let inv = 1.0 / rnorm;
                for c in 0..nr {
                    let v = cz[c * mi + i] * inv;
                    cz[c * mi + i] = v;
                    nmat[i * nr + c] = v;
                }
                self.bred[i] = b * inv;
            }
        }
        Ok(())
    }

    /// Resets the factorisation to the empty active set.
    fn reset_factor(&mut self) {
        self.jm.copy_from(&self.j_init);
        self.active.clear();
        self.is_active.fill(false);
    }

    /// Cold start: unconstrained minimum `y = -J J^T gr`, empty active set.
    fn cold_start(&mut self) {
        self.reset_factor();
        let nr = self.nr;
        let js = self.jm.as_slice();
        for k in 0..nr {
            self.wv[k] = dot(&js[k * nr..(k + 1) * nr], &self.gr);
        }
        self.y.fill(0.0);
        for k in 0..nr {
            axpy(-self.wv[k], &js[k * nr..(k + 1) * nr], &mut self.y);
        }
    }

    /// Warm start from `prev_active` (see module docs, step 4).
    fn warm_start(&mut self, iterations: &mut u32) -> Result<(), QpError> {
        self.reset_factor();
        for t in 0..self.prev_active.len() {
            let i = self.prev_active[t];
            if i >= self.dims.m_in() || !self.usable[i] || self.is_active[i] {
                continue;
            }
            self.compute_d(i);
            // Dependent rows are skipped: `add_active` leaves the factor unchanged.
            let _ = self.add_active(i, 0.0);
        }
        loop {
            self.solve_eqp();
            let q = self.active.len();
            let umax = self.u[..q].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let mut worst = None;
            let mut worst_val = -1e-12 * (1.0 + umax);
            for k in 0..q {
                if self.u[k] < worst_val {
                    worst_val = self.u[k];
                    worst = Some(k);
                }
            }
            match worst {
                Some(l) => {
                    *iterations += 1;
                    if *iterations > self.settings.max_iterations {
                        return Err(QpError::IterationLimit {
                            iterations: *iterations,
                        });
                    }
                    self.drop_active(l);
                }
                None => {
                    for v in self.u[..q].iter_mut() {
                        *v = v.max(0.0);
                    }
                    return Ok(());
                }
            }
        }
    }

    /// Optimum of the reduced QP with the active constraints as equalities:
    /// `t1 = R^{-T} b_A`, `y = J1 t1 - J2 J2^T gr`, `u = R^{-1} (t1 + J1^T gr)`.
    fn solve_eqp(&mut self) {
        let nr = self.nr;
        let q = self.active.len();
        let js = self.jm.as_slice();
        let rs = self.rm.as_slice();
        for k in 0..nr {
            self.wv[k] = dot(&js[k * nr..(k + 1) * nr], &self.gr);
        }
        // t1 in rv[0..q]: forward substitution with R^T.
        for i in 0..q {
            let mut s = self.bred[self.active[i]];
            for k in 0..i {
                s -= rs[i * nr + k] * self.rv[k];
            }
            self.rv[i] = s / rs[i * nr + i];
        }
        self.y.fill(0.0);
        for k in 0..q {
            axpy(self.rv[k], &js[k * nr..(k + 1) * nr], &mut self.y);
        }
        for k in q..nr {
            axpy(-self.wv[k], &js[k * nr..(k + 1) * nr], &mut self.y);
        }
        for i in (0..q).rev() {
            let mut s = self.rv[i] + self.wv[i];
            for k in (i + 1)..q {
                s -= rs[k * nr + i] * self.u[k];
            }
            self.u[i] = s / rs[i * nr + i];
        }
    }

    /// `dv = J^T n_p`.
    fn compute_d(&mut self, p: usize) {
        let nr = self.nr;
        let js = self.jm.as_slice();
        let np = &self.nmat.as_slice()[p * nr..(p + 1) * nr];
        for k in 0..nr {
            self.dv[k] = dot(&js[k * nr..(k + 1) * nr], np);
        }
    }

    /// `(|J2^T n_p|^2, dependent)` for the current `dv`.
    fn dependence(&self) -> (f64, bool) {
        let q = self.active.len();
        let d2: f64 = self.dv[q..].iter().map(|v| v * v).sum();
        let dn: f64 = self.dv.iter().map(|v| v * v).sum();
        let tol = self.settings.dependency_tol;
        (d2, q >= self.nr || d2 <= tol * tol * dn)
    }

    /// Adds constraint `p` (with `dv = J^T n_p` current) to the factorisation. Returns
    /// `false` and changes nothing if `n_p` is numerically dependent on the active normals.
    fn add_active(&mut self, p: usize, multiplier: f64) -> bool {
        let (_, dependent) = self.dependence();
        if dependent {
            return false;
        }
        let nr = self.nr;
        let q = self.active.len();
        let js = self.jm.as_mut_slice();
        for jj in ((q + 1)..nr).rev() {
            let (c, s, h) = givens(self.dv[jj - 1], self.dv[jj]);
            if s == 0.0 {
                continue;
            }
            self.dv[jj - 1] = h;
            self.dv[jj] = 0.0;
            rotate_columns(js, nr, jj - 1, jj, c, s);
        }
        let rs = self.rm.as_mut_slice();
        rs[q * nr..q * nr + q + 1].copy_from_slice(&self.dv[..=q]);
        self.active.push(p);
        self.u[q] = multiplier;
        self.is_active[p] = true;
        true
    }

    /// Removes the constraint at position `l` of the active set and restores the
    /// triangular form of R with Givens rotations (applied to J as well).
    fn drop_active(&mut self, l: usize) {
        let nr = self.nr;
        let q = self.active.len();
        self.is_active[self.active[l]] = false;
        let rs = self.rm.as_mut_slice();
        for k in l..q - 1 {
            rs.copy_within((k + 1) * nr..(k + 1) * nr + k + 2, k * nr);
            self.u[k] = self.u[k + 1];
            self.active[k] = self.active[k + 1];
        }
        self.active.truncate(q - 1);
        let qn = q - 1;
        let js = self.jm.as_mut_slice();
        for k in l..qn {
            let (c, s, h) = givens(rs[k * nr + k], rs[k * nr + k + 1]);
            if s == 0.0 {
                continue;
            }
            rs[k * nr + k] = h;
            rs[k * nr + k + 1] = 0.0;
            for col in (k + 1)..qn {
                let a = rs[col * nr + k];
                let b = rs[col * nr + k + 1];
                rs[col * nr + k] = c * a + s * b;
                rs[col * nr + k + 1] = -s * a + c * b;
            }
            rotate_columns(js, nr, k, k + 1, c, s);
        }
    }

    /// Step 3: the Goldfarb–Idnani iteration from the current (y, A, u).
    fn iterate(&mut self, iterations: &mut u32) -> Result<(), QpError> {
        let nr = self.nr;
        let mi = self.dims.m_in();
        let tol_feas = self.settings.feasibility_tol;
        loop {
            // Most violated constraint: s = cz y - b.
            {
                let s = &mut self.tmp_m;
                for (sv, b) in s.iter_mut().zip(&self.bred) {
                    *sv = -b;
                }
                let cz = self.cz.as_slice();
                for c in 0..nr {
                    axpy(self.y[c], &cz[c * mi..(c + 1) * mi], s);
                }
            }
            let mut p = None;
            let mut worst = 0.0;
            for i in 0..mi {
                if !self.usable[i] || self.is_active[i] {
                    continue;
                }
                let s = self.tmp_m[i];
                if s < -tol_feas * (1.0 + self.bred[i].abs()) && s < worst {
                    worst = s;
                    p = Some(i);
                }
            }
            let Some(p) = p else {
                return Ok(());
            };

            let mut u_plus = 0.0;
            loop {
                *iterations += 1;
                if *iterations > self.settings.max_iterations {
                    return Err(QpError::IterationLimit {
                        iterations: *iterations,
                    });
                }
                self.compute_d(p);
                let q = self.active.len();
                let (d2, dependent) = self.dependence();
                // Dual step r = R^{-1} J1^T n_p.
                {
                    let rs = self.rm.as_slice();
                    for i in (0..q).rev() {
                        let mut s = self.dv[i];
                        for k in (i + 1)..q {
                            s -= rs[k * nr + i] * self.rv[k];
                        }
                        self.rv[i] = s / rs[i * nr + i];
                    }
                }
                let mut t1 = f64::INFINITY;
                let mut l = 0;
                for k in 0..q {
                    if self.rv[k] > DUAL_STEP_TOL {
                        let ratio = self.u[k] / self.rv[k];
                        if ratio < t1 {
                            t1 = ratio;
                            l = k;
                        }
                    }
                }
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    let np = &self.nmat.as_slice()[p * nr..(p + 1) * nr];
                    let sp = dot(np, &self.y) - self.bred[p];
                    (-sp / d2).max(0.0)
                };
                if t1.is_infinite() && t2.is_infinite() {
                    return Err(QpError::Infeasible);
                }
                let t = t1.min(t2);
                if !dependent {
                    // Primal step z = J2 J2^T n_p.
                    self.zv.fill(0.0);
                    let js = self.jm.as_slice();
                    for k in q..nr {
                        axpy(self.dv[k], &js[k * nr..(k + 1) * nr], &mut self.zv);
                    }
                    axpy(t, &self.zv, &mut self.y);
                }
                for k in 0..q {
                    self.u[k] = (self.u[k] - t * self.rv[k]).max(0.0);
                }
                u_plus += t;
                if t2 <= t1 {
                    // Full step: p becomes active (independent by the test above).
                    if !self.add_active(p, u_plus) {
                        return Err(QpError::NumericalFailure {
                            solver: "active-set",
                            reason: "constraint became dependent during a full step",
                        });
                    }
                    break;
                }
                // Partial step: constraint l leaves the active set.
                self.u[l] = 0.0;
                self.drop_active(l);
            }
        }
    }

    /// Recovers x, the multipliers and the objective in the full space.
    fn finish(&mut self, p: &QpProblem, iterations: u32, warm: bool) {
        let (n, me, mi) = (self.dims.n(), self.dims.m_eq(), self.dims.m_in());
        let nr = self.nr;
        let sol = &mut self.solution;
        let x = sol.x.as_mut_slice();
        x.copy_from_slice(&self.xp);
        let zs = self.z.as_slice();
        for c in 0..nr {
            axpy(self.y[c], &zs[c * n..(c + 1) * n], x);
        }
        sol.mult_ineq.fill(0.0);
        for (k, &i) in self.active.iter().enumerate() {
            sol.mult_ineq[i] = self.u[k] / self.row_scale[i];
        }
        // hx = hs x, objective, and stationarity residual r = hx + g - C^T mult_ineq.
        let hs = self.hs.as_slice();
        let r = &mut self.tmp_n;
        r.fill(0.0);
        for k in 0..n {
            axpy(x[k], &hs[k * n..(k + 1) * n], r);
        }
        let g = p.g.as_slice();
        sol.objective = 0.5 * dot(x, r) + dot(g, x);
        axpy(1.0, g, r);
        // Only the active rows carry a multiplier.
        let cs = p.c_ineq.as_slice();
        for &i in &self.active {
            let mu = sol.mult_ineq[i];
            for (k, rk) in r.iter_mut().enumerate() {
                *rk -= cs[k * mi + i] * mu;
            }
        }
        // a_eq^T mult_eq = r. With D = diag(eq_scale) and (D a_eq)^T P = Q R:
        // R P^T (D^{-1} mult_eq) = Q1^T r.
        let w = self.qr.as_slice();
        apply_qt(w, n, me, &self.qr_tau, r);
        for i in (0..me).rev() {
            let mut s = r[i];
            for k in (i + 1)..me {
                s -= w[k * n + i] * r[k];
            }
            r[i] = s / w[i * n + i];
        }
        for (&orig, &rk) in self.qr_perm.iter().zip(r.iter()) {
            sol.mult_eq[orig] = rk * self.eq_scale[orig];
        }
        sol.active_set.clear();
        sol.active_set.extend_from_slice(&self.active);
        sol.active_set.sort_unstable();
        sol.iterations = iterations;
        sol.status = QpStatus::Solved;
        sol.warm_started = warm;
        self.prev_active.clear();
        self.prev_active.extend_from_slice(&self.active);
    }
}

impl QpSolver for ActiveSetSolver {
    fn solve(&mut self, problem: &QpProblem) -> Result<&QpSolution, QpError> {
        ActiveSetSolver::solve(self, problem)
    }

    fn name(&self) -> &'static str {
        "active-set"
    }

    fn dims(&self) -> QpDims {
        self.dims
    }
}
