//! The process loop: transport wiring around [`PhysicsCore`], in lockstep or real time.

use crate::config::{ClockMode, RunConfig};
use crate::core::{CommandReject, PhysicsCore, SafetyStats};
use crate::disturbance::DisturbanceReject;
use crate::plant::{PlantLoadError, build_plant, load_plant, plant_sensors};
use crate::pose::{StartPoseError, load_start_pose};
use aerobot_msgs::{ActuatorCommand, Disturbance, SensorSample, topics};
use aerobot_nodes::physics::DeadlineSort;
use aerobot_plant::Actuators;
use aerobot_process::{LoadModelError, load_aerobot, monotonic_ns, sleep_until_ns};
use aerobot_service::{Next, Peer, ReadyFileError, Shell, ShellConfig, ShellOpenError};
use aerobot_sim::{SimConfig, SimConfigError, Simulator, StepError};
use aerobot_transport::{
    NodeListError, PubSubQos, PublishError, Publisher, PublisherError, ReceiveError, Subscriber,
    SubscriberError, WaitError,
};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Lockstep, before the first command: how often the current sensor sample is published again
/// while waiting, so that a peer which subscribed after the first publication still gets it.
pub const RESEND_PERIOD: Duration = Duration::from_millis(100);

/// Lockstep: node names of the command chain. While waiting for an answer physics checks,
/// every [`PEER_CHECK`], that both are alive; once one of them was seen alive and is gone (a
/// SIGKILL shows at once in iceoryx2's node registry), the tick is stepped as missed.
pub const PEERS: [&str; 2] = ["estimator", "controller"];

/// Lockstep: how often the peers' liveness is checked while an answer is awaited.
pub const PEER_CHECK: Duration = Duration::from_millis(5);

/// How often the start file is looked for.
const START_FILE_POLL: Duration = Duration::from_millis(2);

/// Most disturbance requests taken per tick.
const DISTURBANCE_DRAIN: usize = 16;

