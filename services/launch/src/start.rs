//! Starting a run: the run folder, the process set (spawned in order, each waited for until
//! ready), the launcher's own iceoryx2 node, the scheduled pushes and motions, then `go`.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use aerobot_msgs::{Heartbeat, topics};
use aerobot_transport::{PubSubQos, Transport, TransportConfig};

use crate::events::Events;
use crate::process::{Process, motion_args, push_args};
use crate::supervise::Watch;
use crate::{ENV_PREFIX, ENV_RT, LaunchError, Run, interrupted, io};

/// How long each process gets to create its ready file.
pub const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// Motion injectors run at once, at most: each has a publisher on the motion topic, whose
/// publisher count the stack's QoS bounds (`PubSubQos::stack().max_publishers`).
const MOTION_INJECTORS: usize = 4;
/// How long a live injector gets to send its push.
const INJECTOR_TIMEOUT: Duration = Duration::from_secs(10);

/// How to start (and restart) one process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Spec {
    pub process: Process,
    pub args: Vec<String>,
    /// The `AEROBOT_RT` value, if the scenario has real-time settings for it.
    pub rt: Option<String>,
}

/// A started process.
#[derive(Debug)]
pub(crate) struct Proc {
    pub spec: Spec,
    pub child: Child,
    pub log: PathBuf,
    pub restarts: u32,
    /// The ready file to watch after a restart (reported once it appears).
    pub ready: Option<PathBuf>,
}

/// A started process set; dropping it stops what still runs (SIGTERM, then SIGKILL after 5 s).
#[derive(Debug, Default)]
pub(crate) struct ProcessSet {
    pub procs: Vec<Proc>,
}

impl Drop for ProcessSet {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(5));
    }
}

