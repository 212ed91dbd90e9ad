//! The launcher: validates a scenario, starts the process set in order with readiness checks,
//! injects the scenario's pushes and motions (through `aerobot-disturb` and `aerobot-ctl`, with
//! simulated start times so lockstep runs are deterministic), lets the physics run, supervises
//! every process, injects the scenario's faults, tears everything down and checks that no
//! shared-memory or iceoryx2 file of the run is left behind.
//!
//! # Supervision
//! - The launcher has an iceoryx2 node of its own (`launch`, on the run's prefix): it follows
//!   every process's [`Heartbeat`] (estimator, controller, recorder publish one at 10 Hz) so a
//!   death is reported with the last sign of life (simulated and wall time, state).
//! - A process that dies is restarted if its `[restart]` policy is `on-failure` (signal or
//!   non-zero exit, at most `max_restarts` times): the stale iceoryx2 resources of the dead
//!   process are removed first ([`Transport::cleanup_stale`]), then the same command line runs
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
//!   that no file of the run's prefix remains in `/dev/shm` or the iceoryx2 root.

pub mod scenario;

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, topics};
use aerobot_transport::{PubSubQos, Subscriber, Transport, TransportConfig};
use scenario::{Clock, PROCESSES, RestartPolicy, Scenario, ScenarioError};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Environment variable that isolates a run's iceoryx2 resources (read by the transport).
pub const ENV_PREFIX: &str = "AEROBOT_IOX_PREFIX";
/// Environment variable with a child's real-time settings (parsed by `aerobot-runtime`).
pub const ENV_RT: &str = "AEROBOT_RT";
/// How long the others get to notice a dead physics and exit on their own.
pub const PHYSICS_LOSS_GRACE: Duration = Duration::from_millis(500);
/// When a process dies and is not restarted, how long the rest keeps running before the
/// teardown: the physics notices the broken chain, brakes, and counts the missed commands it
/// then reports.
pub const FAILURE_GRACE: Duration = Duration::from_millis(100);
/// Period of the supervision loop.
const POLL: Duration = Duration::from_millis(2);
/// How long a live injector gets to send its push.
const INJECTOR_TIMEOUT: Duration = Duration::from_secs(10);
/// After a live injector has sent, how long before it is killed (the paused physics takes
/// disturbance requests every 2 ms, so the request is in before its publisher dies).
const INJECTOR_SETTLE: Duration = Duration::from_millis(30);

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
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// Bad scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A file or folder could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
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
fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst) || aerobot_transport::stop_requested()
}

/// How to start (and restart) one process.
#[derive(Debug, Clone)]
struct Spec {
    name: &'static str,
    args: Vec<String>,
    rt: Option<String>,
}

struct Proc {
    spec: Spec,
    child: Child,
    log: PathBuf,
    restarts: u32,
    /// The ready file to watch after a restart (reported once it appears).
    ready: Option<PathBuf>,
}

/// A started process set; dropping it kills what still runs.
struct ProcessSet {
    procs: Vec<Proc>,
}

impl Drop for ProcessSet {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(5));
    }
}