/// Why the physics process stopped with an error (exit code non-zero).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The URDF could not be loaded or does not match the sensor-sample layout.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// The start configuration could not be built.
    #[error(transparent)]
    StartPose(#[from] StartPoseError),
    /// The plant file could not be read, or does not fit the URDF.
    #[error(transparent)]
    Plant(#[from] PlantLoadError),
    /// The simulator refused the model or settings.
    #[error("simulator: {0}")]
    Sim(#[from] SimConfigError),
    /// The shell (iceoryx2 transport, single instance) could not be opened: another physics
    /// process runs on the same iceoryx2 instance, or the transport failed.
    #[error(transparent)]
    Shell(#[from] ShellOpenError),
    /// The sensor publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// A subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// Publishing a sensor sample failed.
    #[error("publishing sensor sample seq {seq}: {source}")]
    Publish {
        /// Its seq.
        seq: u64,
        /// The transport error.
        source: PublishError,
    },
    /// Receiving failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// Waiting for a command failed.
    #[error(transparent)]
    Wait(WaitError),
    /// Lockstep: the command answering a sensor sample did not come.
    #[error(
        "lockstep: no ActuatorCommand answering sensor sample seq {seq} arrived on '{topic}' within {timeout_ms} ms; \
         is the controller (and the estimator feeding it) running with the same iceoryx2 prefix?"
    )]
    PeerTimeout {
        /// The unanswered sensor seq.
        seq: u64,
        /// The command topic.
        topic: &'static str,
        /// The timeout (ms).
        timeout_ms: u128,
    },
    /// The readiness file could not be written.
    #[error(transparent)]
    ReadyFile(#[from] ReadyFileError),
    /// The node registry could not be read (peer liveness).
    #[error(transparent)]
    NodeList(#[from] NodeListError),
    /// A pause file could not be written.
    #[error("--pause-dir: cannot write {path}: {source}")]
    PauseFile {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The summary file could not be written.
    #[error("--summary-file {path}: cannot write: {source}")]
    SummaryFile {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The simulator could not step.
    #[error("tick {tick}: {source}")]
    Step {
        /// Steps taken before.
        tick: u64,
        /// The simulator error.
        source: StepError,
    },
}

/// How a run ended without error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// `--duration` reached.
    Duration,
    /// SIGINT/SIGTERM.
    Signal,
}

/// Counters of a finished run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// How it ended.
    pub end: RunEnd,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (ns).
    pub sim_time_ns: u64,
    /// Ticks stepped without a fresh command.
    pub missed_commands: u64,
    /// Commands refused.
    pub rejected_commands: u64,
    /// Disturbance requests refused.
    pub rejected_disturbances: u64,
    /// Realtime: ticks that ended after their period.
    pub overruns: u64,
    /// Lockstep: ticks stepped as missed because a peer was gone or the wait limit passed.
    pub outage_ticks: u64,
    /// Safety numbers (normal forces, tilt, lift-offs, safe mode).
    pub safety: SafetyStats,
}

impl RunSummary {
    /// The summary as one JSON object (the `--summary-file`). Normal forces of a run without a
    /// step are `null`.
    pub fn to_json(&self) -> serde_json::Value {
        let finite = |x: f64| if x.is_finite() { Some(x) } else { None };
        let s = &self.safety;
        serde_json::json!({
            "end": format!("{:?}", self.end),
            "steps": self.steps,
            "sim_time_s": self.sim_time_ns as f64 * 1e-9,
            "missed_commands": self.missed_commands,
            "rejected_commands": self.rejected_commands,
            "rejected_disturbances": self.rejected_disturbances,
            "overruns": self.overruns,
            "outage_ticks": self.outage_ticks,
            "min_wheel_normal_n": finite(s.min_wheel_normal),
            "min_castor_normal_n": finite(s.min_castor_normal),
            "max_pitch_change_rad": s.max_pitch_change,
            "lift_offs": s.lift_offs,
            "longest_lift_off_steps": s.longest_lift_off_steps,
            "open_steps_at_end": s.open_steps_now,
            "safe_mode_steps": s.safe_mode_steps,
            "safe_mode_entries": s.safe_mode_entries,
            "last_safe_mode_exit_step": s.last_safe_mode_exit_step,
        })
    }
}

/// The ports of the process.
struct Ports {
    sensor: Publisher<SensorSample>,
    command: Subscriber<ActuatorCommand>,
    disturbance: Subscriber<Disturbance>,
}

/// Logs the first few occurrences of a repeated event, then every 1000th (a misbehaving peer
/// sending garbage every tick must not flood the log).
#[derive(Debug, Default)]
struct Throttle(u64);

impl Throttle {
    fn hit(&mut self) -> bool {
        self.0 += 1;
        self.0 <= 10 || self.0.is_multiple_of(1000)
    }
}

#[derive(Debug, Default)]
struct Throttles {
    command: Throttle,
    disturbance: Throttle,
    overrun: Throttle,
    outage: Throttle,
}

/// The effective settings of a run with `config` (`--print-settings`): the validated
/// configuration, the simulator's settings and the plant, without opening a port.
pub fn settings(config: &RunConfig) -> Result<String, RunError> {
    let (model, contacts) = load_aerobot(&config.urdf)?;
    let plant = load_plant(config.plant.as_deref())?;
    let p = build_plant(&plant, config.plant.as_deref(), &model, &contacts)?;
    let sim_config = SimConfig {
        dt: config.period_ns as f64 * 1e-9,
        substeps: config.substeps,
        dissipation: p.dissipation,
        ..SimConfig::default()
    };
    Ok(aerobot_service::settings_text(&[
        ("config", config),
        ("simulator", &sim_config),
        ("plant", &plant),
    ]))
}

/// Runs the physics process until `config.ticks` steps are done or SIGINT/SIGTERM; see the
/// crate docs for the protocol.
pub fn run(config: &RunConfig) -> Result<RunSummary, RunError> {
    let (model, contacts) = load_aerobot(&config.urdf)?;
    // The simulated robot: the URDF with the plant's perturbations (only the physics has them).
    let plant = load_plant(config.plant.as_deref())?;
    let p = build_plant(&plant, config.plant.as_deref(), &model, &contacts)?;
    let q0 = load_start_pose(&config.start_pose, &p.model, &p.contacts)?;
    let sim_config = SimConfig {
        dt: config.period_ns as f64 * 1e-9,
        substeps: config.substeps,
        dissipation: p.dissipation,
        ..SimConfig::default()
    };
    let sim = Simulator::new(p.model, p.contacts, sim_config, &q0)?;
    let mut core = PhysicsCore::with_safe_mode(sim, config.period_ns, config.safe_mode);
    core.set_actuators(Actuators::new(plant.actuators, sim_config.dt));
    core.set_sensors(plant_sensors(&plant, config.plant.as_deref(), core.sim())?);
    // The drivers' safe stop knows the URDF's robot, not the plant's.
    core.set_drivers_model(model, contacts);

    let shell_config = ShellConfig {
        transport: config.transport.clone(),
        heartbeat: None,
        ready_file: config.ready_file.clone(),
        check: PEER_CHECK,
    };
    let mut shell = Shell::open(shell_config, PEERS.map(Peer::watched))?;
    let mut ports = Ports {
        sensor: shell.publisher(topics::SENSOR)?,
        // A realtime physics under `--wait timed` looks at its commands once per tick (see
        // `realtime_timed`): nobody needs to notify it.
        command: if config.clock == ClockMode::Realtime {
            shell.input_subscriber(topics::COMMAND)?
        } else {
            shell.subscriber(topics::COMMAND)?
        },
        disturbance: shell.subscriber(topics::DISTURBANCE)?,
    };
    shell.ready()?;
    let mut throttles = Throttles::default();
    let mut tick = Tick {
        core: &mut core,
        ports: &mut ports,
        shell: &mut shell,
        throttles: &mut throttles,
    };
    if let Some(path) = &config.start_file {
        tracing::info!(file = %path.display(), "physics ready, waiting for the start file");
        if !tick.await_file(path)? {
            return finish(
                config,
                summary(tick.core, RunEnd::Signal, Counts::default()),
            );
        }
    }
    tracing::info!(
        urdf = %config.urdf.display(),
        clock = ?config.clock,
        period_ns = config.period_ns,
        substeps = config.substeps,
        ticks = ?config.ticks,
        plant = %config.plant.as_deref().map_or("ideal".into(), |f| f.display().to_string()),
        "physics running"
    );
    let mut counts = Counts::default();
    let end = match config.clock {
        ClockMode::Lockstep => lockstep(&mut tick, config, &mut counts)?,
        ClockMode::Realtime if tick.shell.wait_strategy().is_timed() => {
            realtime_timed(&mut tick, config, &mut counts)?
        }
        ClockMode::Realtime => realtime(&mut tick, config, &mut counts)?,
    };
    let summary = summary(&core, end, counts);
    tracing::info!(summary = %summary.to_json(), "physics stopped");
    finish(config, summary)
}

/// Writes the summary file, if asked for.
fn finish(config: &RunConfig, summary: RunSummary) -> Result<RunSummary, RunError> {
    if let Some(path) = &config.summary_file {
        let mut text = summary.to_json().to_string();
        text.push('\n');
        std::fs::write(path, text).map_err(|source| RunError::SummaryFile {
            path: path.clone(),
            source,
        })?;
    }
    Ok(summary)
}

/// Counters of the loops.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    /// Realtime: ticks that ended after their period.
    overruns: u64,
    /// Lockstep: ticks stepped as missed because a peer was gone or the wait limit passed.
    outage_ticks: u64,
}

fn summary(core: &PhysicsCore, end: RunEnd, counts: Counts) -> RunSummary {
    RunSummary {
        end,
        steps: core.steps(),
        sim_time_ns: core.sim_time_ns(),
        missed_commands: core.missed_commands(),
        rejected_commands: core.rejected_commands(),
        rejected_disturbances: core.rejected_disturbances(),
        overruns: counts.overruns,
        outage_ticks: counts.outage_ticks,
        safety: *core.safety_stats(),
    }
}

/// QoS of the physics topics: the default with a 64-sample subscriber queue, as the
/// estimator and controller open them (iceoryx2 refuses a process asking for a deeper queue
/// than the topic's creator).
pub fn qos() -> PubSubQos {
    PubSubQos::stack()
}

/// Takes the queued disturbance requests.
fn drain_disturbances(
    core: &mut PhysicsCore,
    ports: &mut Ports,
    throttles: &mut Throttles,
) -> Result<(), RunError> {
    for _ in 0..DISTURBANCE_DRAIN {
        let Some(request) = ports.disturbance.try_receive()? else {
            break;
        };
        match core.offer_disturbance(&request) {
            Ok(()) => tracing::debug!(id = request.id, "disturbance accepted"),
            Err(e) => log_disturbance_reject(&e, throttles),
        }
    }
    Ok(())
}

fn log_disturbance_reject(e: &DisturbanceReject, throttles: &mut Throttles) {
    if throttles.disturbance.hit() {
        tracing::warn!("rejected {e}");
    }
}

/// Offers a received command; `true` if it was valid (fresh or late).
fn offer_command(core: &mut PhysicsCore, cmd: &ActuatorCommand, throttles: &mut Throttles) -> bool {
    match core.offer_command(cmd) {
        Ok(_) => true,
        Err(e) => {
            log_command_reject(&e, throttles);
            false
        }
    }
}

fn log_command_reject(e: &CommandReject, throttles: &mut Throttles) {
    if throttles.command.hit() {
        tracing::warn!("rejected {e}");
    }
}

fn publish(ports: &mut Ports, sample: &SensorSample) -> Result<(), RunError> {
    ports
        .sensor
        .publish(sample)
        .map_err(|source| RunError::Publish {
            seq: sample.header.seq,
            source,
        })
}

/// Publishes the current sample; returns it (for republishing).
fn publish_current(core: &mut PhysicsCore, ports: &mut Ports) -> Result<SensorSample, RunError> {
    let sample = core.sensor_sample();
    publish(ports, &sample)?;
    core.sample_published();
    Ok(sample)
}

/// What the loops work on, borrowed for the run.
struct Tick<'a> {
    core: &'a mut PhysicsCore,
    ports: &'a mut Ports,
    shell: &'a mut Shell<2>,
    throttles: &'a mut Throttles,
}

impl Tick<'_> {
    fn drain_disturbances(&mut self) -> Result<(), RunError> {
        drain_disturbances(self.core, self.ports, self.throttles)
    }

    fn publish_current(&mut self) -> Result<SensorSample, RunError> {
        publish_current(self.core, self.ports)
    }

    /// Waits up to `timeout` for a command and offers it; `Next::Sample(valid)`.
    fn receive_command(&mut self, timeout: Duration) -> Result<Next<bool>, RunError> {
        Ok(
            match self
                .shell
                .wait_for(&mut self.ports.command, timeout)
                .map_err(RunError::Wait)?
            {
                Next::Sample(cmd) => Next::Sample(offer_command(self.core, &cmd, self.throttles)),
                Next::Idle => Next::Idle,
                Next::Stop => Next::Stop,
            },
        )
    }

    /// Steps the simulator once, logging when safe mode is entered or left.
    fn step(&mut self) -> Result<(), RunError> {
        let core = &mut *self.core;
        let was_safe = core.in_safe_mode();
        let tick = core.steps();
        core.step()
            .map_err(|source| RunError::Step { tick, source })?;
        if core.in_safe_mode() != was_safe {
            tracing::warn!(
                sim_time_s = core.sim_time_ns() as f64 * 1e-9,
                safe_mode = core.in_safe_mode(),
                "safe mode {}",
                if core.in_safe_mode() {
                    "entered (brake ramp)"
                } else {
                    "left: valid commands are back"
                }
            );
        }
        Ok(())
    }

    /// Waits until `path` exists, taking disturbance requests meanwhile (a request whose
    /// publisher has exited may no longer be readable later). `Ok(false)`: a stop signal.
    fn await_file(&mut self, path: &Path) -> Result<bool, RunError> {
        while !path.exists() {
            self.drain_disturbances()?;
            if self.shell.sleep(START_FILE_POLL).is_err() {
                return Ok(false);
            }
        }
        self.drain_disturbances()?;
        Ok(true)
    }
}

