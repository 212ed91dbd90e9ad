//! Dissipation of the simulated plant that the control model does not have: joint friction in
//! the actuated joints and rolling resistance at the drive wheel. All zero by default (the
//! ideal plant, bit-identical to a simulator without it).

use crate::NU;
use crate::config::SimConfigError;

/// Joint speed (rad/s) below which Coulomb friction and rolling resistance are a linear
/// function of the speed instead of its sign (a regularised signum). 0.05 rad/s: with the
/// simulator's explicit friction term the equivalent damping `F_c / 0.05` stays stable for
/// Coulomb torques up to ~5 N m on the lightest joint (`d h / I < 2` at h = 0.25 ms).
pub const FRICTION_SPEED: f64 = 0.05;

/// Joint friction and wheel rolling resistance (see [`crate::SimConfig::dissipation`]).
///
/// The friction torque of actuated joint `k` at joint speed `q̇` is
/// `τ_f = −b_k q̇ − F_k sat(q̇ / FRICTION_SPEED)` (`sat` clips to ±1), acting between the
/// joint's parent and child bodies like the motor torque. The rolling resistance is a pure
/// moment on the wheel body, `n = −c_rr N r sat(ω / FRICTION_SPEED)`, with `N` the wheel's
/// normal force (of the previous substep), `r` its radius and `ω` its angular velocity in the
/// world: it acts only while the wheel is in contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dissipation {
    /// Viscous friction `b` per actuated joint, actuated order (N m s/rad). Default 0.
    pub viscous: [f64; NU],
    /// Coulomb friction `F` per actuated joint, actuated order (N m). Default 0.
    pub coulomb: [f64; NU],
    /// Rolling-resistance coefficient `c_rr` of the drive wheel (dimensionless: the moment arm
    /// of the normal force as a fraction of the radius). Default 0.
    pub rolling_resistance: f64,
}

const VISCOUS: [&str; NU] = [
    "dissipation.viscous[0]",
    "dissipation.viscous[1]",
    "dissipation.viscous[2]",
    "dissipation.viscous[3]",
    "dissipation.viscous[4]",
    "dissipation.viscous[5]",
];
const COULOMB: [&str; NU] = [
    "dissipation.coulomb[0]",
    "dissipation.coulomb[1]",
    "dissipation.coulomb[2]",
    "dissipation.coulomb[3]",
    "dissipation.coulomb[4]",
    "dissipation.coulomb[5]",
];

impl Dissipation {
    /// No friction, no rolling resistance: the ideal plant.
    pub const NONE: Dissipation = Dissipation {
        viscous: [0.0; NU],
        coulomb: [0.0; NU],
        rolling_resistance: 0.0,
    };

    /// Every value finite and ≥ 0; see [`SimConfigError::Parameter`].
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let fields = VISCOUS
            .iter()
            .zip(self.viscous)
            .chain(COULOMB.iter().zip(self.coulomb))
            .map(|(f, v)| (*f, v))
            .chain([("dissipation.rolling_resistance", self.rolling_resistance)]);
        for (field, value) in fields {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SimConfigError::Parameter { field, value });
            }
        }
        Ok(())
    }

    /// Friction torque of actuated joint `k` at joint speed `v` (N m); exactly 0 for a joint
    /// without friction.
    #[inline]
    pub fn joint_torque(&self, k: usize, v: f64) -> f64 {
        let (b, f) = (self.viscous[k], self.coulomb[k]);
        if b == 0.0 && f == 0.0 {
            return 0.0;
        }
        -b * v - f * saturate(v)
    }

    /// Rolling-resistance moment on the wheel (N m) at normal force `normal` (N, ≥ 0), wheel
    /// radius `radius` (m) and world angular velocity `omega` (rad/s).
    #[inline]
    pub fn rolling_moment(&self, normal: f64, radius: f64, omega: f64) -> f64 {
        -self.rolling_resistance * normal.max(0.0) * radius * saturate(omega)
    }
}

/// `sat(x / FRICTION_SPEED)`, clipped to ±1.
#[inline]
fn saturate(x: f64) -> f64 {
    (x / FRICTION_SPEED).clamp(-1.0, 1.0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn friction_opposes_motion_and_saturates() {
        let d = Dissipation {
            viscous: [0.5; NU],
            coulomb: [2.0; NU],
            rolling_resistance: 0.02,
        };
        assert_eq!(d.validate(), Ok(()));
        assert_eq!(d.joint_torque(0, 1.0), -0.5 - 2.0);
        assert_eq!(d.joint_torque(0, -1.0), 0.5 + 2.0);
        assert!(
            (d.joint_torque(0, 0.5 * FRICTION_SPEED) - (-0.25 * FRICTION_SPEED - 1.0)).abs()
                < 1e-12
        );
        assert_eq!(Dissipation::NONE.joint_torque(3, 7.0), 0.0);
        assert!((d.rolling_moment(100.0, 0.1, 1.0) + 0.2).abs() < 1e-12);
        assert_eq!(d.rolling_moment(-5.0, 0.1, 1.0), 0.0);
    }

    #[test]
    fn rejects_negative_or_nan_naming_the_field() {
        let mut d = Dissipation::NONE;
        d.coulomb[2] = -1.0;
        let err = d.validate().unwrap_err();
        assert!(err.to_string().contains("dissipation.coulomb[2]"), "{err}");
        let mut d = Dissipation::NONE;
        d.rolling_resistance = f64::NAN;
        let err = d.validate().unwrap_err();
        assert!(err.to_string().contains("rolling_resistance"), "{err}");
    }
}
