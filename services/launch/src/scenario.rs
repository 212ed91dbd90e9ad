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
//! live = false             # true: sent at `at` by an injector started then (see [[kill]])
//!
//! on_physics_loss = "exit" # estimator/controller when physics dies: "exit" (code 1) or "wait"
//! expect = "survives"      # or "tips": the outcome the experiment documents (run.sh checks it)
//!
//! [controller]
//! balance = true           # the push response (observer feed-forward, yielding wheel); false:
//!                          # the paper's controllers as they are
//! push_threshold = "noise" # the push detector's thresholds: "noise" (10 N / 5 N raised to
//!                          # 8 / 4 x the observer's noise RMS over the first 0.3 s) or "fixed"
//! push_limits = "model"    # the yielding wheel's contact limits: "model" (25 N, the model's
//!                          # mu) or "margin" (60 N over a push's first 50 ms, 0.7 mu: for a
//!                          # plant that is not the model; `aerobot-launch run --push-limits`)
//! plan_start = "rest"      # a plan request's start state: "rest" (from hold, no push:
//!                          # v = a = 0, the paper's static start pose; re-plans: measured) or
//!                          # "measured" (the estimate's q, v, a always; before 2026-12-17)
//! tsid = "paper"           # what method "tsid" runs: "paper" (eqs. 15-17 + joint damping +
//!                          # wheel task) or "strict" (eqs. 15-17 exactly)
//! to_feedforward_hz = 500  # the TO follower's feed-forward rate (default: every tick)
//!
//! [estimator]
//! filters = "corner-matched" # or "backward-euler" (the filters before 2026-12-17)
//!
//! [planner]
//! objective = "paper"      # the TO objective: "paper" (eq. 12 as written) or "per-link"
//!
//! [safe_mode]
//! stop = "ramp"            # the physics' safe stop: "ramp" (default) or "lock" (safe_mode.rs)
//!
//! [restart]                # per-process restart policy: "never" (default) or "on-failure"
//! estimator = "on-failure" # estimator | controller | planner | record
//! max_restarts = 3         # per process
//!
//! [rt.controller]          # real-time settings of one child, passed as AEROBOT_RT
//! cpu = 1                  # (all optional): "cpu=1,fifo=80,mlock"
//! fifo = 80
//! mlock = true
//! wait = "prewake"         # physics/estimator/controller: --wait block|spin|busy|prewake|timed
//! prewake_lead_us = 20     # with wait = "prewake"/"timed": poll from 20 µs before a sample is due
//!                          # A realtime run without [rt.*] tables gets the default placement
//!                          # (README, "Latency"); a scenario with any table gets only its own.
//!
//! [[kill]]                 # fault injection: SIGKILL a process at simulated time `at`
//! at = 1.0                 # (lockstep: physics pauses there; realtime: wall s after start)
//! process = "estimator"    # physics | estimator | controller | planner | record | disturb
//! ```
//! `process = "disturb"` kills the injector of a `live` push at the same `at` once it has
//! sent its push (while it lingers with its iceoryx2 publisher open).
//!
//! `plant = "FILE"` or a `[plant]` table: the simulated robot's differences from the URDF
//! (see [`crate::plant`]; default: the ideal plant).
//!
//! Unknown fields are errors; every error names the file and the field.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::process::Process;

/// Processes a `[restart]` policy may name.
pub const RESTARTABLE: [&str; 4] = ["estimator", "controller", "planner", "record"];
/// What a `[[kill]]` may name: the processes and the live disturbance injector.
pub const KILLABLE: [&str; 6] = [
    "physics",
    "estimator",
    "controller",
    "planner",
    "record",
    "disturb",
];

/// Restart policy of one process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// A process that dies ends the run (non-zero).
    #[default]
    Never,
    /// A process that dies (signal or non-zero exit) is restarted, at most `max_restarts`
    /// times; an exit with code 0 still ends the run.
    OnFailure,
}

fn default_max_restarts() -> u32 {
    3
}

/// `[restart]`: per-process policy.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Restart {
    /// The estimator.
    #[serde(default)]
    pub estimator: RestartPolicy,
    /// The controller.
    #[serde(default)]
    pub controller: RestartPolicy,
    /// The planner.
    #[serde(default)]
    pub planner: RestartPolicy,
    /// The recorder (a restarted recorder writes `recording.r<N>.mcap`).
    #[serde(default)]
    pub record: RestartPolicy,
    /// Most restarts per process (1..=100). Default 3.
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
}

