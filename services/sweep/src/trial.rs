//! One trial: write its scenario, run it with the real process set (`aerobot-launch run`), turn
//! the recording into its summary (`aerobot-record report`), judge the summary, and delete the
//! bulky outputs (recording, time series, figures) so a sweep of hundreds of runs stays small.
//!
//! A trial's folder `TRIALS/<name>/` keeps `scenario.toml`, `summary.json`, `launch.log`,
//! `report.log`, `events.jsonl` and the process logs.
//!
//! Lockstep integrity: the physics process steps on without the controller's answer when it
//! waited longer than its `--lockstep-wait-ms` (10 s) — e.g. for a TO plan that takes that long
//! on a loaded machine — and the run then depends on the machine's load. The physics' own
//! summary (`logs/physics.summary.json`) counts those steps in `missed_commands`; the trial
//! reports it ([`TrialRun::missed_commands`]) so the sweep can rerun such a trial.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::plan::{Controller, PushSpec, scenario_text};
use crate::verdict::{Verdict, VerdictError};

/// What a trial runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSpec {
    /// Run name: scenario `name`, output folder and iceoryx2 prefix (short: see
    /// [`MAX_NAME_LEN`]).
    pub name: String,
    /// The controller.
    pub controller: Controller,
    /// The push (`None`: the unpushed reference run).
    pub push: Option<PushSpec>,
}

/// Longest run name the sweep uses (short folder names; any scenario name up to 64
/// characters runs since the iceoryx2 prefix is a hash, `aerobot_transport::run_prefix`).
pub const MAX_NAME_LEN: usize = 24;

/// A trial that ran to its verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialRun {
    /// The verdict.
    pub verdict: Verdict,
    /// Wall time of launch + report (s).
    pub wall_s: f64,
    /// Steps physics took without the controller's answer (lockstep lost when > 0); `None`
    /// when the physics summary is missing or unreadable.
    pub missed_commands: Option<u64>,
    /// The trial's folder.
    pub dir: PathBuf,
}

/// The fields of the physics' `logs/physics.summary.json` the sweep reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct PhysicsSummary {
    /// Steps without a fresh answer from the controller.
    #[serde(default)]
    pub missed_commands: Option<u64>,
}

/// `missed_commands` of the physics summary in the trial folder `dir`, if it can be read.
pub fn missed_commands(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("logs/physics.summary.json")).ok()?;
    serde_json::from_str::<PhysicsSummary>(&text)
        .ok()?
        .missed_commands
}

/// Why a trial could not be run or judged (the machinery failed; the robot falling is a
/// verdict, not an error).
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// The trial's folder or scenario could not be prepared.
    #[error("cannot prepare {path}: {source}")]
    Prepare {
        /// File or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A tool could not be started.
    #[error("cannot start {program}: {source}")]
    Spawn {
        /// The binary.
        program: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `aerobot-launch run` exited non-zero.
    #[error("aerobot-launch failed ({status}); see {log}")]
    Launch {
        /// Exit status.
        status: std::process::ExitStatus,
        /// Its output.
        log: PathBuf,
    },
    /// `aerobot-record report` exited non-zero.
    #[error("aerobot-record report failed ({status}): {last_line}; see {log}")]
    Report {
        /// Exit status.
        status: std::process::ExitStatus,
        /// The last line of its error output.
        last_line: String,
        /// Its error output.
        log: PathBuf,
    },
    /// The summary could not be judged.
    #[error(transparent)]
    Verdict(#[from] VerdictError),
    /// The run lost lockstep (physics stepped on without the controller) in every attempt.
    #[error(
        "lost lockstep in {attempts} attempts ({missed} steps without the controller's answer: \
         physics waited longer than its --lockstep-wait-ms, e.g. for a slow plan); see {log}"
    )]
    LockstepLost {
        /// Attempts made.
        attempts: u32,
        /// Missed commands of the last attempt.
        missed: u64,
        /// The physics log of the last attempt.
        log: PathBuf,
    },
    /// A bulky output could not be deleted.
    #[error("cannot delete {path}: {source}")]
    Cleanup {
        /// File or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl TrialError {
    /// The log that explains the failure, if one does.
    pub fn log(&self) -> Option<&Path> {
        match self {
            TrialError::Launch { log, .. }
            | TrialError::Report { log, .. }
            | TrialError::LockstepLost { log, .. } => Some(log),
            _ => None,
        }
    }
}

/// Runs trials (the real process set in [`ProcessRunner`]; a model in the tests).
pub trait Runner: Sync {
    /// Runs `spec` to its verdict.
    fn run(&self, spec: &TrialSpec) -> Result<TrialRun, TrialError>;
}

/// The tools and folders of real trials.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessRunner {
    /// Folder of the `aerobot-*` release binaries.
    pub bin_dir: PathBuf,
    /// Robot description (passed to the launcher and the report).
    pub urdf: PathBuf,
    /// The plant file of every trial (`aerobot-launch run --plant`); `None`: the ideal plant.
    pub plant: Option<PathBuf>,
    /// The push limits of every trial (`aerobot-launch run --push-limits`); `None`: the
    /// scenario's (`model`).
    pub push_limits: Option<String>,
    /// Where the trial folders go.
    pub trials_dir: PathBuf,
    /// Wall-time limit of one launcher run (s).
    pub timeout_s: f64,
    /// Keep recordings, time series and figures.
    pub keep_outputs: bool,
}

