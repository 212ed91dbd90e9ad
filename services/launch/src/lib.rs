//! The launcher: validates a scenario, starts the process set in order with readiness checks,
//! injects the scenario's pushes and motions (through `aerobot-disturb` and `aerobot-ctl`, with
//! simulated start times so lockstep runs are deterministic), lets the physics run, supervises
//! every process, injects the scenario's faults, tears everything down and checks that no
//! shared-memory or iceoryx2 file of the run is left behind.
//!
//! # Supervision
//! - The launcher has an iceoryx2 node of its own (`launch`, on the run's prefix): it follows
//!   every process's [`aerobot_msgs::Heartbeat`] (estimator, controller, recorder publish one at 10 Hz) so a
//!   death is reported with the last sign of life (simulated and wall time, state).
//! - A process that dies is restarted if its `[restart]` policy is `on-failure` (signal or
//!   non-zero exit, at most `max_restarts` times): the running recorder is first asked
//!   (`SIGUSR1`) to take the samples the dead process published, and answers within ms
//!   (a `drained` event; at most 300 ms are waited), the stale iceoryx2 resources of the dead
//!   process are removed ([`aerobot_transport::Transport::cleanup_stale`]), then the same command line runs
//!   again (a recorder writes `recording.r<N>.mcap`). Otherwise the run ends, non-zero, naming
//!   the process.
//! - When the physics dies, the launcher gives the others [`PHYSICS_LOSS_GRACE`] to notice and
//!   exit by themselves (they do within ~10 ms, see `aerobot-estimator`), records when each
//!   did, then ends the run naming the physics.
//! - Every event (start, ready, kill, death, cleanup, restart, physics loss) is a JSON line in
//!   `<run>/events.jsonl` (`wall_s` since the launcher started, `sim_s` where known) and a line
//!   on stderr.
//! - `[[kill]]` faults: in lockstep the physics pauses at each fault time (`--pause-at`), the
//!   launcher acts (SIGKILL the victim; for `disturb`, start the live push's injector, wait
//!   until it has sent, then SIGKILL it) and resumes the physics: faults hit exact ticks. In
//!   realtime they happen at wall time `at` after the start.
//! - `[rt.<process>]` becomes `AEROBOT_RT=cpu=1,fifo=80,mlock` in that child's environment.
//! - On every exit path (success, a death, Ctrl-C), after the children are gone the launcher
//!   removes the stale resources of killed processes, the instance's node counter, and checks
//!   that no file of the run's prefix remains in `/dev/shm` or the iceoryx2 root
//!   ([`aerobot_transport::leftovers`]).
//!
//! # Parts
//! - [`scenario`]: the scenario file and its validation; [`validate`]: what `check` and `run`
//!   refuse beyond its fields (`--out`, push ends, links and points against the URDF).
//! - [`process`]: the process table ([`process::Process`], in start order) and one function
//!   per command line (each process, the injectors, the CSV export); [`paths`]: the run's files.
//! - `start`: the run folder, spawning in order with readiness checks, the launcher's node,
//!   the scheduled injections, `go`.
//! - [`supervise`]: the loop and its decisions (restart policy, due actions, time limit,
//!   physics-loss notices).
//! - [`teardown`]: the orderly shutdown, the run's report, cleanup and the leftover check.
//! - [`bridge`]: the `[bridge]` table and the `aerobot-bridge` process (Zenoh).
//! - [`runs`]: the run in the registry of running stacks (`aerobot-runs`: found by name by
//!   `aerobot-disturb --run` / `aerobot-ctl --run`), the inject hint printed when it is up,
//!   `aerobot-launch list`.
//! - [`run`]: one scenario end to end, for `aerobot-launch run` and any caller that runs
//!   several.

pub mod bridge;
mod describe;
mod events;
pub mod paths;
pub mod plant;
pub mod process;
pub mod rt;
pub mod runs;
pub mod safe_mode;
pub mod scenario;
mod start;
pub mod supervise;
pub mod teardown;
pub mod validate;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use aerobot_transport::{IOX_ROOT, PrefixFitError, check_prefix_fits, leftovers, run_prefix};

use paths::RunPaths;
use scenario::{Clock, Scenario, ScenarioError};
use start::{ProcessSet, prepare, start_stack};
use supervise::supervise;
use teardown::finish;
pub use teardown::{cleanup_run, with_leftovers};

