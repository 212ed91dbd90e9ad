//! Building the simulated plant from the control model and a [`Plant`].

use crate::spec::Plant;
use aerobot_model::model::BodyInertia;
use aerobot_model::{ContactModel, Model};
use aerobot_sim::{Dissipation, NU};

/// The model, contacts and dissipation the physics simulates.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantModel {
    /// The model with the plant's mass properties.
    pub model: Model,
    /// The contacts with the plant's ground friction and castor radius.
    pub contacts: ContactModel,
    /// Joint friction and rolling resistance (`SimConfig::dissipation`).
    pub dissipation: Dissipation,
}

/// Why a plant does not fit the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApplyError {
    /// `[links.<name>]` names no link of the model.
    #[error("plant: links.{name}: the model has no link '{name}' (links: {known})")]
    UnknownLink {
        /// The name.
        name: String,
        /// The model's links, comma-separated.
        known: String,
    },
    /// `[links.<name>]` names a link attached to the world (its mass does not move).
    #[error("plant: links.{0}: the link is fixed to the world")]
    WorldLink(String),
    /// `[joints.<name>]` names no actuated joint of the model.
    #[error("plant: joints.{name}: the model has no actuated joint '{name}' (actuated: {known})")]
    UnknownJoint {
        /// The name.
        name: String,
        /// The model's actuated joints, comma-separated.
        known: String,
    },
    /// The model does not have Aerobot's six actuators.
    #[error("plant: the model has {0} actuated joints, expected {NU}")]
    Actuators(usize),
}

impl Plant {
    /// The plant built on the control model: `model` and `contacts` as loaded from the URDF.
    /// An ideal plant returns them unchanged (equal, bit for bit).
    pub fn apply(&self, model: &Model, contacts: &ContactModel) -> Result<PlantModel, ApplyError> {
        if model.actuated.len() != NU {
            return Err(ApplyError::Actuators(model.actuated.len()));
        }
        let mut plant_model = model.clone();
        let mut perturbed = false;
        for (name, p) in &self.links {
            let Some(f) = model.frame_id(name) else {
                return Err(ApplyError::UnknownLink {
                    name: name.clone(),
                    known: names(model.frames.iter().map(|f| f.name.as_str())),
                });
            };
            if model.frames[f].body.is_none() {
                return Err(ApplyError::WorldLink(name.clone()));
            }
            let i = &mut plant_model.frames[f].inertia;
            if *p != crate::LinkPerturbation::default() {
                perturbed = true;
                i.mass *= p.mass_scale;
                i.com.x += p.com_offset[0];
                i.com.y += p.com_offset[1];
                i.i_com *= p.mass_scale * p.inertia_scale;
            }
        }
        if perturbed {
            rebuild_bodies(&mut plant_model);
        }
        let mut dissipation = Dissipation {
            rolling_resistance: self.wheel_rolling_resistance,
            ..Dissipation::NONE
        };
        for (name, j) in &self.joints {
            let k = model
                .actuated
                .iter()
                .position(|&i| model.joints[i].name == *name)
                .ok_or_else(|| ApplyError::UnknownJoint {
                    name: name.clone(),
                    known: names(
                        model
                            .actuated
                            .iter()
                            .map(|&i| model.joints[i].name.as_str()),
                    ),
                })?;
            dissipation.viscous[k] = j.viscous;
            dissipation.coulomb[k] = j.coulomb;
        }
        let mut contacts = contacts.clone();
        if let Some(mu) = self.ground_mu {
            contacts.mu = mu;
        }
        if let Some(r) = self.castor_radius {
            contacts.castor_radius = r;
        }
        Ok(PlantModel {
            model: plant_model,
            contacts,
            dissipation,
        })
    }
}

/// Each body's inertia again from its frames' (links') inertias, merged in frame order as the
/// URDF loader merges them (so unperturbed links give the loader's numbers exactly).
fn rebuild_bodies(model: &mut Model) {
    for body in &mut model.bodies {
        body.inertia = BodyInertia::default();
    }
    for frame in &model.frames {
        if let Some(b) = frame.body {
            let in_body = BodyInertia {
                mass: frame.inertia.mass,
                com: frame.placement.act(frame.inertia.com),
                i_com: frame.inertia.i_com,
            };
            model.bodies[b].inertia = model.bodies[b].inertia.merged(&in_body);
        }
    }
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    it.collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_model::{LoadOptions, model_from_str};

    const URDF: &str = include_str!("../../../launch/aerobot.urdf");

    fn aerobot() -> (Model, ContactModel) {
        let model = model_from_str(URDF, "aerobot.urdf", &LoadOptions::default()).unwrap();
        let contacts = ContactModel::aerobot(&model).unwrap();
        (model, contacts)
    }

    #[test]
    fn the_ideal_plant_is_the_model() {
        let (model, contacts) = aerobot();
        let p = Plant::default().apply(&model, &contacts).unwrap();
        assert_eq!(p.model, model);
        assert_eq!(p.contacts, contacts);
        assert_eq!(p.dissipation, Dissipation::NONE);
        // Rebuilding the bodies from unperturbed links gives the loader's numbers exactly.
        let mut rebuilt = model.clone();
        rebuild_bodies(&mut rebuilt);
        assert_eq!(rebuilt, model);
    }

    #[test]
    fn perturbations_land_where_they_say() {
        let (model, contacts) = aerobot();
        let text = r#"
            ground_mu = 0.6
            castor_radius = 0.03
            wheel_rolling_resistance = 0.01
            [links.head]
            mass_scale = 2.0
            [links.torso]
            com_offset = [0.01, 0.0]
            [joints.thigh_joint]
            viscous = 0.5
            coulomb = 1.5
        "#;
        let p = Plant::parse(text, "t")
            .unwrap()
            .apply(&model, &contacts)
            .unwrap();
        let head = model.frame_id("head").unwrap();
        let extra = model.frames[head].inertia.mass;
        assert!((p.model.total_mass() - model.total_mass() - extra).abs() < 1e-12);
        // The head is welded to the torso: the torso body carries the extra mass.
        let torso_body = model.frames[head].body.unwrap();
        assert!(
            (p.model.bodies[torso_body].inertia.mass
                - model.bodies[torso_body].inertia.mass
                - extra)
                .abs()
                < 1e-12
        );
        assert_eq!(p.contacts.mu, 0.6);
        assert_eq!(p.contacts.castor_radius, 0.03);
        assert_eq!(p.dissipation.rolling_resistance, 0.01);
        // thigh_joint is the third actuator.
        assert_eq!(p.dissipation.viscous, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]);
        assert_eq!(p.dissipation.coulomb[2], 1.5);
    }

    #[test]
    fn unknown_names_are_refused_with_the_known_ones() {
        let (model, contacts) = aerobot();
        let err = Plant::parse("[links.tail]\nmass_scale = 2", "t")
            .unwrap()
            .apply(&model, &contacts)
            .unwrap_err();
        assert!(
            err.to_string().contains("links.tail") && err.to_string().contains("torso"),
            "{err}"
        );
        let err = Plant::parse("[joints.neck]\nviscous = 1", "t")
            .unwrap()
            .apply(&model, &contacts)
            .unwrap_err();
        assert!(
            err.to_string().contains("joints.neck") && err.to_string().contains("thigh_joint"),
            "{err}"
        );
    }
}
