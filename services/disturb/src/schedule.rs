//! Push schedules: a TOML file of `[[push]]` tables with the fields of `aerobot-disturb push`.
//!
//! ```toml
//! [[push]]
//! link = "torso"
//! point = "hip"
//! fx = 300
//! duration = 0.2
//! at = 2.5
//!
//! [[push]]
//! link = "torso"
//! point = "0.0,0.3"
//! fx = -150
//! fz = 20
//! duration = 0.02
//! profile = "impulse"
//! delay = 1.0
//! id = 7
//! ```

use std::path::{Path, PathBuf};

use aerobot_model::Model;
use aerobot_msgs::Disturbance;
use serde::Deserialize;

use crate::push::{Limits, PushError, PushSpec, Style, build_disturbance};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleFile {
    #[serde(default)]
    push: Vec<PushSpec>,
}

/// Failure of [`parse_schedule`] / [`load_schedule`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    /// The file could not be read.
    #[error("cannot read schedule {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error, as text.
        message: String,
    },
    /// The file is not valid TOML, or a table has an unknown, missing or mistyped field.
    #[error("{path}: {location}{message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// `[[push]] #n, field `x`, line l: ` as far as it could be determined.
        location: String,
        /// The TOML parser's message (with the offending line).
        message: String,
    },
    /// The file has no `[[push]]` table.
    #[error("{path}: no [[push]] table; expected at least one")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A push is invalid.
    #[error("{path}: [[push]] #{index}: {source}")]
    Push {
        /// The file.
        path: PathBuf,
        /// 1-based position of the `[[push]]` table in the file.
        index: usize,
        /// What is wrong.
        source: PushError,
    },
}

/// Where in `text` the byte offset `at` is: 1-based line, the `[[push]]` table it belongs to
/// (1-based, counting `[[push]]` header lines before it), and the key of a `key = value` line.
fn locate(text: &str, at: usize) -> String {
    let at = at.min(text.len());
    let before = &text[..at];
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    // Headers up to and including the offending line (an error about a whole table points at
    // its header).
    let push_index = text[..line_start + line.len()]
        .lines()
        .filter(|l| l.trim() == "[[push]]")
        .count();
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let mut out = String::new();
    if push_index > 0 {
        out.push_str(&format!("[[push]] #{push_index}, "));
    }
    if let Some(k) = key {
        out.push_str(&format!("field `{k}`, "));
    }
    out.push_str(&format!("line {line_no}: "));
    out
}

/// Parses and validates a schedule: every push through [`build_disturbance`] (fields named as
/// in the file), the default id of the n-th push being n. `path` only names the file in
/// errors.
pub fn parse_schedule(
    text: &str,
    path: &Path,
    model: &Model,
    limits: &Limits,
) -> Result<Vec<Disturbance>, ScheduleError> {
    let file: ScheduleFile = toml::from_str(text).map_err(|e| ScheduleError::Toml {
        path: path.to_path_buf(),
        location: e.span().map(|s| locate(text, s.start)).unwrap_or_default(),
        message: e.message().trim_end().to_owned(),
    })?;
    if file.push.is_empty() {
        return Err(ScheduleError::Empty {
            path: path.to_path_buf(),
        });
    }
    file.push
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            let index = i + 1;
            let default_id = u32::try_from(index).unwrap_or(u32::MAX);
            build_disturbance(spec, model, limits, default_id, Style::Toml).map_err(|source| {
                ScheduleError::Push {
                    path: path.to_path_buf(),
                    index,
                    source,
                }
            })
        })
        .collect()
}