impl Default for Restart {
    fn default() -> Self {
        Restart {
            estimator: RestartPolicy::Never,
            controller: RestartPolicy::Never,
            planner: RestartPolicy::Never,
            record: RestartPolicy::Never,
            max_restarts: default_max_restarts(),
        }
    }
}

impl Restart {
    /// The policy of `process` (`Never` for the physics, which cannot be restarted).
    pub fn policy(&self, process: Process) -> RestartPolicy {
        match process {
            Process::Estimator => self.estimator,
            Process::Controller => self.controller,
            Process::Planner => self.planner,
            Process::Record => self.record,
            Process::Physics => RestartPolicy::Never,
        }
    }
}

/// `[rt.<process>]`: real-time settings of one child, handed over as `AEROBOT_RT`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Rt {
    /// Pin to this CPU.
    pub cpu: Option<u32>,
    /// SCHED_FIFO priority (1..=99).
    pub fifo: Option<u32>,
    /// mlockall.
    pub mlock: Option<bool>,
    /// How the process waits for its samples (`--wait`; loop processes only).
    pub wait: Option<RtWait>,
    /// `--prewake-lead-us` of a `wait = "prewake"` or `"timed"` process.
    pub prewake_lead_us: Option<u64>,
}

/// `[rt.<process>] wait`: the `--wait` of a loop process (physics, estimator, controller).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RtWait {
    /// Sleep until the sample's notification.
    Block,
    /// Poll 200 µs, then block.
    Spin,
    /// Poll (burns a core).
    Busy,
    /// Block until shortly before the next 1 kHz sample is due, then poll.
    Prewake,
    /// No notification: sleep on the clock until shortly before the next 1 kHz sample is due,
    /// then poll (a loop on one CPU, producers above their consumers).
    Timed,
}

impl RtWait {
    /// The `--wait` value.
    pub fn name(self) -> &'static str {
        match self {
            RtWait::Block => "block",
            RtWait::Spin => "spin",
            RtWait::Busy => "busy",
            RtWait::Prewake => "prewake",
            RtWait::Timed => "timed",
        }
    }
}

impl Rt {
    /// The process arguments these settings add (`--wait`, `--prewake-lead-us`).
    pub fn args(&self) -> Vec<String> {
        let mut a = Vec::new();
        if let Some(w) = self.wait {
            a.extend(["--wait".to_string(), w.name().to_string()]);
        }
        if let Some(l) = self.prewake_lead_us {
            a.extend(["--prewake-lead-us".to_string(), l.to_string()]);
        }
        a
    }

    /// The `AEROBOT_RT` value: `cpu=N,fifo=P,mlock`, absent settings left out (empty: none).
    pub fn env_value(&self) -> String {
        aerobot_process::format_rt(&self.as_rt_config())
    }

    /// As [`aerobot_process::RtConfig`]. A priority beyond `i32` (which the scenario check
    /// refuses: 1..=99) becomes `i32::MAX`, which the process refuses in turn; it never wraps.
    pub fn as_rt_config(&self) -> aerobot_process::RtConfig {
        aerobot_process::RtConfig {
            cpu: self.cpu.map(|c| c as usize),
            fifo_priority: self.fifo.map(|p| i32::try_from(p).unwrap_or(i32::MAX)),
            lock_memory: self.mlock == Some(true),
        }
    }
}

/// `[[kill]]`: SIGKILL a process at a simulated time.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kill {
    /// Simulated time (s); realtime: wall seconds after the start.
    pub at: f64,
    /// One of [`KILLABLE`].
    pub process: String,
}

/// What a `[[kill]]` hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KillTarget {
    /// A supervised process.
    Process(Process),
    /// `disturb`: the injector of the live push at the same time.
    Injector,
}

impl Kill {
    /// The target named by [`Self::process`] (`None` if it names none: rejected on load).
    pub fn target(&self) -> Option<KillTarget> {
        match self.process.as_str() {
            "disturb" => Some(KillTarget::Injector),
            name => Process::from_name(name).map(KillTarget::Process),
        }
    }
}

/// What the estimator and controller do when the physics process dies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum OnPhysicsLoss {
    /// Report and exit with code 1.
    #[default]
    Exit,
    /// Report and wait for a new physics process.
    Wait,
}

