//! Command line and the validated run configuration.

use crate::brake::SafeStop;
use crate::core::SafeModeConfig;
use crate::pose::StartPose;
use aerobot_service::{PHYSICS_NODE, ServiceArgs};
use aerobot_sim::MAX_SUBSTEPS;
use aerobot_transport::TransportConfig;
use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

/// `--safe-stop`: the command-line names of [`SafeStop`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SafeStopArg {
    /// Decelerate every joint from its current velocity along one smooth reference, then hold
    /// (the default).
    Ramp,
    /// Brake every joint at the position of the safe-mode entry (the brake before 2026-12-17).
    Lock,
}

impl From<SafeStopArg> for SafeStop {
    fn from(s: SafeStopArg) -> Self {
        match s {
            SafeStopArg::Ramp => SafeStop::Ramp,
            SafeStopArg::Lock => SafeStop::Lock,
        }
    }
}

/// iceoryx2 node name of the physics process.
pub const NODE_NAME: &str = PHYSICS_NODE;

/// How simulated time relates to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClockMode {
    /// One tick per period of the wall clock (absolute-time sleeps); a command that is not
    /// there within `--command-timeout-ms` is replaced by the last one and counted as missed.
    Realtime,
    /// As fast as the loop closes: publish sensor k, wait for the command answering k, step.
    /// Deterministic.
    Lockstep,
}

/// `aerobot-physics`: Aerobot's planar physics. Publishes `SensorSample` on `aerobot/sensor`
/// every tick, applies `ActuatorCommand` (`aerobot/command`) and `Disturbance`
/// (`aerobot/disturbance`).
#[derive(Debug, Clone, Parser)]
#[command(name = "aerobot-physics", version, about)]
pub struct Args {
    /// `--urdf`, `--ready-file`, `--wait` (how to wait for commands; `--clock realtime --wait
    /// timed`: no wake-up for them, each tick takes those published by its deadline).
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Clock: `realtime` (wall-clock paced) or `lockstep` (waits for each command).
    #[arg(long, value_enum, default_value_t = ClockMode::Lockstep)]
    pub clock: ClockMode,
    /// Tick rate (Hz): one sensor sample and one simulator step per tick.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Integration substeps per tick.
    #[arg(long, default_value_t = 4)]
    pub substeps: usize,
    /// Simulated time to run (s); the process publishes the final state and exits 0. Default:
    /// until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Start configuration: `sitting` or a JSON file `{"q": [9 numbers]}`.
    #[arg(long, default_value = "sitting")]
    pub start_pose: String,
    /// Realtime: how long after publishing a sensor sample its command may arrive (ms).
    /// Default: 80 % of the period.
    #[arg(long)]
    pub command_timeout_ms: Option<f64>,
    /// Lockstep, start-up: how long to wait for the first command before giving up with an
    /// error (ms).
    #[arg(long, default_value_t = 2000)]
    pub lockstep_timeout_ms: u64,
    /// Realtime, start-up: the first sample waits this long for its answer before the clock
    /// starts (the start-up handshake; ms). The clock then starts on the first sample's
    /// period grid, so the chain runs in phase from tick 2. Past it the clock starts without
    /// an answer (logged). 0: no handshake, the clock starts at the first sample (the
    /// behaviour before 2026-12-18, whose first 2–4 ticks missed).
    #[arg(long, default_value_t = 1000)]
    pub first_answer_wait_ms: u64,
    /// Lockstep, after the first command: longest wall-clock wait for the answer to one sample
    /// while the peers (`estimator`, `controller`) are alive (ms). Longer than any plan the
    /// controller waits for (its `--plan-timeout-s`, 30 s: a TO re-plan from a pushed state has
    /// taken 7–12 s on a loaded machine, and a shorter wait made lockstep runs depend on the
    /// load); a dead peer is noticed within `PEER_CHECK` instead. Past it the tick is stepped
    /// as missed (safe mode after `--safe-timeout-ms`).
    #[arg(long, default_value_t = 35_000)]
    pub lockstep_wait_ms: u64,
    /// Safe mode: missed ticks during which the last command is held, as simulated time (ms).
    #[arg(long, default_value_t = 5.0)]
    pub safe_timeout_ms: f64,
    /// Safe mode: ramp from the held command to the brake, as simulated time (ms; the `lock`
    /// stop's engagement).
    #[arg(long, default_value_t = 20.0)]
    pub safe_ramp_ms: f64,
    /// Safe mode: the braking law. `ramp`: decelerate every joint from its current velocity
    /// along one smooth reference, then hold; `lock`: brake every joint at the position of the
    /// safe-mode entry (the brake before 2026-12-17, which stops a moving robot at speed).
    #[arg(long, value_enum, default_value_t = SafeStopArg::Ramp)]
    pub safe_stop: SafeStopArg,
    /// Lockstep: pause before publishing the sample of this simulated time (s; repeatable) —
    /// a barrier for a launcher that injects faults at exact simulated times. Needs
    /// `--pause-dir`.
    #[arg(long)]
    pub pause_at: Vec<f64>,
    /// Where the pause files go: at pause `i` (0-based, in time order) the process writes
    /// `paused-<i>` and waits for `resume-<i>`.
    #[arg(long)]
    pub pause_dir: Option<PathBuf>,
    /// Write the run summary (counters and safety numbers) as JSON to this file on exit.
    #[arg(long)]
    pub summary_file: Option<PathBuf>,
    /// iceoryx2 config file (default: $AEROBOT_IOX_CONFIG, else the built-in launch/iceoryx2.toml).
    #[arg(long)]
    pub iceoryx_config: Option<PathBuf>,
    /// iceoryx2 prefix (default: $AEROBOT_IOX_PREFIX, else the config's).
    #[arg(long)]
    pub iceoryx_prefix: Option<String>,
    /// iceoryx2 root directory (default: $AEROBOT_IOX_ROOT, else the config's).
    #[arg(long)]
    pub iceoryx_root: Option<PathBuf>,
    /// Before the first tick, wait until this file exists (a launcher's "go").
    #[arg(long)]
    pub start_file: Option<PathBuf>,
    /// The plant: a TOML file of how the simulated robot differs from the URDF (see
    /// `aerobot-plant`). Default: the ideal plant (the URDF as it is).
    #[arg(long)]
    pub plant: Option<PathBuf>,
}

