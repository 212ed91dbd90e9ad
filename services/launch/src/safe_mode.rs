//! `[safe_mode]` of a scenario: the physics' safe stop (`aerobot-physics --safe-stop`).
//!
//! ```toml
//! [safe_mode]
//! stop = "lock"   # "ramp" (default): decelerate every joint from its velocity, then hold;
//!                 # "lock": brake at the pose of the safe-mode entry (before 2026-12-17)
//! ```

use serde::Deserialize;

/// `[safe_mode]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SafeModeOptions {
    /// The braking law. Default `ramp`.
    #[serde(default)]
    pub stop: SafeStop,
}

/// `[safe_mode] stop`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SafeStop {
    /// A controlled stop along the current motion, then hold (the default).
    #[default]
    Ramp,
    /// The brake before 2026-12-17: every joint braked at its entry position.
    Lock,
}

impl SafeModeOptions {
    /// The physics arguments: `--safe-stop lock` for the lock brake, nothing for the default
    /// (the command line of a scenario without `[safe_mode]` is unchanged).
    pub fn physics_args(&self) -> Vec<String> {
        match self.stop {
            SafeStop::Ramp => Vec::new(),
            SafeStop::Lock => vec!["--safe-stop".into(), "lock".into()],
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use crate::paths::RunPaths;
    use crate::process::Process;
    use crate::scenario::Scenario;
    use std::path::Path;

    fn physics_args(extra: &str) -> Result<Vec<String>, String> {
        let text = format!("name = \"x\"\nduration = 1.0\n{extra}");
        let s = Scenario::parse(&text, Path::new("test.toml")).map_err(|e| e.to_string())?;
        Ok(Process::Physics.args(&s, &RunPaths::new(Path::new("out"), "x"), "u.urdf"))
    }

    #[test]
    fn the_lock_stop_reaches_the_physics_and_the_default_adds_nothing() {
        let default = physics_args("").unwrap();
        assert!(!default.iter().any(|a| a == "--safe-stop"), "{default:?}");
        assert_eq!(
            physics_args("[safe_mode]\nstop = \"ramp\"\n").unwrap(),
            default
        );
        let lock = physics_args("[safe_mode]\nstop = \"lock\"\n").unwrap();
        let at = lock.iter().position(|a| a == "--safe-stop").unwrap();
        assert_eq!(lock[at + 1], "lock");
        let err = physics_args("[safe_mode]\nstop = \"slam\"\n").unwrap_err();
        assert!(err.contains("unknown variant `slam`"), "{err}");
        let err = physics_args("[safe_mode]\nbrake = \"lock\"\n").unwrap_err();
        assert!(err.contains("unknown field `brake`"), "{err}");
    }
}
