//! The scenario's plant: how the simulated robot differs from the URDF the stack uses
//! (`aerobot-plant`). Only the physics process gets it.
//!
//! ```toml
//! plant = "launch/plants/realistic.toml"   # a plant file (relative to the working folder)
//! # or a table of the same fields:
//! [plant]
//! ground_mu = 0.6
//! [plant.links.torso]
//! mass_scale = 1.1
//! ```
//! `aerobot-launch run --plant FILE` replaces the scenario's plant. The run writes the plant
//! it simulates to `<run>/plant.toml` and hands that to `aerobot-physics --plant`; a scenario
//! without a plant runs the ideal plant (no `--plant`).

use crate::paths::RunPaths;
use crate::scenario::{Scenario, ScenarioError};
use aerobot_plant::Plant;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `plant`: a plant file or an inline table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum PlantRef {
    /// A plant file.
    File(PathBuf),
    /// The plant's fields inline.
    Table(toml::Table),
}

/// Why a plant cannot be read or written (wrapped into the scenario's or the launch's error).
#[derive(Debug, thiserror::Error)]
pub enum PlantRefError {
    /// The plant file cannot be read.
    #[error("plant {path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The plant is not valid (names the field).
    #[error(transparent)]
    Invalid(#[from] aerobot_plant::PlantError),
    /// The inline table cannot be written out as TOML.
    #[error("plant: cannot write the table as TOML: {0}")]
    Serialize(#[from] toml::ser::Error),
}

impl PlantRef {
    /// The plant's TOML text and the name errors give it.
    pub fn text(&self) -> Result<(String, String), PlantRefError> {
        match self {
            PlantRef::File(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| PlantRefError::Read {
                    path: path.clone(),
                    source,
                })?;
                Ok((text, path.display().to_string()))
            }
            PlantRef::Table(table) => Ok((toml::to_string(table)?, "[plant]".to_string())),
        }
    }

    /// Reads and validates the plant.
    pub fn load(&self) -> Result<Plant, PlantRefError> {
        let (text, name) = self.text()?;
        Ok(Plant::parse(&text, &name)?)
    }
}

/// Validates the scenario's plant, if any (the error names the scenario, the plant and the
/// field). Link and joint names are checked by the physics against its URDF.
pub fn check(plant: Option<&PlantRef>, scenario: &Path) -> Result<(), ScenarioError> {
    match plant {
        None => Ok(()),
        Some(p) => p.load().map(|_| ()).map_err(|e| ScenarioError::Plant {
            path: scenario.to_path_buf(),
            message: e.to_string(),
        }),
    }
}

/// Where the run writes the plant it simulates.
pub fn plant_file(paths: &RunPaths) -> PathBuf {
    paths.dir.join("plant.toml")
}

/// `--plant <run>/plant.toml` when the scenario has a plant.
pub fn physics_args(scenario: &Scenario, paths: &RunPaths) -> Vec<String> {
    match scenario.plant {
        None => Vec::new(),
        Some(_) => vec![
            "--plant".to_string(),
            plant_file(paths).display().to_string(),
        ],
    }
}

/// Writes the scenario's plant to [`plant_file`] (removes a stale one when there is none).
pub fn write_plant_file(scenario: &Scenario, paths: &RunPaths) -> Result<(), PlantRefError> {
    let file = plant_file(paths);
    match &scenario.plant {
        None => {
            let _ = std::fs::remove_file(&file);
            Ok(())
        }
        Some(p) => {
            let (text, _) = p.text()?;
            std::fs::write(&file, text).map_err(|source| PlantRefError::Read { path: file, source })
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn scenario(extra: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(
            &format!("name = \"p\"\nduration = 1.0\n{extra}"),
            Path::new("s.toml"),
        )
    }

    #[test]
    fn inline_and_file_plants_are_checked_and_passed_to_the_physics() {
        let s =
            scenario("[plant]\nground_mu = 0.6\n[plant.links.torso]\nmass_scale = 1.1\n").unwrap();
        assert!(matches!(s.plant, Some(PlantRef::Table(_))));
        let paths = RunPaths::new(Path::new("/tmp/out"), "p");
        assert_eq!(
            physics_args(&s, &paths),
            ["--plant", "/tmp/out/p/plant.toml"]
        );
        let plant = s.plant.as_ref().unwrap().load().unwrap();
        assert_eq!(plant.ground_mu, Some(0.6));
        assert_eq!(plant.links["torso"].mass_scale, 1.1);

        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../launch/plants/ideal.toml"
        );
        let s = scenario(&format!("plant = \"{file}\"\n")).unwrap();
        assert!(s.plant.as_ref().unwrap().load().unwrap().is_ideal());

        let s = scenario("").unwrap();
        assert!(s.plant.is_none());
        assert!(physics_args(&s, &paths).is_empty());
    }

    #[test]
    fn a_bad_plant_is_refused_naming_scenario_and_field() {
        let err = scenario("[plant.links.torso]\nmass_scale = -2\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("s.toml") && err.contains("links.torso.mass_scale = -2"),
            "{err}"
        );
        let err = scenario("[plant]\nfriction = 1\n").unwrap_err().to_string();
        assert!(err.contains("friction"), "{err}");
        let err = scenario("plant = \"/nonexistent/plant.toml\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/plant.toml"), "{err}");
    }
}