/// Lockstep pause points: before publishing the sample of simulated time `times_ns[i]` the
/// process writes `dir/paused-<i>` and waits for `dir/resume-<i>` (taking disturbance requests
/// meanwhile), so a launcher can inject a fault at an exact tick.
struct Pauses<'a> {
    times_ns: &'a [u64],
    dir: Option<&'a Path>,
    next: usize,
}

impl Pauses<'_> {
    /// Pauses if the current sim time is the next pause point. `Ok(false)`: a stop signal
    /// arrived while paused.
    fn maybe_pause(&mut self, tick: &mut Tick<'_>) -> Result<bool, RunError> {
        let now = tick.core.sim_time_ns();
        while self.times_ns.get(self.next).is_some_and(|&t| t <= now) {
            let i = self.next;
            self.next += 1;
            let Some(dir) = self.dir else { continue };
            let paused = dir.join(format!("paused-{i}"));
            // Written aside and renamed: whoever sees `paused-<i>` reads it whole (a reader
            // polling for it once read it empty, between the create and the write).
            let aside = dir.join(format!(".paused-{i}.tmp"));
            std::fs::write(&aside, format!("{now}\n"))
                .and_then(|()| std::fs::rename(&aside, &paused))
                .map_err(|source| RunError::PauseFile {
                    path: paused.clone(),
                    source,
                })?;
            tracing::info!(sim_time_s = now as f64 * 1e-9, pause = i, "paused");
            if !tick.await_file(&dir.join(format!("resume-{i}")))? {
                return Ok(false);
            }
            tracing::info!(pause = i, "resumed");
        }
        Ok(true)
    }
}

