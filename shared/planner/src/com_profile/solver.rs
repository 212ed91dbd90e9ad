//! The COM solver: the QP of [`super`] set up once per segment count, re-solved per request.

// Dense numeric kernels index several arrays with one loop variable.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::DMatrix;

use super::{
    BOUND_BACKOFF, ComConfigError, ComProfile, ComProfileConfig, ComProfileKind, ComSolveError,
    MAX_SEGMENTS, check_finite, segment_state,
};
use crate::active_set::{ActiveSetOutcome, ActiveSetQp};
use crate::qp::clarabel_settings;

/// Which QP method [`ComProfileSolver::solve_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ComQpMethod {
    /// The QP reduced to the `N` segment snaps (the knot accelerations and jerks are linear in
    /// them, the transitions hold by construction), solved by the dense dual active-set
    /// method ([`crate::active_set`]); clarabel on the sparse form if it fails. The default.
    #[default]
    ActiveSet,
    /// Clarabel's interior-point method on the sparse form (knot accelerations and jerks and
    /// segment snaps as variables, the transitions as equalities): the reference.
    Clarabel,
}

/// The COM solver: its QP is set up once for `n_segments` (its matrices do not depend on the
/// request) and re-solved with a new right-hand side per request, allocation-free.
pub struct ComProfileSolver {
    config: ComProfileConfig,
    solver: DefaultSolver<f64>,
    /// The reduced dense QP of [`ComQpMethod::ActiveSet`].
    reduced: ReducedQp,
    /// Solves that fell back from the active-set method to clarabel.
    pub clarabel_fallbacks: usize,
    /// Nonzeros of `P` without the snap regulariser, and the positions of the `U_k` diagonal.
    p_base: Vec<f64>,
    p_nz: Vec<f64>,
    u_diag: Vec<usize>,
    b: Vec<f64>,
    n_eq: usize,
    /// Scratch for the end-state correction: end-state sensitivity to each segment's snap.
    sens: Vec<[f64; 4]>,
}

impl core::fmt::Debug for ComProfileSolver {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ComProfileSolver")
            .field("config", &self.config)
            .field("n_eq", &self.n_eq)
            .field("m", &self.b.len())
            .field("clarabel_fallbacks", &self.clarabel_fallbacks)
            .finish_non_exhaustive()
    }
}

/// Variable layout of the normalised-time QP for `n` segments: knot `k` holds `[A, Jt]` at
/// `2k, 2k + 1` (`A = d2z/ds2`, `Jt = hs d3z/ds3`, `hs = 1/n`), segment `k` holds
/// `U = hs^2 d4z/ds4` at `2(n+1) + k`. Height and velocity are not variables: their end
/// conditions are two dense rows (sums over all segments).
struct Layout {
    n: usize,
}

impl Layout {
    fn a(&self, k: usize) -> usize {
        2 * k
    }
    fn j(&self, k: usize) -> usize {
        2 * k + 1
    }
    fn u(&self, k: usize) -> usize {
        2 * (self.n + 1) + k
    }
    fn n_var(&self) -> usize {
        3 * self.n + 2
    }
}

/// Row of the height end condition in the QP (`b` set per solve).
const ROW_HEIGHT: usize = 0;

/// Rows of the acceleration-bound constraints (two per Bernstein coefficient): interior knots
/// `1..n` then segment midpoint coefficients `0..n`.
fn n_bound_points(n: usize) -> usize {
    (n - 1) + n
}

