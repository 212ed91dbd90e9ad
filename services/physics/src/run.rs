//! The process loop: transport wiring around [`PhysicsCore`], in lockstep or real time.

use crate::config::{ClockMode, RunConfig};
use crate::core::{CommandReject, PhysicsCore};
use crate::disturbance::DisturbanceReject;
use crate::pose::{StartPoseError, load_start_pose};
use aerobot_msgs::{ActuatorCommand, Disturbance, SensorSample, topics};
use aerobot_runtime::{LoadModelError, apply_rt, load_aerobot, monotonic_ns, sleep_until_ns};
use aerobot_sim::{SimConfig, SimConfigError, Simulator, StepError};
use aerobot_transport::{
    OpenError, PubSubQos, PublishError, Publisher, PublisherError, ReceiveError, Subscriber,
    SubscriberError, Transport, WaitError,
};
use std::time::{Duration, Instant};

/// Lockstep, before the first command: how often the current sensor sample is published again
/// while waiting, so that a peer which subscribed after the first publication still gets it.
pub const RESEND_PERIOD: Duration = Duration::from_millis(100);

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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    let mut core = PhysicsCore::new(sim, config.period_ns);

    let transport = Transport::open(&config.transport)?;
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
                return Ok(summary(&core, RunEnd::Signal, 0));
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
    let end = match config.clock {
        ClockMode::Lockstep => lockstep(&mut core, &mut ports, &transport, config, &mut throttles)?,
        ClockMode::Realtime => realtime(
            &mut core,
            &mut ports,
            &transport,
            config,
            &mut throttles,
            &mut overruns,
        )?,
    };
    let summary = summary(&core, end, overruns);
    tracing::info!(?summary, "physics stopped");
    Ok(summary)
}

fn summary(core: &PhysicsCore, end: RunEnd, overruns: u64) -> RunSummary {
    RunSummary {
        end,
        steps: core.steps(),
        sim_time_ns: core.sim_time_ns(),
        missed_commands: core.missed_commands(),
        rejected_commands: core.rejected_commands(),
        rejected_disturbances: core.rejected_disturbances(),
        overruns,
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

fn offer_command(core: &mut PhysicsCore, cmd: &ActuatorCommand, throttles: &mut Throttles) {
    if let Err(e) = core.offer_command(cmd) {
        log_command_reject(&e, throttles);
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

fn lockstep(
    core: &mut PhysicsCore,
    ports: &mut Ports,
    transport: &Transport,
    config: &RunConfig,
    throttles: &mut Throttles,
) -> Result<RunEnd, RunError> {
    let strategy = transport.wait_strategy();
    let timeout = config.lockstep_timeout;
    let mut answered_once = false;
    loop {
        drain_disturbances(core, ports, throttles)?;
        let sample = publish_current(core, ports)?;
        if config.ticks == Some(core.steps()) {
            return Ok(RunEnd::Duration);
        }
        if transport.stop_requested() {
            return Ok(RunEnd::Signal);
        }
        let start = Instant::now();
        while !core.has_fresh_command() {
            let waited = start.elapsed();
            if waited >= timeout {
                return Err(RunError::PeerTimeout {
                    seq: sample.header.seq,
                    topic: topics::COMMAND,
                    timeout_ms: timeout.as_millis(),
                });
            }
            let mut slice = timeout - waited;
            if !answered_once {
                slice = slice.min(RESEND_PERIOD);
            }
            match ports.command.wait_for(slice, strategy) {
                Ok(Some(cmd)) => offer_command(core, &cmd, throttles),
                Ok(None) if !answered_once => publish(ports, &sample)?,
                Ok(None) => {}
                Err(WaitError::Interrupted) => return Ok(RunEnd::Signal),
                Err(e) => return Err(RunError::Wait(e)),
            }
        }
        answered_once = true;
        step(core)?;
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
                Ok(Some(cmd)) => offer_command(core, &cmd, throttles),
                Ok(None) => break,
                Err(WaitError::Interrupted) => return Ok(RunEnd::Signal),
                Err(e) => return Err(RunError::Wait(e)),
            }
        }
        // Without a fresh command the last torques act again (counted as missed).
        step(core)?;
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
