//! Scenario files (`launch/scenarios/*.toml`): what to run, validated before anything starts.
//!
//! ```toml
//! name = "hold"
//! duration = 5.0           # simulated seconds
//! clock = "lockstep"       # or "realtime"
//! start_pose = "sitting"   # or a JSON file {"q": [...]}
//!
//! [[motion]]               # sent with aerobot-ctl, started at simulated time `at`
//! at = 0.5
//! target = "stand"         # stand | sit | height (+ height = 0.8)
//! method = "to"            # to | tsid | tsid-improved
//! profile = "slow"         # slow | fast (TSID)
//!
//! [[push]]                 # sent with aerobot-disturb, applied at simulated time `at`
//! at = 2.0
//! link = "torso"
//! point = "hip"
//! fx = 100.0
//! duration = 0.2
//! ```
//! Unknown fields are errors; every error names the file and the field.

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Clock mode of the whole stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Clock {
    /// Deterministic, as fast as the machine goes.
    #[default]
    Lockstep,
    /// Wall-clock 1 kHz.
    Realtime,
}

impl Clock {
    /// The CLI spelling.
    pub fn as_arg(&self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Realtime => "realtime",
        }
    }
}

/// A motion of the scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// Start time (simulated s).
    pub at: f64,
    /// `stand`, `sit` or `height`.
    pub target: String,
    /// Hip height for `height` (m).
    pub height: Option<f64>,
    /// `to`, `tsid` or `tsid-improved`. Default `to`.
    #[serde(default = "default_method")]
    pub method: String,
    /// `slow` or `fast`. Default `slow`.
    #[serde(default = "default_profile")]
    pub profile: String,
}

fn default_method() -> String {
    "to".into()
}
fn default_profile() -> String {
    "slow".into()
}
fn default_link() -> String {
    "torso".into()
}
fn default_point() -> String {
    "hip".into()
}
fn default_push_profile() -> String {
    "step".into()
}

/// A push of the scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// Start time (simulated s).
    pub at: f64,
    /// URDF link. Default `torso`.
    #[serde(default = "default_link")]
    pub link: String,
    /// `hip`, `origin`, `com` or `x,z`. Default `hip`.
    #[serde(default = "default_point")]
    pub point: String,
    /// Horizontal force (N).
    pub fx: f64,
    /// Vertical force (N). Default 0.
    #[serde(default)]
    pub fz: f64,
    /// Duration (s).
    pub duration: f64,
    /// `step`, `ramp`, `sine` or `impulse`. Default `step`.
    #[serde(default = "default_push_profile")]
    pub profile: String,
    /// Sine frequency (Hz).
    pub frequency: Option<f64>,
}

/// What to write.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// Export the recording to CSV. Default true.
    #[serde(default = "yes")]
    pub csv: bool,
}

fn yes() -> bool {
    true
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs { csv: true }
    }
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (used for the output folder and the iceoryx2 prefix): letters, digits, `-`, `_`.
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Simulated duration (s).
    pub duration: f64,
    /// Clock mode. Default lockstep.
    #[serde(default)]
    pub clock: Clock,
    /// `sitting` or a JSON pose file. Default sitting.
    #[serde(default = "default_pose")]
    pub start_pose: String,
    /// Motions.
    #[serde(default)]
    pub motion: Vec<Motion>,
    /// Pushes.
    #[serde(default)]
    pub push: Vec<Push>,
    /// Outputs.
    #[serde(default)]
    pub outputs: Outputs,
}

fn default_pose() -> String {
    "sitting".into()
}

/// Why a scenario is rejected.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("cannot read scenario {path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax, unknown field or wrong type (toml's message names line and field).
    #[error("scenario {path}: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// toml's message.
        message: String,
    },
    /// A value out of range.
    #[error("scenario {path}: {field} = {value}: expected {expected}")]
    Field {
        /// File.
        path: PathBuf,
        /// Field path, e.g. `motion[1].at`.
        field: String,
        /// The value.
        value: String,
        /// What was expected.
        expected: String,
    },
}