impl OnPhysicsLoss {
    /// The CLI spelling.
    pub fn as_arg(&self) -> &'static str {
        match self {
            OnPhysicsLoss::Exit => "exit",
            OnPhysicsLoss::Wait => "wait",
        }
    }
}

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
    /// Sent at `at` by an injector started then (instead of before the start); a `[[kill]]`
    /// of `disturb` at the same time kills that injector. Default false.
    #[serde(default)]
    pub live: bool,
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
    /// Name (the output folder; a fragment of it and a hash make the iceoryx2 prefix,
    /// `aerobot_transport::run_prefix`): 1 to 64 letters, digits, `-`, `_`.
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
    /// Restart policies.
    #[serde(default)]
    pub restart: Restart,
    /// Real-time settings per process.
    #[serde(default)]
    pub rt: BTreeMap<String, Rt>,
    /// Faults to inject.
    #[serde(default)]
    pub kill: Vec<Kill>,
    /// Estimator and controller when physics dies. Default exit.
    #[serde(default)]
    pub on_physics_loss: OnPhysicsLoss,
    /// `[controller]`: the controller's options.
    #[serde(default)]
    pub controller: ControllerOptions,
    /// `[estimator]`: the estimator's options.
    #[serde(default)]
    pub estimator: EstimatorOptions,
    /// `[planner]`: the planner's options.
    #[serde(default)]
    pub planner: PlannerOptions,
    /// `[safe_mode]`: the physics' safe stop.
    #[serde(default)]
    pub safe_mode: crate::safe_mode::SafeModeOptions,
    /// What the experiment shows: `"survives"` (default: both contacts kept, no tip) or
    /// `"tips"` (a documented failure, e.g. the paper's controllers under a push they were not
    /// made for). `launch/run.sh` reports an experiment whose outcome differs as failed.
    #[serde(default)]
    pub expect: Expect,
    /// `plant`: how the simulated robot differs from the URDF (a plant file or a table; see
    /// [`crate::plant`]). Default: none, the ideal plant.
    #[serde(default)]
    pub plant: Option<crate::plant::PlantRef>,
    /// `[bridge]`: start `aerobot-bridge` (Zenoh) with the stack (`crate::bridge`).
    #[serde(default)]
    pub bridge: Option<crate::bridge::BridgeOptions>,
}

/// `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerOptions {
    /// The push response (observer feed-forward, a yielding and braking wheel; beyond the
    /// paper). Default true; false runs the paper's controllers as they are.
    #[serde(default = "yes")]
    pub balance: bool,
    /// How the push detector sets its thresholds (`aerobot-controller --push-threshold`).
    /// Default `noise`.
    #[serde(default)]
    pub push_threshold: PushThreshold,
    /// The yielding and braking wheel's contact limits (`aerobot-controller --push-limits`).
    /// Default `model`.
    #[serde(default)]
    pub push_limits: PushLimits,
    /// The state a plan request starts from (`aerobot-controller --plan-start`). Default
    /// `rest`.
    #[serde(default)]
    pub plan_start: PlanStart,
    /// The formulation the `tsid` method runs. Default `paper`.
    #[serde(default)]
    pub tsid: TsidFormulation,
    /// The TO follower's feed-forward rate (Hz; the paper: 500); `None` (default): every tick.
    #[serde(default)]
    pub to_feedforward_hz: Option<f64>,
}

impl Default for ControllerOptions {
    fn default() -> Self {
        ControllerOptions {
            balance: true,
            push_threshold: PushThreshold::default(),
            push_limits: PushLimits::default(),
            plan_start: PlanStart::default(),
            tsid: TsidFormulation::default(),
            to_feedforward_hz: None,
        }
    }
}

/// `[controller] push_threshold`: `aerobot-controller --push-threshold`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PushThreshold {
    /// The fixed thresholds raised to the observer's measured noise floor (the default).
    #[default]
    Noise,
    /// The fixed 10 N / 5 N of issue 13.
    Fixed,
}

/// `[controller] push_limits`: `aerobot-controller --push-limits`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PushLimits {
    /// The model's contact limits: 25 N on each contact, the model's μ (the default).
    #[default]
    Model,
    /// Margins for a plant that is not the model: 60 N on each contact over a push's first
    /// 50 ms, 0.7 of the model's μ.
    Margin,
}

/// `[controller] plan_start`: `aerobot-controller --plan-start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PlanStart {
    /// The estimate's q, q̇, q̈ always (before 2026-12-17).
    Measured,
    /// A motion from `hold`, no push acting, starts with q̇ = q̈ = 0 (the paper's static
    /// start pose; re-plans keep the measured state; the default).
    #[default]
    Rest,
}

