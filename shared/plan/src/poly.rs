//! 7th-order joint polynomials of the trajectory optimisation (TO).
//!
//! Each actuated joint `j` follows one polynomial of degree [`DEGREE`] over the planning horizon
//! `[0, T]`. The TO decision vector stacks the [`N_COEFF`] coefficients of every joint,
//! joint-major: `x = [a; b; c; d; e]`, coefficient `k` of joint `j` at index
//! [`coeff_index`]`(j, k) = 8 j + k`. For the 5 TO joints that is 40 variables.
//!
//! # Normalised time
//!
//! Coefficients multiply powers of the **normalised time** `s = t / T`, not of `t` in seconds:
//!
//! `q_j(t) = sum_k x[8 j + k] * (t / T)^k`, so `Omega(t) = [1, s, s^2, ..., s^7]`.
//!
//! With `t` in seconds, `t^7` spans seven orders of magnitude between `t = 0.1 s` and `t = 2 s`
//! and the columns of the constraint Jacobians would be scaled accordingly; in `s` every basis
//! function lies in `[0, 1]` on the horizon and all coefficients carry the unit of the joint
//! (rad). The public API still takes `t` in seconds: [`PolyBasis`] owns `T` and applies the
//! chain rule (`d/dt = (1/T) d/ds`), so `basis_d1` is `dOmega/dt` in `1/s`, `basis_d2` in
//! `1/s^2`, and so on. A polynomial in `t` with coefficients `c_k` has normalised coefficients
//! `c_k T^k`.
//!
//! Outside `[0, T]` all evaluations extrapolate the polynomial; callers that want to hold the
//! final state clamp `t` themselves (see [`JointSplines::eval_clamped`]).

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Polynomial degree of every joint trajectory.
pub const DEGREE: usize = 7;
/// Coefficients per joint (`DEGREE + 1`).
pub const N_COEFF: usize = DEGREE + 1;
/// Boundary conditions per joint: position, velocity and acceleration at `t = 0` and `t = T`.
pub const N_BOUNDARY_PER_JOINT: usize = 6;

/// Errors of the polynomial utilities. Each variant names the offending argument.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum PolyError {
    /// The horizon duration must be finite and strictly positive.
    #[error("duration must be finite and > 0 s, got {0}")]
    InvalidDuration(f64),
    /// A time argument was NaN or infinite.
    #[error("time `t` must be finite, got {0}")]
    NonFiniteTime(f64),
    /// An input value (coefficient or boundary condition) was NaN or infinite.
    #[error("`{what}` must be finite, got {value}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A slice or matrix argument had the wrong size.
    #[error("`{what}` has wrong size: expected {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Expected length (rows or columns for a matrix, as `what` says).
        expected: usize,
        /// Actual length.
        got: usize,
    },
}

/// Index of coefficient `power` (0..=7, of `s^power`) of joint `joint` in the stacked
/// coefficient vector `x` (joint-major).
#[must_use]
pub const fn coeff_index(joint: usize, power: usize) -> usize {
    joint * N_COEFF + power
}

/// Number of decision variables of `n_joints` joint polynomials (`8 n_joints`).
#[must_use]
pub const fn n_vars(n_joints: usize) -> usize {
    n_joints * N_COEFF
}

/// Index range of joint `joint`'s 8 coefficients in `x`.
#[must_use]
pub const fn joint_block(joint: usize) -> core::ops::Range<usize> {
    coeff_index(joint, 0)..coeff_index(joint + 1, 0)
}