/// Largest push the launcher accepts (N), the injector's default interlock.
pub const PUSH_INTERLOCK_N: f64 = 1000.0;

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scenario text (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        s.validate(path)?;
        Ok(s)
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let err = |field: String, value: String, expected: &str| ScenarioError::Field {
            path: path.to_path_buf(),
            field,
            value,
            expected: expected.to_string(),
        };
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            || self.name.len() > 40
        {
            return Err(err(
                "name".into(),
                format!("{:?}", self.name),
                "1 to 40 letters, digits, '-' or '_'",
            ));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(err(
                "duration".into(),
                self.duration.to_string(),
                "a simulated time in (0, 3600] s",
            ));
        }
        for (i, m) in self.motion.iter().enumerate() {
            if !(m.at.is_finite() && m.at >= 0.0 && m.at < self.duration) {
                return Err(err(
                    format!("motion[{i}].at"),
                    m.at.to_string(),
                    "a time in [0, duration) s",
                ));
            }
            if !matches!(m.target.as_str(), "stand" | "sit" | "height") {
                return Err(err(
                    format!("motion[{i}].target"),
                    format!("{:?}", m.target),
                    "\"stand\", \"sit\" or \"height\"",
                ));
            }
            match (m.target.as_str(), m.height) {
                ("height", Some(h)) if h.is_finite() && h > 0.0 && h < 3.0 => {}
                ("height", h) => {
                    return Err(err(
                        format!("motion[{i}].height"),
                        format!("{h:?}"),
                        "a hip height in (0, 3) m for target \"height\"",
                    ));
                }
                (_, Some(h)) => {
                    return Err(err(
                        format!("motion[{i}].height"),
                        h.to_string(),
                        "no height unless target = \"height\"",
                    ));
                }
                _ => {}
            }
            if !matches!(m.method.as_str(), "to" | "tsid" | "tsid-improved") {
                return Err(err(
                    format!("motion[{i}].method"),
                    format!("{:?}", m.method),
                    "\"to\", \"tsid\" or \"tsid-improved\"",
                ));
            }
            if !matches!(m.profile.as_str(), "slow" | "fast") {
                return Err(err(
                    format!("motion[{i}].profile"),
                    format!("{:?}", m.profile),
                    "\"slow\" or \"fast\"",
                ));
            }
        }
        for (i, p) in self.push.iter().enumerate() {
            if !(p.at.is_finite() && p.at >= 0.0 && p.at < self.duration) {
                return Err(err(
                    format!("push[{i}].at"),
                    p.at.to_string(),
                    "a time in [0, duration) s",
                ));
            }
            for (name, v) in [("fx", p.fx), ("fz", p.fz)] {
                if !v.is_finite() {
                    return Err(err(
                        format!("push[{i}].{name}"),
                        v.to_string(),
                        "a finite force (N)",
                    ));
                }
            }
            let f = p.fx.hypot(p.fz);
            if f > PUSH_INTERLOCK_N {
                return Err(err(
                    format!("push[{i}]"),
                    format!("|F| = {f:.1} N"),
                    "at most the 1000 N interlock",
                ));
            }
            if !(p.duration.is_finite() && p.duration > 0.0) {
                return Err(err(
                    format!("push[{i}].duration"),
                    p.duration.to_string(),
                    "a finite duration > 0 s",
                ));
            }
            if !matches!(p.profile.as_str(), "step" | "ramp" | "sine" | "impulse") {
                return Err(err(
                    format!("push[{i}].profile"),
                    format!("{:?}", p.profile),
                    "\"step\", \"ramp\", \"sine\" or \"impulse\"",
                ));
            }
            if p.profile == "sine" && !p.frequency.is_some_and(|f| f.is_finite() && f > 0.0) {
                return Err(err(
                    format!("push[{i}].frequency"),
                    format!("{:?}", p.frequency),
                    "a frequency > 0 Hz for a sine push",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, String> {
        Scenario::parse(text, Path::new("test.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn a_full_scenario_parses() {
        let s = parse(
            "name = \"x\"\nduration = 5.0\n[[motion]]\nat = 0.5\ntarget = \"stand\"\nmethod = \"tsid\"\nprofile = \"fast\"\n[[push]]\nat = 2.0\nfx = 300.0\nduration = 0.2\n",
        )
        .unwrap();
        assert_eq!(s.clock, Clock::Lockstep);
        assert_eq!(s.push[0].link, "torso");
        assert_eq!(s.motion[0].method, "tsid");
    }

    #[test]
    fn every_bad_field_is_named() {
        let cases = [
            (
                "name = \"x\"\nduration = 5.0\nspeed = 3\n",
                "unknown field `speed`",
            ),
            ("name = \"x\"\nduration = \"long\"\n", "duration"),
            (
                "name = \"x\"\nduration = -1.0\n",
                "duration = -1: expected a simulated time",
            ),
            ("name = \"x y\"\nduration = 1.0\n", "name = \"x y\""),
            (
                "name = \"x\"\nduration = 1.0\n[[motion]]\nat = 2.0\ntarget = \"stand\"\n",
                "motion[0].at = 2",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[motion]]\nat = 0.1\ntarget = \"jump\"\n",
                "motion[0].target = \"jump\"",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[motion]]\nat = 0.1\ntarget = \"height\"\n",
                "motion[0].height = None",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[push]]\nat = 0.1\nfx = 2000.0\nduration = 0.1\n",
                "1000 N interlock",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[push]]\nat = 0.1\nfx = nan\nduration = 0.1\n",
                "push[0].fx = NaN",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[push]]\nat = 0.1\nfx = 1.0\nduration = 0.1\nprofile = \"sine\"\n",
                "push[0].frequency",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[push]]\nat = 0.1\nfx = 1.0\nduration = 0.1\nlnk = \"torso\"\n",
                "unknown field `lnk`",
            ),
        ];
        for (text, expected) in cases {
            let e = parse(text).unwrap_err();
            assert!(e.contains(expected), "{text:?}: {e}");
            assert!(e.contains("test.toml"), "{e}");
        }
    }
}
