//! Plans on disk: [`PlanFile`], a serde mirror of the [`Plan`] sample, written with bincode 2
//! (standard configuration) or as JSON; and [`StartFile`], a start state given as JSON.

use aerobot_msgs::{
    MotionMethod, NQ, PLAN_COEFFS, PLAN_JOINTS, PLAN_MAX_SEGMENTS, PLAN_MESSAGE_LEN, Plan,
    PlanKind, PlanStatus, ProfileName,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format version of [`PlanFile`]; bumped on any change of its fields.
pub const PLAN_FILE_VERSION: u32 = 1;

/// A [`Plan`] sample as a file: the same fields without the header (times and sequence numbers
/// of a run mean nothing offline) and the padding, `snap` cut to its `n_segments` used
/// entries and `message` as a string. Enum fields keep their wire values (`u32`, see
/// [`PlanStatus`], [`PlanKind`], [`MotionMethod`], [`ProfileName`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// [`PLAN_FILE_VERSION`].
    pub version: u32,
    /// Id of the request answered.
    pub id: u32,
    /// [`PlanStatus`].
    pub status: u32,
    /// [`PlanKind`].
    pub kind: u32,
    /// [`MotionMethod`].
    pub method: u32,
    /// Horizon (s).
    pub duration: f64,
    /// Joint plan: 8 normalised-time coefficients per TO joint (rad).
    pub coeffs: [[f64; PLAN_COEFFS]; PLAN_JOINTS],
    /// Start configuration.
    pub q0: [f64; NQ],
    /// End configuration.
    pub qn: [f64; NQ],
    /// [`ProfileName`] (COM plans).
    pub profile: u32,
    /// Segments of the COM profile (= `snap.len()`).
    pub n_segments: u32,
    /// COM profile: horizontal COM held (m).
    pub com_x0: f64,
    /// COM profile: start height (m).
    pub com_z0: f64,
    /// COM profile: snap per segment (m/s⁴), `n_segments` entries.
    pub snap: Vec<f64>,
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time of the solve (ns).
    pub solve_time_ns: u64,
    /// Objective value.
    pub objective: f64,
    /// Worst relative bound use.
    pub worst_ratio: f64,
    /// Human-readable detail.
    pub message: String,
}

impl From<&Plan> for PlanFile {
    fn from(p: &Plan) -> Self {
        let n = (p.n_segments as usize).min(PLAN_MAX_SEGMENTS);
        PlanFile {
            version: PLAN_FILE_VERSION,
            id: p.id,
            status: p.status,
            kind: p.kind,
            method: p.method,
            duration: p.duration,
            coeffs: p.coeffs,
            q0: p.q0,
            qn: p.qn,
            profile: p.profile,
            n_segments: n as u32,
            com_x0: p.com_x0,
            com_z0: p.com_z0,
            snap: p.snap[..n].to_vec(),
            iterations: p.iterations,
            solve_time_ns: p.solve_time_ns,
            objective: p.objective,
            worst_ratio: p.worst_ratio,
            message: p.message().to_string(),
        }
    }
}

/// Why a [`PlanFile`] is not a valid [`Plan`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanFileError {
    /// Written by another format version.
    #[error("plan file version {found}: expected {PLAN_FILE_VERSION}")]
    Version {
        /// Version found.
        found: u32,
    },
    /// An enum field holds an unknown value.
    #[error("plan file field `{field}`: {source}")]
    Enum {
        /// Field.
        field: &'static str,
        /// The value and the valid range.
        source: aerobot_msgs::EnumValueError,
    },
    /// `snap` does not hold `n_segments` entries (at most 256).
    #[error(
        "plan file field `snap` has {len} entries, `n_segments` = {n_segments}: expected equal \
         counts of at most {PLAN_MAX_SEGMENTS}"
    )]
    Segments {
        /// `snap.len()`.
        len: usize,
        /// `n_segments`.
        n_segments: u32,
    },
    /// The message does not fit the sample or contains a NUL byte.
    #[error(
        "plan file field `message` ({len} bytes): expected at most {PLAN_MESSAGE_LEN} bytes \
         without NUL"
    )]
    Message {
        /// Length in bytes.
        len: usize,
    },
}

impl TryFrom<PlanFile> for Plan {
    type Error = PlanFileError;

    fn try_from(f: PlanFile) -> Result<Self, Self::Error> {
        if f.version != PLAN_FILE_VERSION {
            return Err(PlanFileError::Version { found: f.version });
        }
        let enum_err = |field| move |source| PlanFileError::Enum { field, source };
        PlanStatus::try_from(f.status).map_err(enum_err("status"))?;
        PlanKind::try_from(f.kind).map_err(enum_err("kind"))?;
        MotionMethod::try_from(f.method).map_err(enum_err("method"))?;
        ProfileName::try_from(f.profile).map_err(enum_err("profile"))?;
        if f.snap.len() != f.n_segments as usize || f.snap.len() > PLAN_MAX_SEGMENTS {
            return Err(PlanFileError::Segments {
                len: f.snap.len(),
                n_segments: f.n_segments,
            });
        }
        if f.message.len() > PLAN_MESSAGE_LEN || f.message.contains('\0') {
            return Err(PlanFileError::Message {
                len: f.message.len(),
            });
        }
        let mut p = Plan {
            id: f.id,
            status: f.status,
            kind: f.kind,
            method: f.method,
            duration: f.duration,
            coeffs: f.coeffs,
            q0: f.q0,
            qn: f.qn,
            profile: f.profile,
            n_segments: f.n_segments,
            com_x0: f.com_x0,
            com_z0: f.com_z0,
            iterations: f.iterations,
            solve_time_ns: f.solve_time_ns,
            objective: f.objective,
            worst_ratio: f.worst_ratio,
            ..Plan::default()
        };
        p.snap[..f.snap.len()].copy_from_slice(&f.snap);
        p.set_message(&f.message);
        Ok(p)
    }
}

