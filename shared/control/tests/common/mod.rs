//! Seeded generators of TSID-shaped QPs with a known optimum, shared by the tests, the
//! bench and the timing example (included with `#[path]` there).
//!
//! A problem is built backwards from a chosen optimum `x*`: equality right-hand sides
//! `b_eq = a_eq x*`, active rows get `d_i = c_i^T x*`, inactive rows a positive slack, and
//! `g = -h x* + a_eq^T lambda + c_ineq^T mu` with `mu >= 0` supported on the active rows.
//! Then `x*` satisfies the KKT conditions of a strictly convex QP and is its unique optimum.

#![allow(dead_code, clippy::unwrap_used)]

use aerobot_control::solvers::{QpDims, QpProblem};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The benchmark shape: n = 18 (qdd 9, tau 6, lambda 3), m_eq = 12, m_in = 24.
pub fn tsid_dims() -> QpDims {
    QpDims::new(18, 12, 24).unwrap()
}

/// Degenerate features to inject.
#[derive(Debug, Clone, Copy, Default)]
pub struct Degeneracy {
    /// Copy an active row (same c, same d) to another index.
    pub duplicate: bool,
    /// A positive multiple of an active row (parallel, same hyperplane).
    pub parallel: bool,
    /// Zero rows with d <= 0 (disabled rows).
    pub zero_rows: bool,
    /// Rows in the row space of a_eq (constant on the equality manifold).
    pub eq_space_rows: bool,
    /// Some active rows carry a zero multiplier (weakly active).
    pub weakly_active: bool,
    /// More active rows than the nullspace dimension (LICQ fails).
    pub over_active: bool,
}

/// A problem with its known optimum.
#[derive(Debug, Clone)]
pub struct Known {
    pub problem: QpProblem,
    pub x: DVector<f64>,
    /// Rows active at x* by construction (zero slack).
    pub active: Vec<usize>,
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

fn random_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| uniform(rng, -1.0, 1.0))
}

/// TSID-like equality block `[M  -S^T  -Jc^T ; Jc  0  0]` for n = 18, m_eq = 12, or a plain
/// random matrix for other shapes.
fn equality_matrix(rng: &mut ChaCha8Rng, dims: QpDims) -> DMatrix<f64> {
    let (n, me) = (dims.n(), dims.m_eq());
    if n == 18 && me == 12 && rng.random_bool(0.5) {
        let b = random_matrix(rng, 9, 9);
        let mass = &b * b.transpose() * 2.0 + DMatrix::identity(9, 9) * 0.05;
        let jc = random_matrix(rng, 3, 9);
        let mut a = DMatrix::zeros(12, 18);
        a.view_mut((0, 0), (9, 9)).copy_from(&mass);
        for k in 0..6 {
            a[(3 + k, 9 + k)] = -1.0;
        }
        a.view_mut((0, 15), (9, 3)).copy_from(&(-jc.transpose()));
        a.view_mut((9, 0), (3, 9)).copy_from(&jc);
        a
    } else {
        random_matrix(rng, me, n)
    }
}

