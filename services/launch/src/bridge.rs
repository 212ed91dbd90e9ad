//! The scenario's `[bridge]` table and the `aerobot-bridge` process it starts: the stack's
//! topics out to Zenoh, remote motion and push requests in (see `services/bridge`).
//!
//! ```toml
//! [bridge]
//! instance = "lab-robot"        # the <instance> of aerobot/<instance>/<topic>; default: name
//! topics = ["estimate", "controller_status", "heartbeat", "events"]   # the default (events: the run's events.jsonl lines)
//! rate_hz = 100.0               # newest sample each 10 ms; 1000 = every sample
//! accept = ["disturbance", "motion"]                        # the default; [] = none
//! max_requests_per_s = 20.0
//! interlock_n = 1000.0          # remote pushes' force interlock, N
//! # Zenoh: a JSON5 file beside the scenario, and/or these keys on top of it.
//! zenoh_config = "zenoh.json5"
//! mode = "peer"
//! listen = ["tcp/0.0.0.0:7447"]
//! connect = []
//! ```
//!
//! The bridge starts once the stack is up (after `go`), logs to `logs/bridge.log`, writes
//! `logs/bridge.summary.json` when it stops, and is stopped (SIGTERM) when the run ends. It is
//! not one of the supervised processes: if it dies the run goes on, and the launcher says so.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_requests::remote::{FORWARDABLE_TOPICS, REQUEST_KINDS};
use serde::Deserialize;

use crate::events::Events;
use crate::scenario::{Clock, ScenarioError};
use crate::{ENV_PREFIX, LaunchError, Run, io};

/// How long the bridge gets to create its ready file (opening a Zenoh session included).
pub const BRIDGE_READY_TIMEOUT: Duration = Duration::from_secs(30);

fn default_topics() -> Vec<String> {
    ["estimate", "controller_status", "heartbeat", "events"]
        .map(String::from)
        .to_vec()
}
fn default_accept() -> Vec<String> {
    REQUEST_KINDS.map(String::from).to_vec()
}
fn default_rate() -> f64 {
    100.0
}
fn default_requests() -> f64 {
    20.0
}

/// `[bridge]`: forward the stack over Zenoh.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeOptions {
    /// The `<instance>` of the keys (default: the scenario's name).
    #[serde(default)]
    pub instance: Option<String>,
    /// Topics forwarded.
    #[serde(default = "default_topics")]
    pub topics: Vec<String>,
    /// Forwarding rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Request types taken.
    #[serde(default = "default_accept")]
    pub accept: Vec<String>,
    /// Remote requests per second (and burst).
    #[serde(default = "default_requests")]
    pub max_requests_per_s: f64,
    /// Force interlock of remote pushes, N (default: aerobot-disturb's).
    #[serde(default)]
    pub interlock_n: Option<f64>,
    /// Zenoh JSON5 file, relative to the scenario's folder.
    #[serde(default)]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode.
    #[serde(default)]
    pub mode: Option<String>,
    /// Endpoints to listen on.
    #[serde(default)]
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    #[serde(default)]
    pub connect: Vec<String>,
}

impl BridgeOptions {
    /// Checks the table; errors name `bridge.<field>`.
    pub fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let err = |field: &str, value: String, expected: &str| ScenarioError::Field {
            path: path.to_path_buf(),
            field: format!("bridge.{field}"),
            value,
            expected: expected.to_string(),
        };
        for t in &self.topics {
            if !FORWARDABLE_TOPICS.contains(&t.as_str()) {
                return Err(err(
                    "topics",
                    format!("{t:?}"),
                    "estimate, controller_status, heartbeat or sensor",
                ));
            }
        }
        for a in &self.accept {
            if !REQUEST_KINDS.contains(&a.as_str()) {
                return Err(err("accept", format!("{a:?}"), "disturbance or motion"));
            }
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            return Err(err(
                "rate_hz",
                self.rate_hz.to_string(),
                "a rate in (0, 1000] Hz",
            ));
        }
        if !(self.max_requests_per_s.is_finite() && self.max_requests_per_s >= 1.0) {
            return Err(err(
                "max_requests_per_s",
                self.max_requests_per_s.to_string(),
                "a finite rate >= 1",
            ));
        }
        if let Some(f) = self.interlock_n
            && !(f.is_finite() && f > 0.0)
        {
            return Err(err("interlock_n", f.to_string(), "a finite force > 0 N"));
        }
        if let Some(i) = &self.instance
            && (i.is_empty()
                || !i
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'))
        {
            return Err(err(
                "instance",
                format!("{i:?}"),
                "letters, digits, '-' or '_' (one key segment)",
            ));
        }
        if let Some(f) = &self.zenoh_config {
            let full = path.parent().unwrap_or(Path::new(".")).join(f);
            if !full.is_file() {
                return Err(err(
                    "zenoh_config",
                    full.display().to_string(),
                    "a Zenoh JSON5 file (relative to the scenario's folder)",
                ));
            }
        }
        Ok(())
    }