/// Everything [`crate::run()`] needs, validated.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// URDF file.
    pub urdf: PathBuf,
    /// Clock mode.
    pub clock: ClockMode,
    /// Tick period (ns); the simulator's `dt` is exactly this.
    pub period_ns: u64,
    /// Substeps per tick.
    pub substeps: usize,
    /// Ticks to run (`None`: until a stop signal).
    pub ticks: Option<u64>,
    /// Start configuration.
    pub start_pose: StartPose,
    /// Realtime: command deadline after the sensor sample.
    pub command_timeout: Duration,
    /// Lockstep: longest wait for the first command.
    pub lockstep_timeout: Duration,
    /// Realtime: longest wait for the first sample's answer before the clock starts (zero:
    /// no handshake).
    pub first_answer_wait: Duration,
    /// Lockstep: longest wait for one answer after the first, peers alive.
    pub lockstep_wait: Duration,
    /// Safe-mode settings (ticks of `period_ns`).
    pub safe_mode: SafeModeConfig,
    /// Lockstep pause points, simulated ns, ascending.
    pub pause_at_ns: Vec<u64>,
    /// Folder of the pause files.
    pub pause_dir: Option<PathBuf>,
    /// Summary file written on exit.
    pub summary_file: Option<PathBuf>,
    /// Transport options (node name, `--wait`, iceoryx2 overrides).
    pub transport: TransportConfig,
    /// Readiness file written once the ports are open.
    pub ready_file: Option<PathBuf>,
    /// File whose appearance starts the first tick.
    pub start_file: Option<PathBuf>,
    /// Plant file (`None`: the ideal plant).
    pub plant: Option<PathBuf>,
}

/// An invalid command-line value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// `--rate-hz` out of range.
    #[error("--rate-hz {0}: expected a finite rate in [1, 20000] Hz")]
    Rate(f64),
    /// `--substeps` out of range.
    #[error("--substeps {0}: expected 1..={MAX_SUBSTEPS}")]
    Substeps(usize),
    /// `--duration` invalid.
    #[error("--duration {0}: expected a finite number of seconds >= 0")]
    Duration(f64),
    /// `--command-timeout-ms` invalid.
    #[error(
        "--command-timeout-ms {value}: expected a value in (0, {period_ms}] ms (at most one period)"
    )]
    CommandTimeout {
        /// The value.
        value: f64,
        /// The period (ms).
        period_ms: f64,
    },
    /// `--lockstep-timeout-ms 0`.
    #[error("--lockstep-timeout-ms 0: expected > 0")]
    LockstepTimeout,
    /// `--lockstep-wait-ms 0`.
    #[error("--lockstep-wait-ms 0: expected > 0")]
    LockstepWait,
    /// `--safe-timeout-ms` / `--safe-ramp-ms` invalid.
    #[error("--{option} {value}: expected a finite time in [0, 10000] ms")]
    SafeMode {
        /// The option.
        option: &'static str,
        /// The value.
        value: f64,
    },
    /// `--pause-at` invalid.
    #[error("--pause-at {value}: expected a finite simulated time >= 0 s")]
    PauseAt {
        /// The value.
        value: f64,
    },
    /// `--pause-at` without `--pause-dir`.
    #[error("--pause-at needs --pause-dir (where the pause files go)")]
    PauseDir,
}