/// A random TSID-shaped problem with known optimum and the given degeneracies.
pub fn known_problem(rng: &mut ChaCha8Rng, dims: QpDims, deg: Degeneracy) -> Known {
    let (n, me, mi) = (dims.n(), dims.m_eq(), dims.m_in());
    let nr = n - me;
    let mut p = QpProblem::new(dims);

    // h = A^T A + 2 reg I with badly scaled columns (units of qdd, tau, lambda differ).
    let k = rng.random_range(nr.max(1)..=(2 * n));
    let col_scale: Vec<f64> = (0..n)
        .map(|_| 10f64.powf(uniform(rng, -1.0, 1.0)))
        .collect();
    let a = DMatrix::from_fn(k, n, |_, j| uniform(rng, -1.0, 1.0) * col_scale[j]);
    let reg = 10f64.powf(uniform(rng, -5.0, -2.0));
    p.h = a.transpose() * &a + DMatrix::identity(n, n) * (2.0 * reg);
    // exact symmetry (the product is symmetric up to rounding)
    p.h = (&p.h + p.h.transpose()) * 0.5;

    p.a_eq = equality_matrix(rng, dims);
    let x = DVector::from_fn(n, |_, _| uniform(rng, -5.0, 5.0));
    p.b_eq = &p.a_eq * &x;

    let mut c = random_matrix(rng, mi, n);
    let mut active: Vec<usize> = Vec::new();
    let max_act = if deg.over_active {
        (nr + 3).min(mi)
    } else {
        nr.min(mi)
    };
    let n_act = if max_act == 0 {
        0
    } else {
        rng.random_range(0..=max_act)
    };
    let mut idx: Vec<usize> = (0..mi).collect();
    for i in (1..idx.len()).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
    active.extend_from_slice(&idx[..n_act]);
    let free: Vec<usize> = idx[n_act..].to_vec();
    let mut free_iter = free.iter().copied();

    let mut mu = DVector::zeros(mi);
    let mut is_act = vec![false; mi];
    for &i in &active {
        is_act[i] = true;
        mu[i] = if deg.weakly_active && rng.random_bool(0.3) {
            0.0
        } else {
            10f64.powf(uniform(rng, -1.0, 1.5))
        };
    }
    let mut d = DVector::zeros(mi);
    // Degenerate rows are placed on free indices, overwriting their random content.
    let mut fixed_rows: Vec<(usize, f64)> = Vec::new(); // (row, slack) for eq-space rows
    if !active.is_empty() {
        if deg.duplicate
            && let Some(t) = free_iter.next()
        {
            let src = active[rng.random_range(0..active.len())];
            let row = c.row(src).clone_owned();
            c.set_row(t, &row);
            is_act[t] = true;
            active.push(t);
        }
        if deg.parallel
            && let Some(t) = free_iter.next()
        {
            let src = active[rng.random_range(0..active.len())];
            let row = c.row(src) * uniform(rng, 0.2, 5.0);
            c.set_row(t, &row);
            is_act[t] = true;
            active.push(t);
        }
    }
    if deg.zero_rows {
        for _ in 0..2 {
            if let Some(t) = free_iter.next() {
                c.row_mut(t).fill(0.0);
                fixed_rows.push((t, if rng.random_bool(0.5) { 0.0 } else { 1.0 }));
            }
        }
    }
    if deg.eq_space_rows && me > 0 {
        for _ in 0..2 {
            if let Some(t) = free_iter.next() {
                let w = DVector::from_fn(me, |_, _| uniform(rng, -1.0, 1.0));
                let row = w.transpose() * &p.a_eq;
                c.set_row(t, &row);
                fixed_rows.push((t, if rng.random_bool(0.5) { 0.0 } else { 0.5 }));
            }
        }
    }
    let cx = &c * &x;
    for i in 0..mi {
        d[i] = if is_act[i] {
            cx[i]
        } else {
            cx[i] - uniform(rng, 0.05, 2.0)
        };
    }
    for &(t, slack) in &fixed_rows {
        d[t] = cx[t] - slack;
        if slack == 0.0 && c.row(t).iter().all(|v| *v == 0.0) {
            d[t] = 0.0;
        }
    }
    let lambda = DVector::from_fn(me, |_, _| uniform(rng, -10.0, 10.0));
    p.g = -(&p.h * &x) + p.a_eq.transpose() * lambda + c.transpose() * &mu;
    p.c_ineq = c;
    p.d_ineq = d;
    active.sort_unstable();
    Known {
        problem: p,
        x,
        active,
    }
}

/// Relative distance `|a - b|_inf / (1 + |b|_inf)`.
pub fn rel_err(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / (1.0 + b.amax())
}

/// A data-scale used to make KKT residuals relative.
pub fn kkt_scale(p: &QpProblem, x: &DVector<f64>) -> f64 {
    1.0 + p.g.amax() + p.h.amax() * x.amax() + p.b_eq.amax() + p.d_ineq.amax()
}