/// How a lockstep wait for one answer ended.
enum Answer {
    /// The fresh answer came.
    Fresh,
    /// No fresh answer: step as missed.
    Missing,
    /// SIGINT/SIGTERM.
    Stop,
}

/// Lockstep: the state of the command chain (estimator → controller) between ticks.
#[derive(Debug, Default)]
struct Chain {
    answered_once: bool,
    /// A peer is gone or the wait limit passed. Each tick then waits at most one period
    /// (simulated time follows the wall clock while the chain is broken) until any valid
    /// command shows the chain is back.
    outage: bool,
}

impl Chain {
    /// Waits for the answer to `sample` (see [`Self::first_answer`], [`Self::next_answer`]);
    /// `Ok(false)`: a stop signal.
    fn answer(
        &mut self,
        tick: &mut Tick<'_>,
        config: &RunConfig,
        sample: &SensorSample,
        counts: &mut Counts,
    ) -> Result<bool, RunError> {
        let start = Instant::now();
        let outage_before = self.outage;
        let answer = if self.answered_once {
            let limit = if self.outage {
                Duration::from_nanos(config.period_ns)
            } else {
                config.lockstep_wait
            };
            self.next_answer(tick, start, limit, sample)?
        } else {
            first_answer(tick, start, config.lockstep_timeout, sample)?
        };
        match answer {
            Answer::Fresh => {
                if !self.answered_once || outage_before {
                    // See the chain alive now, so that its loss is recognised later.
                    tick.shell.check_peers(true)?;
                }
                self.outage = false;
            }
            Answer::Stop => return Ok(false),
            Answer::Missing => {
                if !self.outage && tick.throttles.outage.hit() {
                    tracing::warn!(
                        seq = sample.header.seq,
                        waited_ms = start.elapsed().as_secs_f64() * 1e3,
                        "no answer to sensor sample: stepping as missed, paced by the wall clock \
                         until commands return"
                    );
                }
                self.outage = true;
                counts.outage_ticks += 1;
            }
        }
        self.answered_once = true;
        Ok(true)
    }

