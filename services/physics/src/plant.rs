//! The plant the physics simulates (`--plant FILE`): the URDF's model and contacts with the
//! perturbations of an [`aerobot_plant::Plant`], built once at start-up. Only the physics
//! reads it; the planner, estimator and controllers keep the nominal URDF.

use aerobot_model::{ContactModel, Model};
use aerobot_plant::{ApplyError, Plant, PlantError, PlantModel, Sensors, SensorsError};
use aerobot_sim::{NU, Simulator};
use std::path::{Path, PathBuf};

/// Why the plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PlantLoadError {
    /// The plant file could not be read.
    #[error("--plant {path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The plant file is not a valid plant (the error names the field).
    #[error("--plant: {0}")]
    Invalid(#[from] PlantError),
    /// The plant names a link or joint the URDF does not have.
    #[error("--plant {path}: {source}")]
    Apply {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        source: ApplyError,
    },
    /// The sensors name a joint the URDF does not actuate.
    #[error("--plant {path}: {source}")]
    Sensors {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        source: SensorsError,
    },
}

/// Reads the plant file (`None`: the ideal plant).
pub fn load_plant(path: Option<&Path>) -> Result<Plant, PlantLoadError> {
    let Some(path) = path else {
        return Ok(Plant::default());
    };
    let text = std::fs::read_to_string(path).map_err(|source| PlantLoadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(Plant::parse(&text, &path.display().to_string())?)
}

/// The simulated plant: `plant` (from `path`, for errors) applied to the URDF's model.
pub fn build_plant(
    plant: &Plant,
    path: Option<&Path>,
    model: &Model,
    contacts: &ContactModel,
) -> Result<PlantModel, PlantLoadError> {
    plant
        .apply(model, contacts)
        .map_err(|source| PlantLoadError::Apply {
            path: path.map(Path::to_path_buf).unwrap_or_default(),
            source,
        })
}

/// The plant's sensors on `sim`'s start state.
pub fn plant_sensors(
    plant: &Plant,
    path: Option<&Path>,
    sim: &Simulator,
) -> Result<Sensors, PlantLoadError> {
    let model = sim.model();
    let mut names = [""; NU];
    for (n, &j) in names.iter_mut().zip(&model.actuated) {
        *n = model.joints[j].name.as_str();
    }
    Sensors::new(&plant.sensors, names, sim.q(), sim.v()).map_err(|source| {
        PlantLoadError::Sensors {
            path: path.map(Path::to_path_buf).unwrap_or_default(),
            source,
        }
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn no_file_is_the_ideal_plant_and_errors_name_file_and_field() {
        assert!(load_plant(None).unwrap().is_ideal());
        let dir = std::env::temp_dir().join(format!("aerobot-plant-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bad.toml");
        std::fs::write(&file, "[links.torso]\nmass_scale = -1\n").unwrap();
        let err = load_plant(Some(&file)).unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains("links.torso.mass_scale"),
            "{err}"
        );
        let err = load_plant(Some(&dir.join("missing.toml")))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("--plant ") && err.contains("missing.toml"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