/// A slowly drifting sequence of `len` TSID-shaped problems (one per 1 ms tick) with a known
/// optimum at every tick: `h`, `a_eq` and `c_ineq` oscillate by a few percent, `x*` moves
/// on a smooth curve, and six rows cycle between active (multiplier `phi_i(t) > 0`, zero
/// slack) and inactive (slack `-phi_i(t)`, zero multiplier), so the active set changes
/// many times while consecutive problems stay close (the warm-start situation).
pub fn drift_sequence(seed: u64, len: usize) -> Vec<Known> {
    use rand::SeedableRng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dims = tsid_dims();
    let (n, me, mi) = (dims.n(), dims.m_eq(), dims.m_in());
    let base = known_problem(&mut rng, dims, Degeneracy::default()).problem;
    let e = random_matrix(&mut rng, n, n);
    let e = &e.transpose() * &e * (0.05 * base.h.amax() / n as f64);
    let f = random_matrix(&mut rng, me, n) * (0.02 * base.a_eq.amax());
    let gmat = random_matrix(&mut rng, mi, n) * 0.02;
    let x0 = DVector::from_fn(n, |_, _| uniform(&mut rng, -5.0, 5.0));
    let xv = DVector::from_fn(n, |_, _| uniform(&mut rng, -0.5, 0.5));
    let lam0 = DVector::from_fn(me, |_, _| uniform(&mut rng, -10.0, 10.0));
    let lamv = DVector::from_fn(me, |_, _| uniform(&mut rng, -1.0, 1.0));
    // phi_i(t) = amp_i sin(w_i t + ph_i) + off_i
    let mut amp = vec![0.0; mi];
    let mut off = vec![0.0; mi];
    let mut w = vec![0.0; mi];
    let mut ph = vec![0.0; mi];
    for i in 0..mi {
        if i < 6 {
            amp[i] = uniform(&mut rng, 0.5, 2.0);
            off[i] = uniform(&mut rng, -0.3, 0.3) * amp[i];
        } else {
            amp[i] = uniform(&mut rng, 0.0, 0.05);
            off[i] = -uniform(&mut rng, 0.1, 2.0);
        }
        w[i] = uniform(&mut rng, 0.5, 1.5);
        ph[i] = uniform(&mut rng, 0.0, std::f64::consts::TAU);
    }
    let period = 250.0;
    (0..len)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / period;
            let mut p = base.clone();
            p.h += &e * (1.0 + t.sin());
            p.a_eq += &f * (0.7 * t).sin();
            p.c_ineq += &gmat * (1.1 * t).cos();
            let x = &x0 + &xv * (0.8 * t).sin();
            let lam = &lam0 + &lamv * (1.3 * t).cos();
            let mut mu = DVector::zeros(mi);
            let mut slack = DVector::zeros(mi);
            let mut active = Vec::new();
            for i in 0..mi {
                let phi = amp[i] * (w[i] * t + ph[i]).sin() + off[i];
                if phi > 0.0 {
                    mu[i] = phi;
                    active.push(i);
                } else {
                    slack[i] = -phi;
                }
            }
            p.b_eq = &p.a_eq * &x;
            p.d_ineq = &p.c_ineq * &x - slack;
            p.g = -(&p.h * &x) + p.a_eq.transpose() * lam + p.c_ineq.transpose() * mu;
            Known {
                problem: p,
                x,
                active,
            }
        })
        .collect()
}