    /// After the first answer: waits up to `limit` in slices of [`PEER_CHECK`]; outside an
    /// outage a peer that is gone makes the tick missed at once.
    fn next_answer(
        &mut self,
        tick: &mut Tick<'_>,
        start: Instant,
        limit: Duration,
        sample: &SensorSample,
    ) -> Result<Answer, RunError> {
        loop {
            if tick.core.has_fresh_command() {
                return Ok(Answer::Fresh);
            }
            let waited = start.elapsed();
            if waited >= limit {
                return Ok(Answer::Missing);
            }
            match tick.receive_command((limit - waited).min(PEER_CHECK))? {
                Next::Sample(valid) => {
                    if valid {
                        // A valid command, fresh or late: the chain is back.
                        self.outage = false;
                    }
                    continue;
                }
                Next::Idle => {}
                Next::Stop => return Ok(Answer::Stop),
            }
            if !self.outage
                && let Some(i) = tick.shell.check_peers(false)?
            {
                tracing::warn!(
                    peer = PEERS[i],
                    seq = sample.header.seq,
                    sim_time_s = sample.header.sim_time_ns as f64 * 1e-9,
                    "peer gone (its iceoryx2 node is dead or removed): stepping on without \
                     commands, safe mode after {} ticks",
                    tick.core.safe_mode_config().timeout_ticks
                );
                return Ok(Answer::Missing);
            }
        }
    }
}