impl ComProfileSolver {
    /// Sets up the QP for `config.n_segments`.
    ///
    /// # Errors
    /// [`ComConfigError`] naming an invalid field. (A clarabel setup failure, which would be a
    /// bug, is reported as a config error on `n_segments`.)
    pub fn new(config: ComProfileConfig) -> Result<Self, ComConfigError> {
        config.validate()?;
        let n = config.n_segments;
        let l = Layout { n };
        // ---- Objective: N * sum_k hs [A, Jt, U] Qt [A, Jt, U]^T  (= integral of A^2 ds).
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        let mut p_push = |r: usize, c: usize, v: f64| {
            let (r, c) = if r <= c { (r, c) } else { (c, r) };
            pi.push(r);
            pj.push(c);
            pv.push(v);
        };
        for k in 0..n {
            let (a, j, u) = (l.a(k), l.j(k), l.u(k));
            p_push(a, a, 2.0);
            p_push(a, j, 1.0);
            p_push(a, u, 1.0 / 3.0);
            p_push(j, j, 2.0 / 3.0);
            p_push(j, u, 0.25);
            p_push(u, u, 0.1);
        }
        let n_var = l.n_var();
        let p = CscMatrix::new_from_triplets(n_var, n_var, pi, pj, pv);
        let mut u_diag = Vec::with_capacity(n);
        for k in 0..n {
            let col = l.u(k);
            let idx = (p.colptr[col]..p.colptr[col + 1]).find(|&i| p.rowval[i] == col);
            match idx {
                Some(i) => u_diag.push(i),
                None => {
                    return Err(ComConfigError {
                        field: "n_segments",
                        value: n as f64,
                        expected: "a size for which the objective pattern builds (bug)",
                    });
                }
            }
        }
        let p_base = p.nzval.clone();
        let q = vec![0.0; n_var];
        // ---- Constraints.
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        let mut a_push = |r: usize, c: usize, v: f64| {
            ai.push(r);
            aj.push(c);
            av.push(v);
        };
        // Height and velocity end conditions, from the exact transitions (all in s-units):
        //   V_{k+1} = V_k + hs (A_k + Jt_k/2 + U_k/6),  V_0 = 0
        //   z_{k+1} = z_k + hs V_k + hs^2 (A_k/2 + Jt_k/6 + U_k/24)
        // so  V_N / hs           = sum_k (A_k + Jt_k/2 + U_k/6)                       = 0
        // and (z_N - z_0) / hs^2 = sum_k (n-1-k)(A_k + Jt_k/2 + U_k/6)
        //                                + (A_k/2 + Jt_k/6 + U_k/24)                  = dz n^2.
        // The height row is divided by n to keep its coefficients O(1).
        let nf = n as f64;
        for k in 0..n {
            let w = (n - 1 - k) as f64;
            a_push(ROW_HEIGHT, l.a(k), (w + 0.5) / nf);
            a_push(ROW_HEIGHT, l.j(k), (w / 2.0 + 1.0 / 6.0) / nf);
            a_push(ROW_HEIGHT, l.u(k), (w / 6.0 + 1.0 / 24.0) / nf);
            a_push(ROW_HEIGHT + 1, l.a(k), 1.0);
            a_push(ROW_HEIGHT + 1, l.j(k), 0.5);
            a_push(ROW_HEIGHT + 1, l.u(k), 1.0 / 6.0);
        }
        row += 2;
        // Rest at both ends: A = Jt = 0.
        for k in [0, n] {
            a_push(row, l.a(k), 1.0);
            a_push(row + 1, l.j(k), 1.0);
            row += 2;
        }
        // Exact acceleration and jerk transitions (b = 0).
        for k in 0..n {
            let (a0, j0, u) = (l.a(k), l.j(k), l.u(k));
            // A_{k+1} = A_k + Jt_k + U_k/2
            a_push(row, l.a(k + 1), 1.0);
            a_push(row, a0, -1.0);
            a_push(row, j0, -1.0);
            a_push(row, u, -0.5);
            row += 1;
            // Jt_{k+1} = Jt_k + U_k
            a_push(row, l.j(k + 1), 1.0);
            a_push(row, j0, -1.0);
            a_push(row, u, -1.0);
            row += 1;
        }
        let n_eq = row;
        // Bernstein coefficients of A on each segment: knots A_k (interior), midpoints
        // A_k + Jt_k / 2; each bounded above (row +) and below (row -).
        for k in 1..n {
            a_push(row, l.a(k), 1.0);
            a_push(row + 1, l.a(k), -1.0);
            row += 2;
        }
        for k in 0..n {
            a_push(row, l.a(k), 1.0);
            a_push(row, l.j(k), 0.5);
            a_push(row + 1, l.a(k), -1.0);
            a_push(row + 1, l.j(k), -0.5);
            row += 2;
        }
        let m = row;
        debug_assert_eq!(m - n_eq, 2 * n_bound_points(n));
        let a = CscMatrix::new_from_triplets(m, n_var, ai, aj, av);
        let b = vec![0.0; m];
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(n_eq), NonnegativeConeT(m - n_eq)];
        // Iterative refinement roughly doubles the solve time (profiled: refinement solves and
        // residual products dominate); it is not needed here because the snaps are corrected
        // to the exact end state afterwards and the bounds are verified exactly.
        let mut settings = clarabel_settings(1e-8, 200);
        settings.iterative_refinement_enable = false;
        let solver =
            DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|_| ComConfigError {
                field: "n_segments",
                value: n as f64,
                expected: "a size clarabel accepts",
            })?;
        let reduced = ReducedQp::new(&config, &l, &p, &a, n_eq);
        Ok(Self {
            config,
            solver,
            reduced,
            clarabel_fallbacks: 0,
            p_nz: p_base.clone(),
            p_base,
            u_diag,
            b,
            n_eq,
            sens: vec![[0.0; 4]; n],
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ComProfileConfig {
        &self.config
    }

    /// Solves the named profile `kind` from height `z0` to `z1` (m) with the horizontal COM held
    /// at `x0` (m), by the default [`ComQpMethod::ActiveSet`].
    ///
    /// # Errors
    /// [`ComSolveError::NonFinite`] for non-finite inputs, [`ComSolveError::Infeasible`] if the
    /// height change cannot be made within the kind's duration and bounds, QP failures.
    pub fn solve(
        &mut self,
        kind: ComProfileKind,
        x0: f64,
        z0: f64,
        z1: f64,
    ) -> Result<ComProfile, ComSolveError> {
        self.solve_with(kind, x0, z0, z1, ComQpMethod::ActiveSet)
    }

    /// [`Self::solve`] by the given QP method (both give the same optimum to the QP tolerance;
    /// `shared/planner`'s tests compare them).
    ///
    /// # Errors
    /// As [`Self::solve`].
    pub fn solve_with(
        &mut self,
        kind: ComProfileKind,
        x0: f64,
        z0: f64,
        z1: f64,
        method: ComQpMethod,
    ) -> Result<ComProfile, ComSolveError> {
        check_finite("x0", x0)?;
        check_finite("z0", z0)?;
        check_finite("z1", z1)?;
        let limits = self.config.limits(kind);
        let n = self.config.n_segments;
        let l = Layout { n };
        let t = limits.duration;
        let accel_max = limits.accel_max;
        let accel_min = (-self.config.gravity + self.config.liftoff_margin).max(-accel_max);
        let delta_z = z1 - z0;
        // Necessary condition: a bang-bang profile with the same bounds.
        let (up, down) = (accel_max, -accel_min);
        let reachable = 0.5 * up * down * t * t / (up + down);
        let infeasible = ComSolveError::Infeasible {
            kind,
            delta_z,
            duration: t,
            accel_min,
            accel_max,
            reachable,
        };
        if delta_z.abs() > reachable {
            return Err(infeasible);
        }
        // ---- Right-hand side.
        self.b.fill(0.0);
        self.b[ROW_HEIGHT] = delta_z * n as f64;
        let t2 = t * t;
        let hi = (accel_max - BOUND_BACKOFF) * t2;
        let lo = (accel_min + BOUND_BACKOFF) * t2;
        let mut row = self.n_eq;
        for _ in 0..n_bound_points(n) {
            self.b[row] = hi;
            self.b[row + 1] = -lo;
            row += 2;
        }
        // Objective: N T^3 (integral zdd^2 + w integral snap^2) = base + w N^4 / T^4 sum U_k^2.
        let snap_diag = snap_diag(&self.config, kind);
        // The active-set method's `Infeasible` (an unbounded dual step) is confirmed by
        // clarabel rather than trusted: it is rare, and a false one would refuse a motion.
        let by_active_set = method == ComQpMethod::ActiveSet
            && match self.reduced.solve(kind, &self.b) {
                ActiveSetOutcome::Solved => true,
                ActiveSetOutcome::Infeasible | ActiveSetOutcome::Failed => {
                    self.clarabel_fallbacks += 1;
                    false
                }
            };
        // ---- Physical snaps: d4z/dt4 = U / (hs^2 T^4).
        let hs = 1.0 / n as f64;
        let scale = 1.0 / (hs * hs * t2 * t2);
        let mut snap = [0.0; MAX_SEGMENTS];
        if by_active_set {
            for (s, u) in snap.iter_mut().zip(&self.reduced.x) {
                *s = u * scale;
            }
        } else {
            self.solve_clarabel(snap_diag, &infeasible)?;
            for (k, s) in snap.iter_mut().enumerate().take(n) {
                *s = self.solver.solution.x[l.u(k)] * scale;
            }
        }
        for s in &snap[..n] {
            check_finite("QP snap", *s)?;
        }
        // ---- Minimum-norm correction of the snaps so that the end state is exact.
        let h = t / n as f64;
        for (k, row) in self.sens.iter_mut().enumerate() {
            let r0 = t - k as f64 * h;
            let r1 = t - (k + 1) as f64 * h;
            *row = [
                (r0.powi(4) - r1.powi(4)) / 24.0,
                (r0.powi(3) - r1.powi(3)) / 6.0,
                (r0 * r0 - r1 * r1) / 2.0,
                h,
            ];
        }
        for _ in 0..2 {
            let mut end = [z0, 0.0, 0.0, 0.0];
            for &s in &snap[..n] {
                end = segment_state(end, s, h);
            }
            let res = [z1 - end[0], -end[1], -end[2], -end[3]];
            // delta = S^T (S S^T)^-1 res with S the 4 x N sensitivity.
            let mut gram = nalgebra::Matrix4::<f64>::zeros();
            for s in &self.sens {
                for i in 0..4 {
                    for j in 0..4 {
                        gram[(i, j)] += s[i] * s[j];
                    }
                }
            }
            let Some(w) = gram
                .lu()
                .solve(&nalgebra::Vector4::new(res[0], res[1], res[2], res[3]))
            else {
                return Err(ComSolveError::QpSetup(
                    "singular end-state sensitivity (bug)".to_string(),
                ));
            };
            for (s, row) in snap.iter_mut().zip(&self.sens) {
                *s += row[0] * w[0] + row[1] * w[1] + row[2] * w[2] + row[3] * w[3];
            }
        }
        // The profile as the controller rebuilds it from the snaps (its end height is the
        // integrated one, equal to `z1` to rounding).
        let profile = ComProfile::from_snap(kind, x0, z0, t, &snap[..n])?;
        let (min, max) = profile.accel_range();
        if min < accel_min - 1e-9 || max > accel_max + 1e-9 || !(min.is_finite() && max.is_finite())
        {
            return Err(ComSolveError::BoundViolation { min, max });
        }
        Ok(profile)
    }
}

impl ComProfileSolver {
    /// Clarabel on the sparse form, with `self.b` already set; the solution stays in
    /// `self.solver.solution`.
    fn solve_clarabel(
        &mut self,
        snap_diag: f64,
        infeasible: &ComSolveError,
    ) -> Result<(), ComSolveError> {
        self.p_nz.copy_from_slice(&self.p_base);
        for &i in &self.u_diag {
            self.p_nz[i] += snap_diag;
        }
        self.solver
            .update_P(&self.p_nz)
            .and_then(|()| self.solver.update_b(&self.b))
            .map_err(|e| ComSolveError::QpSetup(e.to_string()))?;
        self.solver.solve();
        match self.solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(()),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(infeasible.clone())
            }
            other => Err(ComSolveError::Qp(other)),
        }
    }
}

