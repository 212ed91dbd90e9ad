//! Full-loop benchmark: the real process set under `aerobot-launch run --realtime`, the
//! improved-TSID stand/sit motions of `launch/bench/standsit.toml` repeated for the run's
//! length, in several real-time configurations (core placement, SCHED_FIFO + mlock, a CPU hog
//! on the other core).
//!
//! Per-process settings go through the scenario's `[rt.<process>]` table when the launcher
//! accepts it (checked with `aerobot-launch check` on a probe scenario), else through the
//! environment the launcher passes to its children (`AEROBOT_RT_<PROCESS>`, read by
//! `aerobot_process::apply_rt_from_env`). While the run goes, the children of the launcher
//! are found in `/proc` and their CPU time is sampled every [`SAMPLE_PERIOD`]; after it, the
//! recording gives the latencies ([`crate::analysis`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_process::process_rt_var;
use serde::{Deserialize, Serialize};

use crate::analysis::{LoopHistograms, LoopStats, analyze_loop};
use crate::cpu::{CpuHog, children_of};
use crate::cpu_samples::CpuSamples;
pub use crate::cpu_samples::{MissAttribution, ProcessCpu};
use crate::kernel_trace::KernelTrace;
pub use crate::loop_configs::{
    BENCH_BRIDGE, LOOP_CPU, LOOP_FIFO, LoopConfig, OTHER_CPU, PREWAKE_LEAD_US, PREWAKE_POLL_US,
    RtSpec, Wait, standard_configs,
};

/// The launcher's process names, as in `[rt.<process>]` and the binaries `aerobot-<name>`.
pub const PROCESSES: [&str; 5] = ["physics", "estimator", "controller", "planner", "record"];
/// The processes of the 1 kHz loop.
pub const LOOP_PROCESSES: [&str; 3] = ["physics", "estimator", "controller"];
/// Physics tick (the launcher's realtime default), ns.
pub const PERIOD_NS: u64 = 1_000_000;
/// Physics' command deadline after each sensor sample (its default: 80 % of the period), ns.
pub const COMMAND_TIMEOUT_NS: u64 = 800_000;
/// Physics' start-up handshake: the first sample's longest wait for its answer before the
/// clock starts (its `--first-answer-wait-ms` default), ns.
pub const FIRST_ANSWER_WAIT_NS: u64 = 1_000_000_000;
/// How often the processes' CPU time is read.
pub const SAMPLE_PERIOD: Duration = Duration::from_millis(100);
/// The controller queues at most this many motions (`aerobot_controller::MOTION_QUEUE`).
pub const MAX_MOTIONS: usize = 32;

/// Options of the full-loop benchmark.
#[derive(Debug, Clone)]
pub struct LoopBenchOptions {
    /// Folder of the `aerobot-*` binaries.
    pub bin_dir: PathBuf,
    /// Output folder; runs go to `<out>/loop/bench-<config>/`.
    pub out: PathBuf,
    /// Template scenario (`launch/bench/standsit.toml`).
    pub template: PathBuf,
    /// Robot description.
    pub urdf: PathBuf,
    /// Length of each run, wall s.
    pub duration_s: f64,
    /// Profile the loop processes with `perf` for this long in each run (s; `None`: no
    /// breakdown).
    pub profile_s: Option<f64>,
    /// Record a kernel trace of the run and read its misses against it
    /// ([`crate::kernel_trace`]).
    pub kernel_trace: bool,
    /// Stalls to inject on the loop CPU during the run ([`crate::stall`]; `None`: none).
    pub stalls: Option<crate::stall::StallPlan>,
}

/// When profiling starts, wall s after a run's processes appear (past the launch and the
/// first plan).
pub const PROFILE_START_S: f64 = 2.0;

/// The profiler of one run: started once the loop processes have run [`PROFILE_START_S`].
#[derive(Debug, Default)]
struct RunProfile {
    started: Option<Result<crate::profile::Profiler, String>>,
}

impl RunProfile {
    fn poll(
        &mut self,
        opts: &LoopBenchOptions,
        dir: &Path,
        since: Instant,
        procs: &[(String, u32)],
    ) {
        let Some(s) = opts.profile_s else { return };
        let loop_procs: Vec<(String, u32)> = procs
            .iter()
            .filter(|(n, _)| LOOP_PROCESSES.contains(&n.as_str()))
            .cloned()
            .collect();
        if self.started.is_none()
            && loop_procs.len() == LOOP_PROCESSES.len()
            && since.elapsed().as_secs_f64() >= PROFILE_START_S
        {
            let len = s.min(opts.duration_s - PROFILE_START_S - 1.0).max(0.5);
            self.started = Some(crate::profile::Profiler::start(dir, &loop_procs, len));
        }
    }

