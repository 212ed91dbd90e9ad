//! The floor of the full loop: the same three-process chain as the stack (physics → estimator
//! → controller → physics) over the same transport ([`aerobot_transport`], the stack's QoS),
//! with the same samples and the same settings, where each process does only its pure
//! compute — [`PhysicsCore`], [`Estimator::update`], [`ControllerNode::update`] — called
//! in-process: no service shell (heartbeat, watchdog, peer checks), no logging, no recorder
//! and no planner process (the controller plans on a thread of its own, pinned to the other
//! CPU, as the planner process is). The improved-TSID stand/sit motions are those of the
//! stack's run. Every configuration's ratio to the floor is what counts: both run in one
//! `aerobot-bench loop`, on the same noisy machine, minutes apart.
//!
//! Each node keeps the headers of the samples it receives in a preallocated buffer (a copy of
//! 40 bytes per tick) and writes them when it ends; the parent rebuilds the samples the
//! latency analysis reads ([`crate::analysis::analyze_loop`]) from them, so the floor's
//! figures are computed exactly as the stack's are from its recording.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_msgs::{
    ActuatorCommand, ControllerStatus, Header, MotionCommand, MotionMethod, MotionTarget, Plan,
    PlanRequest, ProfileName, SensorSample, StateEstimate, topics,
};
use aerobot_nodes::controller::ControllerNode;
use aerobot_nodes::estimator::Estimator;
use aerobot_nodes::physics::{DeadlineSort, PhysicsCore};
use aerobot_nodes::planner::{Planner, PlannerSettings};
use aerobot_process::{RtConfig, load_aerobot, monotonic_ns, sleep_until_ns};
use aerobot_transport::{
    PubSubQos, Publisher, Subscriber, Transport, TransportConfig, WaitError, WaitStrategy,
};
use serde::{Deserialize, Serialize};

use crate::full_loop::{COMMAND_TIMEOUT_NS, FIRST_ANSWER_WAIT_NS, LoopConfig, PERIOD_NS, RtSpec};

/// A process of the floor chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
pub enum Role {
    /// Steps the simulator at 1 kHz, publishes sensor samples, applies commands.
    Physics,
    /// Filters sensor samples into estimates.
    Estimator,
    /// Answers estimates with commands (and statuses).
    Controller,
}

impl Role {
    /// Every role, in start order (the physics last: its subscribers exist by then).
    pub const ALL: [Role; 3] = [Role::Estimator, Role::Controller, Role::Physics];

    /// The name, as in the stack's `[rt.<process>]` tables.
    pub fn name(self) -> &'static str {
        match self {
            Role::Physics => "physics",
            Role::Estimator => "estimator",
            Role::Controller => "controller",
        }
    }
}

/// What one floor node records of a sample it receives (or, for the controller's statuses,
/// publishes).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stamp {
    /// The sample's header.
    pub seq: u64,
    /// `header.sim_time_ns`.
    pub sim_time_ns: u64,
    /// `header.source_seq`.
    pub source_seq: u64,
    /// `header.wall_ns` (publication).
    pub wall_ns: u64,
    /// Sensor: `missed_commands`; status: `solve_time_ns`.
    pub aux: u64,
    /// Sensor: `status_flags`.
    pub flags: u32,
}

impl Stamp {
    fn of(h: &Header, aux: u64, flags: u32) -> Stamp {
        Stamp {
            seq: h.seq,
            sim_time_ns: h.sim_time_ns,
            source_seq: h.source_seq,
            wall_ns: h.wall_ns,
            aux,
            flags,
        }
    }

    fn header(&self) -> Header {
        Header {
            seq: self.seq,
            sim_time_ns: self.sim_time_ns,
            source_seq: self.source_seq,
            wall_ns: self.wall_ns,
        }
    }
}