/// Chain-rule helper for Jacobians with respect to `x`: adds `scale * basis` into the 8 columns
/// of `joint` in `row` (a row of length `8 J`).
///
/// A function `f(q(t))` has `df/dx[8 j + k] = (df/dq_j) * Omega_k(t)`; call this once per joint
/// with `scale = df/dq_j` and `basis = Omega(t)` (and likewise with `Omegadot`, `Omegaddot` for
/// velocity and acceleration dependence).
///
/// # Errors
/// [`PolyError::Dimension`] if `row` is too short for `joint`.
pub fn accumulate_row(
    row: &mut [f64],
    joint: usize,
    basis: &[f64; N_COEFF],
    scale: f64,
) -> Result<(), PolyError> {
    let block = joint_block(joint);
    let got = row.len();
    let dst = row.get_mut(block.clone()).ok_or(PolyError::Dimension {
        what: "row",
        expected: block.end,
        got,
    })?;
    for (d, b) in dst.iter_mut().zip(basis) {
        *d += scale * b;
    }
    Ok(())
}

/// `order`-th derivative with respect to `s` of the monomials `[1, s, ..., s^7]`.
/// Orders above 7 give zeros.
#[must_use]
pub fn monomials(s: f64, order: usize) -> [f64; N_COEFF] {
    let mut out = [0.0; N_COEFF];
    let mut pow = 1.0; // s^(k - order)
    for (k, slot) in out.iter_mut().enumerate().skip(order) {
        // falling factorial k (k-1) ... (k-order+1)
        let mut fac = 1.0;
        for i in 0..order {
            fac *= (k - i) as f64;
        }
        *slot = fac * pow;
        pow *= s;
    }
    out
}

/// The time scale of a horizon `[0, T]`: evaluates the basis `Omega(t)` and its time
/// derivatives in seconds for coefficients of normalised time `s = t / T` (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolyBasis {
    duration: f64,
    inv_duration: f64,
}

impl PolyBasis {
    /// Basis for a horizon of `duration` seconds (`T`, e.g. `(n - 1) h = 0.9 s`).
    ///
    /// # Errors
    /// [`PolyError::InvalidDuration`] unless `duration` is finite and > 0.
    pub fn new(duration: f64) -> Result<Self, PolyError> {
        if !(duration > 0.0 && duration.is_finite()) {
            return Err(PolyError::InvalidDuration(duration));
        }
        Ok(Self {
            duration,
            inv_duration: 1.0 / duration,
        })
    }

    /// Horizon duration `T` in s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `order`-th time derivative of `Omega` at `t` (s): `(1/T)^order * d^order Omega / ds^order`.
    /// Unit `1/s^order`. Orders above 7 give zeros.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn basis_derivative(&self, t: f64, order: usize) -> Result<[f64; N_COEFF], PolyError> {
        if !t.is_finite() {
            return Err(PolyError::NonFiniteTime(t));
        }
        let mut out = monomials(t * self.inv_duration, order);
        let scale = self.inv_duration.powi(order as i32);
        for v in &mut out {
            *v *= scale;
        }
        Ok(out)
    }

    /// `Omega(t)`: `q_j(t) = Omega(t) . x_j`. Dimensionless.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn basis(&self, t: f64) -> Result<[f64; N_COEFF], PolyError> {
        self.basis_derivative(t, 0)
    }

    /// `dOmega/dt` at `t`, unit 1/s.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn basis_d1(&self, t: f64) -> Result<[f64; N_COEFF], PolyError> {
        self.basis_derivative(t, 1)
    }

    /// `d^2 Omega/dt^2` at `t`, unit 1/s^2.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn basis_d2(&self, t: f64) -> Result<[f64; N_COEFF], PolyError> {
        self.basis_derivative(t, 2)
    }

    /// `d^3 Omega/dt^3` at `t`, unit 1/s^3.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn basis_d3(&self, t: f64) -> Result<[f64; N_COEFF], PolyError> {
        self.basis_derivative(t, 3)
    }

    /// The three equality-constraint rows of one joint at time `t`:
    /// `[Omega(t); dOmega/dt(t); d^2 Omega/dt^2(t)]`, so that `rows[i] . x_j` is the joint's
    /// position (rad), velocity (rad/s) and acceleration (rad/s^2) at `t`.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn boundary_rows(&self, t: f64) -> Result<[[f64; N_COEFF]; 3], PolyError> {
        Ok([self.basis(t)?, self.basis_d1(t)?, self.basis_d2(t)?])
    }
}

