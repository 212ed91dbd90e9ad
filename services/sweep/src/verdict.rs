//! A trial's verdict, read from the `summary.json` that `aerobot-record report` writes.
//!
//! Only the fields the verdict needs are read; every other field is ignored, so fields added
//! to the summary later do not break the sweep. Survived = the run's `success` (both contacts
//! kept on every tick, no tip) and the push's entry in `pushes[]` `survived` (no contact lost,
//! no tip in its recovery window), and — when the summary has them — the entry's
//! `posture_recovered` and `drift_settled` too.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The fields of `summary.json` the sweep reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RunSummary {
    /// Both contacts kept on every tick and no tip.
    pub success: bool,
    /// Tipped at some tick.
    #[serde(default)]
    pub tipped: Option<bool>,
    /// The pushes physics applied.
    #[serde(default)]
    pub pushes: Vec<PushEntry>,
}

/// One entry of `summary.json`'s `pushes[]` (fields the sweep reads).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PushEntry {
    /// The disturbance request's id (the launcher numbers a scenario's pushes from 1).
    pub id: u32,
    /// No contact lost and no tip from the push's start to the end of its recovery window.
    pub survived: bool,
    /// Applied force of largest magnitude `[f_x, f_z]` (N).
    #[serde(default)]
    pub peak_force_n: Option<[f64; 2]>,
    /// Transferred impulse `[J_x, J_z]` (N s).
    #[serde(default)]
    pub impulse_ns: Option<[f64; 2]>,
    /// Largest posture joint change over the recovery window (rad).
    #[serde(default)]
    pub posture_return_error_rad: Option<f64>,
    /// How far the hip rolled over the recovery window (m).
    #[serde(default)]
    pub hip_drift_x_m: Option<f64>,
    /// Posture back within its tolerance (required when present).
    #[serde(default)]
    pub posture_recovered: Option<bool>,
    /// Wheel drift settled (required when present).
    #[serde(default)]
    pub drift_settled: Option<bool>,
}

/// Why a summary cannot be judged (a machinery failure, not the robot falling).
#[derive(Debug, thiserror::Error)]
pub enum VerdictError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not JSON, or a needed field missing or of the wrong type.
    #[error("{path}: {source}")]
    Parse {
        /// File.
        path: PathBuf,
        /// serde_json's message (names the field).
        source: serde_json::Error,
    },
    /// The trial had a push but the summary has no entry for it (physics never applied it).
    #[error("{path}: pushes[] has no entry with id {id}: the push was not applied")]
    NoPush {
        /// File.
        path: PathBuf,
        /// The push id looked for.
        id: u32,
    },
}

/// The verdict of one trial, with what it was made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Verdict {
    /// Everything below that exists is true.
    pub survived: bool,
    /// The run's `success`.
    pub success: bool,
    /// The run's `tipped`, if reported.
    pub tipped: Option<bool>,
    /// The push entry's `survived` (`None`: no push in the trial).
    pub push_survived: Option<bool>,
    /// The push entry's `posture_recovered`, if the summary has it.
    pub posture_recovered: Option<bool>,
    /// The push entry's `drift_settled`, if the summary has it.
    pub drift_settled: Option<bool>,
    /// Applied peak `f_x` (N).
    pub peak_fx_n: Option<f64>,
    /// Applied impulse `J_x` (N s).
    pub impulse_x_ns: Option<f64>,
    /// Posture return error (rad).
    pub posture_return_error_rad: Option<f64>,
    /// Hip drift (m).
    pub hip_drift_x_m: Option<f64>,
}