    /// µs per cycle per stage of each profiled process, its system calls per cycle, and why
    /// there is no profile.
    fn finish(self, cpu: &BTreeMap<String, ProcessCpu>) -> RunProfileResult {
        match self.started {
            None => (BTreeMap::new(), BTreeMap::new(), None),
            Some(Err(why)) => (BTreeMap::new(), BTreeMap::new(), Some(why)),
            Some(Ok(mut p)) => {
                let syscalls = p.syscalls();
                let mut out = BTreeMap::new();
                for (name, shares) in p.finish() {
                    let per_cycle = cpu.get(&name).map_or(0.0, |c| c.us_per_cycle);
                    out.insert(
                        name,
                        shares
                            .into_iter()
                            .map(|(st, f)| (st.name().to_string(), f * per_cycle))
                            .collect(),
                    );
                }
                (out, syscalls, None)
            }
        }
    }
}

/// Stages, system calls and the reason for no profile (see [`RunProfile::finish`]).
type RunProfileResult = (
    BTreeMap<String, BTreeMap<String, f64>>,
    BTreeMap<String, crate::profile::SyscallCounts>,
    Option<String>,
);

/// Why a full-loop run failed.
#[derive(Debug, thiserror::Error)]
pub enum LoopBenchError {
    /// File I/O.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The template is not a valid scenario table.
    #[error("template {path}: {message}")]
    Template {
        /// File.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// `--duration` out of range.
    #[error("--duration {0}: expected a finite number of seconds in [1, 3600]")]
    Duration(f64),
    /// The launcher could not be started.
    #[error("cannot start {exe}: {source}")]
    Spawn {
        /// Executable.
        exe: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The launcher failed.
    #[error("aerobot-launch failed for config {config} with {status}; see {log}")]
    Launch {
        /// Config.
        config: String,
        /// Exit status.
        status: String,
        /// Its log.
        log: PathBuf,
    },
    /// The recording could not be read.
    #[error(transparent)]
    Recording(#[from] aerobot_recording::ReadError),
    /// The floor chain failed.
    #[error("{0}")]
    Floor(String),
    /// A kernel trace could not be read.
    #[error("kernel trace: {0}")]
    Trace(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LoopBenchError + '_ {
    move |source| LoopBenchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The result of one configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopResult {
    /// The configuration.
    pub config: LoopConfig,
    /// How the settings reached the processes.
    pub rt_via: String,
    /// The generated scenario.
    pub scenario: PathBuf,
    /// The run's folder.
    pub run_dir: PathBuf,
    /// Motions scheduled (stand/sit).
    pub motions: usize,
    /// Latencies, misses.
    pub stats: LoopStats,
    /// CPU per process over the window where all were sampled.
    pub cpu: BTreeMap<String, ProcessCpu>,
    /// physics + estimator + controller, % of one core.
    pub loop_cpu_percent: f64,
    /// Length of the CPU window, s.
    pub cpu_window_s: f64,
    /// Real-time warnings the processes logged (e.g. SCHED_FIFO not permitted).
    pub rt_warnings: Vec<String>,
    /// `/proc/loadavg` before the run.
    pub loadavg_before: String,
    /// Wall time of the whole launcher run, s.
    pub wall_s: f64,
    /// What the misses coincided with.
    #[serde(default)]
    pub misses: MissAttribution,
    /// Where each loop process's CPU goes: stage → µs per cycle ([`crate::profile`]).
    #[serde(default)]
    pub stages: BTreeMap<String, BTreeMap<String, f64>>,
    /// System calls and context switches per cycle of each profiled loop process.
    #[serde(default)]
    pub syscalls: BTreeMap<String, crate::profile::SyscallCounts>,
    /// Why there is no breakdown although one was asked for.
    #[serde(default)]
    pub profile_note: Option<String>,
    /// The misses read against the run's kernel trace (`--kernel-trace`).
    #[serde(default)]
    pub kernel_trace: Option<crate::kernel_trace::TracedMisses>,
    /// Why there is no kernel reading although one was asked for.
    #[serde(default)]
    pub kernel_trace_note: Option<String>,
    /// What the stalls injected on the loop CPU cost the run (`--inject-stall-ms`).
    #[serde(default)]
    pub stall_recovery: Option<crate::stall::StallRecovery>,
    /// Why no stalls were injected although they were asked for.
    #[serde(default)]
    pub stall_note: Option<String>,
    /// Histograms (not serialised).
    #[serde(skip)]
    pub histograms: Option<LoopHistograms>,
}

/// `/proc/loadavg`, trimmed.
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// Builds the scenario of `config` from `template`: name `bench-<config>`, realtime,
/// `duration_s`, no CSV export, the template's motions repeated every cycle (cycle = twice the
/// span of the template's motions; stretched so that at most [`MAX_MOTIONS`] fit), and the
/// `[rt.*]` tables when `rt_table` is set. Returns the TOML text and the motion count.
pub fn build_scenario(
    template: &str,
    template_path: &Path,
    config: &LoopConfig,
    duration_s: f64,
    rt_table: bool,
) -> Result<(String, usize), LoopBenchError> {
    let bad = |message: String| LoopBenchError::Template {
        path: template_path.to_path_buf(),
        message,
    };
    let mut t: toml::Table = toml::from_str(template).map_err(|e| bad(e.to_string()))?;
    let motions: Vec<toml::Table> = match t.remove("motion") {
        Some(toml::Value::Array(a)) => a
            .into_iter()
            .map(|v| match v {
                toml::Value::Table(m) => Ok(m),
                _ => Err(bad("motion: expected an array of tables".into())),
            })
            .collect::<Result<_, _>>()?,
        Some(_) => return Err(bad("motion: expected an array of tables".into())),
        None => Vec::new(),
    };
    let at = |m: &toml::Table| -> Result<f64, LoopBenchError> {
        match m.get("at") {
            Some(toml::Value::Float(f)) => Ok(*f),
            Some(toml::Value::Integer(i)) => Ok(*i as f64),
            _ => Err(bad("motion.at: expected a number".into())),
        }
    };
    let mut times = Vec::with_capacity(motions.len());
    for m in &motions {
        times.push(at(m)?);
    }
    let mut scheduled = Vec::new();
    if !motions.is_empty() {
        let first = times.iter().copied().fold(f64::INFINITY, f64::min);
        let last = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut cycle = (2.0 * (last - first)).max(1.0);
        let max_cycles = (MAX_MOTIONS / motions.len()).max(1) as f64;
        let cycles_needed = ((duration_s - first) / cycle).ceil().max(1.0);
        if cycles_needed > max_cycles {
            cycle = (duration_s - first) / max_cycles;
        }
        let mut i = 0.0;
        'cycles: loop {
            for (m, &t0) in motions.iter().zip(&times) {
                let when = t0 + i * cycle;
                // Leave half a second after the last start; never exceed the queue.
                if when > duration_s - 0.5 || scheduled.len() >= MAX_MOTIONS {
                    break 'cycles;
                }
                let mut m = m.clone();
                m.insert(
                    "at".into(),
                    toml::Value::Float((when * 1000.0).round() / 1000.0),
                );
                scheduled.push(toml::Value::Table(m));
            }
            i += 1.0;
        }
    }
    let n = scheduled.len();
    t.insert(
        "name".into(),
        toml::Value::String(format!("bench-{}", config.name)),
    );
    t.insert(
        "description".into(),
        toml::Value::String(format!("aerobot-bench full loop: {}", config.description)),
    );
    t.insert("duration".into(), toml::Value::Float(duration_s));
    t.insert("clock".into(), toml::Value::String("realtime".into()));
    let mut outputs = toml::Table::new();
    outputs.insert("csv".into(), toml::Value::Boolean(false));
    t.insert("outputs".into(), toml::Value::Table(outputs));
    if !scheduled.is_empty() {
        t.insert("motion".into(), toml::Value::Array(scheduled));
    }
    if rt_table && !config.rt.is_empty() {
        let mut rt = toml::Table::new();
        for (p, spec) in &config.rt {
            let mut e = toml::Table::new();
            if let Some(c) = spec.cpu {
                e.insert("cpu".into(), toml::Value::Integer(c as i64));
            }
            if let Some(f) = spec.fifo {
                e.insert("fifo".into(), toml::Value::Integer(i64::from(f)));
            }
            if spec.mlock {
                e.insert("mlock".into(), toml::Value::Boolean(true));
            }
            if let Some(w) = spec.wait {
                e.insert("wait".into(), toml::Value::String(w.name().into()));
            }
            rt.insert(p.clone(), toml::Value::Table(e));
        }
        t.insert("rt".into(), toml::Value::Table(rt));
    }
    if config.bridge {
        let b: toml::Table = toml::from_str(BENCH_BRIDGE).map_err(|e| bad(e.to_string()))?;
        t.insert("bridge".into(), toml::Value::Table(b));
    }
    let text = toml::to_string(&t).map_err(|e| bad(e.to_string()))?;
    Ok((
        format!(
            "# Generated by aerobot-bench from {}\n{text}",
            template_path.display()
        ),
        n,
    ))
}

/// Whether `aerobot-launch check` accepts `[rt.<process>]` tables for every process.
pub fn launcher_has_rt_table(bin_dir: &Path, dir: &Path) -> bool {
    let probe = dir.join("rt-probe.toml");
    let mut text = String::from("name = \"rt-probe\"\nduration = 1.0\nclock = \"realtime\"\n");
    for p in PROCESSES {
        text.push_str(&format!("\n[rt.{p}]\ncpu = 0\nfifo = 10\nmlock = true\n"));
    }
    if std::fs::write(&probe, text).is_err() {
        return false;
    }
    let ok = Command::new(bin_dir.join("aerobot-launch"))
        .arg("check")
        .arg(&probe)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let _ = std::fs::remove_file(&probe);
    ok
}

/// The floor of the full loop ([`crate::floor`]) in `config`'s placement, sampled and analysed
/// as a stack run is.
fn run_floor_config(
    opts: &LoopBenchOptions,
    config: &LoopConfig,
    scenario: PathBuf,
    motions: usize,
) -> Result<LoopResult, LoopBenchError> {
    let run_dir = opts.out.join("loop").join(format!("bench-{}", config.name));
    let exe = opts.bin_dir.join("aerobot-bench");
    let floor_err = |e: crate::floor::FloorError| LoopBenchError::Floor(e.to_string());
    let loadavg_before = loadavg();
    let stalls = Stalls::start(opts);
    let started = Instant::now();
    let mut run = crate::floor::FloorRun::start(
        &exe,
        config,
        &run_dir,
        &scenario,
        &opts.urdf,
        opts.duration_s,
    )
    .map_err(floor_err)?;
    let pids: Vec<(String, u32)> = run
        .pids()
        .into_iter()
        .map(|(n, p)| (n.to_string(), p))
        .collect();
    let mut samples = CpuSamples::default();
    let mut profile = RunProfile::default();
    while !run.physics_done().map_err(floor_err)? {
        samples.sample(&pids);
        profile.poll(opts, &run_dir, run.started, &pids);
        std::thread::sleep(SAMPLE_PERIOD);
    }
    let (rec, rt_warnings) = run.finish().map_err(floor_err)?;
    let stalls = stalls.stop();
    let wall_s = started.elapsed().as_secs_f64();
    let mut result = analysed(
        RunMeta {
            config: config.clone(),
            rt_via: "aerobot-bench floor-node arguments".into(),
            scenario,
            run_dir,
            motions,
            rt_warnings,
            loadavg_before,
            wall_s,
        },
        (&rec.sensor, &rec.estimate, &rec.command, &rec.status),
        &samples,
        profile,
    );
    stalls.read(&mut result, (&rec.sensor, &rec.estimate, &rec.command));
    Ok(result)
}

/// The stall injector of one run ([`crate::stall`]), if the options ask for one.
struct Stalls {
    plan: Option<crate::stall::StallPlan>,
    cpu: usize,
    injector: Option<Result<crate::stall::StallInjector, crate::stall::StallError>>,
}

/// The stalls a run got, once its processes have exited.
struct StallsMade {
    plan: Option<crate::stall::StallPlan>,
    cpu: usize,
    made: Option<Result<Vec<crate::stall::Stall>, crate::stall::StallError>>,
}

impl Stalls {
    /// Starts injecting on the loop CPU (the last), if asked to.
    fn start(opts: &LoopBenchOptions) -> Stalls {
        let cpu = crate::cpu::online_cpus().saturating_sub(1);
        Stalls {
            plan: opts.stalls,
            cpu,
            injector: opts
                .stalls
                .map(|p| crate::stall::StallInjector::start(cpu, p)),
        }
    }

    /// Stops injecting (the run is over).
    fn stop(self) -> StallsMade {
        StallsMade {
            plan: self.plan,
            cpu: self.cpu,
            made: self
                .injector
                .map(|i| i.and_then(crate::stall::StallInjector::finish)),
        }
    }
}

impl StallsMade {
    /// Reads the run against the stalls made (and lists them in its folder).
    fn read(
        self,
        result: &mut LoopResult,
        samples: (
            &[aerobot_msgs::SensorSample],
            &[aerobot_msgs::StateEstimate],
            &[aerobot_msgs::ActuatorCommand],
        ),
    ) {
        let (Some(plan), Some(made)) = (self.plan, self.made) else {
            return;
        };
        match made {
            Ok(stalls) => {
                // For a reader to line the run up with its stalls.
                let list: String = stalls
                    .iter()
                    .map(|s| format!("{} {}\n", s.from_ns, s.to_ns))
                    .collect();
                let path = result.run_dir.join(crate::stall::STALLS_FILE);
                if let Err(e) = std::fs::write(&path, list) {
                    tracing::warn!(path = %path.display(), error = %e, "cannot write the stall list");
                }
                result.stall_recovery = Some(crate::stall::recovery(
                    plan,
                    &stalls,
                    self.cpu as u32,
                    samples,
                    result.stats.loop_closed_seq,
                    COMMAND_TIMEOUT_NS,
                    result.stats.sensor_to_command.p99_ns,
                ));
            }
            Err(e) => result.stall_note = Some(e.to_string()),
        }
    }
}

/// What identifies a run, beside its samples.
struct RunMeta {
    config: LoopConfig,
    rt_via: String,
    scenario: PathBuf,
    run_dir: PathBuf,
    motions: usize,
    rt_warnings: Vec<String>,
    loadavg_before: String,
    wall_s: f64,
}

/// The result of a run, stack or floor alike: latencies from its samples, CPU and misses from
/// its CPU samples, the profile if one was taken.
fn analysed(
    meta: RunMeta,
    (sensor, estimate, command, status): (
        &[aerobot_msgs::SensorSample],
        &[aerobot_msgs::StateEstimate],
        &[aerobot_msgs::ActuatorCommand],
        &[aerobot_msgs::ControllerStatus],
    ),
    samples: &CpuSamples,
    profile: RunProfile,
) -> LoopResult {
    let (stats, histograms) = analyze_loop(
        sensor,
        estimate,
        command,
        status,
        PERIOD_NS,
        COMMAND_TIMEOUT_NS,
    );
    let (cpu, loop_cpu_percent, cpu_window_s) = samples.summary(sensor);
    let (stages, syscalls, profile_note) = profile.finish(&cpu);
    LoopResult {
        misses: samples.attribute_misses(
            sensor,
            &stats.late_ticks,
            stats.solve_time.p99_ns,
            stats.loop_closed_seq,
        ),
        stages,
        syscalls,
        profile_note,
        kernel_trace: None,
        kernel_trace_note: None,
        stall_recovery: None,
        stall_note: None,
        config: meta.config,
        rt_via: meta.rt_via,
        scenario: meta.scenario,
        run_dir: meta.run_dir,
        motions: meta.motions,
        stats,
        cpu,
        loop_cpu_percent,
        cpu_window_s,
        rt_warnings: meta.rt_warnings,
        loadavg_before: meta.loadavg_before,
        wall_s: meta.wall_s,
        histograms: Some(histograms),
    }
}

/// What the launcher's events (the run's `events.jsonl`) say of the real-time settings it
/// applied: its `rt` event (e.g. the default placement it chose), and its warnings (a
/// placement it fell back from, a privilege it lacks).
fn launcher_placement(events: &str) -> (Option<String>, Vec<String>) {
    let mut applied = None;
    let mut warnings = Vec::new();
    for line in events.lines() {
        let Ok(e) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if e["process"] != "launch" {
            continue;
        }
        let detail = e["detail"].as_str().unwrap_or_default().to_string();
        match e["event"].as_str() {
            Some("rt") => applied = applied.or(Some(detail)),
            Some("warning") => warnings.push(format!("launch: {detail}")),
            _ => {}
        }
    }
    (applied, warnings)
}

fn rt_warnings(logs: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(logs) else {
        return out;
    };
    let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    paths.sort();
    for p in paths {
        let Ok(text) = std::fs::read_to_string(&p) else {
            continue;
        };
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for line in text.lines() {
            if line.contains("cannot pin")
                || line.contains("cannot switch to SCHED_FIFO")
                || line.contains("cannot lock memory")
            {
                out.push(format!("{name}: {}", line.trim()));
            }
        }
    }
    out
}

/// Runs one configuration end to end and analyses it.
pub fn run_loop_config(
    opts: &LoopBenchOptions,
    config: &LoopConfig,
    rt_table: bool,
) -> Result<LoopResult, LoopBenchError> {
    if !(opts.duration_s.is_finite() && (1.0..=3600.0).contains(&opts.duration_s)) {
        return Err(LoopBenchError::Duration(opts.duration_s));
    }
    let loop_dir = opts.out.join("loop");
    std::fs::create_dir_all(&loop_dir).map_err(io(&loop_dir))?;
    let template = std::fs::read_to_string(&opts.template).map_err(io(&opts.template))?;
    let (text, motions) =
        build_scenario(&template, &opts.template, config, opts.duration_s, rt_table)?;
    let scenario = loop_dir.join(format!("bench-{}.toml", config.name));
    std::fs::write(&scenario, text).map_err(io(&scenario))?;
    if config.floor {
        return run_floor_config(opts, config, scenario, motions);
    }
    let run_dir = loop_dir.join(format!("bench-{}", config.name));
    let launcher_log = loop_dir.join(format!("bench-{}.launch.log", config.name));
    let log = std::fs::File::create(&launcher_log).map_err(io(&launcher_log))?;
    let log_err = log.try_clone().map_err(io(&launcher_log))?;

    let exe = opts.bin_dir.join("aerobot-launch");
    let mut cmd = Command::new(&exe);
    cmd.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&loop_dir)
        .arg("--bin-dir")
        .arg(&opts.bin_dir)
        .arg("--urdf")
        .arg(&opts.urdf)
        .arg("--realtime")
        .args(config.no_rt.then_some("--no-rt"))
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(log_err)
        .env_remove(aerobot_process::ENV_RT);
    for p in PROCESSES {
        cmd.env_remove(process_rt_var(p));
    }
    let rt_via = if config.rt.is_empty() {
        "none".to_string()
    } else if rt_table {
        "scenario [rt.*] tables".to_string()
    } else {
        for (p, spec) in &config.rt {
            cmd.env(process_rt_var(p), spec.env_value());
        }
        "AEROBOT_RT_<PROCESS> in the launcher's environment".to_string()
    };
    let loadavg_before = loadavg();
    let hog = config.hog_cpu.map(CpuHog::start);
    let stalls = Stalls::start(opts);
    let trace = opts
        .kernel_trace
        .then(|| KernelTrace::start(trace_buffer_kb(opts.duration_s)));
    let started = Instant::now();
    let mut child = cmd.spawn().map_err(|source| LoopBenchError::Spawn {
        exe: exe.clone(),
        source,
    })?;
    let launcher_pid = child.id();
    let mut samples = CpuSamples::default();
    let mut profile = RunProfile::default();
    let mut first_seen: Option<Instant> = None;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) => {}
            Err(source) => {
                return Err(LoopBenchError::Io {
                    path: exe.clone(),
                    source,
                });
            }
        }
        let children: Vec<(String, u32)> = children_of(launcher_pid)
            .into_iter()
            .filter_map(|(pid, exe_name)| {
                let name = exe_name.strip_prefix("aerobot-")?;
                PROCESSES.contains(&name).then(|| (name.to_string(), pid))
            })
            .collect();
        samples.sample(&children);
        if let Some(t) = first_seen {
            profile.poll(opts, &run_dir, t, &children);
        } else if children.len() >= LOOP_PROCESSES.len() {
            first_seen = Some(Instant::now());
        }
        std::thread::sleep(SAMPLE_PERIOD);
    };
    drop(hog);
    let stalls = stalls.stop();
    let wall_s = started.elapsed().as_secs_f64();
    let trace_path = run_dir.join("kernel-trace.txt");
    let trace = trace.map(|t| t.and_then(|t| t.finish(&trace_path)));
    if !status.success() {
        // The trace (up to a GB) is of no use without the run's recording.
        let _ = std::fs::remove_file(&trace_path);
        return Err(LoopBenchError::Launch {
            config: config.name.clone(),
            status: status.to_string(),
            log: launcher_log,
        });
    }
    let rec = aerobot_recording::read_recording(&run_dir.join("recording.mcap"))?;
    let loop_pids = samples.pids_of(&LOOP_PROCESSES);
    // The launcher's own account: a default placement it could not apply (one CPU, no
    // SCHED_FIFO) is said there, not in the processes' logs.
    let (applied, mut warnings) = launcher_placement(
        &std::fs::read_to_string(run_dir.join("events.jsonl")).unwrap_or_default(),
    );
    warnings.extend(rt_warnings(&run_dir.join("logs")));
    let rt_via = match applied {
        Some(a) if config.rt.is_empty() => a,
        _ => rt_via,
    };
    let mut result = analysed(
        RunMeta {
            config: config.clone(),
            rt_via,
            scenario,
            rt_warnings: warnings,
            run_dir,
            motions,
            loadavg_before,
            wall_s,
        },
        (
            &rec.sensor,
            &rec.estimate,
            &rec.command,
            &rec.controller_status,
        ),
        &samples,
        profile,
    );
    if let Some(trace) = trace {
        match trace.and_then(|lost| {
            read_trace(
                &trace_path,
                lost,
                &loop_pids,
                (&rec.sensor, &rec.command),
                &result.stats,
            )
        }) {
            Ok(t) => result.kernel_trace = Some(t),
            Err(e) => result.kernel_trace_note = Some(e.to_string()),
        }
        let _ = std::fs::remove_file(&trace_path);
    }
    stalls.read(&mut result, (&rec.sensor, &rec.estimate, &rec.command));
    Ok(result)
}