impl ProcessRunner {
    /// The folder of trial `name`.
    pub fn trial_dir(&self, name: &str) -> PathBuf {
        self.trials_dir.join(name)
    }

    fn launch(&self, spec: &TrialSpec, dir: &Path) -> Result<(), TrialError> {
        let scenario = dir.join("scenario.toml");
        let text = scenario_text(&spec.name, &spec.controller, spec.push.as_ref());
        std::fs::write(&scenario, text).map_err(|source| TrialError::Prepare {
            path: scenario.clone(),
            source,
        })?;
        let log_path = dir.join("launch.log");
        let prepare = |source| TrialError::Prepare {
            path: log_path.clone(),
            source,
        };
        let log = File::create(&log_path).map_err(prepare)?;
        let log_err = log.try_clone().map_err(prepare)?;
        let program = self.bin_dir.join("aerobot-launch");
        let mut command = Command::new(&program);
        command
            .arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(&self.trials_dir)
            .arg("--bin-dir")
            .arg(&self.bin_dir)
            .arg("--urdf")
            .arg(&self.urdf)
            .arg("--timeout")
            .arg(self.timeout_s.to_string());
        if let Some(plant) = &self.plant {
            command.arg("--plant").arg(plant);
        }
        if let Some(limits) = &self.push_limits {
            command.arg("--push-limits").arg(limits);
        }
        let status = command
            .stdin(Stdio::null())
            .stdout(log)
            .stderr(log_err)
            .status()
            .map_err(|source| TrialError::Spawn {
                program: program.clone(),
                source,
            })?;
        if !status.success() {
            return Err(TrialError::Launch {
                status,
                log: log_path,
            });
        }
        Ok(())
    }

    fn report(&self, spec: &TrialSpec, dir: &Path) -> Result<(), TrialError> {
        let log_path = dir.join("report.log");
        let log = File::create(&log_path).map_err(|source| TrialError::Prepare {
            path: log_path.clone(),
            source,
        })?;
        let program = self.bin_dir.join("aerobot-record");
        let status = Command::new(&program)
            .arg("report")
            .arg(dir.join("recording.mcap"))
            .arg("--out")
            .arg(dir)
            .arg("--name")
            .arg(&spec.name)
            .arg("--urdf")
            .arg(&self.urdf)
            .stdin(Stdio::null())
            // The one-line JSON it prints is summary.json's gist: not needed.
            .stdout(Stdio::null())
            .stderr(log)
            .status()
            .map_err(|source| TrialError::Spawn {
                program: program.clone(),
                source,
            })?;
        if !status.success() {
            let last_line = std::fs::read_to_string(&log_path)
                .ok()
                .and_then(|t| t.lines().last().map(str::to_string))
                .unwrap_or_default();
            return Err(TrialError::Report {
                status,
                last_line,
                log: log_path,
            });
        }
        Ok(())
    }
}

