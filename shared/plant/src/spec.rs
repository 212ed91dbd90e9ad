//! The plant description: its fields, defaults and validation.

use crate::actuator::ActuatorSpec;
use crate::sensor::SensorSpec;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Largest accepted [`LinkPerturbation::mass_scale`] and [`LinkPerturbation::inertia_scale`].
pub const MAX_SCALE: f64 = 10.0;
/// Largest accepted `|com_offset|` component (m).
pub const MAX_COM_OFFSET: f64 = 0.5;

/// The plant: how the simulated robot differs from the URDF. Every field defaults to the
/// ideal plant (see the crate docs for the file format).
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plant {
    /// A label for logs and summaries. Default: none.
    #[serde(default)]
    pub name: Option<String>,
    /// Coulomb friction coefficient between the drive wheel and the ground. Default: the
    /// model's ([`aerobot_model::ContactModel::mu`], 0.8 for Aerobot).
    #[serde(default)]
    pub ground_mu: Option<f64>,
    /// Castor wheel radius (m). Default: the URDF's (its collision cylinder).
    #[serde(default)]
    pub castor_radius: Option<f64>,
    /// Rolling-resistance coefficient `c_rr` of the drive wheel
    /// ([`aerobot_sim::Dissipation::rolling_resistance`]). Default 0.
    #[serde(default)]
    pub wheel_rolling_resistance: f64,
    /// Mass-property errors per URDF link. Default: none.
    #[serde(default)]
    pub links: BTreeMap<String, LinkPerturbation>,
    /// Friction per actuated URDF joint. Default: none.
    #[serde(default)]
    pub joints: BTreeMap<String, JointFriction>,
    /// `[actuators]`: delay, bandwidth, rate limit. Default: ideal.
    #[serde(default)]
    pub actuators: ActuatorSpec,
    /// `[sensors]`: encoders, noise, delay. Default: ideal.
    #[serde(default)]
    pub sensors: SensorSpec,
}

/// `[links.<link>]`: a link's mass properties in the plant, relative to the URDF's.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkPerturbation {
    /// The link's mass × this (its rotational inertia scales with it). Default 1.
    #[serde(default = "one")]
    pub mass_scale: f64,
    /// Added to the link's COM, in the link frame `[x, z]` (m). Default `[0, 0]`.
    #[serde(default)]
    pub com_offset: [f64; 2],
    /// The rotational inertia about the COM × this, on top of `mass_scale`. Default 1.
    #[serde(default = "one")]
    pub inertia_scale: f64,
}

impl Default for LinkPerturbation {
    fn default() -> Self {
        LinkPerturbation {
            mass_scale: 1.0,
            com_offset: [0.0; 2],
            inertia_scale: 1.0,
        }
    }
}

/// `[joints.<joint>]`: friction of an actuated joint ([`aerobot_sim::Dissipation`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFriction {
    /// Viscous friction (N m s/rad). Default 0.
    #[serde(default)]
    pub viscous: f64,
    /// Coulomb friction (N m). Default 0.
    #[serde(default)]
    pub coulomb: f64,
}

fn one() -> f64 {
    1.0
}

/// Why a plant description is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// TOML syntax, an unknown field or a wrong type (toml's message names the key and line).
    #[error("plant {source_name}: {message}")]
    Parse {
        /// The file or table it came from.
        source_name: String,
        /// toml's message.
        message: String,
    },
    /// A value out of range.
    #[error("plant {source_name}: {field} = {value}: expected {expected}")]
    Field {
        /// The file or table it came from.
        source_name: String,
        /// The field, e.g. `links.torso.mass_scale`.
        field: String,
        /// The value.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
}

impl Plant {
    /// Parses and validates plant text (a plant file, or a scenario's `[plant]` table written
    /// out); `source_name` names it in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Plant, PlantError> {
        let plant: Plant = toml::from_str(text).map_err(|e| PlantError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        plant.validate(source_name)?;
        Ok(plant)
    }

