//! A random smooth NLP of the TO's size (shared by the integration test and the SQP bench).
//!
//! `min 0.5 ||M (x - x_t) + 0.1 sin(N x)||^2` subject to `n_eq` nonlinear equalities and
//! `n_ineq` convex-plus-small-sine inequalities, all built around a known strictly feasible
//! point `x_f`, with the target `x_t` far from it so that many inequalities are active.

use aerobot_planner::sqp::{EvalError, NlpDims, NlpProblem};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random smooth NLP with a known feasible point `x_f` and an objective pulling away from it.
#[derive(Debug, Clone)]
pub struct RandomNlp {
    m_res: DMatrix<f64>,
    x_target: DVector<f64>,
    n_res_dir: DMatrix<f64>,
    e: DMatrix<f64>,
    f_dir: DMatrix<f64>,
    a: DMatrix<f64>,
    b_dir: DMatrix<f64>,
    slack: DVector<f64>,
    x_f: DVector<f64>,
}

impl RandomNlp {
    pub fn new(seed: u64, n: usize, n_res: usize, n_eq: usize, n_ineq: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut u = |r: usize, c: usize, s: f64| {
            DMatrix::from_fn(r, c, |_, _| s * rng.random_range(-1.0..1.0))
        };
        let x_f = u(n, 1, 1.0).column(0).into_owned();
        let m_res = u(n_res, n, 1.0);
        let n_res_dir = u(n_res, n, 0.3);
        let e = u(n_eq, n, 1.0);
        let f_dir = u(n_eq, n, 0.5);
        let a = u(n_ineq, n, 1.0);
        let b_dir = u(n_ineq, n, 0.5);
        let dir = u(n, 1, 1.0).column(0).into_owned();
        let x_target = &x_f + dir * 2.0;
        let slack = u(n_ineq, 1, 1.0).column(0).map(|v| 0.2 + 0.4 * v.abs());
        Self {
            m_res,
            x_target,
            n_res_dir,
            e,
            f_dir,
            a,
            b_dir,
            slack,
            x_f,
        }
    }
}

impl NlpProblem for RandomNlp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: self.m_res.ncols(),
            n_res: self.m_res.nrows(),
            n_eq: self.e.nrows(),
            n_ineq: self.a.nrows(),
        }
    }
    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        // r = M (x - x_t) + 0.1 sin(N x)
        let dx = x - &self.x_target;
        r.gemv(1.0, &self.m_res, &dx, 0.0);
        let nx = &self.n_res_dir * x;
        for i in 0..r.len() {
            r[i] += 0.1 * nx[i].sin();
        }
        if let Some(j) = jac {
            j.copy_from(&self.m_res);
            for i in 0..r.len() {
                let w = 0.1 * nx[i].cos();
                for k in 0..x.len() {
                    j[(i, k)] += w * self.n_res_dir[(i, k)];
                }
            }
        }
        Ok(())
    }
    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        // c = E (x - x_f) + 0.05 (sin(F x) - sin(F x_f))
        let dx = x - &self.x_f;
        c.gemv(1.0, &self.e, &dx, 0.0);
        let fx = &self.f_dir * x;
        let ff = &self.f_dir * &self.x_f;
        for i in 0..c.len() {
            c[i] += 0.05 * (fx[i].sin() - ff[i].sin());
        }
        if let Some(j) = jac {
            j.copy_from(&self.e);
            for i in 0..c.len() {
                let w = 0.05 * fx[i].cos();
                for k in 0..x.len() {
                    j[(i, k)] += w * self.f_dir[(i, k)];
                }
            }
        }
        Ok(())
    }
    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        // g = A (x - x_f) + 0.05 ||x - x_f||^2 + 0.02 sin(B x) - 0.02 sin(B x_f) - slack
        let dx = x - &self.x_f;
        let q = 0.05 * dx.norm_squared();
        g.gemv(1.0, &self.a, &dx, 0.0);
        let bx = &self.b_dir * x;
        let bf = &self.b_dir * &self.x_f;
        for i in 0..g.len() {
            g[i] += q + 0.02 * (bx[i].sin() - bf[i].sin()) - self.slack[i];
        }
        if let Some(j) = jac {
            j.copy_from(&self.a);
            for i in 0..g.len() {
                let w = 0.02 * bx[i].cos();
                for k in 0..x.len() {
                    j[(i, k)] += w * self.b_dir[(i, k)] + 0.1 * dx[k];
                }
            }
        }
        Ok(())
    }
}