/// A TSID-structured problem (no known optimum; compare solvers): `x = (qdd 9, tau 6,
/// lambda 3 = [wheel f_z, wheel f_x, castor f_z])`, equalities
/// `[M -S^T -Jc^T; Jc 0 0] x = [-h; -Jcdot v]`, objective from stacked random task rows
/// plus regularisation, and the controller's sparse inequality rows: torque bounds (12),
/// normal forces `>= 30 N` (2), wheel friction cone `|f_x| <= 0.8 f_z` (2), actuated-joint
/// acceleration bounds (12) — 28 rows. `phase` in [0, 1) moves the data smoothly (for
/// warm-start sequences); the equalities are built around a strictly feasible point, so
/// every instance is feasible.
pub fn tsid_structured(seed: u64, phase: f64) -> QpProblem {
    use rand::SeedableRng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dims = QpDims::new(18, 12, 28).unwrap();
    let mut p = QpProblem::new(dims);
    let s = (std::f64::consts::TAU * phase).sin();
    let c = (std::f64::consts::TAU * phase).cos();
    let b = random_matrix(&mut rng, 9, 9);
    let b2 = random_matrix(&mut rng, 9, 9) * 0.1;
    let bm = &b + &b2 * s;
    let mass = &bm * bm.transpose() + DMatrix::identity(9, 9) * 0.05;
    let jc = random_matrix(&mut rng, 3, 9) + random_matrix(&mut rng, 3, 9) * (0.05 * c);
    let mut a_eq = DMatrix::zeros(12, 18);
    a_eq.view_mut((0, 0), (9, 9)).copy_from(&mass);
    for k in 0..6 {
        a_eq[(3 + k, 9 + k)] = -1.0;
    }
    a_eq.view_mut((0, 15), (9, 3)).copy_from(&(-jc.transpose()));
    a_eq.view_mut((9, 0), (3, 9)).copy_from(&jc);
    // Strictly feasible point.
    let mut x0 = DVector::zeros(18);
    for k in 0..9 {
        x0[k] = uniform(&mut rng, -2.0, 2.0) + 0.5 * s;
    }
    for k in 9..15 {
        x0[k] = uniform(&mut rng, -20.0, 20.0);
    }
    x0[15] = uniform(&mut rng, 150.0, 300.0);
    x0[16] = uniform(&mut rng, -0.4, 0.4) * x0[15];
    x0[17] = uniform(&mut rng, 80.0, 150.0);
    p.b_eq = &a_eq * &x0;
    p.a_eq = a_eq;
    // Objective: 8 task rows on qdd, weak regularisation of tau and lambda.
    let mut a = DMatrix::zeros(8 + 18, 18);
    let jt = random_matrix(&mut rng, 8, 9) * 3.0;
    a.view_mut((0, 0), (8, 9)).copy_from(&jt);
    for k in 0..18 {
        a[(8 + k, k)] = if k < 9 { 0.1 } else { 1e-2 };
    }
    let target = DVector::from_fn(8 + 18, |i, _| {
        if i < 8 {
            uniform(&mut rng, -40.0, 40.0) * (1.0 + 0.5 * c)
        } else {
            0.0
        }
    });
    let reg = 1e-6;
    p.h = a.transpose() * &a + DMatrix::identity(18, 18) * (2.0 * reg);
    p.h = (&p.h + p.h.transpose()) * 0.5;
    p.g = -(a.transpose() * target);
    // Inequalities.
    let mut row = 0;
    let mut put = |p: &mut QpProblem, coeffs: &[(usize, f64)], d: f64| {
        for &(j, v) in coeffs {
            p.c_ineq[(row, j)] = v;
        }
        p.d_ineq[row] = d;
        row += 1;
    };
    for k in 0..6 {
        let lim = uniform(&mut rng, 25.0, 60.0);
        put(&mut p, &[(9 + k, 1.0)], -lim);
        put(&mut p, &[(9 + k, -1.0)], -lim);
    }
    put(&mut p, &[(15, 1.0)], 30.0);
    put(&mut p, &[(17, 1.0)], 30.0);
    put(&mut p, &[(16, -1.0), (15, 0.8)], 0.0);
    put(&mut p, &[(16, 1.0), (15, 0.8)], 0.0);
    for k in 3..9 {
        let lim = uniform(&mut rng, 5.0, 30.0);
        put(&mut p, &[(k, 1.0)], -lim);
        put(&mut p, &[(k, -1.0)], -lim);
    }
    p
}
