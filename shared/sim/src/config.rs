//! Settings of the simulator and their validation.

use crate::dissipation::Dissipation;
use aerobot_model::aerobot::LayoutError;

/// Settings of a [`crate::Simulator`]. Every field has a documented default
/// ([`SimConfig::default`]); the switches turn parts of the physics off for tests and studies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Length of one [`crate::Simulator::step`] (s). Default 1 ms: the control period.
    pub dt: f64,
    /// Integration substeps per step (`h = dt / substeps`). Default 4 (h = 0.25 ms): small
    /// enough that an impact at 1 m/s penetrates at most 0.25 mm before the contact closes and
    /// that the joint-limit springs (ω h < 0.2 for the lightest joint) stay well resolved.
    pub substeps: usize,
    /// Apply the model's gravity (`model.gravity`, along −z). Default on.
    pub gravity: bool,
    /// Ground contacts at the drive wheel and the castor. Default on.
    pub contacts: bool,
    /// Coulomb friction at the drive wheel (coefficient `ContactModel::mu`); off makes the
    /// wheel contact frictionless. Default on.
    pub friction: bool,
    /// Clip actuator torques at the URDF efforts. Default on.
    pub torque_limits: bool,
    /// Spring-damper stops at the URDF position limits of the actuated joints. Default on.
    pub joint_limits: bool,
    /// Stiffness of a joint-limit stop (N m/rad). Default 2·10⁴: a joint driven at its full
    /// effort (≤ 250 N m) into the stop settles within 0.0125 rad (0.7°) of the limit.
    pub limit_stiffness: f64,
    /// Damping of a joint-limit stop (N m s/rad), acting only while the joint is past the limit.
    /// Default 100: near critical for the light joints, and `d h / I < 0.3` for the lightest.
    pub limit_damping: f64,
    /// Fraction of a contact penetration (or of the rolling-constraint drift) removed per
    /// substep, in `[0, 1]` (velocity-level Baumgarte stabilisation). Default 0.2.
    pub stabilisation: f64,
    /// A contact enters the contact solver when its gap, extrapolated over one substep, is
    /// below this margin (m). Default 10⁻⁴ m: contacts farther than that are integrated as
    /// free flight with RK4.
    pub contact_margin: f64,
    /// Joint friction and wheel rolling resistance of the plant (the control model has none).
    /// Default [`Dissipation::NONE`]: the ideal plant.
    pub dissipation: Dissipation,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            substeps: 4,
            gravity: true,
            contacts: true,
            friction: true,
            torque_limits: true,
            joint_limits: true,
            limit_stiffness: 2e4,
            limit_damping: 100.0,
            stabilisation: 0.2,
            contact_margin: 1e-4,
            dissipation: Dissipation::NONE,
        }
    }
}

/// Largest accepted [`SimConfig::substeps`].
pub const MAX_SUBSTEPS: usize = 1000;

/// Why [`crate::Simulator::new`] refused its arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimConfigError {
    /// `dt` is not a finite positive number of seconds.
    #[error("config.dt = {0} s: expected a finite value > 0")]
    Dt(f64),
    /// `substeps` out of range.
    #[error("config.substeps = {0}: expected 1..={MAX_SUBSTEPS}")]
    Substeps(usize),
    /// A non-negative finite parameter is negative or non-finite.
    #[error("config.{field} = {value}: expected a finite value >= 0")]
    Parameter {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `stabilisation` outside `[0, 1]`.
    #[error("config.stabilisation = {0}: expected a value in [0, 1]")]
    Stabilisation(f64),
    /// The model does not have Aerobot's coordinate layout.
    #[error("model: {0}")]
    Layout(#[from] LayoutError),
    /// The model does not have Aerobot's six actuators in Aerobot's order.
    #[error("model.actuated = {found:?}: expected the Aerobot actuators {expected:?}")]
    Actuators {
        /// Expected indices.
        expected: [usize; crate::NU],
        /// Indices in the model.
        found: Vec<usize>,
    },
    /// An actuated joint has an invalid effort limit.
    #[error("joint '{joint}' has effort limit {effort} N m: expected a finite value > 0")]
    Effort {
        /// Joint name.
        joint: String,
        /// Its effort limit.
        effort: f64,
    },
    /// An actuated joint has invalid position limits.
    #[error(
        "joint '{joint}' has position limits [{lower}, {upper}]: expected lower < upper (±inf for none)"
    )]
    PositionLimits {
        /// Joint name.
        joint: String,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// The contact model has an invalid friction coefficient.
    #[error("contacts.mu = {0}: expected a finite value >= 0")]
    Friction(f64),
    /// The contact bodies are not bodies of the model.
    #[error("contacts.{field} = {body}: the model has {bodies} bodies")]
    ContactBody {
        /// `wheel_body` or `castor_body`.
        field: &'static str,
        /// The index.
        body: usize,
        /// Number of bodies.
        bodies: usize,
    },
    /// The initial configuration is invalid.
    #[error("q0: {0}")]
    InitialState(#[from] crate::StateError),
}

impl SimConfig {
    /// Checks every field; see [`SimConfigError`].
    pub fn validate(&self) -> Result<(), SimConfigError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SimConfigError::Dt(self.dt));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(SimConfigError::Substeps(self.substeps));
        }
        for (field, value) in [
            ("limit_stiffness", self.limit_stiffness),
            ("limit_damping", self.limit_damping),
            ("contact_margin", self.contact_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SimConfigError::Parameter { field, value });
            }
        }
        if !(0.0..=1.0).contains(&self.stabilisation) {
            return Err(SimConfigError::Stabilisation(self.stabilisation));
        }
        self.dissipation.validate()
    }

    /// Substep length `h = dt / substeps` (s).
    pub fn substep(&self) -> f64 {
        self.dt / self.substeps as f64
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        assert_eq!(SimConfig::default().validate(), Ok(()));
        assert!((SimConfig::default().substep() - 2.5e-4).abs() < 1e-18);
    }

    #[test]
    fn rejects_bad_fields_by_name() {
        let bad = SimConfig {
            dt: f64::NAN,
            ..SimConfig::default()
        };
        assert!(matches!(bad.validate(), Err(SimConfigError::Dt(_))));
        let bad = SimConfig {
            substeps: 0,
            ..SimConfig::default()
        };
        assert_eq!(bad.validate(), Err(SimConfigError::Substeps(0)));
        let bad = SimConfig {
            limit_damping: -1.0,
            ..SimConfig::default()
        };
        let err = bad.validate().unwrap_err();
        assert!(err.to_string().contains("limit_damping"), "{err}");
        let bad = SimConfig {
            stabilisation: f64::NAN,
            ..SimConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(SimConfigError::Stabilisation(_))
        ));
    }
}
