//! The start configuration: the named sitting pose or a JSON file `{"q": [9 numbers]}`.

use aerobot_model::aerobot::{CastorContactError, NQ, sitting_pose};
use aerobot_model::{ContactModel, Data, Model};
use std::path::{Path, PathBuf};

/// Where the start configuration comes from (`--start-pose`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StartPose {
    /// [`aerobot_model::aerobot::sitting_pose`].
    Sitting,
    /// A JSON file `{"q": [9 numbers]}` (m, rad, in Aerobot's coordinate order).
    File(PathBuf),
}

impl StartPose {
    /// `sitting` → [`StartPose::Sitting`], anything else is a file path.
    pub fn parse(arg: &str) -> StartPose {
        if arg == "sitting" {
            StartPose::Sitting
        } else {
            StartPose::File(PathBuf::from(arg))
        }
    }
}

/// Why the start configuration could not be built.
#[derive(Debug, thiserror::Error)]
pub enum StartPoseError {
    /// The sitting pose has no castor contact solution for this model.
    #[error("--start-pose sitting: {0}")]
    Sitting(#[from] CastorContactError),
    /// The file could not be read.
    #[error("--start-pose {path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a JSON object `{"q": [9 numbers]}`.
    #[error("--start-pose {path}: expected a JSON object {{\"q\": [{NQ} numbers]}}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// `q` has the wrong length.
    #[error("--start-pose {path}: \"q\" has {found} entries, expected {NQ}")]
    Length {
        /// The file.
        path: PathBuf,
        /// Entries found.
        found: usize,
    },
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    q: Vec<f64>,
}

/// The start configuration `q` (nq = 9; m, rad). JSON cannot hold NaN or infinity, so a parsed
/// file is finite.
pub fn load_start_pose(
    pose: &StartPose,
    model: &Model,
    contacts: &ContactModel,
) -> Result<[f64; NQ], StartPoseError> {
    match pose {
        StartPose::Sitting => {
            let mut data = Data::new(model);
            Ok(sitting_pose(model, contacts, &mut data)?)
        }
        StartPose::File(path) => read_pose_file(path),
    }
}

fn read_pose_file(path: &Path) -> Result<[f64; NQ], StartPoseError> {
    let text = std::fs::read_to_string(path).map_err(|source| StartPoseError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let doc: PoseFile = serde_json::from_str(&text).map_err(|source| StartPoseError::Parse {
        path: path.to_path_buf(),
        source,
    })?;
    let q: [f64; NQ] = doc
        .q
        .as_slice()
        .try_into()
        .map_err(|_| StartPoseError::Length {
            path: path.to_path_buf(),
            found: doc.q.len(),
        })?;
    Ok(q)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let path = std::env::temp_dir().join(format!(
            "aerobot-physics-pose-{}-{name}.json",
            std::process::id()
        ));
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn reads_a_pose_file_and_names_what_is_wrong() {
        let good = write("good", r#"{"q": [0, 0.1, 0.5, 0, -0.8, -2.0, 1.5, 0, 0]}"#);
        assert_eq!(read_pose_file(&good).unwrap()[1], 0.1);
        let short = write("short", r#"{"q": [0, 0.1]}"#);
        let err = read_pose_file(&short).unwrap_err();
        assert!(
            err.to_string().contains("has 2 entries, expected 9"),
            "{err}"
        );
        let extra = write("extra", r#"{"q": [0,0,0,0,0,0,0,0,0], "v": []}"#);
        assert!(matches!(
            read_pose_file(&extra),
            Err(StartPoseError::Parse { .. })
        ));
        let err = read_pose_file(Path::new("/nonexistent/pose.json")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/pose.json"), "{err}");
        for p in [good, short, extra] {
            let _ = std::fs::remove_file(p);
        }
        assert_eq!(StartPose::parse("sitting"), StartPose::Sitting);
    }
}