/// `[controller] tsid`: `aerobot-controller --tsid-formulation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TsidFormulation {
    /// The paper's COM tasks with joint damping and the wheel task (the default).
    #[default]
    Paper,
    /// The paper's eqs. 15-17 exactly: the COM tasks and the regularisation, nothing else.
    Strict,
}

/// `[estimator]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct EstimatorOptions {
    /// How the filters' corners become their smoothing factors
    /// (`aerobot-estimator --filter-discretisation`). Default `corner-matched`.
    #[serde(default)]
    pub filters: FilterDiscretisation,
}

/// `[estimator] filters`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FilterDiscretisation {
    /// The corners are the −3 dB points (the default).
    #[default]
    CornerMatched,
    /// α = ωΔt/(1+ωΔt): the filters before 2026-12-17.
    BackwardEuler,
}

/// `[planner]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlannerOptions {
    /// The TO objective (`aerobot-planner serve --objective`). Default `paper`.
    #[serde(default)]
    pub objective: PlannerObjective,
}

/// `[planner] objective`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerObjective {
    /// Eq. 12 as written: the whole-body COM acceleration squared.
    #[default]
    Paper,
    /// Each link's mass-weighted COM acceleration squared on its own.
    PerLink,
}

impl PlannerObjective {
    /// The value of `aerobot-planner serve --objective`.
    pub fn as_arg(self) -> &'static str {
        match self {
            PlannerObjective::Paper => "paper",
            PlannerObjective::PerLink => "per-link",
        }
    }
}