/// Position, velocity and acceleration of one joint at a horizon end (rad, rad/s, rad/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundaryState {
    /// Position in rad.
    pub q: f64,
    /// Velocity in rad/s.
    pub qd: f64,
    /// Acceleration in rad/s^2.
    pub qdd: f64,
}

impl BoundaryState {
    /// A state at rest at `q`.
    #[must_use]
    pub const fn at_rest(q: f64) -> Self {
        Self {
            q,
            qd: 0.0,
            qdd: 0.0,
        }
    }

    fn check(&self, what: &'static str) -> Result<(), PolyError> {
        for value in [self.q, self.qd, self.qdd] {
            if !value.is_finite() {
                return Err(PolyError::NonFinite { what, value });
            }
        }
        Ok(())
    }
}

/// Writes the linear boundary-condition system `A x = b` of `J` joint polynomials.
///
/// `a` must be `6 J x 8 J`, `b` of length `6 J`. Rows `6 j .. 6 j + 6` belong to joint `j` in
/// the order `[q(0), qd(0), qdd(0), q(T), qd(T), qdd(T)]`; all other entries of `a` are set to
/// zero. In the TO the equalities are `c(x) = A x - b` with Jacobian `A`. A zero-velocity,
/// zero-acceleration start is `BoundaryState::at_rest(q0)`; a moving start passes the measured
/// `qd`, `qdd`.
///
/// # Errors
/// [`PolyError::Dimension`] for wrongly sized `a`/`b`, [`PolyError::NonFinite`] for non-finite
/// boundary values.
pub fn boundary_system<const J: usize>(
    basis: &PolyBasis,
    start: &[BoundaryState; J],
    end: &[BoundaryState; J],
    a: &mut DMatrix<f64>,
    b: &mut DVector<f64>,
) -> Result<(), PolyError> {
    let rows = N_BOUNDARY_PER_JOINT * J;
    let cols = n_vars(J);
    if a.nrows() != rows {
        return Err(PolyError::Dimension {
            what: "a (rows)",
            expected: rows,
            got: a.nrows(),
        });
    }
    if a.ncols() != cols {
        return Err(PolyError::Dimension {
            what: "a (columns)",
            expected: cols,
            got: a.ncols(),
        });
    }
    if b.len() != rows {
        return Err(PolyError::Dimension {
            what: "b",
            expected: rows,
            got: b.len(),
        });
    }
    let r0 = basis.boundary_rows(0.0)?;
    let r1 = basis.boundary_rows(basis.duration())?;
    a.fill(0.0);
    for j in 0..J {
        start[j].check("start")?;
        end[j].check("end")?;
        let targets = [
            start[j].q,
            start[j].qd,
            start[j].qdd,
            end[j].q,
            end[j].qd,
            end[j].qdd,
        ];
        for (i, target) in targets.into_iter().enumerate() {
            let row = N_BOUNDARY_PER_JOINT * j + i;
            let coeffs = if i < 3 { &r0[i] } else { &r1[i - 3] };
            for (k, c) in coeffs.iter().enumerate() {
                a[(row, coeff_index(j, k))] = *c;
            }
            b[row] = target;
        }
    }
    Ok(())
}

/// How [`fit_boundary`] uses the two coefficients left free by the 6 boundary conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitKind {
    /// The quintic minimum-jerk polynomial (`s^6`, `s^7` coefficients zero). It minimises
    /// `integral_0^T qddd^2 dt` among **all** functions meeting the 6 conditions, hence also
    /// within the 7th-order family. Default SQP initial guess.
    #[default]
    MinJerk,
    /// The 7th-order polynomial with additionally zero jerk at both ends (8 conditions,
    /// unique; the minimum-snap polynomial for these conditions).
    ZeroEndJerk,
}