/// Start-up: republishes `sample` every [`RESEND_PERIOD`] until the first answer; gives up
/// after `timeout`.
fn first_answer(
    tick: &mut Tick<'_>,
    start: Instant,
    timeout: Duration,
    sample: &SensorSample,
) -> Result<Answer, RunError> {
    loop {
        if tick.core.has_fresh_command() {
            return Ok(Answer::Fresh);
        }
        let waited = start.elapsed();
        if waited >= timeout {
            return Err(RunError::PeerTimeout {
                seq: sample.header.seq,
                topic: topics::COMMAND,
                timeout_ms: timeout.as_millis(),
            });
        }
        match tick.receive_command((timeout - waited).min(RESEND_PERIOD))? {
            Next::Sample(_) => {}
            Next::Idle => publish(tick.ports, sample)?,
            Next::Stop => return Ok(Answer::Stop),
        }
    }
}

/// Lockstep: publish sample k, wait for the command answering it, step.
fn lockstep(
    tick: &mut Tick<'_>,
    config: &RunConfig,
    counts: &mut Counts,
) -> Result<RunEnd, RunError> {
    let mut chain = Chain::default();
    let mut pauses = Pauses {
        times_ns: &config.pause_at_ns,
        dir: config.pause_dir.as_deref(),
        next: 0,
    };
    loop {
        if !pauses.maybe_pause(tick)? {
            return Ok(RunEnd::Signal);
        }
        tick.drain_disturbances()?;
        let sample = tick.publish_current()?;
        if config.ticks == Some(tick.core.steps()) {
            return Ok(RunEnd::Duration);
        }
        if tick.shell.stop_requested() || !chain.answer(tick, config, &sample, counts)? {
            return Ok(RunEnd::Signal);
        }
        tick.step()?;
    }
}

/// Realtime: one tick per period on absolute deadlines; a command that is not there within
/// the command timeout is replaced by the last one's torques (counted as missed, safe mode
/// after the timeout).
fn realtime(
    tick: &mut Tick<'_>,
    config: &RunConfig,
    counts: &mut Counts,
) -> Result<RunEnd, RunError> {
    let period = config.period_ns;
    let command_timeout = config.command_timeout.as_nanos() as u64;
    let mut tick_start = monotonic_ns();
    tick.drain_disturbances()?;
    if let Some(end) = publish_or_end(tick, config)? {
        return Ok(end);
    }
    if let Some(end) = first_answer_handshake(tick, config, &mut tick_start)? {
        return Ok(end);
    }
    loop {
        let deadline = tick_start + command_timeout;
        while !tick.core.has_fresh_command() {
            let now = monotonic_ns();
            if now >= deadline {
                break;
            }
            match tick.receive_command(Duration::from_nanos(deadline - now))? {
                Next::Sample(_) => {}
                Next::Idle => break,
                Next::Stop => return Ok(RunEnd::Signal),
            }
        }
        tick.step()?;
        pace(tick, counts, &mut tick_start, period);
        tick.drain_disturbances()?;
        if let Some(end) = publish_or_end(tick, config)? {
            return Ok(end);
        }
    }
}

/// The last slot of the period grid through `start_ns` at or before `now_ns`.
fn grid_slot(start_ns: u64, now_ns: u64, period_ns: u64) -> u64 {
    start_ns + now_ns.saturating_sub(start_ns) / period_ns * period_ns
}

/// Realtime start-up: the clock starts when the chain has answered the first sample (just
/// published, at `tick_start`), or after [`RunConfig::first_answer_wait`] without an answer
/// (logged). Without it the first 2–4 ticks missed: the chain took 1–2 ms per hop to notice
/// its first samples (an idle timed wait looks every 1 ms) and the controller's first compute
/// 0.1–0.2 ms. The sample is republished every [`RESEND_PERIOD`] for a peer that subscribed
/// late. `tick_start` moves on to the last slot of the first sample's period grid before now,
/// so the next tick comes on that grid, in the phase the chain's timed waits have learnt.
/// `Some(end)`: a stop signal.
fn first_answer_handshake(
    tick: &mut Tick<'_>,
    config: &RunConfig,
    tick_start: &mut u64,
) -> Result<Option<RunEnd>, RunError> {
    let wait = config.first_answer_wait;
    if wait.is_zero() {
        return Ok(None);
    }
    let start = Instant::now();
    while !tick.core.has_fresh_command() {
        let waited = start.elapsed();
        if waited >= wait {
            tracing::warn!(
                waited_ms = waited.as_millis(),
                "no answer to the first sensor sample: starting the clock without one"
            );
            break;
        }
        match tick.receive_command((wait - waited).min(RESEND_PERIOD))? {
            Next::Sample(_) => {}
            Next::Idle => {
                tick.publish_current()?;
            }
            Next::Stop => return Ok(Some(RunEnd::Signal)),
        }
    }
    *tick_start = grid_slot(*tick_start, monotonic_ns(), config.period_ns);
    tracing::debug!(
        first_answer_us = start.elapsed().as_micros(),
        "the chain answered the first sample: clock started"
    );
    Ok(None)
}