/// Reads `path` and [`parse_schedule`]s it.
pub fn load_schedule(
    path: &Path,
    model: &Model,
    limits: &Limits,
) -> Result<Vec<Disturbance>, ScheduleError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScheduleError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse_schedule(&text, path, model, limits)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_model::{LoadOptions, model_from_str};
    use aerobot_msgs::StartMode;

    fn model() -> Model {
        use aerobot_test_support::urdf;
        model_from_str(urdf::TEXT, urdf::PATH, &LoadOptions::default()).unwrap()
    }

    fn parse(text: &str) -> Result<Vec<Disturbance>, ScheduleError> {
        parse_schedule(text, Path::new("pushes.toml"), &model(), &Limits::default())
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    const GOOD: &str = r#"
[[push]]
link = "torso"
point = "hip"
fx = 300
duration = 0.2
at = 2.5

[[push]]
link = "head"
point = "0.0,0.1"
fx = -150.5
fz = 20
duration = 0.02
profile = "impulse"
delay = 1.0
id = 7

[[push]]
link = "torso"
point = "com"
fx = 50
duration = 1.0
profile = "sine"
frequency = 2.0
"#;

    #[test]
    fn a_schedule_becomes_one_sample_per_push() {
        let pushes = parse(GOOD).unwrap();
        assert_eq!(pushes.len(), 3);
        assert_eq!(pushes[0].id, 1, "default id = position");
        assert_eq!(
            pushes[0].force,
            [300.0, 0.0],
            "integer TOML values are accepted"
        );
        assert_eq!(pushes[0].start_mode(), Ok(StartMode::AtSimTime));
        assert_eq!(pushes[0].start_ns, 2_500_000_000);
        assert_eq!(pushes[1].id, 7);
        assert_eq!(pushes[1].link_name(), Ok("head"));
        assert_eq!(pushes[1].point, [0.0, 0.1]);
        assert_eq!(pushes[1].force, [-150.5, 20.0]);
        assert_eq!(pushes[1].start_mode(), Ok(StartMode::AfterReceipt));
        assert_eq!(
            (pushes[1].start_ns, pushes[1].duration_ns),
            (1_000_000_000, 20_000_000)
        );
        assert_eq!(pushes[2].id, 3);
        assert_eq!(pushes[2].frequency_hz, 2.0);
        assert!((pushes[2].point[1] - 0.22).abs() < 1e-12);
    }

    #[test]
    fn unknown_fields_are_named_with_the_push() {
        let text = GOOD.replacen("fz = 20", "fzz = 20", 1);
        let msg = err(&text);
        assert!(
            msg.starts_with("pushes.toml: [[push]] #2, field `fzz`, line 13: unknown field `fzz`"),
            "{msg}"
        );
        let msg = err(&format!("title = \"x\"\n{GOOD}"));
        assert!(
            msg.starts_with("pushes.toml: field `title`, line 1: unknown field `title`"),
            "{msg}"
        );
    }

    #[test]
    fn mistyped_and_missing_fields_are_named() {
        let text = GOOD.replacen("fx = 300", "fx = \"300\"", 1);
        let msg = err(&text);
        assert!(
            msg.starts_with("pushes.toml: [[push]] #1, field `fx`, line 5: invalid type: string"),
            "{msg}"
        );
        let text = GOOD.replacen("profile = \"impulse\"", "profile = \"kick\"", 1);
        let msg = err(&text);
        assert!(
            msg.contains("[[push]] #2, field `profile`") && msg.contains("unknown variant `kick`"),
            "{msg}"
        );
        let text = GOOD.replacen("duration = 1.0\n", "", 1);
        let msg = err(&text);
        assert!(
            msg.contains("[[push]] #3") && msg.contains("missing field `duration`"),
            "{msg}"
        );
    }

    #[test]
    fn invalid_values_name_the_file_the_push_and_the_field() {
        let text = GOOD.replacen("fx = -150.5", "fx = nan", 1);
        assert_eq!(
            err(&text),
            "pushes.toml: [[push]] #2: field `fx` is NaN; expected a finite number"
        );
        let text = GOOD.replacen("frequency = 2.0", "frequency = -1.0", 1);
        assert_eq!(
            err(&text),
            "pushes.toml: [[push]] #3: field `frequency` is -1 Hz; expected > 0"
        );
        let text = GOOD.replacen("delay = 1.0", "delay = 1.0\nat = 3.0", 1);
        assert_eq!(
            err(&text),
            "pushes.toml: [[push]] #2: field `delay` and field `at` are mutually exclusive; \
             give one (or neither: start on receipt)"
        );
        let text = GOOD.replacen("link = \"head\"", "link = \"hed\"", 1);
        assert!(
            err(&text).starts_with(
                "pushes.toml: [[push]] #2: field `link` is \"hed\", which is not a link of the URDF"
            ),
            "{}",
            err(&text)
        );
        let text = GOOD.replacen("fx = 50", "fx = 5000", 1);
        assert!(err(&text).contains("exceeds the interlock limit of 1000 N"));
    }

    #[test]
    fn empty_and_broken_files_are_errors() {
        assert_eq!(
            err(""),
            "pushes.toml: no [[push]] table; expected at least one"
        );
        let msg = err("[[push]\nlink = 1");
        assert!(msg.starts_with("pushes.toml: "), "{msg}");
        let missing = load_schedule(
            Path::new("/nonexistent/pushes.toml"),
            &model(),
            &Limits::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            missing.starts_with("cannot read schedule /nonexistent/pushes.toml: "),
            "{missing}"
        );
    }
}