/// Normalised-time coefficients (`[c_0 .. c_7]` of `s^k`, rad) of the polynomial meeting
/// `q, qd, qdd` at `t = 0` (`start`) and `t = T` (`end`), see [`FitKind`].
///
/// # Errors
/// [`PolyError::NonFinite`] for non-finite boundary values.
pub fn fit_boundary(
    basis: &PolyBasis,
    start: BoundaryState,
    end: BoundaryState,
    kind: FitKind,
) -> Result<[f64; N_COEFF], PolyError> {
    start.check("start")?;
    end.check("end")?;
    let t = basis.duration();
    let mut c = [0.0; N_COEFF];
    // Start: q(0) = c0, q_s(0) = c1, q_ss(0) = 2 c2 (q_s = T qd, q_ss = T^2 qdd).
    c[0] = start.q;
    c[1] = t * start.qd;
    c[2] = 0.5 * t * t * start.qdd;
    // End residuals after the start part, in normalised units.
    let r0 = end.q - (c[0] + c[1] + c[2]);
    let r1 = t * end.qd - (c[1] + 2.0 * c[2]);
    let r2 = t * t * end.qdd - 2.0 * c[2];
    match kind {
        FitKind::MinJerk => {
            // Inverse of [[1,1,1],[3,4,5],[6,12,20]] (rows: q, q_s, q_ss at s = 1).
            c[3] = 10.0 * r0 - 4.0 * r1 + 0.5 * r2;
            c[4] = -15.0 * r0 + 7.0 * r1 - r2;
            c[5] = 6.0 * r0 - 3.0 * r1 + 0.5 * r2;
        }
        FitKind::ZeroEndJerk => {
            // c3 = 0 (zero start jerk); inverse of
            // [[1,1,1,1],[4,5,6,7],[12,20,30,42],[24,60,120,210]] applied to [r0, r1, r2, 0].
            c[4] = 35.0 * r0 - 15.0 * r1 + 2.5 * r2;
            c[5] = -84.0 * r0 + 39.0 * r1 - 7.0 * r2;
            c[6] = 70.0 * r0 - 34.0 * r1 + 6.5 * r2;
            c[7] = -20.0 * r0 + 10.0 * r1 - 2.0 * r2;
        }
    }
    Ok(c)
}

/// `J` joint polynomials over one horizon (normalised-time coefficients, see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSplines<const J: usize> {
    basis: PolyBasis,
    coeffs: [[f64; N_COEFF]; J],
}

impl<const J: usize> JointSplines<J> {
    /// Number of stacked coefficients (`8 J`).
    pub const N_VARS: usize = n_vars(J);

    /// From per-joint coefficient arrays.
    ///
    /// # Errors
    /// [`PolyError::NonFinite`] for a non-finite coefficient.
    pub fn new(basis: PolyBasis, coeffs: [[f64; N_COEFF]; J]) -> Result<Self, PolyError> {
        check_finite(coeffs.iter().flatten(), "coeffs")?;
        Ok(Self { basis, coeffs })
    }

    /// From the stacked decision vector `x` (length `8 J`, joint-major).
    ///
    /// # Errors
    /// [`PolyError::Dimension`] / [`PolyError::NonFinite`].
    pub fn from_flat(basis: PolyBasis, x: &[f64]) -> Result<Self, PolyError> {
        let mut out = Self {
            basis,
            coeffs: [[0.0; N_COEFF]; J],
        };
        out.set_from_flat(x)?;
        Ok(out)
    }