    /// Validates a parsed TOML table (a scenario's inline `[plant]`).
    pub fn from_table(table: toml::Table, source_name: &str) -> Result<Plant, PlantError> {
        let plant: Plant = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| PlantError::Parse {
                source_name: source_name.to_string(),
                message: e.to_string().trim_end().to_string(),
            })?;
        plant.validate(source_name)?;
        Ok(plant)
    }

    /// No perturbation at all.
    pub fn is_ideal(&self) -> bool {
        self.ground_mu.is_none()
            && self.castor_radius.is_none()
            && self.wheel_rolling_resistance == 0.0
            && self
                .links
                .values()
                .all(|l| *l == LinkPerturbation::default())
            && self.joints.values().all(|j| *j == JointFriction::default())
            && self.actuators.is_ideal()
            && self.sensors.is_ideal()
    }

    /// Checks every range (names are checked against the model by [`Plant::apply`]).
    pub fn validate(&self, source_name: &str) -> Result<(), PlantError> {
        let err = |field: String, value: f64, expected: &'static str| PlantError::Field {
            source_name: source_name.to_string(),
            field,
            value: value.to_string(),
            expected,
        };
        if let Some(mu) = self.ground_mu
            && !(mu.is_finite() && (0.0..=5.0).contains(&mu))
        {
            return Err(err(
                "ground_mu".into(),
                mu,
                "a friction coefficient in [0, 5]",
            ));
        }
        if let Some(r) = self.castor_radius
            && !(r.is_finite() && r > 0.0 && r <= 0.5)
        {
            return Err(err("castor_radius".into(), r, "a radius in (0, 0.5] m"));
        }
        let c = self.wheel_rolling_resistance;
        if !(c.is_finite() && (0.0..=0.5).contains(&c)) {
            return Err(err(
                "wheel_rolling_resistance".into(),
                c,
                "a coefficient in [0, 0.5]",
            ));
        }
        for (name, l) in &self.links {
            for (key, s) in [
                ("mass_scale", l.mass_scale),
                ("inertia_scale", l.inertia_scale),
            ] {
                if !(s.is_finite() && s > 0.0 && s <= MAX_SCALE) {
                    return Err(err(format!("links.{name}.{key}"), s, "a factor in (0, 10]"));
                }
            }
            for (i, o) in l.com_offset.iter().enumerate() {
                if !(o.is_finite() && o.abs() <= MAX_COM_OFFSET) {
                    return Err(err(
                        format!("links.{name}.com_offset[{i}]"),
                        *o,
                        "an offset in [-0.5, 0.5] m",
                    ));
                }
            }
        }
        if let Some((field, value, expected)) = self.actuators.invalid() {
            return Err(err(field.into(), value, expected));
        }
        if let Some((field, value, expected)) = self.sensors.invalid() {
            return Err(err(field, value, expected));
        }
        for (name, j) in &self.joints {
            if !(j.viscous.is_finite() && (0.0..=100.0).contains(&j.viscous)) {
                return Err(err(
                    format!("joints.{name}.viscous"),
                    j.viscous,
                    "a viscous coefficient in [0, 100] N m s/rad",
                ));
            }
            if !(j.coulomb.is_finite() && (0.0..=5.0).contains(&j.coulomb)) {
                return Err(err(
                    format!("joints.{name}.coulomb"),
                    j.coulomb,
                    "a Coulomb torque in [0, 5] N m (the regularised friction's stable range)",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn empty_text_is_the_ideal_plant() {
        let p = Plant::parse("", "t").unwrap();
        assert_eq!(p, Plant::default());
        assert!(p.is_ideal());
        let p = Plant::parse("name = \"x\"\n[links.torso]\nmass_scale = 1.0\n", "t").unwrap();
        assert!(p.is_ideal());
    }

    #[test]
    fn every_field_parses() {
        let text = r#"
            name = "r"
            ground_mu = 0.6
            castor_radius = 0.04
            wheel_rolling_resistance = 0.01
            [links.torso]
            mass_scale = 1.1
            com_offset = [0.01, -0.02]
            inertia_scale = 0.9
            [joints.thigh_joint]
            viscous = 0.5
            coulomb = 1.0
        "#;
        let p = Plant::parse(text, "t").unwrap();
        assert!(!p.is_ideal());
        assert_eq!(p.ground_mu, Some(0.6));
        assert_eq!(p.links["torso"].com_offset, [0.01, -0.02]);
        assert_eq!(p.joints["thigh_joint"].coulomb, 1.0);
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            ("ground_mu = -0.1", "ground_mu = -0.1"),
            ("castor_radius = 0.0", "castor_radius = 0"),
            (
                "wheel_rolling_resistance = nan",
                "wheel_rolling_resistance = NaN",
            ),
            (
                "[links.torso]\nmass_scale = 0",
                "links.torso.mass_scale = 0",
            ),
            (
                "[links.arm]\ninertia_scale = 11",
                "links.arm.inertia_scale = 11",
            ),
            (
                "[links.torso]\ncom_offset = [0, 0.6]",
                "links.torso.com_offset[1] = 0.6",
            ),
            (
                "[joints.thigh_joint]\nviscous = -1",
                "joints.thigh_joint.viscous = -1",
            ),
            (
                "[joints.thigh_joint]\ncoulomb = 9",
                "joints.thigh_joint.coulomb = 9",
            ),
        ];
        for (text, expected) in cases {
            let err = Plant::parse(text, "f.toml").unwrap_err().to_string();
            assert!(err.starts_with("plant f.toml: "), "{err}");
            assert!(err.contains(expected), "{text}: {err}");
        }
        let err = Plant::parse("[links.torso]\nmass = 2", "f.toml").unwrap_err();
        assert!(err.to_string().contains("mass"), "{err}");
        let err = Plant::parse("gravity = 2", "f.toml").unwrap_err();
        assert!(err.to_string().contains("gravity"), "{err}");
    }
}