/// `expect`: the outcome an experiment shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Expect {
    /// Both contacts kept, no tip.
    #[default]
    Survives,
    /// The robot tips or loses a contact.
    Tips,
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
    /// The plant is not valid (the message names the plant and the field).
    #[error("scenario {path}: {message}")]
    Plant {
        /// File.
        path: PathBuf,
        /// The plant's error.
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
        crate::validate::times(&s, path)?;
        Ok(s)
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        if let Some(b) = &self.bridge {
            b.validate(path)?;
        }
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
            || self.name.len() > 64
        {
            return Err(err(
                "name".into(),
                format!("{:?}", self.name),
                "1 to 64 letters, digits, '-' or '_'",
            ));
        }
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(err(
                "duration".into(),
                self.duration.to_string(),
                "a simulated time in (0, 3600] s",
            ));
        }
        crate::plant::check(self.plant.as_ref(), path)?;
        if let Some(hz) = self.controller.to_feedforward_hz
            && !(hz.is_finite() && hz > 0.0 && hz <= 1000.0)
        {
            return Err(err(
                "controller.to_feedforward_hz".into(),
                hz.to_string(),
                "a rate in (0, 1000] Hz",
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
        if !(1..=100).contains(&self.restart.max_restarts) {
            return Err(err(
                "restart.max_restarts".into(),
                self.restart.max_restarts.to_string(),
                "1..=100",
            ));
        }
        for (name, rt) in &self.rt {
            if Process::from_name(name).is_none() {
                return Err(err(
                    format!("rt.{name}"),
                    format!("{name:?}"),
                    "a table named after a process: record, physics, planner, estimator or controller",
                ));
            }
            if let Some(p) = rt.fifo
                && !(1..=99).contains(&p)
            {
                return Err(err(
                    format!("rt.{name}.fifo"),
                    p.to_string(),
                    "a SCHED_FIFO priority in 1..=99",
                ));
            }
            let is_loop = matches!(name.as_str(), "physics" | "estimator" | "controller");
            if rt.wait.is_some() && !is_loop {
                return Err(err(
                    format!("rt.{name}.wait"),
                    format!("{:?}", rt.wait.map(RtWait::name).unwrap_or_default()),
                    "no wait setting: only physics, estimator and controller take one",
                ));
            }
            if let Some(l) = rt.prewake_lead_us
                && (!matches!(rt.wait, Some(RtWait::Prewake | RtWait::Timed)) || l > 10_000)
            {
                return Err(err(
                    format!("rt.{name}.prewake_lead_us"),
                    l.to_string(),
                    "0..=10000 µs, with wait = \"prewake\" or \"timed\"",
                ));
            }
            if let Some(c) = rt.cpu
                && c >= 1024
            {
                return Err(err(
                    format!("rt.{name}.cpu"),
                    c.to_string(),
                    "a CPU index in 0..1024",
                ));
            }
        }
        for (i, k) in self.kill.iter().enumerate() {
            if !(k.at.is_finite() && k.at >= 0.0 && k.at < self.duration) {
                return Err(err(
                    format!("kill[{i}].at"),
                    k.at.to_string(),
                    "a time in [0, duration) s",
                ));
            }
            if k.target().is_none() {
                return Err(err(
                    format!("kill[{i}].process"),
                    format!("{:?}", k.process),
                    "physics, estimator, controller, planner, record or disturb",
                ));
            }
            if k.target() == Some(KillTarget::Injector)
                && !self.push.iter().any(|p| p.live && p.at == k.at)
            {
                return Err(err(
                    format!("kill[{i}]"),
                    format!("process = \"disturb\", at = {}", k.at),
                    "a [[push]] with live = true and the same `at` (its injector is the one killed)",
                ));
            }
        }
        Ok(())
    }

    /// Simulated times at which something happens during the run (live pushes, kills),
    /// ascending, without duplicates: the physics' pause points in lockstep.
    pub fn action_times(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self
            .kill
            .iter()
            .map(|k| k.at)
            .chain(self.push.iter().filter(|p| p.live).map(|p| p.at))
            .collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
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
        assert_eq!(s.restart.policy(Process::Estimator), RestartPolicy::Never);
        assert!(s.kill.is_empty() && s.rt.is_empty());
    }

    #[test]
    fn restart_rt_and_kill_tables() {
        let s = parse(
            "name = \"x\"\nduration = 3.0\n[restart]\nestimator = \"on-failure\"\nmax_restarts = 2\n\
             [rt.controller]\ncpu = 1\nfifo = 80\nmlock = true\n[rt.physics]\ncpu = 0\n[rt.planner]\nmlock = false\n\
             [[push]]\nat = 2.0\nfx = 300.0\nduration = 0.2\nlive = true\n\
             [[kill]]\nat = 2.0\nprocess = \"disturb\"\n[[kill]]\nat = 1.0\nprocess = \"estimator\"\n",
        )
        .unwrap();
        assert_eq!(
            s.restart.policy(Process::Estimator),
            RestartPolicy::OnFailure
        );
        assert_eq!(s.restart.policy(Process::Controller), RestartPolicy::Never);
        assert_eq!(s.restart.policy(Process::Physics), RestartPolicy::Never);
        assert_eq!(s.restart.max_restarts, 2);
        assert_eq!(s.rt["controller"].env_value(), "cpu=1,fifo=80,mlock");
        assert_eq!(s.rt["physics"].env_value(), "cpu=0");
        assert_eq!(s.rt["planner"].env_value(), "");
        assert_eq!(s.action_times(), vec![1.0, 2.0]);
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
            (
                "name = \"x\"\nduration = 1.0\n[restart]\nphysics = \"on-failure\"\n",
                "unknown field `physics`",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[restart]\nestimator = \"always\"\n",
                "unknown variant `always`",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[restart]\nmax_restarts = 0\n",
                "restart.max_restarts = 0: expected 1..=100",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.controller]\nfifo = 120\n",
                "rt.controller.fifo = 120: expected a SCHED_FIFO priority in 1..=99",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.planer]\ncpu = 1\n",
                "rt.planer",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.physics]\ncpus = 1\n",
                "unknown field `cpus`",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.record]\nwait = \"prewake\"\n",
                "rt.record.wait = \"prewake\": expected no wait setting",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.physics]\nwait = \"sometimes\"\n",
                "unknown variant `sometimes`",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[rt.physics]\nwait = \"block\"\nprewake_lead_us = 20\n",
                "rt.physics.prewake_lead_us = 20: expected 0..=10000 µs, with wait = \"prewake\" or \"timed\"",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[kill]]\nat = 0.5\nprocess = \"launcher\"\n",
                "kill[0].process = \"launcher\"",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[kill]]\nat = 1.5\nprocess = \"estimator\"\n",
                "kill[0].at = 1.5: expected a time in [0, duration) s",
            ),
            (
                "name = \"x\"\nduration = 1.0\n[[kill]]\nat = 0.5\nprocess = \"disturb\"\n",
                "with live = true and the same `at`",
            ),
            (
                "name = \"x\"\nduration = 1.0\non_physics_loss = \"panic\"\n",
                "unknown variant `panic`",
            ),
        ];
        for (text, expected) in cases {
            let e = parse(text).unwrap_err();
            assert!(e.contains(expected), "{text:?}: {e}");
            assert!(e.contains("test.toml"), "{e}");
        }
    }
}