impl ProcessSet {
    /// SIGTERM to every process still running (last started first), then waits up to `grace`
    /// for all of them, SIGKILLing the ones still there; empties the set.
    pub fn shutdown(&mut self, grace: Duration) {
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

    /// The started `process`, if it is in the set.
    pub fn get(&mut self, process: Process) -> Option<&mut Proc> {
        self.procs.iter_mut().find(|p| p.spec.process == process)
    }

    /// The first process (other than `except`) that has exited: its index and status.
    pub fn exited(&mut self, except: Option<Process>) -> Option<(usize, ExitStatus)> {
        for (i, p) in self.procs.iter_mut().enumerate() {
            if Some(p.spec.process) == except {
                continue;
            }
            if let Ok(Some(status)) = p.child.try_wait() {
                return Some((i, status));
            }
        }
        None
    }
}

/// The launcher's own iceoryx2 node and the heartbeats it follows (the watch is dropped first).
pub(crate) struct LauncherNode {
    pub watch: Watch,
    pub transport: Transport,
}

/// Creates the run folder and its `logs/`, recreates `.ready/` empty, removes a stale physics
/// summary, writes the run's plant file, the run description, and opens `events.jsonl`.
pub(crate) fn prepare(run: &Run<'_>) -> Result<Events, LaunchError> {
    let paths = &run.paths;
    for d in [&paths.dir, &paths.logs] {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    if paths.ready.exists() {
        std::fs::remove_dir_all(&paths.ready).map_err(io(&paths.ready))?;
    }
    std::fs::create_dir_all(&paths.ready).map_err(io(&paths.ready))?;
    let start = Instant::now();
    let events = Events::create(&paths.events, start)?;
    let _ = std::fs::remove_file(&paths.physics_summary);
    // Before the description: it runs the physics with `--plant <this file> --print-settings`.
    crate::plant::write_plant_file(run.scenario, paths)
        .map_err(|e| LaunchError::Plant(e.to_string()))?;
    crate::describe::write_run_description(run)?;
    Ok(events)
}

/// The first start's [`Spec`] of `process`: its command line and real-time settings.
pub(crate) fn spec(run: &Run<'_>, process: Process) -> Spec {
    let mut args = process.args(run.scenario, &run.paths, &run.urdf);
    if process == Process::Record {
        args.extend(crate::describe::record_extra_args(run));
    }
    with_rt(run, process, args)
}

/// A [`Spec`] of `process` with command line `args` plus the run's real-time settings for it
/// (`AEROBOT_RT` and the `--wait` arguments).
pub(crate) fn with_rt(run: &Run<'_>, process: Process, mut args: Vec<String>) -> Spec {
    let rt = run.placement.rt.get(process.name());
    if let Some(r) = rt {
        args.extend(r.args());
    }
    Spec {
        process,
        args,
        rt: rt.map(|r| r.env_value()).filter(|v| !v.is_empty()),
    }
}

/// Spawns `spec`'s binary from the run's binary folder with the run's prefix (and its
/// `AEROBOT_RT`), stdout and stderr into its log (appended to after a restart).
pub(crate) fn spawn(
    run: &Run<'_>,
    spec: &Spec,
    append: bool,
) -> Result<(Child, PathBuf), LaunchError> {
    let binary = run.opts.bin_dir.join(spec.process.binary());
    let log = run.paths.log(spec.process);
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
        .env(ENV_PREFIX, run.prefix)
        .stdin(Stdio::null())
        .stdout(file)
        .stderr(err);
    if let Some(rt) = &spec.rt {
        cmd.env(ENV_RT, rt);
    }
    let child = cmd.spawn().map_err(|source| LaunchError::Spawn {
        process: spec.process.name().to_string(),
        binary: binary.clone(),
        source,
    })?;
    Ok((child, log))
}

/// Spawns `process` (first start) into `set` and logs it.
fn start_process(
    run: &Run<'_>,
    set: &mut ProcessSet,
    process: Process,
    events: &mut Events,
) -> Result<(), LaunchError> {
    let spec = spec(run, process);
    let (child, log) = spawn(run, &spec, false)?;
    events.log(
        None,
        "started",
        process.name(),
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
    Ok(())
}

/// Waits until `process`'s ready `file` exists; fails if any process of the set exits first,
/// on Ctrl-C, or after `timeout`.
fn wait_ready(
    set: &mut ProcessSet,
    process: Process,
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
                process: p.spec.process.name().to_string(),
                status: status.to_string(),
                last_sign: String::new(),
                log: p.log.clone(),
            });
        }
        if Instant::now() >= deadline {
            let log = set.get(process).map(|p| p.log.clone()).unwrap_or_default();
            return Err(LaunchError::NotReady {
                process: process.name().to_string(),
                timeout_s: timeout.as_secs_f64(),
                log,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Starts the stack into `set`: the recorder (waited for: it creates every topic with its deep
/// queues), the launcher's node, the other processes (each waited for), the scheduled pushes
/// and motions; then writes the `go` file. Returns the launcher's node and the `go` instant.
pub(crate) fn start_stack(
    run: &Run<'_>,
    set: &mut ProcessSet,
    events: &mut Events,
) -> Result<(LauncherNode, Instant), LaunchError> {
    let [first, rest @ ..] = Process::ALL;
    start_process(run, set, first, events)?;
    wait_ready(set, first, &run.paths.ready_file(first), READY_TIMEOUT)?;
    // The recorder has created every topic with its deep queues: now the launcher's node.
    let transport = Transport::open(&TransportConfig::new("launch").with_prefix(run.prefix))
        .map_err(|e| LaunchError::Transport(e.to_string()))?;
    let watch = Watch::new(
        transport
            .subscriber::<Heartbeat>(topics::HEARTBEAT, &PubSubQos::stack())
            .map_err(|e| LaunchError::Transport(e.to_string()))?,
    );
    let node = LauncherNode { watch, transport };
    for process in rest {
        start_process(run, set, process, events)?;
    }
    for process in rest {
        wait_ready(set, process, &run.paths.ready_file(process), READY_TIMEOUT)?;
    }
    events.log(None, "ready", "launch", "every process is ready");
    // The scheduled pushes one after the other (the physics sums overlapping pushes in the
    // order they came), then the motions [`MOTION_INJECTORS`] at a time: each injector lingers
    // a fraction of a second until its subscriber has taken the sample, and the controller
    // starts its queued motions by time, whatever order they came in.
    let mut injected = 0;
    for (i, p) in run.scenario.push.iter().enumerate() {
        if !p.live {
            inject(run, "aerobot-disturb", &push_args(p, i + 1, &run.urdf))?;
            injected += 1;
        }
    }
    let motions: Vec<(&str, Vec<String>)> = run
        .scenario
        .motion
        .iter()
        .enumerate()
        .map(|(i, m)| ("aerobot-ctl", motion_args(m, i + 1)))
        .collect();
    for batch in motions.chunks(MOTION_INJECTORS) {
        inject_all(run, batch)?;
    }
    events.log(
        None,
        "injected",
        "launch",
        &format!("{injected} scheduled pushes, {} motions", motions.len()),
    );
    // Everything is listening and scheduled: let the physics start stepping.
    let go_file = run.paths.go_file();
    std::fs::write(&go_file, b"go\n").map_err(io(&go_file))?;
    let go = Instant::now();
    events.log(Some(0.0), "go", "launch", "");
    Ok((node, go))
}

/// Runs `tool` (a binary of the run's binary folder) with `args` to completion; fails naming
/// it, with its stderr, if it exits non-zero.
pub(crate) fn inject(run: &Run<'_>, tool: &str, args: &[String]) -> Result<(), LaunchError> {
    inject_all(run, &[(tool, args.to_vec())])
}

/// Runs every `(tool, args)` at once and waits for all; fails naming the first (in the given
/// order) that could not start or exited non-zero, with its stderr.
pub(crate) fn inject_all(run: &Run<'_>, tools: &[(&str, Vec<String>)]) -> Result<(), LaunchError> {
    let mut children = Vec::with_capacity(tools.len());
    for (tool, args) in tools {
        let binary = run.opts.bin_dir.join(tool);
        let child = Command::new(&binary)
            .args(args)
            .env(ENV_PREFIX, run.prefix)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| LaunchError::Spawn {
                process: tool.to_string(),
                binary: binary.clone(),
                source,
            });
        children.push((tool, child));
    }
    let mut first_error = None;
    for (tool, child) in children {
        let result = child.and_then(|c| {
            c.wait_with_output().map_err(|source| LaunchError::Spawn {
                process: tool.to_string(),
                binary: run.opts.bin_dir.join(tool),
                source,
            })
        });
        let err = match result {
            Ok(out) if out.status.success() => None,
            Ok(out) => Some(LaunchError::Inject {
                tool: tool.to_string(),
                status: out.status.to_string(),
                stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
            }),
            Err(e) => Some(e),
        };
        if first_error.is_none() {
            first_error = err;
        }
    }
    first_error.map_or(Ok(()), Err)
}

/// A live push's injector: started at its time, killed or reaped later.
#[derive(Debug)]
pub(crate) struct Injector {
    pub at: f64,
    pub child: Child,
    pub killed: bool,
}

/// Starts `aerobot-disturb push` for `args` and waits until it has printed the request it
/// sent (one JSON line on stdout).
pub(crate) fn start_injector(run: &Run<'_>, args: &[String]) -> Result<Child, LaunchError> {
    let binary = run.opts.bin_dir.join("aerobot-disturb");
    let mut child = Command::new(&binary)
        .args(args)
        .env(ENV_PREFIX, run.prefix)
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

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::LaunchOptions;
    use crate::paths::RunPaths;
    use crate::scenario::Scenario;

    fn options(realtime: bool) -> LaunchOptions {
        LaunchOptions {
            scenario: PathBuf::from("t.toml"),
            out: PathBuf::from("out"),
            bin_dir: PathBuf::from("bin"),
            urdf: PathBuf::from("u.urdf"),
            realtime,
            timeout: None,
            rt_defaults: true,
            live: None,
            live_rate_hz: None,
            plant: None,
            push_limits: None,
            plan_start: None,
        }
    }

    fn run<'a>(scenario: &'a Scenario, opts: &'a LaunchOptions) -> Run<'a> {
        Run {
            scenario,
            opts,
            prefix: "p_",
            paths: RunPaths::new(&opts.out, &scenario.name),
            urdf: "u.urdf".into(),
            placement: crate::rt::placement(
                scenario,
                opts.realtime,
                opts.rt_defaults,
                &crate::rt::Capabilities::probe(),
            ),
        }
    }

    #[test]
    fn a_process_gets_aerobot_rt_only_for_non_empty_settings() {
        let scenario = Scenario::parse(
            "name = \"x\"\nduration = 1.0\n[rt.physics]\ncpu = 1\nfifo = 80\nmlock = true\n[rt.planner]\nmlock = false\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let opts = options(false);
        let run = run(&scenario, &opts);
        let physics = spec(&run, Process::Physics);
        assert_eq!(physics.rt.as_deref(), Some("cpu=1,fifo=80,mlock"));
        assert_eq!(
            physics.args,
            Process::Physics.args(&scenario, &run.paths, "u.urdf")
        );
        assert_eq!(spec(&run, Process::Planner).rt, None, "all settings off");
        assert_eq!(spec(&run, Process::Estimator).rt, None, "no table");
    }

    #[test]
    fn a_wait_setting_becomes_the_process_arguments() {
        let scenario = Scenario::parse(
            "name = \"x\"\nduration = 1.0\n[rt.estimator]\ncpu = 1\nwait = \"prewake\"\nprewake_lead_us = 35\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let opts = options(true);
        let run = run(&scenario, &opts);
        let e = spec(&run, Process::Estimator);
        assert_eq!(e.rt.as_deref(), Some("cpu=1"));
        assert_eq!(
            &e.args[e.args.len() - 4..],
            ["--wait", "prewake", "--prewake-lead-us", "35"]
        );
        // The scenario's tables win over the default: the controller gets nothing.
        assert_eq!(
            spec(&run, Process::Controller).args,
            Process::Controller.args(&scenario, &run.paths, "u.urdf")
        );
    }
}