/// The QP in the segment snaps `U` alone. The sparse form's variables are linear in them,
/// `x = E U`: from rest at the start, `Jt_k = Σ_{i<k} U_i` and `A_k = Σ_{i<k} (k − i − ½) U_i`,
/// so the transition rows and the start conditions hold identically and drop out. What is
/// left is a dense QP of `N` variables (64 by default) with four equalities (end height,
/// velocity, acceleration, jerk) and the `2 (2N − 1)` acceleration bounds, whose Hessian
/// `Eᵀ P E` changes per request only on its diagonal (the snap regulariser): the size for
/// which a dual active-set method beats an interior point's factorisation of the sparse
/// `(3N + 2)`-variable form.
struct ReducedQp {
    /// `A E` on the kept rows.
    a: DMatrix<f64>,
    /// Row of the sparse form behind each row of `a` (equalities first).
    rows: Vec<usize>,
    n_eq: usize,
    q: Vec<f64>,
    b: Vec<f64>,
    /// Snaps `U` of the last solve.
    x: Vec<f64>,
    z: Vec<f64>,
    /// One workspace per [`ComProfileKind`] (`Slow`, `Fast`), each holding the factorisation
    /// of its Hessian `Eᵀ P E + w_kind I`: the regulariser depends only on the kind's
    /// duration, so a request factorises nothing. `None` if the factorisation failed (then
    /// the kind is solved by clarabel).
    qp: [Option<ActiveSetQp>; 2],
}