/// What a node writes when it ends (`<dir>/<role>.json`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NodeRecord {
    /// Sensor samples (estimator).
    pub sensor: Vec<Stamp>,
    /// Estimates (controller).
    pub estimate: Vec<Stamp>,
    /// Commands (physics).
    pub command: Vec<Stamp>,
    /// Statuses as published (controller).
    pub status: Vec<Stamp>,
    /// Real-time settings that could not be applied.
    pub rt_warnings: Vec<String>,
}

/// `aerobot-bench floor-node`: one process of the floor chain.
#[derive(Debug, Clone, clap::Args)]
pub struct FloorNodeArgs {
    /// Which process.
    #[arg(long, value_enum)]
    pub role: Role,
    /// Output folder (records, ready files).
    #[arg(long)]
    pub dir: PathBuf,
    /// Physics: ticks to run.
    #[arg(long, default_value_t = 1000)]
    pub ticks: u64,
    /// Controller: the scenario whose `[[motion]]`s it runs.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Robot description.
    #[arg(long, default_value = aerobot_process::DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority.
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub fifo: Option<i32>,
    /// mlockall.
    #[arg(long)]
    pub mlock: bool,
    /// How to wait: block, prewake or timed (the physics then takes its commands once per
    /// tick, as `aerobot-physics --wait timed`).
    #[arg(long, value_enum, default_value_t = WaitArg::Block)]
    pub wait: WaitArg,
    /// The planner thread's CPU (controller).
    #[arg(long)]
    pub planner_cpu: Option<usize>,
}

/// `--wait` of a floor node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WaitArg {
    /// Blocking waits.
    Block,
    /// Pre-wake waits.
    Prewake,
    /// Timed waits, no notification.
    Timed,
}

impl WaitArg {
    fn strategy(self) -> WaitStrategy {
        match self {
            WaitArg::Block => WaitStrategy::Block,
            WaitArg::Prewake => crate::full_loop::Wait::Prewake.strategy(),
            WaitArg::Timed => crate::full_loop::Wait::Timed.strategy(),
        }
    }
}

/// Why the floor failed.
#[derive(Debug, thiserror::Error)]
pub enum FloorError {
    /// File I/O.
    #[error("{path}: {message}")]
    File {
        /// Path.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The robot model or a node could not be built.
    #[error("floor {role}: {message}")]
    Setup {
        /// Role.
        role: &'static str,
        /// Why.
        message: String,
    },
    /// Transport.
    #[error("floor {role}: {message}")]
    Transport {
        /// Role.
        role: &'static str,
        /// Why.
        message: String,
    },
    /// A node failed or did not get ready.
    #[error("floor node {role} failed: {message}; see {log}")]
    Node {
        /// Role.
        role: &'static str,
        /// Why.
        message: String,
        /// Its log.
        log: PathBuf,
    },
}

fn setup(role: Role) -> impl Fn(String) -> FloorError {
    move |message| FloorError::Setup {
        role: role.name(),
        message,
    }
}

fn transport_err(role: Role) -> impl Fn(String) -> FloorError {
    move |message| FloorError::Transport {
        role: role.name(),
        message,
    }
}

fn file(path: &Path) -> impl Fn(String) -> FloorError + '_ {
    move |message| FloorError::File {
        path: path.to_path_buf(),
        message,
    }
}

/// How long the estimator and controller wait for a sample before they look for the stop
/// file again.
const IDLE: Duration = Duration::from_millis(20);

