//! The launcher: validates a scenario, starts the process set in order with readiness checks,
//! injects the scenario's pushes and motions (through `aerobot-disturb` and `aerobot-ctl`, with
//! simulated start times so lockstep runs are deterministic), lets the physics run, supervises
//! every process (one that dies ends the run, named, non-zero), tears everything down and
//! checks that no shared-memory file of the run is left behind.

pub mod scenario;

use scenario::{Clock, Scenario, ScenarioError};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Environment variable that isolates a run's iceoryx2 resources (read by the transport).
pub const ENV_PREFIX: &str = "AEROBOT_IOX_PREFIX";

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
    #[error("{process} exited during the run with {status} (see {log})")]
    Died {
        /// Process.
        process: String,
        /// Exit status.
        status: String,
        /// Its log.
        log: PathBuf,
    },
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

struct Proc {
    name: &'static str,
    child: Child,
    log: PathBuf,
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

    /// The first process (other than `except`) that has exited, with its status.
    fn exited(&mut self, except: Option<&str>) -> Option<(String, ExitStatus, PathBuf)> {
        for p in self.procs.iter_mut() {
            if Some(p.name) == except {
                continue;
            }
            if let Ok(Some(status)) = p.child.try_wait() {
                return Some((p.name.to_string(), status, p.log.clone()));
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
    /// Wall time of the run (s).
    pub wall_s: f64,
}

fn spawn(
    set: &mut ProcessSet,
    name: &'static str,
    opts: &LaunchOptions,
    logs: &Path,
    prefix: &str,
    args: &[String],
) -> Result<(), LaunchError> {
    let binary = opts.bin_dir.join(format!("aerobot-{name}"));
    let log = logs.join(format!("{name}.log"));
    let file = std::fs::File::create(&log).map_err(io(&log))?;
    let err = file.try_clone().map_err(io(&log))?;
    let child = Command::new(&binary)
        .args(args)
        .env(ENV_PREFIX, prefix)
        .stdin(Stdio::null())
        .stdout(file)
        .stderr(err)
        .spawn()
        .map_err(|source| LaunchError::Spawn {
            process: name.to_string(),
            binary: binary.clone(),
            source,
        })?;
    set.procs.push(Proc { name, child, log });
    Ok(())
}

fn wait_ready(
    set: &mut ProcessSet,
    name: &str,
    file: &Path,
    timeout: Duration,
) -> Result<(), LaunchError> {
    let deadline = Instant::now() + timeout;
    while !file.exists() {
        if INTERRUPTED.load(Ordering::SeqCst) {
            return Err(LaunchError::Interrupted);
        }
        if let Some((process, status, log)) = set.exited(None) {
            return Err(LaunchError::Died {
                process,
                status: status.to_string(),
                log,
            });
        }
        if Instant::now() >= deadline {
            let log = set
                .procs
                .iter()
                .find(|p| p.name == name)
                .map(|p| p.log.clone())
                .unwrap_or_default();
            return Err(LaunchError::NotReady {
                process: name.to_string(),
                timeout_s: timeout.as_secs_f64(),
                log,
            });
        }
        std::thread::sleep(Duration::from_millis(10));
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

/// iceoryx2 0.10 keeps one 4-byte node counter per prefix in `/dev/shm`
/// (`<prefix>…_node.…global_mgmt`) after every node of that prefix is gone; with a prefix of
/// its own per run, the launcher removes it once all its processes have exited.
fn remove_instance_counter(prefix: &str) {
    let Ok(entries) = std::fs::read_dir("/dev/shm") else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) && name.ends_with("global_mgmt") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Runs one scenario end to end.
pub fn run(opts: &LaunchOptions) -> Result<RunReport, LaunchError> {
    let mut scenario = Scenario::load(&opts.scenario)?;
    if opts.realtime {
        scenario.clock = Clock::Realtime;
    }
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
    let recording = dir.join("recording.mcap");
    let prefix = format!(
        "aerobot_{}_{}_",
        scenario.name.replace('-', "_"),
        std::process::id()
    );
    let urdf = opts.urdf.display().to_string();
    let clock = scenario.clock.as_arg().to_string();
    let rf = |name: &str| ready.join(name);
    let s = |x: &str| x.to_string();
    let start = Instant::now();
    let mut set = ProcessSet { procs: Vec::new() };
    let ready_timeout = Duration::from_secs(30);

    spawn(
        &mut set,
        "record",
        opts,
        &logs,
        &prefix,
        &[
            s("run"),
            s("--out"),
            recording.display().to_string(),
            s("--ready-file"),
            rf("record").display().to_string(),
        ],
    )?;
    wait_ready(&mut set, "record", &rf("record"), ready_timeout)?;
    spawn(
        &mut set,
        "physics",
        opts,
        &logs,
        &prefix,
        &[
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
            // In lockstep a tick that starts a motion waits for its plan (the controller waits
            // up to its 30 s plan timeout; a re-plan from a moving state takes seconds): the
            // physics must wait longer than that before calling the controller dead.
            s("--lockstep-timeout-ms"),
            s("35000"),
        ],
    )?;
    spawn(
        &mut set,
        "planner",
        opts,
        &logs,
        &prefix,
        &[
            s("serve"),
            s("--urdf"),
            urdf.clone(),
            s("--ready-file"),
            rf("planner").display().to_string(),
        ],
    )?;
    spawn(
        &mut set,
        "estimator",
        opts,
        &logs,
        &prefix,
        &[
            s("--urdf"),
            urdf.clone(),
            s("--ready-file"),
            rf("estimator").display().to_string(),
        ],
    )?;
    spawn(
        &mut set,
        "controller",
        opts,
        &logs,
        &prefix,
        &[
            s("--urdf"),
            urdf.clone(),
            s("--clock"),
            clock.clone(),
            s("--ready-file"),
            rf("controller").display().to_string(),
        ],
    )?;
    for name in ["physics", "planner", "estimator", "controller"] {
        wait_ready(&mut set, name, &rf(name), ready_timeout)?;
    }
    for (i, p) in scenario.push.iter().enumerate() {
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
            (i + 1).to_string(),
            s("--urdf"),
            urdf.clone(),
        ];
        if let Some(f) = p.frequency {
            args.extend([s("--frequency"), f.to_string()]);
        }
        inject("aerobot-disturb", opts, &prefix, &args)?;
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
        inject("aerobot-ctl", opts, &prefix, &args)?;
    }
    // Everything is listening and scheduled: let the physics start stepping.
    std::fs::write(rf("go"), b"go\n").map_err(io(&rf("go")))?;

    let timeout = opts.timeout.unwrap_or(match scenario.clock {
        Clock::Lockstep => 120.0 + 20.0 * scenario.duration,
        Clock::Realtime => 30.0 + 2.0 * scenario.duration,
    });
    loop {
        if INTERRUPTED.load(Ordering::SeqCst) {
            return Err(LaunchError::Interrupted);
        }
        if let Some(p) = set.procs.iter_mut().find(|p| p.name == "physics")
            && let Ok(Some(status)) = p.child.try_wait()
        {
            if !status.success() {
                return Err(LaunchError::Died {
                    process: "physics".into(),
                    status: status.to_string(),
                    log: p.log.clone(),
                });
            }
            break;
        }
        if let Some((process, status, log)) = set.exited(Some("physics")) {
            return Err(LaunchError::Died {
                process,
                status: status.to_string(),
                log,
            });
        }
        if start.elapsed().as_secs_f64() > timeout {
            return Err(LaunchError::Timeout(timeout));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Orderly shutdown: everyone but the recorder first, then the recorder (so it sees the
    // last samples), each with SIGTERM.
    let (rec, others): (Vec<Proc>, Vec<Proc>) = std::mem::take(&mut set.procs)
        .into_iter()
        .partition(|p| p.name == "record");
    set.procs = others;
    set.shutdown(Duration::from_secs(5));
    set.procs = rec;
    set.shutdown(Duration::from_secs(5));
    let wall_s = start.elapsed().as_secs_f64();
    let summary_path = recording.with_extension("summary.json");
    let recorder_summary = std::fs::read_to_string(&summary_path).ok();
    if scenario.outputs.csv && recording.exists() {
        inject(
            "aerobot-record",
            opts,
            &prefix,
            &[
                s("export"),
                recording.display().to_string(),
                s("--csv"),
                dir.join("csv").display().to_string(),
            ],
        )?;
    }
    remove_instance_counter(&prefix);
    let left = leftovers(&prefix);
    if !left.is_empty() {
        return Err(LaunchError::Leftovers(left));
    }
    Ok(RunReport {
        dir,
        recording,
        recorder_summary,
        wall_s,
    })
}
