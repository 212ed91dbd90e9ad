//! Planar spatial algebra in the sagittal plane.
//!
//! Everything lives in the x–z plane; rotations are about +y, and a positive angle tilts +z
//! toward +x. With that convention the cross product of the out-of-plane unit vector with an
//! in-plane vector is `ŷ × (x, z) = (z, −x)`.
//!
//! Spatial vectors have three components ordered (angular, x, z):
//! - [`Motion`] `(ω, vₓ, v_z)`: angular velocity about +y and the linear velocity of the body
//!   point that coincides with the frame origin (Featherstone's spatial velocity);
//! - [`Force`] `(n, fₓ, f_z)`: moment about +y at the frame origin and the force.
//!
//! The dynamics algorithms of this crate express every spatial quantity in the world frame at the
//! world origin (Featherstone's "absolute coordinates"), so no frame transforms are needed in the
//! recursions; the body-to-world placement [`Se2`] is only used to place joints and points.
//!
//! Every type is generic over the scalar ([`Real`]: `f64`, the default, or a dual number).

use crate::scalar::Real;
use nalgebra::{Matrix3, Vector2};

/// `ŷ × r` for an in-plane vector `r = (x, z)`: `(z, −x)`.
#[inline]
pub fn y_cross<T: Real>(r: Vector2<T>) -> Vector2<T> {
    Vector2::new(r.y, -r.x)
}

/// The in-plane dot product.
#[inline]
pub(crate) fn dot2<T: Real>(a: Vector2<T>, b: Vector2<T>) -> T {
    a.x * b.x + a.y * b.y
}

/// A vector of constants.
#[inline]
pub(crate) fn cast2<T: Real>(v: Vector2<f64>) -> Vector2<T> {
    Vector2::new(T::from_f64(v.x), T::from_f64(v.y))
}

/// `v · s` for a constant `s`.
#[inline]
pub(crate) fn scale2<T: Real>(v: Vector2<T>, s: f64) -> Vector2<T> {
    Vector2::new(v.x.scale(s), v.y.scale(s))
}

/// A spatial motion vector (twist or spatial acceleration): `(ω, vₓ, v_z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion<T: Real = f64> {
    /// Angular component about +y (rad/s or rad/s²).
    pub w: T,
    /// Linear component of the point at the frame origin (m/s or m/s²).
    pub v: Vector2<T>,
}

impl Motion<f64> {
    /// The zero motion.
    pub const ZERO: Motion = Motion {
        w: 0.0,
        v: Vector2::new(0.0, 0.0),
    };
}

impl<T: Real> Motion<T> {
    /// The zero motion (any scalar).
    #[inline]
    pub fn zero() -> Self {
        Motion {
            w: T::zero(),
            v: Vector2::new(T::zero(), T::zero()),
        }
    }

    /// Builds a motion from its angular and linear (x, z) parts.
    #[inline]
    pub fn new(w: T, vx: T, vz: T) -> Self {
        Motion {
            w,
            v: Vector2::new(vx, vz),
        }
    }

    /// Linear velocity of the body point at world position `p`: `v + ω ŷ × p`.
    #[inline]
    pub fn linear_at(&self, p: Vector2<T>) -> Vector2<T> {
        self.v + y_cross(p) * self.w
    }

    /// Spatial cross product for motions, `self × m` (Featherstone's `crm(self) m`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion::new(
            T::zero(),
            self.w * m.v.y - m.w * self.v.y,
            -self.w * m.v.x + m.w * self.v.x,
        )
    }

    /// Spatial cross product for forces, `self ×* f` (Featherstone's `crf(self) f`).
    #[inline]
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        Force::new(
            self.v.y * f.f.x - self.v.x * f.f.y,
            self.w * f.f.y,
            -self.w * f.f.x,
        )
    }

    /// The power pairing `self · f = ω n + v · f`.
    #[inline]
    pub fn dot(&self, f: &Force<T>) -> T {
        self.w * f.n + dot2(self.v, f.f)
    }

    /// `self · scale`.
    #[inline]
    pub fn scale(&self, s: T) -> Motion<T> {
        Motion {
            w: self.w * s,
            v: self.v * s,
        }
    }
}

impl<T: Real> core::ops::Add for Motion<T> {
    type Output = Motion<T>;
    #[inline]
    fn add(self, o: Motion<T>) -> Motion<T> {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
}

impl<T: Real> core::ops::AddAssign for Motion<T> {
    #[inline]
    fn add_assign(&mut self, o: Motion<T>) {
        self.w += o.w;
        self.v += o.v;
    }
}

/// A spatial force (wrench) at the frame origin: `(n, fₓ, f_z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force<T: Real = f64> {
    /// Moment about +y at the frame origin (N m).
    pub n: T,
    /// Force (N).
    pub f: Vector2<T>,
}

