//! Everything the planner needs to know about the robot at one instant of a joint trajectory.
//!
//! The planner's decision variables move the five TO joints (stabiliser, thigh, torso, both
//! shoulders); the wheel is held relative to the shank and the base follows from the closed
//! contact chain ([`ClosedChain`]). [`SampleEvaluator::eval`] turns the joints' position,
//! velocity and acceleration `y = (q_j, q̇_j, q̈_j)` (15 numbers) into a flat vector of outputs
//! (torso angle, link COM accelerations, COM and ZMP x, support segment, contact-consistent
//! torques and contact forces, hip height).
//!
//! # Exact derivatives
//!
//! [`SampleEvaluator::eval_with_derivatives`] adds the outputs' derivatives along `N` given
//! directions of `y` (the TO seeds the 10 null-space coordinates, the final pose the 5 joint
//! angles), exactly, by forward-mode automatic differentiation: the model's kinematics, RNEA,
//! COM, ZMP and contact algorithms are generic over the scalar ([`aerobot_model::Real`]) and
//! run once on dual numbers ([`Dual`]`<N>`). The closed chain is not differentiated through
//! its Newton iterations: the base is solved in `f64` as in [`SampleEvaluator::eval`], and its
//! derivative follows from the implicit-function theorem, `dq_b = −J_b⁻¹ J_j dq_j` (the
//! constraint's Jacobian is `J_c`); the base velocity and acceleration are then solved in dual
//! numbers, so their derivatives include those of `J_c(q)` and `J̇_c q̇`.
//!
//! Why forward-mode AD rather than Pinocchio-style analytic derivatives: the outputs are a
//! long chain (closure, RNEA, the contact split, link COMs, a ZMP quotient) of which each
//! would need its own derivative recursion and test; with `N ≤ 15` directions one dual pass
//! is already cheap. Measured with `cargo bench -p aerobot-planner --bench trajectory --
//! aerobot_sample` (one sample mid stand-up, 2026-12-17, load average ~7 on 2 vCPUs): the
//! `f64` value 3.6 µs; the Jacobian along the 15 coordinates of `y` 22 µs exact against 172 µs
//! by the 30 central differences it replaces (9e73a0d); along the TO's 10 directions 17 µs.
//! Analytic recursions were not written (so not measured): after this change the TO's time
//! is no longer dominated by the derivatives (the dense check, the QPs and the line search
//! share it), so the simpler AD, checked against differences, was kept.
//! [`SampleEvaluator::eval_with_jacobian_fd`] (central differences) is kept
//! only as the tests' oracle.
//!
//! The derivatives with respect to the spline coefficients follow exactly by the chain rule,
//! since `y` is linear in them.