impl ProcessSet {
    fn shutdown(&mut self, grace: Duration) {
        for p in self.procs.iter_mut().rev() {
            if let Ok(None) = p.child.try_wait() {
                // SAFETY: kill(2) on our own child's pid.
                unsafe { libc::kill(p.child.id() as libc::pid_t, libc::SIGTERM) };
            }
        }
        let deadline = Instant::now() + grace;
        for p in self.procs.iter_mut() {
            loop {
                match p.child.try_wait() {
                    Ok(Some(_)) | Err(_) => break,
                    Ok(None) if Instant::now() >= deadline => {
                        let _ = p.child.kill();
                        let _ = p.child.wait();
                        break;
                    }
                    Ok(None) => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        }
        self.procs.clear();
    }

    fn get(&mut self, name: &str) -> Option<&mut Proc> {
        self.procs.iter_mut().find(|p| p.spec.name == name)
    }

    /// The first process (other than `except`) that has exited: its index and status.
    fn exited(&mut self, except: Option<&str>) -> Option<(usize, ExitStatus)> {
        for (i, p) in self.procs.iter_mut().enumerate() {
            if Some(p.spec.name) == except {
                continue;
            }
            if let Ok(Some(status)) = p.child.try_wait() {
                return Some((i, status));
            }
        }
        None
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LaunchError + '_ {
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

/// The run's event log: `events.jsonl` plus a line on stderr per event.
struct Events {
    file: std::fs::File,
    start: Instant,
}

impl Events {
    fn log(&mut self, sim_s: Option<f64>, event: &str, process: &str, detail: &str) {
        let wall_s = self.start.elapsed().as_secs_f64();
        let line = serde_json::json!({
            "wall_s": wall_s,
            "sim_s": sim_s,
            "event": event,
            "process": process,
            "detail": detail,
        });
        let _ = writeln!(self.file, "{line}");
        match sim_s {
            Some(t) => eprintln!(
                "aerobot-launch: [{wall_s:8.3} s, sim {t:.3} s] {process}: {event} {detail}"
            ),
            None => eprintln!("aerobot-launch: [{wall_s:8.3} s] {process}: {event} {detail}"),
        }
    }
}

/// The newest heartbeat of every process, and the newest simulated time any of them reported.
struct Watch {
    sub: Subscriber<Heartbeat>,
    last: [Option<(Heartbeat, Instant)>; ProcessId::ALL.len()],
    sim_ns: u64,
}

impl Watch {
    fn drain(&mut self) {
        while let Ok(Some(hb)) = self.sub.try_receive() {
            self.sim_ns = self.sim_ns.max(hb.header.sim_time_ns);
            if let Some(slot) = self.last.get_mut(hb.process as usize) {
                *slot = Some((hb, Instant::now()));
            }
        }
    }

    fn sim_s(&self) -> f64 {
        self.sim_ns as f64 * 1e-9
    }

    /// ", last heartbeat #7 at 1.200 s simulated, 0.080 s ago (Running)", or "".
    fn last_sign(&self, process: &str) -> String {
        let id = match process {
            "physics" => ProcessId::Physics,
            "estimator" => ProcessId::Estimator,
            "controller" => ProcessId::Controller,
            "planner" => ProcessId::Planner,
            "record" => ProcessId::Recorder,
            _ => ProcessId::Disturb,
        };
        match &self.last[id as usize] {
            None => String::new(),
            Some((hb, at)) => format!(
                ", last heartbeat #{} at {:.3} s simulated, {:.3} s ago ({:?})",
                hb.header.seq,
                hb.header.sim_time_ns as f64 * 1e-9,
                at.elapsed().as_secs_f64(),
                ProcessState::try_from(hb.state).unwrap_or_default()
            ),
        }
    }
}

fn spawn_proc(
    spec: &Spec,
    opts: &LaunchOptions,
    logs: &Path,
    prefix: &str,
    append: bool,
) -> Result<(Child, PathBuf), LaunchError> {
    let binary = opts.bin_dir.join(format!("aerobot-{}", spec.name));
    let log = logs.join(format!("{}.log", spec.name));
    let file = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(append)
        .truncate(!append)
        .open(&log)
        .map_err(io(&log))?;
    let err = file.try_clone().map_err(io(&log))?;
    let mut cmd = Command::new(&binary);
    cmd.args(&spec.args)
        .env(ENV_PREFIX, prefix)
        .stdin(Stdio::null())
        .stdout(file)
        .stderr(err);
    if let Some(rt) = &spec.rt {
        cmd.env(ENV_RT, rt);
    }
    let child = cmd.spawn().map_err(|source| LaunchError::Spawn {
        process: spec.name.to_string(),
        binary: binary.clone(),
        source,
    })?;
    Ok((child, log))
}

fn wait_ready(
    set: &mut ProcessSet,
    name: &str,
    file: &Path,
    timeout: Duration,
) -> Result<(), LaunchError> {
    let deadline = Instant::now() + timeout;
    while !file.exists() {
        if interrupted() {
            return Err(LaunchError::Interrupted);
        }
        if let Some((i, status)) = set.exited(None) {
            let p = &set.procs[i];
            return Err(LaunchError::Died {
                process: p.spec.name.to_string(),
                status: status.to_string(),
                last_sign: String::new(),
                log: p.log.clone(),
            });
        }
        if Instant::now() >= deadline {
            let log = set.get(name).map(|p| p.log.clone()).unwrap_or_default();
            return Err(LaunchError::NotReady {
                process: name.to_string(),
                timeout_s: timeout.as_secs_f64(),
                log,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

fn inject(
    tool: &str,
    opts: &LaunchOptions,
    prefix: &str,
    args: &[String],
) -> Result<(), LaunchError> {
    let binary = opts.bin_dir.join(tool);
    let out = Command::new(&binary)
        .args(args)
        .env(ENV_PREFIX, prefix)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| LaunchError::Spawn {
            process: tool.to_string(),
            binary: binary.clone(),
            source,
        })?;
    if !out.status.success() {
        return Err(LaunchError::Inject {
            tool: tool.to_string(),
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(())
}

/// Files under `/dev/shm` and the iceoryx2 root whose names contain `prefix`.
pub fn leftovers(prefix: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for root in [
        PathBuf::from("/dev/shm"),
        PathBuf::from("/tmp/aerobot-iceoryx2"),
    ] {
        let mut stack = vec![root];
        while let Some(dir) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p.clone());
                }
                if p.file_name()
                    .is_some_and(|n| n.to_string_lossy().contains(prefix))
                {
                    found.push(p);
                }
            }
        }
    }
    found
}

/// After every process of the run is gone: removes what killed processes left (dead nodes'
/// ports, services, shared memory) and the instance's node counter. Returns the number of dead
/// nodes cleaned.
pub fn cleanup_run(prefix: &str) -> u64 {
    let cfg = TransportConfig::new("launch_cleanup").with_prefix(prefix);
    let cleaned = match Transport::open(&cfg) {
        Ok(t) => {
            // `open` already removed the dead nodes it found; once more for a node that was
            // being removed by another process at that moment.
            t.startup_cleanup().cleaned + t.cleanup_stale().cleaned
        }
        Err(e) => {
            eprintln!("aerobot-launch: cannot open the run's iceoryx2 instance to clean up: {e}");
            0
        }
    };
    if let Err(e) = Transport::remove_instance_segment(&cfg) {
        eprintln!("aerobot-launch: cannot remove the run's iceoryx2 node counter: {e}");
    }
    cleaned
}

/// A live push's injector: started at its time, killed or reaped later.
struct Injector {
    at: f64,
    child: Child,
    killed: bool,
}

/// Starts `aerobot-disturb push` for `args` and waits until it has printed the request it
/// sent (one JSON line on stdout).
fn start_injector(
    opts: &LaunchOptions,
    prefix: &str,
    args: &[String],
) -> Result<Child, LaunchError> {
    let binary = opts.bin_dir.join("aerobot-disturb");
    let mut child = Command::new(&binary)
        .args(args)
        .env(ENV_PREFIX, prefix)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| LaunchError::Spawn {
            process: "disturb".into(),
            binary: binary.clone(),
            source,
        })?;
    let stdout: Option<ChildStdout> = child.stdout.take();
    let (tx, rx) = mpsc::channel();
    if let Some(out) = stdout {
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = std::io::BufReader::new(out).read_line(&mut line);
            let _ = tx.send(line);
        });
    }
    match rx.recv_timeout(INJECTOR_TIMEOUT) {
        Ok(line) if !line.trim().is_empty() => Ok(child),
        _ => {
            let _ = child.kill();
            let out = child.wait_with_output().ok();
            Err(LaunchError::Inject {
                tool: "aerobot-disturb".into(),
                status: out
                    .as_ref()
                    .map_or("no exit status".into(), |o| o.status.to_string()),
                stderr: out
                    .map(|o| String::from_utf8_lossy(&o.stderr).trim().to_string())
                    .unwrap_or_default(),
            })
        }
    }
}

fn push_args(p: &scenario::Push, id: usize, urdf: &str) -> Vec<String> {
    let s = |x: &str| x.to_string();
    let mut args = vec![
        s("push"),
        s("--link"),
        p.link.clone(),
        s("--point"),
        p.point.clone(),
        format!("--fx={}", p.fx),
        format!("--fz={}", p.fz),
        s("--duration"),
        p.duration.to_string(),
        s("--at"),
        p.at.to_string(),
        s("--profile"),
        p.profile.clone(),
        s("--id"),
        id.to_string(),
        s("--urdf"),
        urdf.to_string(),
    ];
    if let Some(f) = p.frequency {
        args.extend([s("--frequency"), f.to_string()]);
    }
    args
}

/// Sends SIGKILL to `pid` (a child of ours).
fn sigkill(pid: u32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
}

/// Runs one scenario end to end.
pub fn run(opts: &LaunchOptions) -> Result<RunReport, LaunchError> {
    let mut scenario = Scenario::load(&opts.scenario)?;
    if opts.realtime {
        scenario.clock = Clock::Realtime;
    }
    let prefix = format!(
        "aerobot_{}_{}_",
        scenario.name.replace('-', "_"),
        std::process::id()
    );
    let result = run_stack(&scenario, opts, &prefix);
    if result.is_err() {
        let path = opts
            .out
            .join(&scenario.name)
            .join("logs/physics.summary.json");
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
    let left = leftovers(&prefix);
    match result {
        Ok(report) if left.is_empty() => Ok(report),
        Ok(_) => Err(LaunchError::Leftovers(left)),
        Err(e) => {
            if !left.is_empty() {
                eprintln!("aerobot-launch: files of the run remain after shutdown: {left:?}");
            }
            Err(e)
        }
    }
}

fn run_stack(
    scenario: &Scenario,
    opts: &LaunchOptions,
    prefix: &str,
) -> Result<RunReport, LaunchError> {
    let dir = opts.out.join(&scenario.name);
    let logs = dir.join("logs");
    let ready = dir.join(".ready");
    for d in [&dir, &logs] {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    if ready.exists() {
        std::fs::remove_dir_all(&ready).map_err(io(&ready))?;
    }
    std::fs::create_dir_all(&ready).map_err(io(&ready))?;
    let events_path = dir.join("events.jsonl");
    let start = Instant::now();
    let mut events = Events {
        file: std::fs::File::create(&events_path).map_err(io(&events_path))?,
        start,
    };
    let recording = dir.join("recording.mcap");
    let physics_summary_path = logs.join("physics.summary.json");
    let _ = std::fs::remove_file(&physics_summary_path);
    let urdf = opts.urdf.display().to_string();
    let clock = scenario.clock.as_arg().to_string();
    let rf = |name: &str| ready.join(name);
    let s = |x: &str| x.to_string();
    let ready_timeout = Duration::from_secs(30);
    let action_times = scenario.action_times();

    let mut physics_args = vec![
        s("--urdf"),
        urdf.clone(),
        s("--clock"),
        clock.clone(),
        s("--duration"),
        scenario.duration.to_string(),
        s("--start-pose"),
        scenario.start_pose.clone(),
        s("--ready-file"),
        rf("physics").display().to_string(),
        s("--start-file"),
        rf("go").display().to_string(),
        s("--summary-file"),
        physics_summary_path.display().to_string(),
    ];
    if scenario.clock == Clock::Lockstep && !action_times.is_empty() {
        for t in &action_times {
            physics_args.push(format!("--pause-at={t}"));
        }
        physics_args.extend([s("--pause-dir"), ready.display().to_string()]);
    }
    let loss = scenario.on_physics_loss.as_arg().to_string();
    let args_of = |name: &str| -> Vec<String> {
        match name {
            "record" => vec![
                s("run"),
                s("--out"),
                recording.display().to_string(),
                s("--ready-file"),
                rf("record").display().to_string(),
            ],
            "physics" => physics_args.clone(),
            "planner" => vec![
                s("serve"),
                s("--urdf"),
                urdf.clone(),
                s("--ready-file"),
                rf("planner").display().to_string(),
            ],
            "estimator" => vec![
                s("--urdf"),
                urdf.clone(),
                s("--ready-file"),
                rf("estimator").display().to_string(),
                s("--on-physics-loss"),
                loss.clone(),
            ],
            _ => vec![
                s("--urdf"),
                urdf.clone(),
                s("--clock"),
                clock.clone(),
                s("--ready-file"),
                rf("controller").display().to_string(),
                s("--on-physics-loss"),
                loss.clone(),
            ],
        }
    };
    let mut set = ProcessSet { procs: Vec::new() };
    let start_proc = |set: &mut ProcessSet, name: &'static str, events: &mut Events| {
        let spec = Spec {
            name,
            args: args_of(name),
            rt: scenario
                .rt
                .get(name)
                .map(|r| r.env_value())
                .filter(|v| !v.is_empty()),
        };
        let (child, log) = spawn_proc(&spec, opts, &logs, prefix, false)?;
        events.log(
            None,
            "started",
            name,
            &format!(
                "pid {}{}",
                child.id(),
                spec.rt
                    .as_deref()
                    .map(|r| format!(", {ENV_RT}={r}"))
                    .unwrap_or_default()
            ),
        );
        set.procs.push(Proc {
            spec,
            child,
            log,
            restarts: 0,
            ready: None,
        });
        Ok::<(), LaunchError>(())
    };

    start_proc(&mut set, PROCESSES[0], &mut events)?;
    wait_ready(&mut set, "record", &rf("record"), ready_timeout)?;
    // The recorder has created every topic with its deep queues: now the launcher's node.
    let transport = Transport::open(&TransportConfig::new("launch").with_prefix(prefix))
        .map_err(|e| LaunchError::Transport(e.to_string()))?;
    let mut watch = Watch {
        sub: transport
            .subscriber::<Heartbeat>(topics::HEARTBEAT, &PubSubQos::stack())
            .map_err(|e| LaunchError::Transport(e.to_string()))?,
        last: [None; ProcessId::ALL.len()],
        sim_ns: 0,
    };
    for name in &PROCESSES[1..] {
        start_proc(&mut set, name, &mut events)?;
    }
    for name in &PROCESSES[1..] {
        wait_ready(&mut set, name, &rf(name), ready_timeout)?;
    }
    for (i, p) in scenario.push.iter().enumerate() {
        if !p.live {
            inject("aerobot-disturb", opts, prefix, &push_args(p, i + 1, &urdf))?;
        }
    }
    for (i, m) in scenario.motion.iter().enumerate() {
        let mut args = vec![s(&m.target)];
        if let Some(h) = m.height {
            args.push(h.to_string());
        }
        args.extend([
            s("--method"),
            m.method.clone(),
            s("--profile"),
            m.profile.clone(),
            s("--at"),
            m.at.to_string(),
            s("--id"),
            (i + 1).to_string(),
        ]);
        inject("aerobot-ctl", opts, prefix, &args)?;
    }
    // Everything is listening and scheduled: let the physics start stepping.
    std::fs::write(rf("go"), b"go\n").map_err(io(&rf("go")))?;
    let go = Instant::now();
    events.log(Some(0.0), "go", "launch", "");

    let timeout = opts.timeout.unwrap_or(match scenario.clock {
        Clock::Lockstep => 120.0 + 20.0 * scenario.duration,
        Clock::Realtime => 30.0 + 2.0 * scenario.duration,
    });
    let mut next_action = 0;
    let mut injectors: Vec<Injector> = Vec::new();
    let mut restarts_total = 0;
    loop {
        if interrupted() {
            return Err(LaunchError::Interrupted);
        }
        watch.drain();
        // Faults and live pushes due now.
        if let Some(&t) = action_times.get(next_action) {
            let due = match scenario.clock {
                Clock::Lockstep => rf(&format!("paused-{next_action}")).exists(),
                Clock::Realtime => go.elapsed().as_secs_f64() >= t,
            };
            if due {
                for (i, p) in scenario.push.iter().enumerate() {
                    if p.live && p.at == t {
                        let child = start_injector(opts, prefix, &push_args(p, i + 1, &urdf))?;
                        events.log(
                            Some(t),
                            "push sent",
                            "disturb",
                            &format!("pid {}, fx {} N, {} s", child.id(), p.fx, p.duration),
                        );
                        injectors.push(Injector {
                            at: t,
                            child,
                            killed: false,
                        });
                    }
                }
                for k in scenario.kill.iter().filter(|k| k.at == t) {
                    if k.process == "disturb" {
                        std::thread::sleep(INJECTOR_SETTLE);
                        for inj in injectors.iter_mut().filter(|i| i.at == t && !i.killed) {
                            sigkill(inj.child.id());
                            inj.killed = true;
                            events.log(
                                Some(t),
                                "killed",
                                "disturb",
                                &format!("SIGKILL to pid {} while it lingers", inj.child.id()),
                            );
                        }
                    } else if let Some(p) = set.get(&k.process) {
                        sigkill(p.child.id());
                        events.log(
                            Some(t),
                            "killed",
                            p.spec.name,
                            &format!("SIGKILL to pid {}", p.child.id()),
                        );
                    }
                }
                // Simulated time is at least `t` now (heartbeats lag behind).
                watch.sim_ns = watch.sim_ns.max((t * 1e9).round() as u64);
                if scenario.clock == Clock::Lockstep {
                    let resume = rf(&format!("resume-{next_action}"));
                    std::fs::write(&resume, b"resume\n").map_err(io(&resume))?;
                }
                next_action += 1;
            }
        }
        // Live injectors: a killed one is expected to die, others must succeed.
        let mut k = 0;
        while k < injectors.len() {
            match injectors[k].child.try_wait() {
                Ok(Some(status)) => {
                    let inj = injectors.swap_remove(k);
                    if !inj.killed && !status.success() {
                        return Err(LaunchError::Inject {
                            tool: "aerobot-disturb".into(),
                            status: status.to_string(),
                            stderr: String::new(),
                        });
                    }
                }
                _ => k += 1,
            }
        }
        // Restarted processes becoming ready.
        for p in set.procs.iter_mut() {
            if let Some(r) = &p.ready
                && r.exists()
            {
                events.log(Some(watch.sim_s()), "ready", p.spec.name, "after restart");
                p.ready = None;
            }
        }
        // The physics: its end is the run's end.
        if let Some(p) = set.get("physics")
            && let Ok(Some(status)) = p.child.try_wait()
        {
            if status.success() {
                break;
            }
            let log = p.log.clone();
            events.log(Some(watch.sim_s()), "died", "physics", &format!("{status}"));
            let died = Instant::now();
            // Who notices, and how fast: the `Stopping` heartbeat each sends when it sees the
            // physics' node dead, then its exit.
            let mut pending: Vec<&'static str> = ["estimator", "controller"]
                .into_iter()
                .filter(|n| set.get(n).is_some())
                .collect();
            let mut noticed: Vec<&'static str> = Vec::new();
            while !pending.is_empty() && died.elapsed() < PHYSICS_LOSS_GRACE {
                while let Ok(Some(hb)) = watch.sub.try_receive() {
                    let who = match ProcessId::try_from(hb.process) {
                        Ok(ProcessId::Estimator) => "estimator",
                        Ok(ProcessId::Controller) => "controller",
                        _ => continue,
                    };
                    if hb.state == u32::from(ProcessState::Stopping) && !noticed.contains(&who) {
                        noticed.push(who);
                        events.log(
                            None,
                            "noticed physics loss",
                            who,
                            &format!(
                                "reported {:.1} ms after the physics died",
                                died.elapsed().as_secs_f64() * 1e3
                            ),
                        );
                    }
                }
                pending.retain(|name| {
                    let Some(p) = set.get(name) else { return false };
                    match p.child.try_wait() {
                        Ok(Some(st)) => {
                            events.log(
                                None,
                                "exited after physics loss",
                                name,
                                &format!(
                                    "{:.1} ms after the physics died, {st}",
                                    died.elapsed().as_secs_f64() * 1e3
                                ),
                            );
                            false
                        }
                        _ => true,
                    }
                });
                std::thread::sleep(Duration::from_millis(1));
            }
            for name in pending {
                events.log(None, "still running", name, "after the physics died");
            }
            return Err(LaunchError::Died {
                process: "physics".into(),
                status: status.to_string(),
                last_sign: String::new(),
                log,
            });
        }
        if let Some((i, status)) = set.exited(Some("physics")) {
            let name = set.procs[i].spec.name;
            let last_sign = watch.last_sign(name);
            events.log(
                Some(watch.sim_s()),
                "died",
                name,
                &format!("{status}{last_sign}"),
            );
            let policy = scenario.restart.policy(name);
            let p = &mut set.procs[i];
            if policy == RestartPolicy::OnFailure
                && !status.success()
                && p.restarts < scenario.restart.max_restarts
            {
                let report = transport.cleanup_stale();
                events.log(
                    Some(watch.sim_s()),
                    "cleaned",
                    name,
                    &format!(
                        "stale iceoryx2 resources of {} dead node(s) removed ({} failed)",
                        report.cleaned, report.failed
                    ),
                );
                p.restarts += 1;
                restarts_total += 1;
                let mut spec = p.spec.clone();
                if name == "record" {
                    // Keep what the dead recorder wrote; the new one writes its own file.
                    if let Some(k) = spec.args.iter().position(|a| a == "--out") {
                        spec.args[k + 1] = dir
                            .join(format!("recording.r{}.mcap", p.restarts))
                            .display()
                            .to_string();
                    }
                }
                let ready_file = rf(name);
                let _ = std::fs::remove_file(&ready_file);
                let (child, log) = spawn_proc(&spec, opts, &logs, prefix, true)?;
                events.log(
                    Some(watch.sim_s()),
                    "restarted",
                    name,
                    &format!(
                        "pid {} (restart {} of at most {})",
                        child.id(),
                        p.restarts,
                        scenario.restart.max_restarts
                    ),
                );
                p.child = child;
                p.log = log;
                p.ready = Some(ready_file);
                continue;
            }
            let log = p.log.clone();
            std::thread::sleep(FAILURE_GRACE);
            return Err(LaunchError::Died {
                process: name.to_string(),
                status: status.to_string(),
                last_sign,
                log,
            });
        }
        if start.elapsed().as_secs_f64() > timeout {
            return Err(LaunchError::Timeout(timeout));
        }
        std::thread::sleep(POLL);
    }
    events.log(
        Some(scenario.duration),
        "finished",
        "physics",
        "duration reached",
    );
    // Orderly shutdown: everyone but the recorder first, then the recorder (so it sees the
    // last samples), each with SIGTERM.
    let (rec, others): (Vec<Proc>, Vec<Proc>) = std::mem::take(&mut set.procs)
        .into_iter()
        .partition(|p| p.spec.name == "record");
    set.procs = others;
    set.shutdown(Duration::from_secs(5));
    drop(watch);
    drop(transport);
    set.procs = rec;
    set.shutdown(Duration::from_secs(5));
    for mut inj in injectors {
        let _ = inj.child.kill();
        let _ = inj.child.wait();
    }
    let wall_s = start.elapsed().as_secs_f64();
    let summary_path = recording.with_extension("summary.json");
    let recorder_summary = std::fs::read_to_string(&summary_path).ok();
    let physics_summary = std::fs::read_to_string(&physics_summary_path).ok();
    if scenario.outputs.csv && recording.exists() {
        inject(
            "aerobot-record",
            opts,
            prefix,
            &[
                s("export"),
                recording.display().to_string(),
                s("--csv"),
                dir.join("csv").display().to_string(),
            ],
        )?;
    }
    Ok(RunReport {
        dir,
        recording,
        recorder_summary,
        physics_summary,
        restarts: restarts_total,
        wall_s,
    })
}