    /// Overwrites the coefficients from the stacked vector `x` (length `8 J`); no allocation.
    /// On error `self` is unchanged.
    ///
    /// # Errors
    /// [`PolyError::Dimension`] / [`PolyError::NonFinite`].
    pub fn set_from_flat(&mut self, x: &[f64]) -> Result<(), PolyError> {
        if x.len() != Self::N_VARS {
            return Err(PolyError::Dimension {
                what: "x",
                expected: Self::N_VARS,
                got: x.len(),
            });
        }
        check_finite(x.iter(), "x")?;
        for (j, block) in self.coeffs.iter_mut().enumerate() {
            block.copy_from_slice(&x[joint_block(j)]);
        }
        Ok(())
    }

    /// Writes the stacked coefficient vector into `out` (length `8 J`).
    ///
    /// # Errors
    /// [`PolyError::Dimension`] if `out` has the wrong length.
    pub fn write_flat(&self, out: &mut [f64]) -> Result<(), PolyError> {
        if out.len() != Self::N_VARS {
            return Err(PolyError::Dimension {
                what: "out",
                expected: Self::N_VARS,
                got: out.len(),
            });
        }
        for (j, block) in self.coeffs.iter().enumerate() {
            out[joint_block(j)].copy_from_slice(block);
        }
        Ok(())
    }

    /// Per-joint coefficients (`coeffs[j][k]` multiplies `s^k`).
    #[must_use]
    pub fn coeffs(&self) -> &[[f64; N_COEFF]; J] {
        &self.coeffs
    }

    /// The time scale.
    #[must_use]
    pub fn basis(&self) -> &PolyBasis {
        &self.basis
    }

    /// Fits each joint with [`fit_boundary`]: an initial guess for the SQP.
    ///
    /// # Errors
    /// [`PolyError::NonFinite`] for non-finite boundary values.
    pub fn fit(
        basis: PolyBasis,
        start: &[BoundaryState; J],
        end: &[BoundaryState; J],
        kind: FitKind,
    ) -> Result<Self, PolyError> {
        let mut coeffs = [[0.0; N_COEFF]; J];
        for j in 0..J {
            coeffs[j] = fit_boundary(&basis, start[j], end[j], kind)?;
        }
        Ok(Self { basis, coeffs })
    }

    /// Joint positions (rad), velocities (rad/s) and accelerations (rad/s^2) at `t` (s),
    /// written into the caller's buffers; no allocation. Extrapolates outside `[0, T]`.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite (buffers untouched).
    pub fn eval(
        &self,
        t: f64,
        q: &mut [f64; J],
        qd: &mut [f64; J],
        qdd: &mut [f64; J],
    ) -> Result<(), PolyError> {
        let [b0, b1, b2] = self.basis.boundary_rows(t)?;
        for j in 0..J {
            q[j] = dot(&self.coeffs[j], &b0);
            qd[j] = dot(&self.coeffs[j], &b1);
            qdd[j] = dot(&self.coeffs[j], &b2);
        }
        Ok(())
    }

    /// Like [`Self::eval`] with `t` clamped to `[0, T]` (the polynomial's boundary values are
    /// returned beyond the horizon; with TO end conditions these are at rest).
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn eval_clamped(
        &self,
        t: f64,
        q: &mut [f64; J],
        qd: &mut [f64; J],
        qdd: &mut [f64; J],
    ) -> Result<(), PolyError> {
        if !t.is_finite() {
            return Err(PolyError::NonFiniteTime(t));
        }
        self.eval(t.clamp(0.0, self.basis.duration()), q, qd, qdd)
    }

    /// Joint jerks (rad/s^3) at `t`.
    ///
    /// # Errors
    /// [`PolyError::NonFiniteTime`] if `t` is not finite.
    pub fn eval_jerk(&self, t: f64, qddd: &mut [f64; J]) -> Result<(), PolyError> {
        let b3 = self.basis.basis_d3(t)?;
        for (out, c) in qddd.iter_mut().zip(&self.coeffs) {
            *out = dot(c, &b3);
        }
        Ok(())
    }
}