    /// The bridge's command line for the run of scenario `name` (`scenario_dir`: where the
    /// scenario file is, for `zenoh_config`; `events`: the run's `events.jsonl`, followed for
    /// the topic `events`).
    pub fn args(
        &self,
        name: &str,
        clock: Clock,
        urdf: &str,
        scenario_dir: &Path,
        ready: &Path,
        summary: &Path,
        events: &Path,
    ) -> Vec<String> {
        let mut a = vec![
            "--instance".to_string(),
            self.instance.clone().unwrap_or_else(|| name.to_string()),
            "--clock".into(),
            match clock {
                Clock::Lockstep => "lockstep",
                Clock::Realtime => "realtime",
            }
            .into(),
            "--urdf".into(),
            urdf.to_string(),
            "--topics".into(),
            self.topics.join(","),
            "--rate-hz".into(),
            self.rate_hz.to_string(),
            "--accept".into(),
            if self.accept.is_empty() {
                "none".into()
            } else {
                self.accept.join(",")
            },
            "--max-requests-per-s".into(),
            self.max_requests_per_s.to_string(),
            "--ready-file".into(),
            ready.display().to_string(),
            "--summary".into(),
            summary.display().to_string(),
        ];
        if self.topics.iter().any(|t| t == "events") {
            a.extend(["--events".into(), events.display().to_string()]);
        }
        if let Some(f) = self.interlock_n {
            a.extend(["--interlock-n".into(), f.to_string()]);
        }
        if let Some(f) = &self.zenoh_config {
            a.extend([
                "--zenoh-config".into(),
                scenario_dir.join(f).display().to_string(),
            ]);
        }
        if let Some(m) = &self.mode {
            a.extend(["--mode".into(), m.clone()]);
        }
        for l in &self.listen {
            a.extend(["--listen".into(), l.clone()]);
        }
        for c in &self.connect {
            a.extend(["--connect".into(), c.clone()]);
        }
        a
    }
}

/// The running bridge; dropping it stops it (SIGTERM, then SIGKILL after 5 s).
#[derive(Debug)]
pub(crate) struct BridgeProc {
    child: Child,
}

impl Drop for BridgeProc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            match self.child.try_wait() {
                Ok(Some(_)) | Err(_) => break,
                Ok(None) if Instant::now() >= deadline => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    break;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }
}

/// Starts the bridge of a run whose scenario has a `[bridge]` table, and waits until it is
/// ready.
pub(crate) fn start(run: &Run<'_>, events: &mut Events) -> Result<Option<BridgeProc>, LaunchError> {
    let Some(b) = &run.scenario.bridge else {
        return Ok(None);
    };
    let ready = run.paths.ready.join("bridge");
    let summary = run.paths.logs.join("bridge.summary.json");
    let scenario_dir = run.opts.scenario.parent().unwrap_or(Path::new("."));
    let args = b.args(
        &run.scenario.name,
        run.scenario.clock,
        &run.urdf,
        scenario_dir,
        &ready,
        &summary,
        &run.paths.events,
    );
    let log = run.paths.logs.join("bridge.log");
    let file = std::fs::File::create(&log).map_err(io(&log))?;
    let err = file.try_clone().map_err(io(&log))?;
    let binary = run.opts.bin_dir.join("aerobot-bridge");
    let child = Command::new(&binary)
        .args(&args)
        .env(ENV_PREFIX, run.prefix)
        .stdin(Stdio::null())
        .stdout(file)
        .stderr(err)
        .spawn()
        .map_err(|source| LaunchError::Spawn {
            process: "bridge".into(),
            binary: binary.clone(),
            source,
        })?;
    events.log(None, "started", "bridge", &format!("pid {}", child.id()));
    let mut proc = BridgeProc { child };
    let deadline = Instant::now() + BRIDGE_READY_TIMEOUT;
    while !ready.exists() {
        if let Ok(Some(status)) = proc.child.try_wait() {
            return Err(LaunchError::Died {
                process: "bridge".into(),
                status: status.to_string(),
                last_sign: String::new(),
                log,
            });
        }
        if Instant::now() >= deadline {
            return Err(LaunchError::NotReady {
                process: "bridge".into(),
                timeout_s: BRIDGE_READY_TIMEOUT.as_secs_f64(),
                log,
            });
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    events.log(None, "ready", "bridge", &args.join(" "));
    Ok(Some(proc))
}