/// Environment variable that isolates a run's iceoryx2 resources (read by the transport).
pub const ENV_PREFIX: &str = "AEROBOT_IOX_PREFIX";
/// Environment variable with a child's real-time settings (parsed by `aerobot-process`).
pub const ENV_RT: &str = "AEROBOT_RT";
/// How long the others get to notice a dead physics and exit on their own.
pub const PHYSICS_LOSS_GRACE: Duration = Duration::from_millis(500);
/// When a process dies and is not restarted, how long the rest keeps running before the
/// teardown: the physics notices the broken chain, brakes, and counts the missed commands it
/// then reports.
pub const FAILURE_GRACE: Duration = Duration::from_millis(100);

/// Options of one run.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Output folder; the run writes `<out>/<scenario name>/`.
    pub out: PathBuf,
    /// Folder of the process binaries (default: the launcher's own folder).
    pub bin_dir: PathBuf,
    /// Robot description.
    pub urdf: PathBuf,
    /// Run at wall-clock 1 kHz whatever the scenario says.
    pub realtime: bool,
    /// Give up if the run takes longer than this (wall s); default from the scenario.
    pub timeout: Option<f64>,
    /// Apply the default real-time placement to a realtime run without `[rt.*]` tables
    /// ([`rt::DEFAULT`]; `aerobot-launch run --no-rt` turns it off).
    pub rt_defaults: bool,
    /// Serve the run live to Foxglove on this address (`aerobot-record run --live`).
    pub live: Option<String>,
    /// Rate of the live view's 1 kHz topics, Hz (default: the recorder's, 50 Hz).
    pub live_rate_hz: Option<f64>,
    /// A plant file replacing the scenario's plant (`aerobot-launch run --plant`).
    pub plant: Option<PathBuf>,
    /// The controller's push limits replacing the scenario's `[controller] push_limits`
    /// (`aerobot-launch run --push-limits`).
    pub push_limits: Option<scenario::PushLimits>,
    /// The controller's plan start state replacing the scenario's `[controller] plan_start`
    /// (`aerobot-launch run --plan-start`).
    pub plan_start: Option<scenario::PlanStart>,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Bad scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario, `--out` or `--urdf` refused before anything starts ([`validate`]).
    #[error(transparent)]
    Check(#[from] validate::ValidateError),
    /// A file or folder could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The plant file of the run could not be written.
    #[error("{0}")]
    Plant(String),
    /// A process could not be started.
    #[error("cannot start {process} ({binary}): {source}")]
    Spawn {
        /// Process name.
        process: String,
        /// Binary.
        binary: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A process did not become ready in time.
    #[error("{process} did not become ready within {timeout_s} s (see {log})")]
    NotReady {
        /// Process.
        process: String,
        /// Timeout.
        timeout_s: f64,
        /// Its log.
        log: PathBuf,
    },
    /// A process died (or exited) during the run.
    #[error("{process} exited during the run with {status}{last_sign} (see {log})")]
    Died {
        /// Process.
        process: String,
        /// Exit status.
        status: String,
        /// Its last heartbeat or sample, as text (may be empty).
        last_sign: String,
        /// Its log.
        log: PathBuf,
    },
    /// The iceoryx2 root is too long for the run's prefix.
    #[error(transparent)]
    Prefix(#[from] PrefixFitError),
    /// The launcher's own iceoryx2 node could not be opened.
    #[error("launcher transport: {0}")]
    Transport(String),
    /// An injector (`aerobot-ctl` or `aerobot-disturb`) failed.
    #[error("{tool} failed with {status}: {stderr}")]
    Inject {
        /// Tool.
        tool: String,
        /// Status.
        status: String,
        /// Its error output.
        stderr: String,
    },
    /// The run took too long.
    #[error("the run did not finish within {0} s of wall time")]
    Timeout(f64),
    /// Ctrl-C.
    #[error("interrupted")]
    Interrupted,
    /// Shared-memory files of the run remain.
    #[error("shared-memory files of the run remain after shutdown: {0:?}")]
    Leftovers(Vec<PathBuf>),
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Installs SIGINT/SIGTERM handlers that make a run tear down and return
/// [`LaunchError::Interrupted`].
pub fn install_signal_handlers() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// Ctrl-C / SIGTERM, by our handler or (once the launcher's iceoryx2 node replaced it)
/// iceoryx2's.
pub(crate) fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst) || aerobot_transport::stop_requested()
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LaunchError + '_ {
    move |source| LaunchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What a finished run produced.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The run's folder.
    pub dir: PathBuf,
    /// The MCAP recording.
    pub recording: PathBuf,
    /// The recorder's per-topic summary (JSON text), if it wrote one.
    pub recorder_summary: Option<String>,
    /// The physics' summary (JSON text: counters, min normal forces, tilt, safe mode).
    pub physics_summary: Option<String>,
    /// Processes restarted during the run.
    pub restarts: u32,
    /// Wall time of the run (s).
    pub wall_s: f64,
}

/// Runs one scenario end to end: loads it (`--realtime` overrides its clock), starts, supervises
/// and tears down the stack on a prefix of its own, then cleans up and checks for leftovers.
/// The library entry point of `aerobot-launch run` (and of anything that runs several
/// scenarios).
pub fn run(opts: &LaunchOptions) -> Result<RunReport, LaunchError> {
    let mut scenario = validate::check(&opts.scenario, &opts.out, &opts.urdf)?;
    if opts.realtime {
        scenario.clock = Clock::Realtime;
    }
    if let Some(limits) = opts.push_limits {
        scenario.controller.push_limits = limits;
    }
    if let Some(start) = opts.plan_start {
        scenario.controller.plan_start = start;
    }
    if let Some(file) = &opts.plant {
        let plant = Some(plant::PlantRef::File(file.clone()));
        plant::check(plant.as_ref(), &opts.scenario)?;
        scenario.plant = plant;
    }
    let prefix = run_prefix(&scenario.name, std::process::id());
    let root = std::env::var_os(aerobot_transport::ENV_ROOT)
        .map_or_else(|| PathBuf::from(IOX_ROOT), PathBuf::from);
    check_prefix_fits(&root, &prefix)?;
    // Removed when the run is over, on every path (the guard drops at the end of `run`).
    let _registration = runs::register(
        &scenario,
        &prefix,
        &root,
        &RunPaths::new(&opts.out, &scenario.name).dir,
    )
    .map_err(|w| eprintln!("aerobot-launch: warning: {w}"))
    .ok();
    let result = run_stack(&scenario, opts, &prefix);
    if result.is_err() {
        let path = RunPaths::new(&opts.out, &scenario.name).physics_summary;
        if let Ok(text) = std::fs::read_to_string(&path) {
            eprintln!("aerobot-launch: physics summary: {}", text.trim());
        }
    }
    // Every child is gone now (the process set was dropped): clean what killed ones left.
    let cleaned = cleanup_run(&prefix);
    if cleaned > 0 {
        eprintln!(
            "aerobot-launch: removed the stale iceoryx2 resources of {cleaned} dead process(es)"
        );
    }
    with_leftovers(result, leftovers(&prefix))
}

/// One run in progress: what every part (start, supervise, teardown) reads.
pub(crate) struct Run<'a> {
    pub scenario: &'a Scenario,
    pub opts: &'a LaunchOptions,
    /// The run's iceoryx2 prefix (`AEROBOT_IOX_PREFIX` of every child).
    pub prefix: &'a str,
    pub paths: RunPaths,
    /// `opts.urdf` as an argument.
    pub urdf: String,
    /// The real-time settings applied to the processes.
    pub placement: rt::Placement,
}