/// Total bound violation (normalised units, `zdd T²`, m) the active set may leave: far inside
/// [`BOUND_BACKOFF`]` T²`, so the exact check after the end-state correction holds.
const VIOLATION_TOL: f64 = 1e-10;

fn kind_index(kind: ComProfileKind) -> usize {
    match kind {
        ComProfileKind::Slow => 0,
        ComProfileKind::Fast => 1,
    }
}

/// Diagonal that the snap regulariser adds to the normalised QP's Hessian for `kind`:
/// `N T³ w ∫ snap² dt = w N⁴ / T⁴ Σ U_k²`.
fn snap_diag(config: &ComProfileConfig, kind: ComProfileKind) -> f64 {
    let t = config.limits(kind).duration;
    2.0 * config.snap_weight * (config.n_segments as f64).powi(4) / t.powi(4)
}

impl ReducedQp {
    /// Reduces the sparse form (`p` upper triangular without the regulariser, `a` with its
    /// `n_eq_full` equality rows first) by `E`, and factorises each kind's Hessian.
    fn new(
        config: &ComProfileConfig,
        l: &Layout,
        p: &CscMatrix<f64>,
        a: &CscMatrix<f64>,
        n_eq_full: usize,
    ) -> Self {
        let (n, n_var) = (l.n, l.n_var());
        let mut e = DMatrix::zeros(n_var, n);
        for k in 0..=n {
            for i in 0..k {
                e[(l.a(k), i)] = (k - i) as f64 - 0.5;
                e[(l.j(k), i)] = 1.0;
            }
        }
        for k in 0..n {
            e[(l.u(k), k)] = 1.0;
        }
        let mut p_full = DMatrix::<f64>::zeros(n_var, n_var);
        let mut a_full = DMatrix::<f64>::zeros(a.m, n_var);
        for c in 0..n_var {
            for idx in p.colptr[c]..p.colptr[c + 1] {
                let (r, v) = (p.rowval[idx], p.nzval[idx]);
                p_full[(r, c)] += v;
                if r != c {
                    p_full[(c, r)] += v;
                }
            }
            for idx in a.colptr[c]..a.colptr[c + 1] {
                a_full[(a.rowval[idx], c)] += a.nzval[idx];
            }
        }
        let p_base = e.transpose() * &p_full * &e;
        let ae = a_full * &e;
        // The rows that vanish under E (start conditions, transitions) are exactly zero: their
        // coefficients are small integers and halves.
        let mut rows: Vec<usize> = (0..n_eq_full)
            .filter(|&r| ae.row(r).iter().any(|v| *v != 0.0))
            .collect();
        let n_eq = rows.len();
        rows.extend(n_eq_full..a.m);
        let m = rows.len();
        let a_red = DMatrix::from_fn(m, n, |i, c| ae[(rows[i], c)]);
        let factored = |kind| {
            let mut hessian = p_base.clone();
            let diag = snap_diag(config, kind);
            for k in 0..n {
                hessian[(k, k)] += diag;
            }
            let mut qp = ActiveSetQp::new(n, m);
            qp.violation_tol = Some(VIOLATION_TOL);
            qp.factor(&hessian).then_some(qp)
        };
        Self {
            a: a_red,
            rows,
            n_eq,
            q: vec![0.0; n],
            b: vec![0.0; m],
            x: vec![0.0; n],
            z: vec![0.0; m],
            qp: [
                factored(ComProfileKind::Slow),
                factored(ComProfileKind::Fast),
            ],
        }
    }

    /// Solves `kind`'s QP with the sparse form's right-hand side `b_full`.
    fn solve(&mut self, kind: ComProfileKind, b_full: &[f64]) -> ActiveSetOutcome {
        let Some(qp) = self.qp[kind_index(kind)].as_mut() else {
            return ActiveSetOutcome::Failed;
        };
        for (b, &r) in self.b.iter_mut().zip(&self.rows) {
            *b = b_full[r];
        }
        qp.solve_factored(
            &self.q,
            &self.a,
            &self.b,
            self.n_eq,
            &mut self.x,
            &mut self.z,
        )
    }
}