impl RunConfig {
    /// Validates `args`.
    pub fn from_args(args: &Args) -> Result<RunConfig, ConfigError> {
        if !(args.rate_hz.is_finite() && (1.0..=20_000.0).contains(&args.rate_hz)) {
            return Err(ConfigError::Rate(args.rate_hz));
        }
        let period_ns = (1e9 / args.rate_hz).round() as u64;
        if !(1..=MAX_SUBSTEPS).contains(&args.substeps) {
            return Err(ConfigError::Substeps(args.substeps));
        }
        let ticks = match args.duration {
            None => None,
            Some(d) if d.is_finite() && d >= 0.0 => {
                Some((d * 1e9 / period_ns as f64).round() as u64)
            }
            Some(d) => return Err(ConfigError::Duration(d)),
        };
        let period_ms = period_ns as f64 * 1e-6;
        let command_timeout = match args.command_timeout_ms {
            None => Duration::from_nanos(period_ns * 4 / 5),
            Some(ms) if ms > 0.0 && ms <= period_ms => Duration::from_secs_f64(ms * 1e-3),
            Some(value) => return Err(ConfigError::CommandTimeout { value, period_ms }),
        };
        if args.lockstep_timeout_ms == 0 {
            return Err(ConfigError::LockstepTimeout);
        }
        if args.lockstep_wait_ms == 0 {
            return Err(ConfigError::LockstepWait);
        }
        for (option, value) in [
            ("safe-timeout-ms", args.safe_timeout_ms),
            ("safe-ramp-ms", args.safe_ramp_ms),
        ] {
            if !(value.is_finite() && (0.0..=10_000.0).contains(&value)) {
                return Err(ConfigError::SafeMode { option, value });
            }
        }
        let mut pause_at_ns = Vec::with_capacity(args.pause_at.len());
        for &value in &args.pause_at {
            if !(value.is_finite() && (0.0..1e6).contains(&value)) {
                return Err(ConfigError::PauseAt { value });
            }
            // On a tick: the pause happens before publishing that tick's sample.
            let ticks = (value * 1e9 / period_ns as f64).round() as u64;
            pause_at_ns.push(ticks * period_ns);
        }
        pause_at_ns.sort_unstable();
        if !pause_at_ns.is_empty() && args.pause_dir.is_none() {
            return Err(ConfigError::PauseDir);
        }
        let mut transport = TransportConfig::new(NODE_NAME).with_wait(args.service.wait_strategy());
        if let Some(f) = &args.iceoryx_config {
            transport = transport.with_config_file(f);
        }
        if let Some(p) = &args.iceoryx_prefix {
            transport = transport.with_prefix(p);
        }
        if let Some(r) = &args.iceoryx_root {
            transport = transport.with_root_path(r);
        }
        Ok(RunConfig {
            urdf: args.service.urdf.clone(),
            clock: args.clock,
            period_ns,
            substeps: args.substeps,
            ticks,
            start_pose: StartPose::parse(&args.start_pose),
            command_timeout,
            lockstep_timeout: Duration::from_millis(args.lockstep_timeout_ms),
            first_answer_wait: Duration::from_millis(args.first_answer_wait_ms),
            lockstep_wait: Duration::from_millis(args.lockstep_wait_ms),
            safe_mode: SafeModeConfig {
                stop: args.safe_stop.into(),
                ..SafeModeConfig::from_ms(args.safe_timeout_ms, args.safe_ramp_ms, period_ns)
            },
            pause_at_ns,
            pause_dir: args.pause_dir.clone(),
            summary_file: args.summary_file.clone(),
            transport,
            ready_file: args.service.ready_file.clone(),
            start_file: args.start_file.clone(),
            plant: args.plant.clone(),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn parse(extra: &[&str]) -> Result<RunConfig, ConfigError> {
        let mut argv = vec!["aerobot-physics"];
        argv.extend_from_slice(extra);
        RunConfig::from_args(&Args::try_parse_from(argv).unwrap())
    }

    #[test]
    fn defaults() {
        let c = parse(&[]).unwrap();
        assert_eq!(c.period_ns, 1_000_000);
        assert_eq!(c.clock, ClockMode::Lockstep);
        assert_eq!(c.substeps, 4);
        assert_eq!(c.ticks, None);
        assert_eq!(c.command_timeout, Duration::from_micros(800));
        assert_eq!(c.start_pose, StartPose::Sitting);
        assert_eq!(c.urdf, PathBuf::from("launch/aerobot.urdf"));
        assert_eq!(c.transport.node_name, NODE_NAME);
        assert_eq!(c.safe_mode.timeout_ticks, 5);
        assert_eq!(c.safe_mode.ramp_ticks, 20);
        assert_eq!(c.safe_mode.stop, SafeStop::Ramp);
        assert_eq!(c.lockstep_wait, Duration::from_secs(35));
        assert!(c.pause_at_ns.is_empty());
        // The node's defaults, which the latency floor runs with, are the command line's.
        assert_eq!(c.period_ns, aerobot_nodes::physics::DEFAULT_PERIOD_NS);
        assert_eq!(c.substeps, aerobot_sim::SimConfig::default().substeps);
        assert_eq!(c.safe_mode, SafeModeConfig::default());
    }

    #[test]
    fn safe_mode_and_pause_options() {
        let c = parse(&[
            "--safe-timeout-ms",
            "12",
            "--safe-ramp-ms",
            "0",
            "--pause-at",
            "1.5",
            "--pause-at",
            "0.25",
            "--pause-dir",
            "/tmp/p",
            "--safe-stop",
            "lock",
        ])
        .unwrap();
        assert_eq!(c.safe_mode.stop, SafeStop::Lock);
        assert!(Args::try_parse_from(["aerobot-physics", "--safe-stop", "slam"]).is_err());
        assert_eq!(c.safe_mode.timeout_ticks, 12);
        assert_eq!(c.safe_mode.ramp_ticks, 1);
        assert_eq!(c.pause_at_ns, vec![250_000_000, 1_500_000_000]);
        let err = parse(&["--safe-timeout-ms", "NaN"]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "--safe-timeout-ms NaN: expected a finite time in [0, 10000] ms"
        );
        let err = parse(&["--pause-at", "1"]).unwrap_err();
        assert_eq!(err, ConfigError::PauseDir);
        let err = parse(&["--pause-at=-1", "--pause-dir", "/tmp"]).unwrap_err();
        assert!(err.to_string().starts_with("--pause-at -1"), "{err}");
        assert_eq!(
            parse(&["--lockstep-wait-ms", "0"]).unwrap_err(),
            ConfigError::LockstepWait
        );
    }

    #[test]
    fn every_option() {
        let c = parse(&[
            "--clock",
            "realtime",
            "--rate-hz",
            "500",
            "--substeps",
            "8",
            "--duration",
            "1.5",
            "--start-pose",
            "pose.json",
            "--command-timeout-ms",
            "1.5",
            "--iceoryx-prefix",
            "aerobot_x_",
            "--wait",
            "busy",
            "--ready-file",
            "/tmp/r",
        ])
        .unwrap();
        assert_eq!(c.clock, ClockMode::Realtime);
        assert_eq!(c.period_ns, 2_000_000);
        assert_eq!(c.ticks, Some(750));
        assert_eq!(c.start_pose, StartPose::File("pose.json".into()));
        assert_eq!(c.command_timeout, Duration::from_micros(1500));
        assert_eq!(c.transport.prefix.as_deref(), Some("aerobot_x_"));
        assert_eq!(c.transport.wait, aerobot_transport::WaitStrategy::BusyPoll);
        assert_eq!(c.ready_file, Some(PathBuf::from("/tmp/r")));
    }

    #[test]
    fn rejects_out_of_range_values_naming_the_option() {
        assert_eq!(
            parse(&["--rate-hz", "0"]).unwrap_err(),
            ConfigError::Rate(0.0)
        );
        assert!(parse(&["--rate-hz", "NaN"]).is_err());
        assert_eq!(
            parse(&["--substeps", "0"]).unwrap_err(),
            ConfigError::Substeps(0)
        );
        let err = parse(&["--duration=-1"]).unwrap_err();
        assert!(err.to_string().starts_with("--duration -1"), "{err}");
        let err = parse(&["--command-timeout-ms", "2"]).unwrap_err();
        assert!(err.to_string().contains("at most one period"), "{err}");
        assert!(Args::try_parse_from(["aerobot-physics", "--wait", "sometimes"]).is_err());
        assert!(Args::try_parse_from(["aerobot-physics", "--clock", "fast"]).is_err());
    }
}
