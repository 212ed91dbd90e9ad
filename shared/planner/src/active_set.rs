//! A dense dual active-set QP solver (Goldfarb and Idnani, "A numerically stable dual method
//! for solving strictly convex quadratic programs", Math. Programming 27, 1983; the
//! QuadProg++ formulation) for the SQP's subproblems.
//!
//! Solves `min 0.5 xᵀ P x + qᵀ x  s.t.  A_eq x = b_eq,  A_in x ≤ b_in` for a positive definite
//! `P`, in the [`crate::qp`] layout (one dense `m × n` matrix `A`, equality rows first). It
//! starts from the unconstrained minimum and adds the most violated constraint at a time,
//! keeping the factorisation `J = L⁻ᵀ Q` and the triangular `R` of the active set up to date
//! by Givens rotations; every iterate is dual feasible, so the first primal-feasible one is
//! the optimum. An iteration costs one `A x` product (`m n`) and `O(n²)` updates, which for
//! the TO's few variables (10) and many rows (~1700, or ~7000 with constraints every 5 ms) is
//! far cheaper than an interior-point iteration's sparse `(n + m)`-dimensional factorisation.
//! Every buffer is sized at construction: a solve allocates nothing.

// Dense numeric kernels index several arrays with one loop variable.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

/// Outcome of [`ActiveSetQp::solve`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ActiveSetOutcome {
    /// `x` and the multipliers `z` are the optimum.
    Solved,
    /// No point meets the constraints (a step of infinite length was needed).
    Infeasible,
    /// `P` is not positive definite, the equality rows are dependent, or the iteration
    /// limit was reached (the caller falls back to the interior-point solver).
    Failed,
}

/// Workspace of the dual active-set method for `n` variables and `m` rows.
#[derive(Debug, Clone)]
pub(crate) struct ActiveSetQp {
    n: usize,
    m: usize,
    l: DMatrix<f64>,
    j: DMatrix<f64>,
    /// `J = L⁻ᵀ` of the last [`Self::factor`] (`j` is rotated during a solve).
    j0: DMatrix<f64>,
    /// `tr(P)` and `tr(P⁻¹)` of the last factorisation (QuadProg++'s tolerance).
    c1: f64,
    c2: f64,
    r: DMatrix<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    rr: Vec<f64>,
    u: Vec<f64>,
    u_old: Vec<f64>,
    np: Vec<f64>,
    x_old: Vec<f64>,
    /// Active rows: `active[k]` is the row of the `k`-th active constraint.
    active: Vec<usize>,
    active_old: Vec<usize>,
    /// `s_i = b_i − A_i x` (≥ 0 when row `i` holds).
    s: Vec<f64>,
    is_active: Vec<bool>,
    excluded: Vec<bool>,
    /// Iterations of the last solve (constraint additions and drops).
    pub iterations: usize,
    /// Largest total violation `Σ max(0, A_i x − b_i)` accepted as feasible; `None`: QuadProg++'s
    /// `(m − n_eq) ε tr(P) tr(P⁻¹) 100`, which grows with the conditioning of `P` (fine for the
    /// SQP's 10 variables, too loose for the COM profile's 64–256 snaps).
    pub violation_tol: Option<f64>,
    /// Warm start ([`Self::set_warm_start`]): the inequality rows active at the last solved QP,
    /// which the next solve adds first (while violated) before the most violated row overall.
    warm_start: bool,
    hint: Vec<usize>,
    hint_len: usize,
}

impl ActiveSetQp {
    pub(crate) fn new(n: usize, m: usize) -> Self {
        ActiveSetQp {
            n,
            m,
            l: DMatrix::zeros(n, n),
            j: DMatrix::zeros(n, n),
            j0: DMatrix::zeros(n, n),
            c1: 0.0,
            c2: 0.0,
            r: DMatrix::zeros(n, n),
            d: vec![0.0; n],
            z: vec![0.0; n],
            rr: vec![0.0; n + 1],
            u: vec![0.0; n + 1],
            u_old: vec![0.0; n + 1],
            np: vec![0.0; n],
            x_old: vec![0.0; n],
            active: vec![0; n + 1],
            active_old: vec![0; n + 1],
            s: vec![0.0; m],
            is_active: vec![false; m],
            excluded: vec![false; m],
            iterations: 0,
            violation_tol: None,
            warm_start: false,
            hint: vec![0; n + 1],
            hint_len: 0,
        }
    }