/// On-disk encoding of a plan file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// bincode 2, `bincode::config::standard()` (varint integers, little endian).
    Bincode,
    /// Pretty-printed JSON.
    Json,
}

/// Why a file could not be written or read; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The bincode encoding failed.
    #[error("{path}: cannot encode the plan: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why.
        source: bincode::error::EncodeError,
    },
    /// The bincode data is not a plan file.
    #[error("{path}: not a bincode plan file: {source}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Why.
        source: bincode::error::DecodeError,
    },
    /// Bytes left after the bincode plan.
    #[error("{path}: {extra} unexpected bytes after the plan")]
    Trailing {
        /// The file.
        path: PathBuf,
        /// Extra bytes.
        extra: usize,
    },
    /// The JSON is malformed or does not match the expected fields (a NaN or infinity is
    /// written as `null` by JSON and cannot be read back).
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// The file decodes but is not a valid plan.
    #[error("{path}: {source}")]
    Plan {
        /// The file.
        path: PathBuf,
        /// Why.
        source: PlanFileError,
    },
}

/// Encodes `plan` in `format`.
pub fn encode_plan_file(plan: &PlanFile, format: FileFormat) -> Result<Vec<u8>, EncodeFileError> {
    match format {
        FileFormat::Bincode => Ok(bincode::serde::encode_to_vec(
            plan,
            bincode::config::standard(),
        )?),
        FileFormat::Json => {
            let mut text = serde_json::to_string_pretty(plan)?;
            text.push('\n');
            Ok(text.into_bytes())
        }
    }
}

/// Why [`encode_plan_file`] failed.
#[derive(Debug, thiserror::Error)]
pub enum EncodeFileError {
    /// bincode.
    #[error(transparent)]
    Bincode(#[from] bincode::error::EncodeError),
    /// JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// Most bytes a bincode plan file may claim while it is decoded (a plan is ~3 KB: 40 + 18
/// numbers, at most 256 snaps, a 256-byte message).
pub const DECODE_LIMIT_BYTES: usize = 64 * 1024;

/// Decodes a plan file; JSON if the first non-blank byte is `{`, else bincode.
pub fn decode_plan_file(bytes: &[u8], path: &Path) -> Result<PlanFile, FileError> {
    let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
    if first == Some(&b'{') {
        return serde_json::from_slice(bytes).map_err(|source| FileError::Json {
            path: path.to_path_buf(),
            source,
        });
    }
    // The limit bounds what a length prefix may claim: without it a corrupt `snap` or
    // `message` length (up to 2⁶⁴) was allocated before it was read, and aborted the process.
    let config = bincode::config::standard().with_limit::<DECODE_LIMIT_BYTES>();
    let (file, used): (PlanFile, usize) = bincode::serde::decode_from_slice(bytes, config)
        .map_err(|source| FileError::Decode {
            path: path.to_path_buf(),
            source,
        })?;
    if used != bytes.len() {
        return Err(FileError::Trailing {
            path: path.to_path_buf(),
            extra: bytes.len() - used,
        });
    }
    Ok(file)
}

/// Writes `plan` to `path` in `format`.
pub fn write_plan(path: &Path, plan: &Plan, format: FileFormat) -> Result<(), FileError> {
    let bytes = encode_plan_file(&PlanFile::from(plan), format).map_err(|e| match e {
        EncodeFileError::Bincode(source) => FileError::Encode {
            path: path.to_path_buf(),
            source,
        },
        EncodeFileError::Json(source) => FileError::Json {
            path: path.to_path_buf(),
            source,
        },
    })?;
    std::fs::write(path, bytes).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a plan file (either format) from `path`.
pub fn read_plan_file(path: &Path) -> Result<PlanFile, FileError> {
    let bytes = std::fs::read(path).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode_plan_file(&bytes, path)
}

/// Reads a plan file and checks it into a [`Plan`] sample (header zero).
pub fn read_plan(path: &Path) -> Result<Plan, FileError> {
    Plan::try_from(read_plan_file(path)?).map_err(|source| FileError::Plan {
        path: path.to_path_buf(),
        source,
    })
}

/// A start state as JSON: `{"q": [9 numbers]}`, optionally with `"v"` and `"a"` (default
/// zeros).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFile {
    /// Configuration.
    pub q: [f64; NQ],
    /// Velocity (default zeros).
    #[serde(default)]
    pub v: [f64; NQ],
    /// Acceleration (default zeros).
    #[serde(default)]
    pub a: [f64; NQ],
}

/// Reads a [`StartFile`].
pub fn read_start(path: &Path) -> Result<StartFile, FileError> {
    let bytes = std::fs::read(path).map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|source| FileError::Json {
        path: path.to_path_buf(),
        source,
    })
}