impl Force<f64> {
    /// The zero force.
    pub const ZERO: Force = Force {
        n: 0.0,
        f: Vector2::new(0.0, 0.0),
    };
}

impl<T: Real> Force<T> {
    /// The zero force (any scalar).
    #[inline]
    pub fn zero() -> Self {
        Force {
            n: T::zero(),
            f: Vector2::new(T::zero(), T::zero()),
        }
    }

    /// Builds a force from its moment and linear (x, z) parts.
    #[inline]
    pub fn new(n: T, fx: T, fz: T) -> Self {
        Force {
            n,
            f: Vector2::new(fx, fz),
        }
    }

    /// The spatial force at the origin of a pure force `f` applied at world point `p`:
    /// moment `(p × f)_y = p_z f_x − p_x f_z`.
    #[inline]
    pub fn at_point(f: Vector2<T>, p: Vector2<T>) -> Self {
        Force {
            n: p.y * f.x - p.x * f.y,
            f,
        }
    }
}

impl<T: Real> core::ops::Add for Force<T> {
    type Output = Force<T>;
    #[inline]
    fn add(self, o: Force<T>) -> Force<T> {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
}

impl<T: Real> core::ops::AddAssign for Force<T> {
    #[inline]
    fn add_assign(&mut self, o: Force<T>) {
        self.n += o.n;
        self.f += o.f;
    }
}

impl<T: Real> core::ops::SubAssign for Force<T> {
    #[inline]
    fn sub_assign(&mut self, o: Force<T>) {
        self.n -= o.n;
        self.f -= o.f;
    }
}

/// A planar spatial inertia as a symmetric 3 × 3 matrix acting on [`Motion`] to give the
/// momentum [`Force`] (same component order).
///
/// For a body of mass `m`, COM `c` and rotational inertia `I_c` about its COM, expressed at the
/// world origin:
/// `[[I_c + m|c|², m c_z, −m c_x], [m c_z, m, 0], [−m c_x, 0, m]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia<T: Real = f64>(pub Matrix3<T>);

impl<T: Real> Default for Inertia<T> {
    fn default() -> Self {
        Inertia(Matrix3::zeros())
    }
}

impl<T: Real> Inertia<T> {
    /// The zero inertia (a massless body).
    pub fn zero() -> Self {
        Self::default()
    }

    /// Inertia of a body with mass `m` (kg), COM `c` (m, in the expressing frame) and
    /// rotational inertia `i_c` about its COM (kg m²).
    pub fn from_mass_com(m: f64, c: Vector2<T>, i_c: f64) -> Self {
        let (mx, mz) = (c.x.scale(m), c.y.scale(m));
        let z = T::zero();
        let mass = T::from_f64(m);
        Inertia(Matrix3::new(
            T::from_f64(i_c) + (c.x * c.x + c.y * c.y).scale(m),
            mz,
            -mx,
            mz,
            mass,
            z,
            -mx,
            z,
            mass,
        ))
    }

    /// `I m`: the momentum (or the inertial force) of motion `m`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion<T>) -> Force<T> {
        let a = &self.0;
        let row = |r: usize| a[(r, 0)] * m.w + a[(r, 1)] * m.v.x + a[(r, 2)] * m.v.y;
        Force::new(row(0), row(1), row(2))
    }

    /// Mass (kg).
    #[inline]
    pub fn mass(&self) -> T {
        self.0[(1, 1)]
    }

    /// First mass moment `m c` (kg m).
    #[inline]
    pub fn mass_moment(&self) -> Vector2<T> {
        Vector2::new(-self.0[(2, 0)], self.0[(1, 0)])
    }
}

impl<T: Real> core::ops::AddAssign for Inertia<T> {
    #[inline]
    fn add_assign(&mut self, o: Inertia<T>) {
        self.0 += o.0;
    }
}

/// A rigid placement in the plane: a rotation about +y by `angle` and a translation.
///
/// Maps a point from the child frame to the parent frame: `p_parent = R(angle) p_child +
/// translation`, with `R(θ) (x, z) = (x cos θ + z sin θ, −x sin θ + z cos θ)` (so the child's
/// +z axis points along `(sin θ, cos θ)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se2<T: Real = f64> {
    /// Rotation angle about +y (rad).
    pub angle: T,
    /// Cosine of `angle` (cached).
    pub cos: T,
    /// Sine of `angle` (cached).
    pub sin: T,
    /// Translation (m).
    pub translation: Vector2<T>,
}

impl Default for Se2 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Se2<f64> {
    /// The identity placement.
    pub const IDENTITY: Se2 = Se2 {
        angle: 0.0,
        cos: 1.0,
        sin: 0.0,
        translation: Vector2::new(0.0, 0.0),
    };
}