use aerobot_model::aerobot::{BASE_PITCH, HIP_FRAME, NQ, THIGH, TORSO, WHEEL};
use aerobot_model::{
    ClosedChain, ClosureError, ContactModel, Data, Dual, Model, Real, acceleration_pass,
    center_of_mass_from_kinematics, contact_jacobian, contact_points, forward_kinematics,
    rnea_from_kinematics, velocity_pass, zmp,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

pub use aerobot_plan::joint_plan::{NJ, NY, TO_JOINTS};

/// Index of the torso's world pitch (rad, 0 = upright) in the output vector.
pub const OUT_TORSO: usize = 0;
/// Index of the COM x (m).
pub const OUT_COM_X: usize = 1;
/// Index of the multibody ZMP x (m).
pub const OUT_ZMP: usize = 2;
/// Index of the support segment's rear end (castor contact x, m).
pub const OUT_SUPPORT_MIN: usize = 3;
/// Index of the support segment's front end (wheel contact x, m).
pub const OUT_SUPPORT_MAX: usize = 4;
/// First of the 6 actuator torques (N m), in `model.actuated` order.
pub const OUT_TAU: usize = 5;
/// First of the 3 contact forces `[wheel f_z, wheel f_x, castor f_z]` (N).
pub const OUT_LAMBDA: usize = 11;
/// Index of the hip (torso joint origin) height (m).
pub const OUT_HIP_Z: usize = 14;
/// Index of the COM z (m).
pub const OUT_COM_Z: usize = 15;
/// First of the link COM accelerations: `[ẍ_0, z̈_0, ẍ_1, z̈_1, ...]` over the model's frames.
pub const OUT_LINK_ACC: usize = 16;

/// Length of the output vector for `model`.
pub fn n_outputs(model: &Model) -> usize {
    OUT_LINK_ACC + 2 * model.frames.len()
}

/// Evaluates a sample and its derivatives along `N` directions of `y`; owns its workspaces
/// (no allocation per call).
#[derive(Debug, Clone)]
pub struct SampleEvaluator<const N: usize = NY> {
    model: Model,
    contacts: ContactModel,
    dual: Data<Dual<N>>,
    chain: ClosedChain,
    wheel: f64,
    base_guess: [f64; 3],
    hip_frame: usize,
    q: [f64; NQ],
    v: [f64; NQ],
    a: [f64; NQ],
    plus: Vec<f64>,
    minus: Vec<f64>,
    /// Central-difference step on `y` (rad, rad/s, rad/s²). Default 1e-5.
    pub fd_step: f64,
}

impl<const N: usize> SampleEvaluator<N> {
    /// An evaluator anchored at `q0`: the wheel is held at `q0[WHEEL]`, the rolling reference
    /// and the first base guess are `q0`'s.
    pub fn new(model: &Model, contacts: &ContactModel, q0: &[f64; NQ]) -> Self {
        let mut chain = ClosedChain::new(model, contacts, q0);
        chain.tolerance = 1e-14;
        chain.max_iterations = 30;
        let n = n_outputs(model);
        SampleEvaluator {
            model: model.clone(),
            contacts: contacts.clone(),
            dual: Data::for_scalar(model),
            chain,
            wheel: q0[WHEEL],
            base_guess: [q0[0], q0[1], q0[2]],
            hip_frame: model.frame_id(HIP_FRAME).unwrap_or(0),
            q: *q0,
            v: [0.0; NQ],
            a: [0.0; NQ],
            plus: vec![0.0; n],
            minus: vec![0.0; n],
            fd_step: 1e-5,
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contacts.
    pub fn contacts(&self) -> &ContactModel {
        &self.contacts
    }

    /// The full state `(q, v, a)` of the last evaluation.
    pub fn state(&self) -> (&[f64; NQ], &[f64; NQ], &[f64; NQ]) {
        (&self.q, &self.v, &self.a)
    }

    /// Predicts the base of an evaluation `dt` seconds after the last one along the last
    /// base velocity and acceleration, `q_b + dt v_b + dt²/2 a_b`, as the first guess of the
    /// closed chain's Newton iteration (instead of the last base itself). For evaluations
    /// that follow each other in time on a fine grid ([`crate::to::check_plan`]): the
    /// guess is then within `O(dt³)` of the solution and Newton needs one step instead of
    /// about three. The solution is the same to the chain's tolerance.
    pub fn predict_base(&mut self, dt: f64) {
        for k in 0..3 {
            let guess = self.q[k] + dt * self.v[k] + 0.5 * dt * dt * self.a[k];
            if guess.is_finite() {
                self.base_guess[k] = guess;
            }
        }
    }

    /// Sets `(q, v, a)` from `y` and closes the chain (base from the contacts), in `f64`.
    fn close(&mut self, y: &[f64; NY]) -> Result<(), ClosureError> {
        self.q[..3].copy_from_slice(&self.base_guess);
        self.q[WHEEL] = self.wheel;
        self.v = [0.0; NQ];
        self.a = [0.0; NQ];
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            self.q[j] = y[k];
            self.v[j] = y[NJ + k];
            self.a[j] = y[2 * NJ + k];
        }
        self.chain.complete(
            &self.model,
            &self.contacts,
            &mut self.q,
            &mut self.v,
            &mut self.a,
        )?;
        self.base_guess.copy_from_slice(&self.q[..3]);
        Ok(())
    }

    /// The contact constraint's residual `c(q)` (m) of the last evaluation's closed `q`
    /// ([`ClosedChain::last_residual`]).
    pub fn contact_residual(&self) -> [f64; 3] {
        self.chain.last_residual().into()
    }

    /// Closes the chain for `y` and writes the outputs (length [`n_outputs`]).
    pub fn eval(&mut self, y: &[f64; NY], out: &mut [f64]) -> Result<(), ClosureError> {
        self.close(y)?;
        let (model, contacts) = (&self.model, &self.contacts);
        // The chain's completion left the placements and velocities of (q, v) in its
        // workspace: only the accelerations remain to be propagated.
        let data = self.chain.kinematics_mut();
        acceleration_pass(model, data, &self.v, &self.a);
        let mut put = |i: usize, x: f64| out[i] = x;
        outputs(model, contacts, data, &self.q, self.hip_frame, &mut put)
    }

    /// [`Self::eval`] plus `jac = d out / d y · dy` (`n_outputs × N`): the outputs'
    /// derivatives along the `N` directions `dy` (column `d` of the seed is `dy[·][d]`),
    /// exact, by forward-mode automatic differentiation (see the module docs).
    #[allow(clippy::needless_range_loop)]
    pub fn eval_with_derivatives(
        &mut self,
        y: &[f64; NY],
        dy: &[[f64; N]; NY],
        out: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ClosureError> {
        self.close(y)?;
        let (model, contacts) = (&self.model, &self.contacts);
        // The base's derivative from the implicit-function theorem on c(q) = 0, whose
        // Jacobian is J_c: dq_b = −J_b⁻¹ Σ_j J_c[:, j] dq_j. J_c(q) is in the chain's
        // workspace since its completion.
        let jc = &self.chain.kinematics().jc;
        let jb = Lu3::new(&Matrix3::from_fn(|r, c| jc[(r, c)]));
        let mut q = [Dual::<N>::constant(0.0); NQ];
        let mut v = q;
        let mut a = q;
        for i in 0..NQ {
            q[i].re = self.q[i];
            v[i].re = self.v[i];
            a[i].re = self.a[i];
        }
        for (k, &j) in TO_JOINTS.iter().enumerate() {
            q[j].eps = dy[k];
            v[j].eps = dy[NJ + k];
            a[j].eps = dy[2 * NJ + k];
        }
        for d in 0..N {
            let mut rhs = Vector3::zeros();
            for r in 0..3 {
                for (k, &j) in TO_JOINTS.iter().enumerate() {
                    rhs[r] -= jc[(r, j)] * dy[k][d];
                }
            }
            let dqb = jb.solve(&rhs).ok_or(ClosureError::Singular)?;
            for b in 0..3 {
                q[b].eps[d] = dqb[b];
            }
        }
        // Base velocity and acceleration, J_c v = 0 and J_c a + J̇_c v = 0, in dual numbers.
        let dd = &mut self.dual;
        forward_kinematics(model, dd, &q);
        contact_jacobian(model, contacts, dd);
        let base = |dd: &Data<Dual<N>>, x: &[Dual<N>; NQ], drift: bool| {
            let mut rhs = if drift {
                -dd.jc_dot_v
            } else {
                Vector3::from_element(Dual::constant(0.0))
            };
            for r in 0..3 {
                for i in 3..NQ {
                    rhs[r] -= dd.jc[(r, i)] * x[i];
                }
            }
            Dual::solve3(&Matrix3::from_fn(|r, c| dd.jc[(r, c)]), &rhs)
        };
        let vb = base(dd, &v, false).ok_or(ClosureError::Singular)?;
        v[..3].copy_from_slice(vb.as_slice());
        velocity_pass(model, dd, &v);
        contact_jacobian(model, contacts, dd);
        let ab = base(dd, &a, true).ok_or(ClosureError::Singular)?;
        a[..3].copy_from_slice(ab.as_slice());
        acceleration_pass(model, dd, &v, &a);
        let mut put = |i: usize, x: Dual<N>| {
            out[i] = x.re;
            for (d, e) in x.eps.iter().enumerate() {
                jac[(i, d)] = *e;
            }
        };
        outputs(model, contacts, dd, &q, self.hip_frame, &mut put)
    }

    /// [`Self::eval`] plus `jac = d out / d y · dy` by central differences of step
    /// [`Self::fd_step`]: the test oracle of [`Self::eval_with_derivatives`].
    pub fn eval_with_jacobian_fd(
        &mut self,
        y: &[f64; NY],
        dy: &[[f64; N]; NY],
        out: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ClosureError> {
        let mut plus = std::mem::take(&mut self.plus);
        let mut minus = std::mem::take(&mut self.minus);
        let result = (|| {
            let h = self.fd_step;
            for d in 0..N {
                let (mut yp, mut ym) = (*y, *y);
                for i in 0..NY {
                    yp[i] += h * dy[i][d];
                    ym[i] -= h * dy[i][d];
                }
                self.eval(&yp, &mut plus)?;
                self.eval(&ym, &mut minus)?;
                for r in 0..out.len() {
                    jac[(r, d)] = (plus[r] - minus[r]) / (2.0 * h);
                }
            }
            self.eval(y, out)
        })();
        self.plus = plus;
        self.minus = minus;
        result
    }
}

impl SampleEvaluator<NY> {
    /// [`SampleEvaluator::eval_with_derivatives`] along every coordinate of `y`:
    /// `jac = d out / d y` (`n_outputs × 15`), exact.
    pub fn eval_with_jacobian(
        &mut self,
        y: &[f64; NY],
        out: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ClosureError> {
        self.eval_with_derivatives(y, &IDENTITY_SEED, out, jac)
    }
}

/// The seed of the derivatives along every coordinate of `y`.
pub const IDENTITY_SEED: [[f64; NY]; NY] = {
    let mut s = [[0.0; NY]; NY];
    let mut i = 0;
    while i < NY {
        s[i][i] = 1.0;
        i += 1;
    }
    s
};

/// A 3 × 3 linear solve in the scalar of the outputs.
trait Solve3: Real {
    fn solve3(a: &Matrix3<Self>, b: &Vector3<Self>) -> Option<Vector3<Self>>;
}

impl Solve3 for f64 {
    fn solve3(a: &Matrix3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
        a.lu().solve(b)
    }
}

impl<const N: usize> Solve3 for Dual<N> {
    /// `A x = b` with `A = A₀ + Σ Aₖ εₖ`: `x₀ = A₀⁻¹ b₀`, `xₖ = A₀⁻¹ (bₖ − Aₖ x₀)`.
    fn solve3(a: &Matrix3<Self>, b: &Vector3<Self>) -> Option<Vector3<Self>> {
        let lu = Lu3::new(&a.map(|x| x.re));
        let x0 = lu.solve(&b.map(|x| x.re))?;
        let mut x = x0.map(Dual::constant);
        for d in 0..N {
            let mut rhs = Vector3::zeros();
            for r in 0..3 {
                rhs[r] = b[r].eps[d];
                for c in 0..3 {
                    rhs[r] -= a[(r, c)].eps[d] * x0[c];
                }
            }
            let xd = lu.solve(&rhs)?;
            for r in 0..3 {
                x[r].eps[d] = xd[r];
            }
        }
        Some(x)
    }
}

/// nalgebra's LU of a 3 × 3 matrix with a solve that does the same floating-point operations
/// in the same order as [`nalgebra::linalg::LU::solve`] (so the same results to the bit, which
/// the tests check) without its generic views: the derivatives solve with one factorisation
/// for each of up to 16 right-hand sides.
struct Lu3 {
    lu: nalgebra::linalg::LU<f64, nalgebra::U3, nalgebra::U3>,
    /// The unit-lower factor's entries below the diagonal and the upper factor.
    l: Matrix3<f64>,
    u: Matrix3<f64>,
}

impl Lu3 {
    fn new(a: &Matrix3<f64>) -> Self {
        let lu = a.lu();
        let (l, u) = (lu.l(), lu.u());
        Lu3 { lu, l, u }
    }

    /// `A⁻¹ b`, `None` if `A` is singular (a zero pivot), as `LU::solve`.
    #[inline]
    fn solve(&self, b: &Vector3<f64>) -> Option<Vector3<f64>> {
        let mut x = *b;
        self.lu.p().permute_rows(&mut x);
        // Forward substitution with the unit diagonal (nalgebra divides by the diagonal 1 and
        // updates with `y = (−c) x + y`: the same operations).
        for i in 0..2 {
            let c = x[i] / 1.0;
            for r in i + 1..3 {
                x[r] = -c * self.l[(r, i)] + x[r];
            }
        }
        for i in (0..3).rev() {
            let d = self.u[(i, i)];
            if d == 0.0 {
                return None;
            }
            let c = x[i] / d;
            x[i] = c;
            for r in 0..i {
                x[r] = -c * self.u[(r, i)] + x[r];
            }
        }
        Some(x)
    }
}

/// Every output from the kinematics (placements, velocities, accelerations) in `data`:
/// contact-consistent inverse dynamics `S^T τ + J_c^T λ = M a + h`, split into the unactuated
/// base rows (which give λ) and the actuated rows (which give τ); COM, ZMP, support segment,
/// torso angle, hip height, link COM accelerations.
///
/// `data` must hold [`contact_jacobian`] of its placements and velocities (both callers
/// compute it for the base's acceleration, after the velocity pass; the acceleration pass
/// does not change it), so it is not evaluated a second time here.
fn outputs<T: Solve3>(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data<T>,
    q: &[T; NQ],
    hip_frame: usize,
    put: &mut impl FnMut(usize, T),
) -> Result<(), ClosureError> {
    let b = rnea_from_kinematics(model, data).clone_owned_fixed();
    // J_c is in `data` already (see above); RNEA does not touch it.
    let jb_t = Matrix3::from_fn(|r, c| data.jc[(c, r)]);
    let lambda = T::solve3(&jb_t, &Vector3::new(b[0], b[1], b[2])).ok_or(ClosureError::Singular)?;
    for (k, &j) in model.actuated.iter().enumerate() {
        let mut t = b[j];
        for r in 0..3 {
            t -= data.jc[(r, j)] * lambda[r];
        }
        put(OUT_TAU + k, t);
    }
    for r in 0..3 {
        put(OUT_LAMBDA + r, lambda[r]);
    }
    let com = center_of_mass_from_kinematics(model, data, false);
    put(OUT_COM_X, com.x);
    put(OUT_COM_Z, com.y);
    put(OUT_ZMP, zmp(model, data).unwrap_or(T::from_f64(f64::NAN)));
    let support = contact_points(contacts, data).support_segment();
    put(OUT_SUPPORT_MIN, support[0]);
    put(OUT_SUPPORT_MAX, support[1]);
    put(OUT_TORSO, q[BASE_PITCH] + q[THIGH] + q[TORSO]);
    put(OUT_HIP_Z, data.o_m_f[hip_frame].translation.y);
    for k in 0..model.frames.len() {
        let acc = data.link_com[k][2];
        put(OUT_LINK_ACC + 2 * k, acc.x);
        put(OUT_LINK_ACC + 2 * k + 1, acc.y);
    }
    Ok(())
}

/// `rnea` returns a borrowed `DVector`; copy it into a stack array.
trait CloneFixed<T> {
    fn clone_owned_fixed(&self) -> [T; NQ];
}

impl<T: Real> CloneFixed<T> for nalgebra::DVector<T> {
    fn clone_owned_fixed(&self) -> [T; NQ] {
        let mut out = [T::zero(); NQ];
        out.copy_from_slice(self.as_slice());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Lu3::solve` gives nalgebra's `LU::solve` to the bit, pivoting or not, and `None` where
    /// it does.
    #[test]
    fn lu3_solve_is_nalgebras_to_the_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..20_000 {
            let mut a = Matrix3::from_fn(|_, _| next() * 10f64.powi((k % 7) as i32 - 3));
            if k % 97 == 0 {
                // A singular one: two equal rows.
                let row = a.row(0).into_owned();
                a.set_row(2, &row);
            }
            let b = Vector3::new(next(), next(), next());
            let expected = a.lu().solve(&b);
            let got = Lu3::new(&a).solve(&b);
            match (expected, got) {
                (Some(e), Some(g)) => {
                    for i in 0..3 {
                        assert_eq!(e[i].to_bits(), g[i].to_bits(), "{a} {b}");
                    }
                }
                (None, None) => {}
                (e, g) => panic!("{a} {b}: nalgebra {e:?}, Lu3 {g:?}"),
            }
        }
    }
}