/// Runs one floor node until its end (physics: `ticks`; the others: the stop file).
pub fn run_floor_node(args: &FloorNodeArgs) -> Result<(), FloorError> {
    let role = args.role;
    let (model, contacts) = load_aerobot(&args.urdf).map_err(|e| setup(role)(e.to_string()))?;
    // The controller's planner thread is started before the real-time settings, on its own CPU.
    let planner = match role {
        Role::Controller => Some(PlannerThread::start(
            Planner::new(model.clone(), contacts.clone(), PlannerSettings::default())
                .map_err(|e| setup(role)(e.to_string()))?,
            args.planner_cpu,
        )),
        _ => None,
    };
    let rt = aerobot_process::apply_rt(&RtConfig {
        cpu: args.cpu,
        fifo_priority: args.fifo,
        lock_memory: args.mlock,
    });
    let wait = args.wait.strategy();
    let transport = Transport::open(&TransportConfig::new(role.name()).with_wait(wait))
        .map_err(|e| transport_err(role)(e.to_string()))?;
    let qos = PubSubQos::stack();
    let ticks = usize::try_from(args.ticks).unwrap_or(usize::MAX);
    let mut record = NodeRecord {
        rt_warnings: rt.warnings,
        ..NodeRecord::default()
    };
    let stop = args.dir.join("stop");
    match role {
        Role::Physics => {
            // The physics' defaults (`aerobot-physics --start-pose sitting`).
            let period_ns = aerobot_nodes::physics::DEFAULT_PERIOD_NS;
            let q0 = aerobot_model::aerobot::sitting_pose(
                &model,
                &contacts,
                &mut aerobot_model::Data::new(&model),
            )
            .map_err(|e| setup(role)(e.to_string()))?;
            let sim = aerobot_sim::Simulator::new(
                model,
                contacts,
                aerobot_sim::SimConfig {
                    dt: period_ns as f64 * 1e-9,
                    ..aerobot_sim::SimConfig::default()
                },
                &q0,
            )
            .map_err(|e| setup(role)(e.to_string()))?;
            let mut core = PhysicsCore::with_safe_mode(
                sim,
                period_ns,
                aerobot_nodes::physics::SafeModeConfig::default(),
            );
            let mut sensor: Publisher<SensorSample> = transport
                .publisher(topics::SENSOR, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            let mut command: Subscriber<ActuatorCommand> = transport
                .input_subscriber(topics::COMMAND, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            record.command.reserve_exact(ticks);
            ready(&args.dir, role)?;
            let run = if wait.is_timed() {
                physics_loop_timed
            } else {
                physics_loop
            };
            run(
                &mut core,
                &mut sensor,
                &mut command,
                wait,
                ticks,
                &mut record,
            )
            .map_err(transport_err(role))?;
        }
        Role::Estimator => {
            let (filters, observer) = aerobot_nodes::estimator::default_settings();
            let mut est = Estimator::new(model, contacts, &filters, observer)
                .map_err(|e| setup(role)(e.to_string()))?;
            let mut sensor: Subscriber<SensorSample> = transport
                .input_subscriber(topics::SENSOR, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            let mut estimate: Publisher<StateEstimate> = transport
                .publisher(topics::ESTIMATE, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            record.sensor.reserve_exact(ticks);
            ready(&args.dir, role)?;
            // The stop file is looked for only when no sample came (a stat per tick is a
            // system call the stack's loop does not make).
            loop {
                match sensor.wait_for(IDLE, wait) {
                    Ok(Some(s)) => {
                        estimate
                            .publish(&est.update(&s))
                            .map_err(|e| transport_err(role)(e.to_string()))?;
                        push(
                            &mut record.sensor,
                            Stamp::of(&s.header, s.missed_commands, s.status_flags),
                        );
                    }
                    Ok(None) if stop.exists() => break,
                    Ok(None) => {}
                    Err(WaitError::Interrupted) => break,
                    Err(e) => return Err(transport_err(role)(e.to_string())),
                }
            }
        }
        Role::Controller => {
            let settings = aerobot_nodes::controller::default_settings();
            let mut node = ControllerNode::new(model, contacts, settings);
            for m in motions(args.scenario.as_deref())? {
                node.queue_motion(m);
            }
            let mut estimate: Subscriber<StateEstimate> = transport
                .input_subscriber(topics::ESTIMATE, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            let mut command: Publisher<ActuatorCommand> = transport
                .publisher(topics::COMMAND, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            let mut status: Publisher<ControllerStatus> = transport
                .publisher(topics::CONTROLLER_STATUS, &qos)
                .map_err(|e| transport_err(role)(e.to_string()))?;
            record.estimate.reserve_exact(ticks);
            record.status.reserve_exact(ticks);
            let planner = planner.ok_or_else(|| setup(role)("no planner thread".into()))?;
            ready(&args.dir, role)?;
            loop {
                let e = match estimate.wait_for(IDLE, wait) {
                    Ok(Some(e)) => e,
                    Ok(None) if stop.exists() => break,
                    Ok(None) => continue,
                    Err(WaitError::Interrupted) => break,
                    Err(e) => return Err(transport_err(role)(e.to_string())),
                };
                node.resync_if_needed(&e);
                let t = e.header.sim_time_ns as f64 * 1e-9;
                while let Ok(p) = planner.plans.try_recv() {
                    node.on_plan(&p, t);
                }
                if let Some(r) = node.due_request(&e) {
                    let _ = planner.requests.send(r);
                }
                let start = monotonic_ns();
                let (c, mut s) = node.update(&e).map_err(|e| setup(role)(e.to_string()))?;
                s.solve_time_ns = monotonic_ns().saturating_sub(start);
                command
                    .publish(&c)
                    .map_err(|e| transport_err(role)(e.to_string()))?;
                status
                    .publish(&s)
                    .map_err(|e| transport_err(role)(e.to_string()))?;
                push(&mut record.estimate, Stamp::of(&e.header, 0, 0));
                push(&mut record.status, Stamp::of(&s.header, s.solve_time_ns, 0));
            }
        }
    }
    let out = args.dir.join(format!("{}.json", role.name()));
    let text = serde_json::to_string(&record).map_err(|e| file(&out)(e.to_string()))?;
    std::fs::write(&out, text).map_err(|e| file(&out)(e.to_string()))
}

/// Appends within the preallocated capacity (a full buffer keeps its first samples).
fn push(v: &mut Vec<Stamp>, s: Stamp) {
    if v.len() < v.capacity() {
        v.push(s);
    }
}

fn ready(dir: &Path, role: Role) -> Result<(), FloorError> {
    let p = dir.join(format!("{}.ready", role.name()));
    std::fs::write(&p, b"ready\n").map_err(|e| file(&p)(e.to_string()))
}

/// Publishes the physics' current sample.
fn publish(core: &mut PhysicsCore, sensor: &mut Publisher<SensorSample>) -> Result<(), String> {
    sensor
        .publish(&core.sensor_sample())
        .map_err(|e| e.to_string())?;
    core.sample_published();
    Ok(())
}

/// The next tick of the stack's schedule: a period on, restarted at now when more than a
/// period behind; sleeps until it.
fn pace(tick_start: &mut u64) {
    *tick_start += PERIOD_NS;
    let now = monotonic_ns();
    if now > *tick_start + PERIOD_NS {
        *tick_start = now;
    } else if now < *tick_start {
        sleep_until_ns(*tick_start);
    }
}

/// The stack's start-up handshake (`aerobot-physics --first-answer-wait-ms`): after the
/// first sample, wait for its answer before the clock starts, then move `tick_start` to the
/// last slot of the first sample's period grid. `Ok(false)`: a stop signal.
fn first_answer(
    core: &mut PhysicsCore,
    command: &mut Subscriber<ActuatorCommand>,
    wait: WaitStrategy,
    tick_start: &mut u64,
    record: &mut NodeRecord,
) -> Result<bool, String> {
    let until = *tick_start + FIRST_ANSWER_WAIT_NS;
    while !core.has_fresh_command() {
        let now = monotonic_ns();
        if now >= until {
            break;
        }
        match command.wait_for(Duration::from_nanos(until - now), wait) {
            Ok(Some(c)) => {
                let _ = core.offer_command(&c);
                push(&mut record.command, Stamp::of(&c.header, 0, 0));
            }
            Ok(None) => break,
            Err(WaitError::Interrupted) => return Ok(false),
            Err(e) => return Err(e.to_string()),
        }
    }
    let behind = monotonic_ns().saturating_sub(*tick_start);
    *tick_start += behind / PERIOD_NS * PERIOD_NS;
    Ok(true)
}

/// The stack's realtime physics loop without its shell: publish, wait for the answer until
/// the command deadline, step, sleep until the next tick.
fn physics_loop(
    core: &mut PhysicsCore,
    sensor: &mut Publisher<SensorSample>,
    command: &mut Subscriber<ActuatorCommand>,
    wait: WaitStrategy,
    ticks: usize,
    record: &mut NodeRecord,
) -> Result<(), String> {
    let mut tick_start = monotonic_ns();
    for k in 0..ticks {
        publish(core, sensor)?;
        if k == 0 && !first_answer(core, command, wait, &mut tick_start, record)? {
            return Ok(());
        }
        let deadline = tick_start + COMMAND_TIMEOUT_NS;
        while !core.has_fresh_command() {
            let now = monotonic_ns();
            if now >= deadline {
                break;
            }
            match command.wait_for(Duration::from_nanos(deadline - now), wait) {
                Ok(Some(c)) => {
                    let _ = core.offer_command(&c);
                    push(&mut record.command, Stamp::of(&c.header, 0, 0));
                }
                Ok(None) => break,
                Err(WaitError::Interrupted) => return Ok(()),
                Err(e) => return Err(e.to_string()),
            }
        }
        core.step().map_err(|e| e.to_string())?;
        pace(&mut tick_start);
    }
    Ok(())
}

/// The stack's `--wait timed` realtime physics loop without its shell: at each tick take the
/// commands published by the last sample's deadline, step, publish, sleep until the next tick
/// (later commands are taken after the step).
fn physics_loop_timed(
    core: &mut PhysicsCore,
    sensor: &mut Publisher<SensorSample>,
    command: &mut Subscriber<ActuatorCommand>,
    wait: WaitStrategy,
    ticks: usize,
    record: &mut NodeRecord,
) -> Result<(), String> {
    let drain = PubSubQos::stack().subscriber_max_buffer_size;
    let mut sort = DeadlineSort::with_capacity(drain);
    let mut tick_start = monotonic_ns();
    for k in 0..ticks {
        publish(core, sensor)?;
        if k == 0 && !first_answer(core, command, wait, &mut tick_start, record)? {
            return Ok(());
        }
        let deadline = tick_start + COMMAND_TIMEOUT_NS;
        pace(&mut tick_start);
        if aerobot_transport::stop_requested() {
            return Ok(());
        }
        sort.begin();
        for _ in 0..drain {
            let Some(c) = command.try_receive().map_err(|e| e.to_string())? else {
                break;
            };
            push(&mut record.command, Stamp::of(&c.header, 0, 0));
            if sort.on_time(&c, deadline) {
                let _ = core.offer_command(&c);
            }
        }
        core.step().map_err(|e| e.to_string())?;
        for c in sort.late() {
            let _ = core.offer_command(c);
        }
    }
    Ok(())
}

/// The controller's planner: a thread answering plan requests, as the planner process does.
struct PlannerThread {
    requests: crossbeam_channel::Sender<PlanRequest>,
    plans: crossbeam_channel::Receiver<Plan>,
}

impl PlannerThread {
    fn start(mut planner: Planner, cpu: Option<usize>) -> PlannerThread {
        let (requests, rx) = crossbeam_channel::bounded::<PlanRequest>(8);
        let (tx, plans) = crossbeam_channel::bounded::<Plan>(8);
        std::thread::spawn(move || {
            if let Some(c) = cpu {
                let _ = crate::cpu::place_thread(c, None);
            }
            while let Ok(r) = rx.recv() {
                if tx.send(planner.plan(&r)).is_err() {
                    return;
                }
            }
        });
        PlannerThread { requests, plans }
    }
}

/// The `[[motion]]`s of a generated bench scenario as motion commands.
fn motions(scenario: Option<&Path>) -> Result<Vec<MotionCommand>, FloorError> {
    let Some(path) = scenario else {
        return Ok(Vec::new());
    };
    let bad = file(path);
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let t: toml::Table = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let mut out = Vec::new();
    let list = t
        .get("motion")
        .and_then(|m| m.as_array())
        .cloned()
        .unwrap_or_default();
    for (i, m) in list.iter().enumerate() {
        let field = |k: &str| m.get(k).and_then(|v| v.as_str()).unwrap_or("");
        let target = match field("target") {
            "stand" => MotionTarget::Stand,
            "sit" => MotionTarget::Sit,
            other => {
                return Err(bad(format!(
                    "motion[{i}].target = {other:?}: expected stand or sit"
                )));
            }
        };
        let method = match field("method") {
            "to" => MotionMethod::To,
            "tsid" => MotionMethod::Tsid,
            "tsid-improved" => MotionMethod::TsidImproved,
            other => {
                return Err(bad(format!(
                    "motion[{i}].method = {other:?}: expected to, tsid or tsid-improved"
                )));
            }
        };
        let profile = match field("profile") {
            "fast" => ProfileName::Fast,
            _ => ProfileName::Slow,
        };
        let at = m.get("at").and_then(|v| v.as_float()).unwrap_or(0.0);
        out.push(MotionCommand {
            id: u32::try_from(i + 1).unwrap_or(u32::MAX),
            target: target.into(),
            method: method.into(),
            profile: profile.into(),
            at_sim_ns: (at * 1e9) as u64,
            ..MotionCommand::default()
        });
    }
    Ok(out)
}

/// The samples [`crate::analysis::analyze_loop`] reads, rebuilt from the nodes' records.
#[derive(Debug, Default)]
pub struct FloorSamples {
    /// Sensor samples (header, `missed_commands`, `status_flags`).
    pub sensor: Vec<SensorSample>,
    /// Estimates (header).
    pub estimate: Vec<StateEstimate>,
    /// Commands (header).
    pub command: Vec<ActuatorCommand>,
    /// Statuses (header, `solve_time_ns`).
    pub status: Vec<ControllerStatus>,
}

impl FloorSamples {
    fn from_records(records: &[NodeRecord]) -> FloorSamples {
        let mut s = FloorSamples::default();
        for r in records {
            s.sensor.extend(r.sensor.iter().map(|x| SensorSample {
                header: x.header(),
                missed_commands: x.aux,
                status_flags: x.flags,
                ..SensorSample::default()
            }));
            s.estimate.extend(r.estimate.iter().map(|x| StateEstimate {
                header: x.header(),
                ..StateEstimate::default()
            }));
            s.command.extend(r.command.iter().map(|x| ActuatorCommand {
                header: x.header(),
                ..ActuatorCommand::default()
            }));
            s.status.extend(r.status.iter().map(|x| ControllerStatus {
                header: x.header(),
                solve_time_ns: x.aux,
                ..ControllerStatus::default()
            }));
        }
        s
    }
}

/// A started floor node.
#[derive(Debug)]
struct FloorChild {
    role: Role,
    child: Child,
    log: PathBuf,
}

impl Drop for FloorChild {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

impl Drop for FloorRun {
    /// The nodes first (each [`FloorChild`] kills a node still running), then what they leave
    /// in the chain's iceoryx2 instance, as the launcher does after a run: dead nodes'
    /// resources and the instance's node counter in `/dev/shm`.
    fn drop(&mut self) {
        self.children.clear();
        let cfg = TransportConfig::new("floor_cleanup").with_prefix(&self.prefix);
        if let Ok(t) = Transport::open(&cfg) {
            let _ = t.startup_cleanup();
            let _ = t.cleanup_stale();
        }
        if let Err(e) = Transport::remove_instance_segment(&cfg) {
            eprintln!("aerobot-bench: cannot remove the floor's iceoryx2 node counter: {e}");
        }
    }
}

/// The started chain: `(role, pid)` of each node, for the CPU sampling.
#[derive(Debug)]
pub struct FloorRun {
    children: Vec<FloorChild>,
    dir: PathBuf,
    /// The chain's iceoryx2 prefix (`aerobot_floor_<pid>_`), cleaned up on drop.
    prefix: String,
    /// When the physics was started.
    pub started: Instant,
}

impl FloorRun {
    /// Starts the chain of `config` for `duration_s` (estimator and controller first, each
    /// waited for until ready, then the physics) with the motions of `scenario`.
    pub fn start(
        bench_exe: &Path,
        config: &LoopConfig,
        dir: &Path,
        scenario: &Path,
        urdf: &Path,
        duration_s: f64,
    ) -> Result<FloorRun, FloorError> {
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| file(dir)(e.to_string()))?;
        }
        std::fs::create_dir_all(dir).map_err(|e| file(dir)(e.to_string()))?;
        let prefix = format!("aerobot_floor_{}_", std::process::id());
        let ticks = (duration_s * 1e9 / PERIOD_NS as f64).round() as u64;
        let mut run = FloorRun {
            children: Vec::new(),
            dir: dir.to_path_buf(),
            prefix: prefix.clone(),
            started: Instant::now(),
        };
        for role in Role::ALL {
            let spec = config.rt.get(role.name()).copied().unwrap_or_default();
            let log = dir.join(format!("{}.log", role.name()));
            let out = std::fs::File::create(&log).map_err(|e| file(&log)(e.to_string()))?;
            let err = out.try_clone().map_err(|e| file(&log)(e.to_string()))?;
            let mut cmd = Command::new(bench_exe);
            cmd.arg("floor-node")
                .args(["--role", role.name()])
                .arg("--dir")
                .arg(dir)
                .args(["--ticks", &ticks.to_string()])
                .arg("--scenario")
                .arg(scenario)
                .arg("--urdf")
                .arg(urdf)
                .args(node_rt_args(&spec))
                .args(["--planner-cpu", &crate::full_loop::OTHER_CPU.to_string()])
                .env(aerobot_transport::ENV_PREFIX, &prefix)
                .env_remove(aerobot_process::ENV_RT)
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err);
            let child = cmd.spawn().map_err(|e| file(bench_exe)(e.to_string()))?;
            run.children.push(FloorChild { role, child, log });
            run.await_ready(role)?;
        }
        run.started = Instant::now();
        Ok(run)
    }

    /// `(role name, pid)` of each node.
    pub fn pids(&self) -> Vec<(&'static str, u32)> {
        self.children
            .iter()
            .map(|c| (c.role.name(), c.child.id()))
            .collect()
    }

    /// Whether the physics has ended.
    pub fn physics_done(&mut self) -> Result<bool, FloorError> {
        let Some(c) = self.children.iter_mut().find(|c| c.role == Role::Physics) else {
            return Ok(true);
        };
        match c.child.try_wait() {
            Ok(Some(st)) if st.success() => Ok(true),
            Ok(Some(st)) => Err(FloorError::Node {
                role: "physics",
                message: st.to_string(),
                log: c.log.clone(),
            }),
            Ok(None) => Ok(false),
            Err(e) => Err(FloorError::Node {
                role: "physics",
                message: e.to_string(),
                log: c.log.clone(),
            }),
        }
    }

    /// Stops the estimator and controller, waits for every node and reads their records.
    pub fn finish(mut self) -> Result<(FloorSamples, Vec<String>), FloorError> {
        let stop = self.dir.join("stop");
        std::fs::write(&stop, b"stop\n").map_err(|e| file(&stop)(e.to_string()))?;
        let mut records = Vec::new();
        let mut warnings = Vec::new();
        for c in &mut self.children {
            let st = c.child.wait().map_err(|e| FloorError::Node {
                role: c.role.name(),
                message: e.to_string(),
                log: c.log.clone(),
            })?;
            if !st.success() {
                return Err(FloorError::Node {
                    role: c.role.name(),
                    message: st.to_string(),
                    log: c.log.clone(),
                });
            }
            let p = self.dir.join(format!("{}.json", c.role.name()));
            let text = std::fs::read_to_string(&p).map_err(|e| file(&p)(e.to_string()))?;
            let r: NodeRecord = serde_json::from_str(&text).map_err(|e| file(&p)(e.to_string()))?;
            warnings.extend(
                r.rt_warnings
                    .iter()
                    .map(|w| format!("{}: {w}", c.role.name())),
            );
            records.push(r);
        }
        Ok((FloorSamples::from_records(&records), warnings))
    }

    fn await_ready(&mut self, role: Role) -> Result<(), FloorError> {
        let p = self.dir.join(format!("{}.ready", role.name()));
        let start = Instant::now();
        while !p.exists() {
            if let Some(c) = self.children.last_mut()
                && let Ok(Some(st)) = c.child.try_wait()
            {
                return Err(FloorError::Node {
                    role: role.name(),
                    message: format!("exited before it was ready: {st}"),
                    log: c.log.clone(),
                });
            }
            if start.elapsed() > Duration::from_secs(30) {
                return Err(FloorError::Node {
                    role: role.name(),
                    message: "not ready within 30 s".into(),
                    log: self.dir.join(format!("{}.log", role.name())),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }
}

fn node_rt_args(spec: &RtSpec) -> Vec<String> {
    let mut a = Vec::new();
    if let Some(c) = spec.cpu {
        a.extend(["--cpu".to_string(), c.to_string()]);
    }
    if let Some(f) = spec.fifo {
        a.extend(["--fifo".to_string(), f.to_string()]);
    }
    if spec.mlock {
        a.push("--mlock".to_string());
    }
    match spec.wait {
        Some(crate::full_loop::Wait::Prewake) => a.extend(["--wait".into(), "prewake".into()]),
        Some(crate::full_loop::Wait::Timed) => a.extend(["--wait".into(), "timed".into()]),
        Some(crate::full_loop::Wait::Block) | None => {}
    }
    a
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn stamps_rebuild_the_fields_the_analysis_reads() {
        let h = Header {
            seq: 7,
            sim_time_ns: 6_000_000,
            source_seq: 0,
            wall_ns: 123,
        };
        let r = NodeRecord {
            sensor: vec![Stamp::of(&h, 3, 5)],
            status: vec![Stamp::of(&h, 42_000, 0)],
            ..NodeRecord::default()
        };
        let s = FloorSamples::from_records(&[r]);
        assert_eq!(s.sensor[0].header, h);
        assert_eq!(
            (s.sensor[0].missed_commands, s.sensor[0].status_flags),
            (3, 5)
        );
        assert_eq!(s.status[0].solve_time_ns, 42_000);
        assert!(s.estimate.is_empty() && s.command.is_empty());
    }

    #[test]
    fn the_bench_motions_become_motion_commands() {
        let dir = std::env::temp_dir().join(format!("floor-motions-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        std::fs::write(
            &p,
            "[[motion]]\nat = 0.5\nmethod = \"tsid-improved\"\nprofile = \"slow\"\ntarget = \"stand\"\n",
        )
        .unwrap();
        let m = motions(Some(&p)).unwrap();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].at_sim_ns, 500_000_000);
        assert_eq!(m[0].target, u32::from(MotionTarget::Stand));
        std::fs::write(
            &p,
            "[[motion]]\nat = 0.5\nmethod = \"x\"\ntarget = \"stand\"\n",
        )
        .unwrap();
        let e = motions(Some(&p)).unwrap_err().to_string();
        assert!(
            e.contains("motion[0].method") && e.contains("s.toml"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