impl<T: Real> Se2<T> {
    /// The identity placement (any scalar).
    #[inline]
    pub fn identity() -> Self {
        Se2 {
            angle: T::zero(),
            cos: T::one(),
            sin: T::zero(),
            translation: Vector2::new(T::zero(), T::zero()),
        }
    }

    /// A constant placement of this scalar from an `f64` one.
    #[inline]
    pub fn cast_from(p: &Se2<f64>) -> Self {
        Se2 {
            angle: T::from_f64(p.angle),
            cos: T::from_f64(p.cos),
            sin: T::from_f64(p.sin),
            translation: cast2(p.translation),
        }
    }

    /// A placement from its angle (rad) and translation (m).
    pub fn new(angle: T, translation: Vector2<T>) -> Self {
        let (sin, cos) = angle.sin_cos();
        Se2 {
            angle,
            cos,
            sin,
            translation,
        }
    }

    /// Rotates an in-plane vector from the child to the parent orientation.
    #[inline]
    pub fn rotate(&self, r: Vector2<T>) -> Vector2<T> {
        Vector2::new(
            self.cos * r.x + self.sin * r.y,
            -self.sin * r.x + self.cos * r.y,
        )
    }

    /// Rotates a constant in-plane vector.
    #[inline]
    pub fn rotate_f64(&self, r: Vector2<f64>) -> Vector2<T> {
        Vector2::new(
            self.cos.scale(r.x) + self.sin.scale(r.y),
            -self.sin.scale(r.x) + self.cos.scale(r.y),
        )
    }

    /// Maps a point from the child to the parent frame.
    #[inline]
    pub fn act(&self, p: Vector2<T>) -> Vector2<T> {
        self.rotate(p) + self.translation
    }

    /// Maps a constant point from the child to the parent frame.
    #[inline]
    pub fn act_f64(&self, p: Vector2<f64>) -> Vector2<T> {
        self.rotate_f64(p) + self.translation
    }

    /// A pure translation (angle 0, no sine or cosine to evaluate).
    #[inline]
    pub fn from_translation(translation: Vector2<T>) -> Self {
        Se2 {
            translation,
            ..Se2::identity()
        }
    }

    /// Composition `self * other` (apply `other` first, then `self`).
    ///
    /// When `other` does not rotate (its angle exactly zero, as every fixed URDF placement of
    /// the planar model and every prismatic joint), the sum's sine and cosine are `self`'s, so
    /// none is evaluated: the same placement as [`Se2::new`] of the summed angle, up to the
    /// sign of a zero.
    #[inline]
    pub fn compose(&self, other: &Se2<T>) -> Se2<T> {
        let translation = self.act(other.translation);
        if other.angle.is_zero() {
            return Se2 {
                angle: self.angle + other.angle,
                cos: self.cos,
                sin: self.sin,
                translation,
            };
        }
        Se2::new(self.angle + other.angle, translation)
    }

    /// `self` followed by a rotation by `angle` about the origin of its child frame: the
    /// composition with `Se2::new(angle, 0)` without evaluating that factor's sine and cosine
    /// (one `sin_cos` instead of two; the same placement up to the sign of a zero).
    #[inline]
    pub fn then_rotate(&self, angle: T) -> Se2<T> {
        Se2::new(self.angle + angle, self.translation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn z_axis_tilts_toward_x_for_positive_angle() {
        let p = Se2::new(0.3, Vector2::zeros());
        let z = p.rotate(Vector2::new(0.0, 1.0));
        assert!((z.x - 0.3f64.sin()).abs() < 1e-15 && (z.y - 0.3f64.cos()).abs() < 1e-15);
    }

    #[test]
    fn inertia_momentum_matches_point_mass() {
        let c = Vector2::new(0.3, -0.7);
        let inertia = Inertia::from_mass_com(2.0, c, 0.1);
        let v = Motion::new(1.5, 0.2, -0.4);
        let h = inertia.mul_motion(&v);
        let vc = v.linear_at(c);
        // linear momentum m v_c; angular momentum I_c ω + (c × m v_c)_y
        assert!((h.f - 2.0 * vc).norm() < 1e-14);
        let l = 0.1 * 1.5 + (c.y * 2.0 * vc.x - c.x * 2.0 * vc.y);
        assert!((h.n - l).abs() < 1e-14);
        assert!((inertia.mass_moment() - 2.0 * c).norm() < 1e-15);
    }

    #[test]
    fn cross_products_are_dual() {
        // (v × m) · f = −m · (v ×* f)
        let v = Motion::new(0.7, -1.1, 0.4);
        let m = Motion::new(-0.3, 0.5, 2.0);
        let f = Force::new(1.2, -0.8, 0.9);
        let lhs = v.cross_motion(&m).dot(&f);
        let rhs = -m.dot(&v.cross_force(&f));
        assert!((lhs - rhs).abs() < 1e-14);
    }
}