/// A realtime tick's start: publishes the current sample; the run's end if that was the last
/// tick or a stop was asked for.
fn publish_or_end(tick: &mut Tick<'_>, config: &RunConfig) -> Result<Option<RunEnd>, RunError> {
    tick.publish_current()?;
    if config.ticks == Some(tick.core.steps()) {
        return Ok(Some(RunEnd::Duration));
    }
    if tick.shell.stop_requested() {
        return Ok(Some(RunEnd::Signal));
    }
    Ok(None)
}

/// Moves `tick_start` on by a period and sleeps until it; a tick that ended after it is an
/// overrun (counted, logged with a throttle), and more than a period behind the schedule
/// restarts at now instead of bursting.
fn pace(tick: &mut Tick<'_>, counts: &mut Counts, tick_start: &mut u64, period: u64) {
    *tick_start += period;
    let now = monotonic_ns();
    if now > *tick_start {
        counts.overruns += 1;
        if tick.throttles.overrun.hit() {
            tracing::warn!(
                late_ns = now - *tick_start,
                tick = tick.core.steps(),
                "tick overran its period"
            );
        }
        if now > *tick_start + period {
            *tick_start = now;
        }
    } else {
        sleep_until_ns(*tick_start);
    }
}

/// Realtime under `--wait timed`: one wake-up per tick. At tick k+1 the physics takes the
/// commands queued since sample k — those published by sample k's deadline (its tick plus the
/// command timeout, by their `header.wall_ns`) before the step, as the answer to k; later
/// ones after it, as [`realtime`] takes a command that misses its deadline — steps, publishes
/// sample k+1 and sleeps until tick k+2. The state sequence and the deadline are
/// [`realtime`]'s; nobody wakes the physics for a command, and each sample is published one
/// step's compute after its tick instead of at it.
fn realtime_timed(
    tick: &mut Tick<'_>,
    config: &RunConfig,
    counts: &mut Counts,
) -> Result<RunEnd, RunError> {
    let period = config.period_ns;
    let command_timeout = config.command_timeout.as_nanos() as u64;
    // At most a queue's worth of commands per tick (more wait for the next), preallocated.
    let drain = qos().subscriber_max_buffer_size;
    let mut sort = DeadlineSort::with_capacity(drain);
    let mut tick_start = monotonic_ns();
    tick.drain_disturbances()?;
    if let Some(end) = publish_or_end(tick, config)? {
        return Ok(end);
    }
    if let Some(end) = first_answer_handshake(tick, config, &mut tick_start)? {
        return Ok(end);
    }
    loop {
        let deadline = tick_start + command_timeout;
        pace(tick, counts, &mut tick_start, period);
        sort.begin();
        for _ in 0..drain {
            let Some(cmd) = tick.ports.command.try_receive()? else {
                break;
            };
            if sort.on_time(&cmd, deadline) {
                offer_command(tick.core, &cmd, tick.throttles);
            }
        }
        tick.drain_disturbances()?;
        tick.step()?;
        for cmd in sort.late() {
            offer_command(tick.core, cmd, tick.throttles);
        }
        if let Some(end) = publish_or_end(tick, config)? {
            return Ok(end);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::grid_slot;

    /// After the handshake the next tick (the slot + a period) comes on the first sample's
    /// grid, in the phase the chain's timed waits learnt from it.
    #[test]
    fn the_clock_restarts_on_the_first_samples_grid() {
        const P: u64 = 1_000_000;
        assert_eq!(grid_slot(5_000_123, 5_000_123, P), 5_000_123);
        assert_eq!(grid_slot(5_000_123, 5_999_999, P), 5_000_123);
        assert_eq!(grid_slot(5_000_123, 8_400_000, P), 8_000_123);
        assert_eq!(grid_slot(5_000_123, 8_000_123, P), 8_000_123);
        // A clock read before the start (cannot happen, but is not an underflow).
        assert_eq!(grid_slot(5_000_123, 4_000_000, P), 5_000_123);
    }
}