fn run_stack(
    scenario: &Scenario,
    opts: &LaunchOptions,
    prefix: &str,
) -> Result<RunReport, LaunchError> {
    let run = Run {
        scenario,
        opts,
        prefix,
        paths: RunPaths::new(&opts.out, &scenario.name),
        urdf: opts.urdf.display().to_string(),
        placement: rt::placement(
            scenario,
            scenario.clock == Clock::Realtime,
            opts.rt_defaults,
            &rt::Capabilities::probe(),
        ),
    };
    let mut events = prepare(&run)?;
    events.log(None, "rt", "launch", &run.placement.summary);
    for w in &run.placement.warnings {
        events.log(None, "warning", "launch", w);
    }
    // Dropped last on an error: the launcher's node goes before the processes are stopped.
    let mut set = ProcessSet::default();
    let (mut node, go) = start_stack(&run, &mut set, &mut events)?;
    // Stopped (dropped) when this function returns, before the run's files are cleaned up.
    let _bridge = bridge::start(&run, &mut events)?;
    for line in runs::inject_hint(&scenario.name, prefix, scenario.clock).lines() {
        eprintln!("aerobot-launch: {line}");
    }
    let supervised = supervise(&run, &mut set, &mut node, &mut events, go)?;
    events.log(
        Some(scenario.duration),
        "finished",
        "physics",
        "duration reached",
    );
    finish(&run, &mut set, node, supervised, &mut events)
}