/// `aᵀ b` of two coefficient (or basis-row) vectors.
#[must_use]
pub fn dot(a: &[f64; N_COEFF], b: &[f64; N_COEFF]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn check_finite<'a>(
    values: impl Iterator<Item = &'a f64>,
    what: &'static str,
) -> Result<(), PolyError> {
    for &value in values {
        if !value.is_finite() {
            return Err(PolyError::NonFinite { what, value });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_coeffs<const J: usize>(rng: &mut ChaCha8Rng) -> [[f64; N_COEFF]; J] {
        let mut c = [[0.0; N_COEFF]; J];
        for row in &mut c {
            for v in row.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
        }
        c
    }

    #[test]
    fn basis_derivatives_match_central_differences() {
        let basis = PolyBasis::new(1.7).unwrap();
        let eps = 1e-5;
        for &t in &[0.0, 0.13, 0.9, 1.7, 2.3] {
            for order in 0..3 {
                let lo = basis.basis_derivative(t - eps, order).unwrap();
                let hi = basis.basis_derivative(t + eps, order).unwrap();
                let d = basis.basis_derivative(t, order + 1).unwrap();
                for k in 0..N_COEFF {
                    let fd = (hi[k] - lo[k]) / (2.0 * eps);
                    let tol = 1e-6 * (1.0 + d[k].abs());
                    assert!(
                        (fd - d[k]).abs() < tol,
                        "order {order} k {k} t {t}: fd {fd} vs {}",
                        d[k]
                    );
                }
            }
        }
    }

    #[test]
    fn basis_is_normalised_time_monomials() {
        let basis = PolyBasis::new(2.0).unwrap();
        let b = basis.basis(1.0).unwrap();
        for (k, v) in b.iter().enumerate() {
            assert!((v - 0.5f64.powi(k as i32)).abs() < 1e-15);
        }
        // d/dt s^7 = 7 s^6 / T at s = 1.
        assert!((basis.basis_d1(2.0).unwrap()[7] - 3.5).abs() < 1e-14);
        // Named derivative functions agree with the generic one.
        assert_eq!(
            basis.basis_d3(0.3).unwrap(),
            basis.basis_derivative(0.3, 3).unwrap()
        );
        assert_eq!(basis.basis_derivative(0.3, 8).unwrap(), [0.0; N_COEFF]);
    }

    #[test]
    fn spline_eval_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let basis = PolyBasis::new(0.9).unwrap();
        let s = JointSplines::<5>::new(basis, random_coeffs(&mut rng)).unwrap();
        let eps = 1e-5;
        let (mut q, mut qd, mut qdd) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        let (mut ql, mut qdl, mut qddl) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        let (mut qh, mut qdh, mut qddh) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        let mut jerk = [0.0; 5];
        for &t in &[0.05, 0.4, 0.85] {
            s.eval(t, &mut q, &mut qd, &mut qdd).unwrap();
            s.eval(t - eps, &mut ql, &mut qdl, &mut qddl).unwrap();
            s.eval(t + eps, &mut qh, &mut qdh, &mut qddh).unwrap();
            s.eval_jerk(t, &mut jerk).unwrap();
            for j in 0..5 {
                let fd_v = (qh[j] - ql[j]) / (2.0 * eps);
                let fd_a = (qdh[j] - qdl[j]) / (2.0 * eps);
                let fd_j = (qddh[j] - qddl[j]) / (2.0 * eps);
                assert!((fd_v - qd[j]).abs() < 1e-6 * (1.0 + qd[j].abs()));
                assert!((fd_a - qdd[j]).abs() < 1e-6 * (1.0 + qdd[j].abs()));
                assert!((fd_j - jerk[j]).abs() < 1e-5 * (1.0 + jerk[j].abs()));
            }
        }
    }

    #[test]
    fn flat_layout_round_trips_and_matches_coeff_index() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let basis = PolyBasis::new(0.9).unwrap();
        let c = random_coeffs::<5>(&mut rng);
        let s = JointSplines::new(basis, c).unwrap();
        let mut x = [0.0; 40];
        s.write_flat(&mut x).unwrap();
        for (j, row) in c.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert_eq!(x[coeff_index(j, k)], *v);
            }
        }
        let back = JointSplines::<5>::from_flat(basis, &x).unwrap();
        assert_eq!(back, s);
        assert!(matches!(
            JointSplines::<5>::from_flat(basis, &x[..39]),
            Err(PolyError::Dimension {
                what: "x",
                expected: 40,
                got: 39
            })
        ));
        let mut bad = x;
        bad[17] = f64::NAN;
        assert!(matches!(
            JointSplines::<5>::from_flat(basis, &bad),
            Err(PolyError::NonFinite { what: "x", .. })
        ));
    }

    #[test]
    fn accumulate_row_is_the_jacobian_of_q() {
        // d q_2(t) / dx must equal Omega(t) in joint 2's block.
        let basis = PolyBasis::new(0.9).unwrap();
        let omega = basis.basis(0.37).unwrap();
        let mut row = [0.0; 40];
        accumulate_row(&mut row, 2, &omega, 1.0).unwrap();
        let mut x = [0.0; 40];
        for (i, v) in x.iter_mut().enumerate() {
            *v = (i as f64 * 0.37).sin();
        }
        let s = JointSplines::<5>::from_flat(basis, &x).unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        s.eval(0.37, &mut q, &mut qd, &mut qdd).unwrap();
        let lin: f64 = row.iter().zip(&x).map(|(a, b)| a * b).sum();
        assert!((lin - q[2]).abs() < 1e-14);
        assert!(accumulate_row(&mut row[..39], 4, &omega, 1.0).is_err());
    }

    #[test]
    fn fits_meet_boundary_conditions() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for &duration in &[0.9, 1.6, 2.0] {
            let basis = PolyBasis::new(duration).unwrap();
            let mut start = [BoundaryState::default(); 5];
            let mut end = [BoundaryState::default(); 5];
            for j in 0..5 {
                start[j] = BoundaryState {
                    q: rng.random_range(-1.5..1.5),
                    qd: rng.random_range(-2.0..2.0),
                    qdd: rng.random_range(-5.0..5.0),
                };
                end[j] = BoundaryState::at_rest(rng.random_range(-1.5..1.5));
            }
            for kind in [FitKind::MinJerk, FitKind::ZeroEndJerk] {
                let s = JointSplines::fit(basis, &start, &end, kind).unwrap();
                let (mut q, mut qd, mut qdd) = ([0.0; 5], [0.0; 5], [0.0; 5]);
                let mut jerk = [0.0; 5];
                s.eval(0.0, &mut q, &mut qd, &mut qdd).unwrap();
                for j in 0..5 {
                    assert!((q[j] - start[j].q).abs() < 1e-9);
                    assert!((qd[j] - start[j].qd).abs() < 1e-9);
                    assert!((qdd[j] - start[j].qdd).abs() < 1e-9);
                }
                s.eval(duration, &mut q, &mut qd, &mut qdd).unwrap();
                for j in 0..5 {
                    assert!((q[j] - end[j].q).abs() < 1e-9, "{kind:?} q end");
                    assert!(qd[j].abs() < 1e-9, "{kind:?} qd end");
                    assert!(qdd[j].abs() < 1e-9, "{kind:?} qdd end");
                }
                if kind == FitKind::ZeroEndJerk {
                    for t in [0.0, duration] {
                        s.eval_jerk(t, &mut jerk).unwrap();
                        for v in jerk {
                            assert!(v.abs() < 1e-8, "jerk {v} at {t}");
                        }
                    }
                } else {
                    for c in s.coeffs() {
                        assert_eq!(c[6], 0.0);
                        assert_eq!(c[7], 0.0);
                    }
                }
                // Boundary system residual A x - b vanishes.
                let mut a = DMatrix::zeros(30, 40);
                let mut b = DVector::zeros(30);
                boundary_system(&basis, &start, &end, &mut a, &mut b).unwrap();
                let mut x = DVector::zeros(40);
                s.write_flat(x.as_mut_slice()).unwrap();
                let res = &a * &x - &b;
                assert!(res.amax() < 1e-9, "boundary residual {}", res.amax());
            }
        }
    }

    /// Integral of jerk^2 over [0, T] by composite Simpson (exact for the degree-8 integrand
    /// of a quintic-or-septic jerk squared up to rounding with enough panels).
    fn jerk_energy(c: &[f64; N_COEFF], basis: &PolyBasis) -> f64 {
        let n = 400;
        let h = basis.duration() / n as f64;
        let f = |t: f64| {
            let b = basis.basis_d3(t).unwrap();
            dot(c, &b).powi(2)
        };
        let mut acc = f(0.0) + f(basis.duration());
        for i in 1..n {
            acc += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        acc * h / 3.0
    }

    #[test]
    fn min_jerk_fit_minimises_jerk_energy_in_the_septic_family() {
        let basis = PolyBasis::new(0.9).unwrap();
        let start = BoundaryState {
            q: 0.2,
            qd: 0.5,
            qdd: -1.0,
        };
        let end = BoundaryState::at_rest(-0.4);
        let c = fit_boundary(&basis, start, end, FitKind::MinJerk).unwrap();
        let e0 = jerk_energy(&c, &basis);
        // Null space of the 6 boundary conditions: s^3 (1 - s)^3 (alpha + beta s).
        let null = |alpha: f64, beta: f64| {
            // s^3 (1 - 3s + 3s^2 - s^3) (alpha + beta s)
            let base = [0.0, 0.0, 0.0, 1.0, -3.0, 3.0, -1.0, 0.0];
            let mut out = [0.0; N_COEFF];
            for k in 0..7 {
                out[k] += alpha * base[k];
                out[k + 1] += beta * base[k];
            }
            out
        };
        let zs = fit_boundary(&basis, start, end, FitKind::ZeroEndJerk).unwrap();
        assert!(jerk_energy(&zs, &basis) > e0);
        for (alpha, beta) in [
            (0.1, 0.0),
            (-0.1, 0.0),
            (0.0, 0.1),
            (0.0, -0.1),
            (0.05, -0.07),
        ] {
            let d = null(alpha, beta);
            let mut p = c;
            for k in 0..N_COEFF {
                p[k] += d[k];
            }
            assert!(
                jerk_energy(&p, &basis) > e0,
                "perturbation ({alpha},{beta})"
            );
        }
    }

    #[test]
    fn invalid_inputs_are_rejected() {
        assert_eq!(PolyBasis::new(0.0), Err(PolyError::InvalidDuration(0.0)));
        assert!(PolyBasis::new(f64::NAN).is_err());
        assert!(PolyBasis::new(f64::INFINITY).is_err());
        let basis = PolyBasis::new(1.0).unwrap();
        assert!(matches!(
            basis.basis(f64::NAN),
            Err(PolyError::NonFiniteTime(_))
        ));
        let bad = BoundaryState {
            q: 0.0,
            qd: f64::NAN,
            qdd: 0.0,
        };
        assert!(matches!(
            fit_boundary(&basis, bad, BoundaryState::default(), FitKind::MinJerk),
            Err(PolyError::NonFinite { what: "start", .. })
        ));
        let mut a = DMatrix::zeros(6, 7);
        let mut b = DVector::zeros(6);
        let s = [BoundaryState::default()];
        assert!(matches!(
            boundary_system(&basis, &s, &s, &mut a, &mut b),
            Err(PolyError::Dimension {
                what: "a (columns)",
                expected: 8,
                got: 7
            })
        ));
    }
}
