//! Lockstep throughput: how fast the deterministic runs behind `launch/run.sh`, the
//! push-recovery sweep and any Monte-Carlo study advance. Each scenario is run through
//! `aerobot-launch run` (lockstep, the whole process set, recording included) and timed two
//! ways: the stepping alone (the launcher's `go` event to the physics' `finished` event, from
//! the run's `events.jsonl`) and the whole run (launch, stepping, teardown, as a user waits
//! for it). Both are given as simulated seconds per wall second.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use serde::{Deserialize, Serialize};

/// The scenarios timed by default: a TSID stand-up, the TO stand-up and a pushed run.
pub const DEFAULT_SCENARIOS: [&str; 3] = [
    "launch/scenarios/tsid-slow.toml",
    "launch/scenarios/to.toml",
    "launch/scenarios/improved-slow-push.toml",
];

/// One timed run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LockstepRun {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Simulated time stepped, s.
    pub sim_s: f64,
    /// Wall time from `go` to the physics' end, s.
    pub stepping_wall_s: f64,
    /// Wall time of the whole `aerobot-launch run`, s.
    pub total_wall_s: f64,
}

impl LockstepRun {
    /// Simulated s per wall s while stepping.
    pub fn stepping_speed(&self) -> f64 {
        self.sim_s / self.stepping_wall_s
    }

    /// Simulated s per wall s of the whole run.
    pub fn total_speed(&self) -> f64 {
        self.sim_s / self.total_wall_s
    }

    /// Wall µs per simulated 1 ms tick while stepping.
    pub fn us_per_tick(&self) -> f64 {
        self.stepping_wall_s / (self.sim_s * 1e3) * 1e6
    }
}

/// Why a lockstep run could not be timed.
#[derive(Debug, thiserror::Error)]
pub enum LockstepError {
    /// The launcher could not be run or failed.
    #[error("aerobot-launch run {scenario}: {message}")]
    Launch {
        /// Scenario.
        scenario: PathBuf,
        /// Why.
        message: String,
    },
    /// The run's events lack `go` or `finished`.
    #[error("{events}: {message}")]
    Events {
        /// The events file.
        events: PathBuf,
        /// What is missing.
        message: String,
    },
}

/// `(wall_s of go, wall_s and sim_s of the physics' finished)` from an `events.jsonl`.
pub fn stepping_window(events: &str) -> Option<(f64, f64, f64)> {
    let mut go = None;
    let mut fin = None;
    for line in events.lines() {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        let wall = v["wall_s"].as_f64();
        match (v["event"].as_str(), v["process"].as_str()) {
            (Some("go"), _) => go = wall,
            (Some("finished"), Some("physics")) => fin = wall.zip(v["sim_s"].as_f64()),
            _ => {}
        }
    }
    let (g, (f, sim)) = (go?, fin?);
    (f > g).then_some((g, f, sim))
}

/// Runs `scenario` in lockstep under `out` and times it.
pub fn time_scenario(
    bin_dir: &Path,
    scenario: &Path,
    out: &Path,
) -> Result<LockstepRun, LockstepError> {
    let fail = |message: String| LockstepError::Launch {
        scenario: scenario.to_path_buf(),
        message,
    };
    let started = Instant::now();
    let o = Command::new(bin_dir.join("aerobot-launch"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .arg("--bin-dir")
        .arg(bin_dir)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| fail(e.to_string()))?;
    let total_wall_s = started.elapsed().as_secs_f64();
    if !o.status.success() {
        return Err(fail(format!(
            "{}: {}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )));
    }
    let report: serde_json::Value = serde_json::from_slice(&o.stdout)
        .map_err(|e| fail(format!("its report is not JSON: {e}")))?;
    let run_dir = PathBuf::from(report["run"].as_str().unwrap_or_default());
    let events = run_dir.join("events.jsonl");
    let text = std::fs::read_to_string(&events).map_err(|e| LockstepError::Events {
        events: events.clone(),
        message: e.to_string(),
    })?;
    let (go, fin, sim_s) = stepping_window(&text).ok_or_else(|| LockstepError::Events {
        events: events.clone(),
        message: "no `go` followed by the physics' `finished`".into(),
    })?;
    Ok(LockstepRun {
        scenario: scenario.to_path_buf(),
        sim_s,
        stepping_wall_s: fin - go,
        total_wall_s,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_stepping_window_is_read_from_the_events() {
        let ev = r#"{"detail":"pid 1","event":"started","process":"record","sim_s":null,"wall_s":0.0005}
{"detail":"","event":"go","process":"launch","sim_s":0.0,"wall_s":0.628}
{"detail":"duration reached","event":"finished","process":"physics","sim_s":6.5,"wall_s":1.4396}"#;
        let (g, f, sim) = stepping_window(ev).unwrap();
        assert_eq!((g, f, sim), (0.628, 1.4396, 6.5));
        let r = LockstepRun {
            scenario: "x".into(),
            sim_s: sim,
            stepping_wall_s: f - g,
            total_wall_s: 2.0,
        };
        assert!((r.stepping_speed() - 6.5 / 0.8116).abs() < 1e-9);
        assert!((r.us_per_tick() - 0.8116 / 6500.0 * 1e6).abs() < 1e-6);
        assert!(stepping_window(r#"{"event":"go","process":"launch","wall_s":1.0}"#).is_none());
    }
}