/// The misses of the stack run in `run_dir` read against the kernel trace `trace` (the loop
/// processes found in it by name): `aerobot-bench trace-misses`.
pub fn trace_misses(
    run_dir: &Path,
    trace: &Path,
) -> Result<crate::kernel_trace::TracedMisses, LoopBenchError> {
    let rec = aerobot_recording::read_recording(&run_dir.join("recording.mcap"))?;
    let (stats, _) = analyze_loop(
        &rec.sensor,
        &rec.estimate,
        &rec.command,
        &rec.controller_status,
        PERIOD_NS,
        COMMAND_TIMEOUT_NS,
    );
    let trace_err = |e: crate::kernel_trace::TraceError| LoopBenchError::Trace(e.to_string());
    let pids = crate::kernel_trace::stack_pids_of(trace).map_err(trace_err)?;
    let reading = crate::kernel_trace::dark_intervals_of(trace, &pids).map_err(trace_err)?;
    let mut t = crate::kernel_trace::attribute(
        &rec.sensor,
        &rec.command,
        &reading,
        stats.loop_closed_seq,
        COMMAND_TIMEOUT_NS,
        stats.sensor_to_command.p99_ns,
    );
    t.excerpt = trace.to_path_buf();
    Ok(t)
}

/// A kernel trace's ring buffer per CPU for a run of `duration_s`: 1 MB per second (measured:
/// the loop CPU filled 420 MB in ~550 s of a soak), at least 16 MB.
fn trace_buffer_kb(duration_s: f64) -> u64 {
    ((duration_s.max(0.0) * 1000.0) as u64).max(16_384)
}

