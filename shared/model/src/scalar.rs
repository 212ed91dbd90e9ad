//! The scalar the kinematic and dynamic algorithms compute in: `f64`, or a forward-mode dual
//! number [`Dual`] that carries `N` directional derivatives along with the value.
//!
//! The algorithms that the planner differentiates — [`crate::forward_kinematics`] and its
//! velocity and acceleration passes, [`crate::rnea`], [`crate::center_of_mass`],
//! [`crate::zmp`], [`crate::contact_points`], [`crate::contact_jacobian`] — are generic over
//! [`Real`]; evaluated on `Dual<N>` inputs seeded with `N` directions they return the exact
//! (to rounding) directional derivatives of every output, with no step size to choose.
//! The [`crate::Model`] itself (lengths, masses, inertias) stays `f64`.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use nalgebra::{ClosedAddAssign, ClosedDivAssign, ClosedMulAssign, ClosedSubAssign};
use num_traits::{One, Zero};

/// A real scalar of the algorithms: `f64` or [`Dual`].
pub trait Real:
    nalgebra::Scalar
    + Copy
    + Debug
    + PartialEq
    + Zero
    + One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + ClosedDivAssign
    + Neg<Output = Self>
{
    /// A constant (no derivative).
    fn from_f64(x: f64) -> Self;
    /// The value (the real part of a dual number).
    fn re(self) -> f64;
    /// `(sin, cos)`.
    fn sin_cos(self) -> (Self, Self);
    /// `self · s` for a constant `s` (cheaper than a full product for a dual number).
    fn scale(self, s: f64) -> Self;
}

impl Real for f64 {
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn re(self) -> f64 {
        self
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline]
    fn scale(self, s: f64) -> Self {
        self * s
    }
}

/// A forward-mode dual number: a value and its derivatives along `N` directions,
/// `x = re + Σₖ eps[k] εₖ` with `εₖ εₗ = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives along each direction.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant (all derivatives zero).
    #[inline]
    pub const fn constant(re: f64) -> Self {
        Dual { re, eps: [0.0; N] }
    }

    /// The `k`-th input variable: value `re`, derivative 1 along direction `k`.
    #[inline]
    pub fn variable(re: f64, k: usize) -> Self {
        let mut eps = [0.0; N];
        eps[k] = 1.0;
        Dual { re, eps }
    }

    #[inline]
    fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in &mut eps {
            *e *= df;
        }
        Dual { re: f, eps }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.re += o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps) {
            *a += b;
        }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        self.re -= o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps) {
            *a -= b;
        }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut eps = [0.0; N];
        for ((e, a), b) in eps.iter_mut().zip(self.eps).zip(o.eps) {
            *e = a * o.re + self.re * b;
        }
        Dual {
            re: self.re * o.re,
            eps,
        }
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let re = self.re / o.re;
        let mut eps = [0.0; N];
        for ((e, a), b) in eps.iter_mut().zip(self.eps).zip(o.eps) {
            *e = (a - re * b) * inv;
        }
        Dual { re, eps }
    }
}

impl<const N: usize> DivAssign for Dual<N> {
    #[inline]
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.re, -1.0)
    }
}

impl<const N: usize> Zero for Dual<N> {
    #[inline]
    fn zero() -> Self {
        Self::constant(0.0)
    }
    #[inline]
    fn is_zero(&self) -> bool {
        self.re == 0.0 && self.eps.iter().all(|e| *e == 0.0)
    }
}

impl<const N: usize> One for Dual<N> {
    #[inline]
    fn one() -> Self {
        Self::constant(1.0)
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline]
    fn from_f64(x: f64) -> Self {
        Self::constant(x)
    }
    #[inline]
    fn re(self) -> f64 {
        self.re
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn scale(self, s: f64) -> Self {
        self.chain(self.re * s, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_quotient_and_sine_rules() {
        let x = Dual::<2>::variable(0.7, 0);
        let y = Dual::<2>::variable(-1.3, 1);
        let f = (x * y + x.sin_cos().0) / y;
        // f = x + sin(x)/y: df/dx = 1 + cos(x)/y, df/dy = -sin(x)/y²
        let (s, c) = 0.7f64.sin_cos();
        assert!((f.re - (0.7 + s / -1.3)).abs() < 1e-15);
        assert!((f.eps[0] - (1.0 + c / -1.3)).abs() < 1e-15);
        assert!((f.eps[1] - (-s / (1.3 * 1.3))).abs() < 1e-15);
        assert_eq!((-x).eps, [-1.0, 0.0]);
        assert_eq!(x.scale(3.0).eps, [3.0, 0.0]);
    }
}