/// Deletes the bulky outputs of a judged trial in `dir`: every `recording*.mcap`, `csv/`,
/// `timeseries.csv`, `figure.svg` and `figure.png`.
pub fn delete_bulky_outputs(dir: &Path) -> Result<(), TrialError> {
    let cleanup = |path: &Path| {
        let path = path.to_path_buf();
        move |source| TrialError::Cleanup { path, source }
    };
    let entries = std::fs::read_dir(dir).map_err(cleanup(dir))?;
    for entry in entries {
        let entry = entry.map_err(cleanup(dir))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let path = entry.path();
        let recording = name.starts_with("recording") && name.ends_with(".mcap");
        if recording || matches!(&*name, "timeseries.csv" | "figure.svg" | "figure.png") {
            std::fs::remove_file(&path).map_err(cleanup(&path))?;
        } else if name == "csv" && path.is_dir() {
            std::fs::remove_dir_all(&path).map_err(cleanup(&path))?;
        }
    }
    Ok(())
}

impl Runner for ProcessRunner {
    fn run(&self, spec: &TrialSpec) -> Result<TrialRun, TrialError> {
        let start = Instant::now();
        let dir = self.trial_dir(&spec.name);
        // A folder left by an earlier sweep must not lend this trial its summary.
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|source| TrialError::Prepare {
                path: dir.clone(),
                source,
            })?;
        }
        std::fs::create_dir_all(&dir).map_err(|source| TrialError::Prepare {
            path: dir.clone(),
            source,
        })?;
        self.launch(spec, &dir)?;
        self.report(spec, &dir)?;
        // The launcher numbers a scenario's pushes from 1.
        let verdict = Verdict::read(&dir.join("summary.json"), spec.push.map(|_| 1))?;
        if !self.keep_outputs {
            delete_bulky_outputs(&dir)?;
        }
        Ok(TrialRun {
            verdict,
            wall_s: start.elapsed().as_secs_f64(),
            missed_commands: missed_commands(&dir),
            dir,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulky_outputs_go_and_the_summary_and_logs_stay() {
        let dir = std::env::temp_dir().join(format!("aerobot-sweep-clean-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("csv")).expect("mkdir");
        std::fs::create_dir_all(dir.join("logs")).expect("mkdir");
        let gone = [
            "recording.mcap",
            "recording.r1.mcap",
            "timeseries.csv",
            "figure.svg",
            "figure.png",
            "csv/sensor.csv",
        ];
        let kept = [
            "summary.json",
            "recording.summary.json",
            "launch.log",
            "report.log",
            "events.jsonl",
            "scenario.toml",
            "logs/physics.log",
        ];
        for f in gone.iter().chain(&kept) {
            std::fs::write(dir.join(f), "x").expect("write");
        }
        delete_bulky_outputs(&dir).expect("cleanup");
        for f in gone {
            assert!(!dir.join(f).exists(), "{f} remains");
        }
        assert!(!dir.join("csv").exists());
        for f in kept {
            assert!(dir.join(f).exists(), "{f} deleted");
        }
        std::fs::remove_dir_all(&dir).expect("rm");
    }

    #[test]
    fn missed_commands_come_from_the_physics_summary() {
        let dir = std::env::temp_dir().join(format!("aerobot-sweep-missed-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("logs")).expect("mkdir");
        assert_eq!(missed_commands(&dir), None);
        std::fs::write(
            dir.join("logs/physics.summary.json"),
            r#"{"end": "Duration", "missed_commands": 333, "outage_ticks": 333, "steps": 6500}"#,
        )
        .expect("write");
        assert_eq!(missed_commands(&dir), Some(333));
        std::fs::remove_dir_all(&dir).expect("rm");
    }
}