/// The misses of a run against its kernel trace at `path` (then cut down to an excerpt
/// around each miss, `kernel-trace-misses.txt` beside it).
fn read_trace(
    path: &Path,
    lost_events: u64,
    loop_pids: &[u32],
    (sensor, command): (
        &[aerobot_msgs::SensorSample],
        &[aerobot_msgs::ActuatorCommand],
    ),
    stats: &LoopStats,
) -> Result<crate::kernel_trace::TracedMisses, crate::kernel_trace::TraceError> {
    let reading = crate::kernel_trace::dark_intervals_of(path, loop_pids)?;
    let mut t = crate::kernel_trace::attribute(
        sensor,
        command,
        &reading,
        stats.loop_closed_seq,
        COMMAND_TIMEOUT_NS,
        stats.sensor_to_command.p99_ns,
    );
    t.lost_events = lost_events;
    // Every miss's window, not only the listed ones: `trace-misses` reads them all again.
    let times: Vec<u64> = crate::kernel_trace::miss_windows(sensor, stats.loop_closed_seq)
        .iter()
        .map(|m| m.tick_ns)
        .collect();
    let excerpt = path.with_file_name("kernel-trace-misses.txt");
    crate::kernel_trace::excerpt(path, &times, 3_000_000, &excerpt)?;
    t.excerpt = excerpt;
    Ok(t)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const TEMPLATE: &str = include_str!("../../launch/bench/standsit.toml");

    /// The 2026-12-18 soak started from a shell kept off the loop CPU: the launcher saw one
    /// CPU and fell back, which its events say and the report must too.
    #[test]
    fn the_launchers_placement_and_its_warnings_come_from_its_events() {
        let log = r#"{"detail":"default real-time placement (no [rt.*] tables): controller fifo=80,mlock; physics fifo=82,mlock","event":"rt","process":"launch","sim_s":null,"wall_s":0.036}
{"detail":"the default placement needs two CPUs, the launcher may use [0]: processes stay unpinned","event":"warning","process":"launch","sim_s":null,"wall_s":0.036}
{"detail":"pid 2310","event":"started","process":"record","sim_s":null,"wall_s":0.036}
{"detail":"a warning of another process","event":"warning","process":"physics","sim_s":null,"wall_s":0.1}
not json
"#;
        let (applied, warnings) = launcher_placement(log);
        assert_eq!(
            applied.as_deref(),
            Some(
                "default real-time placement (no [rt.*] tables): controller fifo=80,mlock; physics fifo=82,mlock"
            )
        );
        assert_eq!(
            warnings,
            [
                "launch: the default placement needs two CPUs, the launcher may use [0]: processes stay unpinned"
            ]
        );
        assert_eq!(
            launcher_placement("record: started pid 1\n"),
            (None, vec![])
        );
    }

    #[test]
    fn template_motions_are_repeated_within_the_queue() {
        let cfg = standard_configs()
            .into_iter()
            .find(|c| c.name == "split-fifo")
            .unwrap();
        let cfg = &cfg;
        let (text, n) =
            build_scenario(TEMPLATE, Path::new("standsit.toml"), cfg, 60.0, true).unwrap();
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(t["name"].as_str(), Some("bench-split-fifo"));
        assert_eq!(t["clock"].as_str(), Some("realtime"));
        assert_eq!(t["duration"].as_float(), Some(60.0));
        let motions = t["motion"].as_array().unwrap();
        assert_eq!(motions.len(), n);
        // stand 0.5, sit 3.0, cycle 5 s: 12 cycles start before 59.5 s.
        assert_eq!(n, 24);
        let ats: Vec<f64> = motions
            .iter()
            .map(|m| m["at"].as_float().unwrap())
            .collect();
        assert!(ats.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(motions[2]["target"].as_str(), Some("stand"));
        assert!((ats[2] - 5.5).abs() < 1e-9);
        assert_eq!(t["rt"]["physics"]["fifo"].as_integer(), Some(80));
        assert_eq!(t["rt"]["record"]["cpu"].as_integer(), Some(0));
        assert!(t["rt"]["record"].get("fifo").is_none());

        // Ten minutes: stretched to 16 cycles, 32 motions.
        let (text, n) =
            build_scenario(TEMPLATE, Path::new("standsit.toml"), cfg, 600.0, false).unwrap();
        assert_eq!(n, MAX_MOTIONS);
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert!(t.get("rt").is_none());
        let last = t["motion"].as_array().unwrap().last().unwrap()["at"]
            .as_float()
            .unwrap();
        assert!(last < 600.0 && last > 500.0, "{last}");

        // A short run keeps what fits.
        let (_, n) = build_scenario(TEMPLATE, Path::new("t"), cfg, 3.0, false).unwrap();
        assert_eq!(n, 1);
    }

    #[test]
    fn env_values_use_the_launcher_format() {
        let s = RtSpec {
            cpu: Some(1),
            fifo: Some(80),
            mlock: true,
            wait: None,
        };
        assert_eq!(s.env_value(), "cpu=1,fifo=80,mlock");
        assert_eq!(
            aerobot_process::parse_rt("AEROBOT_RT", &s.env_value()).unwrap(),
            s.as_rt_config()
        );
        assert_eq!(RtSpec::default().env_value(), "");
    }

    #[test]
    fn standard_configs_are_distinct_and_name_known_processes() {
        let c = standard_configs();
        let names: std::collections::BTreeSet<_> = c.iter().map(|c| &c.name).collect();
        assert_eq!(names.len(), c.len());
        for cfg in &c {
            for p in cfg.rt.keys() {
                assert!(PROCESSES.contains(&p.as_str()), "{p}");
            }
            // Never SCHED_FIFO on the planner or recorder (they may compute for long).
            for p in ["planner", "record"] {
                assert!(cfg.rt.get(p).is_none_or(|s| s.fifo.is_none()));
            }
        }
    }

    #[test]
    fn a_bad_template_is_named() {
        let e = build_scenario(
            "motion = 3",
            Path::new("bad.toml"),
            &standard_configs()[0],
            5.0,
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("bad.toml") && e.contains("motion"), "{e}");
        assert!(matches!(
            run_loop_config(
                &LoopBenchOptions {
                    bin_dir: "/nonexistent".into(),
                    out: std::env::temp_dir(),
                    template: "x".into(),
                    urdf: "x".into(),
                    duration_s: f64::NAN,
                    profile_s: None,
                    kernel_trace: false,
                    stalls: None,
                },
                &standard_configs()[0],
                false
            ),
            Err(LoopBenchError::Duration(_))
        ));
    }
}
