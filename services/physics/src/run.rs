//! The process loop: transport wiring around [`PhysicsCore`], in lockstep or real time.

use crate::config::{ClockMode, RunConfig};
use crate::core::{CommandReject, PhysicsCore, SafetyStats};
use crate::disturbance::DisturbanceReject;
use crate::pose::{StartPoseError, load_start_pose};
use aerobot_msgs::{ActuatorCommand, Disturbance, SensorSample, topics};
use aerobot_runtime::{LoadModelError, apply_rt, load_aerobot, monotonic_ns, sleep_until_ns};
use aerobot_sim::{SimConfig, SimConfigError, Simulator, StepError};
use aerobot_transport::{
    InstanceError, NodeListError, OpenError, PeerWatch, PubSubQos, PublishError, Publisher,
    PublisherError, ReceiveError, Subscriber, SubscriberError, Transport, WaitError,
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
    /// The simulator refused the model or settings.
    #[error("simulator: {0}")]
    Sim(#[from] SimConfigError),
    /// The iceoryx2 transport could not be opened.
    #[error("iceoryx2 transport: {0}")]
    Transport(#[from] OpenError),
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
    #[error("--ready-file {path}: cannot write: {source}")]
    ReadyFile {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Another physics process runs on the same iceoryx2 instance.
    #[error(transparent)]
    Instance(#[from] InstanceError),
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

/// Runs the physics process until `config.ticks` steps are done or SIGINT/SIGTERM; see the
/// crate docs for the protocol.
pub fn run(config: &RunConfig) -> Result<RunSummary, RunError> {
    let (model, contacts) = load_aerobot(&config.urdf)?;
    let q0 = load_start_pose(&config.start_pose, &model, &contacts)?;
    let sim_config = SimConfig {
        dt: config.period_ns as f64 * 1e-9,
        substeps: config.substeps,
        ..SimConfig::default()
    };
    let sim = Simulator::new(model, contacts, sim_config, &q0)?;
    let mut core = PhysicsCore::with_safe_mode(sim, config.period_ns, config.safe_mode);

    let transport = Transport::open(&config.transport)?;
    transport.ensure_single_instance()?;
    let qos = qos();
    let mut ports = Ports {
        sensor: transport.publisher(topics::SENSOR, &qos)?,
        command: transport.subscriber(topics::COMMAND, &qos)?,
        disturbance: transport.subscriber(topics::DISTURBANCE, &qos)?,
    };
    apply_rt(&config.rt);
    if let Some(path) = &config.ready_file {
        std::fs::write(path, b"ready\n").map_err(|source| RunError::ReadyFile {
            path: path.clone(),
            source,
        })?;
    }
    if let Some(path) = &config.start_file {
        tracing::info!(file = %path.display(), "physics ready, waiting for the start file");
        let mut throttles = Throttles::default();
        while !path.exists() {
            // Take pushes scheduled before the start now: a sample whose publisher has
            // exited may no longer be readable later.
            drain_disturbances(&mut core, &mut ports, &mut throttles)?;
            if transport.wait(START_FILE_POLL).is_err() {
                return finish(config, summary(&core, RunEnd::Signal, 0, 0));
            }
        }
        drain_disturbances(&mut core, &mut ports, &mut throttles)?;
    }
    tracing::info!(
        urdf = %config.urdf.display(),
        clock = ?config.clock,
        period_ns = config.period_ns,
        substeps = config.substeps,
        ticks = ?config.ticks,
        "physics running"
    );
    let mut throttles = Throttles::default();
    let mut overruns = 0;
    let mut outage_ticks = 0;
    let end = match config.clock {
        ClockMode::Lockstep => lockstep(
            &mut core,
            &mut ports,
            &transport,
            config,
            &mut throttles,
            &mut outage_ticks,
        )?,
        ClockMode::Realtime => realtime(
            &mut core,
            &mut ports,
            &transport,
            config,
            &mut throttles,
            &mut overruns,
        )?,
    };
    let summary = summary(&core, end, overruns, outage_ticks);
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

fn summary(core: &PhysicsCore, end: RunEnd, overruns: u64, outage_ticks: u64) -> RunSummary {
    RunSummary {
        end,
        steps: core.steps(),
        sim_time_ns: core.sim_time_ns(),
        missed_commands: core.missed_commands(),
        rejected_commands: core.rejected_commands(),
        rejected_disturbances: core.rejected_disturbances(),
        overruns,
        outage_ticks,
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

fn step(core: &mut PhysicsCore) -> Result<(), RunError> {
    let tick = core.steps();
    core.step()
        .map_err(|source| RunError::Step { tick, source })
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
    fn maybe_pause(
        &mut self,
        core: &mut PhysicsCore,
        ports: &mut Ports,
        transport: &Transport,
        throttles: &mut Throttles,
    ) -> Result<bool, RunError> {
        let now = core.sim_time_ns();
        while self.times_ns.get(self.next).is_some_and(|&t| t <= now) {
            let i = self.next;
            self.next += 1;
            let Some(dir) = self.dir else { continue };
            let paused = dir.join(format!("paused-{i}"));
            let resume = dir.join(format!("resume-{i}"));
            std::fs::write(&paused, format!("{now}\n")).map_err(|source| RunError::PauseFile {
                path: paused.clone(),
                source,
            })?;
            tracing::info!(sim_time_s = now as f64 * 1e-9, pause = i, "paused");
            while !resume.exists() {
                drain_disturbances(core, ports, throttles)?;
                if transport.wait(START_FILE_POLL).is_err() {
                    return Ok(false);
                }
            }
            drain_disturbances(core, ports, throttles)?;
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

fn lockstep(
    core: &mut PhysicsCore,
    ports: &mut Ports,
    transport: &Transport,
    config: &RunConfig,
    throttles: &mut Throttles,
    outage_ticks: &mut u64,
) -> Result<RunEnd, RunError> {
    let strategy = transport.wait_strategy();
    let period = Duration::from_nanos(config.period_ns);
    let mut answered_once = false;
    // Outage: a peer is gone or the wait limit passed. Each tick then waits at most one period
    // (simulated time follows the wall clock while the chain is broken) until any valid
    // command shows the chain is back.
    let mut outage = false;
    let mut peers = PeerWatch::new(PEERS, PEER_CHECK);
    let mut pauses = Pauses {
        times_ns: &config.pause_at_ns,
        dir: config.pause_dir.as_deref(),
        next: 0,
    };
    loop {
        if !pauses.maybe_pause(core, ports, transport, throttles)? {
            return Ok(RunEnd::Signal);
        }
        drain_disturbances(core, ports, throttles)?;
        let sample = publish_current(core, ports)?;
        if config.ticks == Some(core.steps()) {
            return Ok(RunEnd::Duration);
        }
        if transport.stop_requested() {
            return Ok(RunEnd::Signal);
        }
        let start = Instant::now();
        let outage_before = outage;
        let answer = if !answered_once {
            // Start-up: republish until the first answer, give up after the timeout.
            let timeout = config.lockstep_timeout;
            loop {
                if core.has_fresh_command() {
                    break Answer::Fresh;
                }
                let waited = start.elapsed();
                if waited >= timeout {
                    return Err(RunError::PeerTimeout {
                        seq: sample.header.seq,
                        topic: topics::COMMAND,
                        timeout_ms: timeout.as_millis(),
                    });
                }
                match ports
                    .command
                    .wait_for((timeout - waited).min(RESEND_PERIOD), strategy)
                {
                    Ok(Some(cmd)) => {
                        offer_command(core, &cmd, throttles);
                    }
                    Ok(None) => publish(ports, &sample)?,
                    Err(WaitError::Interrupted) => break Answer::Stop,
                    Err(e) => return Err(RunError::Wait(e)),
                }
            }
        } else {
            let limit = if outage { period } else { config.lockstep_wait };
            loop {
                if core.has_fresh_command() {
                    break Answer::Fresh;
                }
                let waited = start.elapsed();
                if waited >= limit {
                    break Answer::Missing;
                }
                let slice = (limit - waited).min(PEER_CHECK);
                match ports.command.wait_for(slice, strategy) {
                    Ok(Some(cmd)) => {
                        if offer_command(core, &cmd, throttles) {
                            // A valid command, fresh or late: the chain is back.
                            outage = false;
                        }
                        continue;
                    }
                    Ok(None) => {}
                    Err(WaitError::Interrupted) => break Answer::Stop,
                    Err(e) => return Err(RunError::Wait(e)),
                }
                if !outage && let Some(i) = peers.check(transport, Instant::now(), false)? {
                    tracing::warn!(
                        peer = PEERS[i],
                        seq = sample.header.seq,
                        sim_time_s = sample.header.sim_time_ns as f64 * 1e-9,
                        "peer gone (its iceoryx2 node is dead or removed): stepping on without \
                         commands, safe mode after {} ticks",
                        core.safe_mode_config().timeout_ticks
                    );
                    break Answer::Missing;
                }
            }
        };
        match answer {
            Answer::Fresh => {
                if !answered_once || outage_before {
                    // See the chain alive now, so that its loss is recognised later.
                    peers.check(transport, Instant::now(), true)?;
                }
                outage = false;
            }
            Answer::Stop => return Ok(RunEnd::Signal),
            Answer::Missing => {
                if !outage && throttles.outage.hit() {
                    tracing::warn!(
                        seq = sample.header.seq,
                        waited_ms = start.elapsed().as_secs_f64() * 1e3,
                        "no answer to sensor sample: stepping as missed, paced by the wall clock \
                         until commands return"
                    );
                }
                outage = true;
                *outage_ticks += 1;
            }
        }
        answered_once = true;
        let was_safe = core.in_safe_mode();
        step(core)?;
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
    }
}

fn realtime(
    core: &mut PhysicsCore,
    ports: &mut Ports,
    transport: &Transport,
    config: &RunConfig,
    throttles: &mut Throttles,
    overruns: &mut u64,
) -> Result<RunEnd, RunError> {
    let strategy = transport.wait_strategy();
    let period = config.period_ns;
    let command_timeout = config.command_timeout.as_nanos() as u64;
    let mut tick_start = monotonic_ns();
    loop {
        drain_disturbances(core, ports, throttles)?;
        publish_current(core, ports)?;
        if config.ticks == Some(core.steps()) {
            return Ok(RunEnd::Duration);
        }
        if transport.stop_requested() {
            return Ok(RunEnd::Signal);
        }
        let deadline = tick_start + command_timeout;
        while !core.has_fresh_command() {
            let now = monotonic_ns();
            if now >= deadline {
                break;
            }
            match ports
                .command
                .wait_for(Duration::from_nanos(deadline - now), strategy)
            {
                Ok(Some(cmd)) => {
                    offer_command(core, &cmd, throttles);
                }
                Ok(None) => break,
                Err(WaitError::Interrupted) => return Ok(RunEnd::Signal),
                Err(e) => return Err(RunError::Wait(e)),
            }
        }
        // Without a fresh command the last torques act again (counted as missed), safe mode
        // after the timeout.
        let was_safe = core.in_safe_mode();
        step(core)?;
        if core.in_safe_mode() != was_safe {
            tracing::warn!(
                sim_time_s = core.sim_time_ns() as f64 * 1e-9,
                safe_mode = core.in_safe_mode(),
                "safe mode changed"
            );
        }
        tick_start += period;
        let now = monotonic_ns();
        if now > tick_start {
            *overruns += 1;
            if throttles.overrun.hit() {
                tracing::warn!(
                    late_ns = now - tick_start,
                    tick = core.steps(),
                    "tick overran its period"
                );
            }
            if now > tick_start + period {
                // More than a period behind: restart the schedule instead of bursting.
                tick_start = now;
            }
        } else {
            sleep_until_ns(tick_start);
        }
    }
}