    /// Switches the warm start on or off (off by default) and forgets the last active set.
    /// The dual method may add any violated row at each step and still ends at the QP's
    /// unique optimum; trying the last solve's active rows first makes a sequence of similar
    /// QPs (the SQP's) take a few additions each instead of adding and dropping rows that are
    /// violated at the unconstrained minimum but not active at the optimum. The optimum is the
    /// same up to rounding; the path and the work are not.
    pub(crate) fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
        self.hint_len = 0;
    }

    /// Forgets the last active set (the next solve starts cold).
    pub(crate) fn clear_hint(&mut self) {
        self.hint_len = 0;
    }

    /// Solves the QP; `x` (length `n`) and `z` (length `m`: the multipliers in clarabel's
    /// sign convention, `P x + q + Aᵀ z = 0`, `z ≥ 0` on the inequality rows) are written on
    /// [`ActiveSetOutcome::Solved`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        n_eq: usize,
        x: &mut [f64],
        z: &mut [f64],
    ) -> ActiveSetOutcome {
        if !self.factor(p) {
            return ActiveSetOutcome::Failed;
        }
        self.solve_factored(q, a, b, n_eq, x, z)
    }

    /// Factorises `P = L Lᵀ` and forms `J = L⁻ᵀ`, for [`Self::solve_factored`] to reuse over
    /// solves with the same `P`. `false` if `P` is not (numerically) positive definite.
    pub(crate) fn factor(&mut self, p: &DMatrix<f64>) -> bool {
        let n = self.n;
        debug_assert!(p.shape() == (n, n));
        // Cholesky P = L Lᵀ (lower triangle of `l`), the project's for a `DMatrix`.
        self.l.copy_from(p);
        if aerobot_model::linalg::cholesky_in_place(&mut self.l).is_err() {
            return false;
        }
        self.c1 = p.trace();
        self.c2 = 0.0;
        // J = L⁻ᵀ: column i of L⁻¹ by forward substitution is row i of J.
        self.j0.fill(0.0);
        for i in 0..n {
            for rw in i..n {
                let mut v = if rw == i { 1.0 } else { 0.0 };
                for k in i..rw {
                    v -= self.l[(rw, k)] * self.j0[(i, k)];
                }
                self.j0[(i, rw)] = v / self.l[(rw, rw)];
            }
            self.c2 += self.j0[(i, i)];
        }
        true
    }

    /// [`Self::solve`] with the `P` of the last successful [`Self::factor`].
    pub(crate) fn solve_factored(
        &mut self,
        q: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        n_eq: usize,
        x: &mut [f64],
        z: &mut [f64],
    ) -> ActiveSetOutcome {
        let (n, m) = (self.n, self.m);
        debug_assert!(a.shape() == (m, n) && b.len() == m);
        self.iterations = 0;
        let (c1, c2) = (self.c1, self.c2);
        self.j.copy_from(&self.j0);
        // Unconstrained minimum x = −P⁻¹ q.
        for i in 0..n {
            let mut v = -q[i];
            for k in 0..i {
                v -= self.l[(i, k)] * x[k];
            }
            x[i] = v / self.l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut v = x[i];
            for k in i + 1..n {
                v -= self.l[(k, i)] * x[k];
            }
            x[i] = v / self.l[(i, i)];
        }
        self.r.fill(0.0);
        self.u.fill(0.0);
        let mut r_norm = 1.0;
        let mut iq = 0;
        // Equalities: A_i x = b_i, always active.
        for i in 0..n_eq {
            for c in 0..n {
                self.np[c] = a[(i, c)];
            }
            self.direction(iq);
            let zz = dot(&self.z, &self.z);
            let t2 = if zz > f64::EPSILON {
                (b[i] - dot(&self.np, x)) / dot(&self.z, &self.np)
            } else {
                0.0
            };
            for c in 0..n {
                x[c] += t2 * self.z[c];
            }
            self.u[iq] = t2;
            for k in 0..iq {
                self.u[k] -= t2 * self.rr[k];
            }
            self.active[iq] = i;
            if !self.add_constraint(&mut iq, &mut r_norm) {
                return ActiveSetOutcome::Failed;
            }
        }
        self.is_active.fill(false);
        let max_iter = 10 * (m + n) + 50;
        'l1: loop {
            self.iterations += 1;
            if self.iterations > max_iter {
                return ActiveSetOutcome::Failed;
            }
            for k in n_eq..iq {
                self.is_active[self.active[k]] = true;
            }
            self.slacks(a, b, x);
            let mut psi = 0.0;
            for i in n_eq..m {
                self.excluded[i] = false;
                psi += self.s[i].min(0.0);
            }
            let tol = self
                .violation_tol
                .unwrap_or((m - n_eq) as f64 * f64::EPSILON * c1 * c2 * 100.0);
            if psi.abs() <= tol {
                break 'l1;
            }
            self.u_old[..iq].copy_from_slice(&self.u[..iq]);
            self.active_old[..iq].copy_from_slice(&self.active[..iq]);
            self.x_old.copy_from_slice(x);
            'l2: loop {
                let mut ss = 0.0;
                let mut ip = usize::MAX;
                for &i in &self.hint[..self.hint_len] {
                    if i < m && self.s[i] < ss && !self.is_active[i] && !self.excluded[i] {
                        ss = self.s[i];
                        ip = i;
                    }
                }
                if ip == usize::MAX {
                    for i in n_eq..m {
                        if self.s[i] < ss && !self.is_active[i] && !self.excluded[i] {
                            ss = self.s[i];
                            ip = i;
                        }
                    }
                }
                if ip == usize::MAX {
                    break 'l1;
                }
                // The constraint in QuadProg++'s form nᵀx + c ≥ 0: n = −A_ip.
                for c in 0..n {
                    self.np[c] = -a[(ip, c)];
                }
                self.u[iq] = 0.0;
                self.active[iq] = ip;
                loop {
                    self.iterations += 1;
                    if self.iterations > max_iter {
                        return ActiveSetOutcome::Failed;
                    }
                    self.direction(iq);
                    // Partial step: largest dual step keeping the multipliers ≥ 0.
                    let mut t1 = f64::INFINITY;
                    let mut drop = usize::MAX;
                    for k in n_eq..iq {
                        if self.rr[k] > 0.0 && self.u[k] / self.rr[k] < t1 {
                            t1 = self.u[k] / self.rr[k];
                            drop = self.active[k];
                        }
                    }
                    // Full step: the primal step that makes row ip hold.
                    let zn = dot(&self.z, &self.np);
                    let t2 = if dot(&self.z, &self.z) > f64::EPSILON {
                        -self.s[ip] / zn
                    } else {
                        f64::INFINITY
                    };
                    let t = t1.min(t2);
                    if t >= f64::INFINITY || !t.is_finite() {
                        return ActiveSetOutcome::Infeasible;
                    }
                    if t2 >= f64::INFINITY {
                        for k in 0..iq {
                            self.u[k] -= t * self.rr[k];
                        }
                        self.u[iq] += t;
                        self.is_active[drop] = false;
                        self.delete_constraint(n_eq, &mut iq, drop);
                        continue;
                    }
                    for c in 0..n {
                        x[c] += t * self.z[c];
                    }
                    for k in 0..iq {
                        self.u[k] -= t * self.rr[k];
                    }
                    self.u[iq] += t;
                    if (t - t2).abs() <= f64::EPSILON * t2.abs().max(1.0) {
                        if !self.add_constraint(&mut iq, &mut r_norm) {
                            // Degenerate: exclude ip, restore the last feasible active set.
                            self.excluded[ip] = true;
                            self.delete_constraint(n_eq, &mut iq, ip);
                            self.is_active.fill(false);
                            for k in n_eq..iq {
                                self.active[k] = self.active_old[k];
                                self.u[k] = self.u_old[k];
                                self.is_active[self.active[k]] = true;
                            }
                            x.copy_from_slice(&self.x_old);
                            continue 'l2;
                        }
                        self.is_active[ip] = true;
                        continue 'l1;
                    }
                    self.is_active[drop] = false;
                    self.delete_constraint(n_eq, &mut iq, drop);
                    let mut v = b[ip];
                    for c in 0..n {
                        v -= a[(ip, c)] * x[c];
                    }
                    self.s[ip] = v;
                }
            }
        }
        if !x.iter().all(|v| v.is_finite()) {
            return ActiveSetOutcome::Failed;
        }
        if self.warm_start {
            self.hint_len = iq - n_eq;
            self.hint[..self.hint_len].copy_from_slice(&self.active[n_eq..iq]);
        }
        z.fill(0.0);
        for k in 0..iq {
            let row = self.active[k];
            // Equalities were added as nᵀx = b with n = A_i; inequalities with n = −A_i.
            z[row] = if k < n_eq { -self.u[k] } else { self.u[k] };
        }
        ActiveSetOutcome::Solved
    }

    /// `s = b − A x` on every row.
    fn slacks(&mut self, a: &DMatrix<f64>, b: &[f64], x: &[f64]) {
        self.s.copy_from_slice(b);
        for c in 0..self.n {
            let xc = x[c];
            if xc != 0.0 {
                for (s, av) in self.s.iter_mut().zip(a.column(c).iter()) {
                    *s -= av * xc;
                }
            }
        }
    }

    /// `d = Jᵀ np`, the primal step `z = J₂ d₂` and the dual step `r = R⁻¹ d₁` for `iq`
    /// active constraints.
    fn direction(&mut self, iq: usize) {
        let n = self.n;
        for i in 0..n {
            let mut v = 0.0;
            for k in 0..n {
                v += self.j[(k, i)] * self.np[k];
            }
            self.d[i] = v;
        }
        for i in 0..n {
            let mut v = 0.0;
            for k in iq..n {
                v += self.j[(i, k)] * self.d[k];
            }
            self.z[i] = v;
        }
        for i in (0..iq).rev() {
            let mut v = self.d[i];
            for k in i + 1..iq {
                v -= self.r[(i, k)] * self.rr[k];
            }
            self.rr[i] = v / self.r[(i, i)];
        }
    }

    /// Appends `d` to `R` (Givens rotations of `J`'s columns `iq..n`); `false` if the new
    /// constraint is linearly dependent on the active ones.
    fn add_constraint(&mut self, iq: &mut usize, r_norm: &mut f64) -> bool {
        let n = self.n;
        for jj in (*iq + 1..n).rev() {
            let (mut cc, mut ss) = (self.d[jj - 1], self.d[jj]);
            let h = cc.hypot(ss);
            if h < f64::EPSILON {
                continue;
            }
            self.d[jj] = 0.0;
            ss /= h;
            cc /= h;
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[jj - 1] = -h;
            } else {
                self.d[jj - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in 0..n {
                let (t1, t2) = (self.j[(k, jj - 1)], self.j[(k, jj)]);
                self.j[(k, jj - 1)] = t1 * cc + t2 * ss;
                self.j[(k, jj)] = xny * (t1 + self.j[(k, jj - 1)]) - t2;
            }
        }
        *iq += 1;
        for i in 0..*iq {
            self.r[(i, *iq - 1)] = self.d[i];
        }
        let last = self.d[*iq - 1].abs();
        if last <= f64::EPSILON * *r_norm {
            return false;
        }
        *r_norm = r_norm.max(last);
        true
    }

    /// Removes active row `row` (an inequality) and restores `R`'s triangular form.
    fn delete_constraint(&mut self, n_eq: usize, iq: &mut usize, row: usize) {
        let n = self.n;
        let Some(qq) = (n_eq..*iq).find(|&k| self.active[k] == row) else {
            return;
        };
        for i in qq..*iq - 1 {
            self.active[i] = self.active[i + 1];
            self.u[i] = self.u[i + 1];
            for jj in 0..n {
                self.r[(jj, i)] = self.r[(jj, i + 1)];
            }
        }
        self.active[*iq - 1] = self.active[*iq];
        self.u[*iq - 1] = self.u[*iq];
        self.active[*iq] = 0;
        self.u[*iq] = 0.0;
        for jj in 0..*iq {
            self.r[(jj, *iq - 1)] = 0.0;
        }
        *iq -= 1;
        if *iq == 0 {
            return;
        }
        for jj in qq..*iq {
            let (mut cc, mut ss) = (self.r[(jj, jj)], self.r[(jj + 1, jj)]);
            let h = cc.hypot(ss);
            if h < f64::EPSILON {
                continue;
            }
            cc /= h;
            ss /= h;
            self.r[(jj + 1, jj)] = 0.0;
            if cc < 0.0 {
                self.r[(jj, jj)] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.r[(jj, jj)] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in jj + 1..*iq {
                let (t1, t2) = (self.r[(jj, k)], self.r[(jj + 1, k)]);
                self.r[(jj, k)] = t1 * cc + t2 * ss;
                self.r[(jj + 1, k)] = xny * (t1 + self.r[(jj, k)]) - t2;
            }
            for k in 0..n {
                let (t1, t2) = (self.j[(k, jj)], self.j[(k, jj + 1)]);
                self.j[(k, jj)] = t1 * cc + t2 * ss;
                self.j[(k, jj + 1)] = xny * (self.j[(k, jj)] + t1) - t2;
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