impl Verdict {
    /// Judges `summary`; `push_id` is the trial's push (`None`: an unpushed reference run,
    /// judged by `success` alone). `path` names the file in errors.
    pub fn judge(
        summary: &RunSummary,
        push_id: Option<u32>,
        path: &Path,
    ) -> Result<Verdict, VerdictError> {
        let push = match push_id {
            None => None,
            Some(id) => Some(summary.pushes.iter().find(|p| p.id == id).ok_or_else(|| {
                VerdictError::NoPush {
                    path: path.to_path_buf(),
                    id,
                }
            })?),
        };
        let push_ok = push.is_none_or(|p| {
            p.survived && p.posture_recovered != Some(false) && p.drift_settled != Some(false)
        });
        Ok(Verdict {
            survived: summary.success && push_ok,
            success: summary.success,
            tipped: summary.tipped,
            push_survived: push.map(|p| p.survived),
            posture_recovered: push.and_then(|p| p.posture_recovered),
            drift_settled: push.and_then(|p| p.drift_settled),
            peak_fx_n: push.and_then(|p| p.peak_force_n).map(|f| f[0]),
            impulse_x_ns: push.and_then(|p| p.impulse_ns).map(|j| j[0]),
            posture_return_error_rad: push.and_then(|p| p.posture_return_error_rad),
            hip_drift_x_m: push.and_then(|p| p.hip_drift_x_m),
        })
    }

    /// Reads `path` (a run's `summary.json`) and judges it.
    pub fn read(path: &Path, push_id: Option<u32>) -> Result<Verdict, VerdictError> {
        let text = std::fs::read_to_string(path).map_err(|source| VerdictError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let summary: RunSummary =
            serde_json::from_str(&text).map_err(|source| VerdictError::Parse {
                path: path.to_path_buf(),
                source,
            })?;
        Verdict::judge(&summary, push_id, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn judge(json: &str, push: Option<u32>) -> Result<Verdict, VerdictError> {
        let s: RunSummary = serde_json::from_str(json).map_err(|source| VerdictError::Parse {
            path: "summary.json".into(),
            source,
        })?;
        Verdict::judge(&s, push, Path::new("summary.json"))
    }

    const TODAY: &str = r#"{"name": "x", "success": true, "tipped": false, "new_field": [1, 2],
        "pushes": [{"id": 1, "start_s": 2.5, "end_s": 2.6, "peak_force_n": [-300.0, 0.0],
        "impulse_ns": [-30.0, 0.0], "survived": true, "posture_return_error_rad": 0.2,
        "hip_drift_x_m": -0.1, "recovery_end_s": 4.0, "estimate_error": {"peak": 3}}]}"#;

    #[test]
    fn todays_summary_is_read_and_unknown_fields_are_ignored() {
        let v = judge(TODAY, Some(1)).expect("verdict");
        assert!(v.survived);
        assert_eq!(v.push_survived, Some(true));
        assert_eq!((v.posture_recovered, v.drift_settled), (None, None));
        assert_eq!(v.peak_fx_n, Some(-300.0));
        assert_eq!(v.impulse_x_ns, Some(-30.0));
    }

    #[test]
    fn a_run_that_fails_later_is_not_survived() {
        let json = TODAY.replace(r#""success": true"#, r#""success": false"#);
        let v = judge(&json, Some(1)).expect("verdict");
        assert!(!v.survived);
        assert_eq!(v.push_survived, Some(true));
    }

    #[test]
    fn posture_and_drift_flags_are_required_when_present() {
        for (field, value, survived) in [
            ("posture_recovered", "false", false),
            ("drift_settled", "false", false),
            ("drift_settled", "true", true),
            ("posture_recovered", "null", true),
        ] {
            let json = TODAY.replace(
                r#""survived": true"#,
                &format!(r#""survived": true, "{field}": {value}"#),
            );
            let v = judge(&json, Some(1)).expect("verdict");
            assert_eq!(v.survived, survived, "{field} = {value}");
        }
    }

    #[test]
    fn a_missing_push_entry_is_an_error_and_the_reference_needs_none() {
        let json = r#"{"success": true, "pushes": []}"#;
        let e = judge(json, Some(1)).expect_err("no push");
        assert!(e.to_string().contains("no entry with id 1"), "{e}");
        assert!(judge(json, None).expect("reference").survived);
    }

    #[test]
    fn a_summary_without_success_names_the_field() {
        let e = judge(r#"{"pushes": []}"#, None).expect_err("no success");
        assert!(e.to_string().contains("success"), "{e}");
    }
}
