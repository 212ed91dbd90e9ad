//! The state estimator: the paper's first-order low-pass filters on `q` (980 Hz), `v` (500 Hz)
//! and `a` (100 Hz, from the filtered `v`), then COM position/velocity/acceleration, ZMP and the
//! support segment from the filtered state. [`Estimator::update`] is the pure part (called by
//! tests with recorded inputs); [`run`] is the iceoryx2 adapter.
//!
//! Watchdog: the process publishes a [`aerobot_msgs::Heartbeat`] every 100 ms of wall time
//! (state `Running`, `Degraded` while no sensor sample came for [`PHYSICS_CHECK`], `Stopping`
//! on the way out). When no sensor sample arrives for [`PHYSICS_CHECK`] it looks the physics
//! node up in iceoryx2's node registry; a physics process that was alive and is gone (killed,
//! crashed) is noticed within ~[`PHYSICS_CHECK`]: with `--on-physics-loss exit` (default) the
//! estimator reports it and exits 1, with `wait` it logs it and waits for a new physics (its
//! filters restart on the new physics' first sample). A sensor seq that goes back (a new
//! physics) also restarts the filters.

use aerobot_filters::{FilterConfigError, StateFilter, StateFilterConfig};
use aerobot_model::{ContactModel, Data, Model, center_of_mass, contact_points, zmp};
use aerobot_msgs::{
    NQ, ProcessId, ProcessState, SensorSample, StateEstimate, WireMessage, estimate_flags, topics,
};
use aerobot_runtime::{
    DEFAULT_URDF, LoadModelError, RtConfig, apply_rt, load_aerobot, monotonic_ns,
};
use aerobot_transport::{
    HEARTBEAT_PERIOD, HeartbeatPublisher, InstanceError, NodeListError, OpenError, PeerStatus,
    PeerWatch, PubSubQos, PublishError, PublisherError, SubscriberError, Transport,
    TransportConfig, WaitError, WaitStrategy,
};
use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// iceoryx2 node name of this process.
pub const NODE_NAME: &str = "estimator";
/// iceoryx2 node name of the physics process.
pub const PHYSICS_NODE: &str = "physics";
/// Without a sensor sample for this long the physics node's liveness is checked (and again
/// every period): a killed physics is noticed within about this time.
pub const PHYSICS_CHECK: Duration = Duration::from_millis(10);

/// What to do when the physics process is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnPhysicsLoss {
    /// Report it and exit with code 1.
    Exit,
    /// Report it and wait for a new physics process.
    Wait,
}

/// Command line of `aerobot-estimator`.
#[derive(Debug, Parser)]
#[command(
    name = "aerobot-estimator",
    version,
    about = "Filters sensor samples into state estimates (COM, ZMP)"
)]
pub struct Args {
    /// Robot description.
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// Sample rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Corner frequency of the position filter (Hz).
    #[arg(long, default_value_t = 980.0)]
    pub q_corner_hz: f64,
    /// Corner frequency of the velocity filter (Hz).
    #[arg(long, default_value_t = 500.0)]
    pub v_corner_hz: f64,
    /// Corner frequency of the acceleration filter (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub a_corner_hz: f64,
    /// File created once the process is ready (subscribed and publishing).
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// How to wait for sensor samples: block, spin (spin 200 µs then block), busy.
    #[arg(long, default_value = "block")]
    pub wait: String,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority.
    #[arg(long)]
    pub fifo_priority: Option<i32>,
    /// Lock memory.
    #[arg(long)]
    pub lock_memory: bool,
    /// When the physics process dies: `exit` (code 1) or `wait` for a new one.
    #[arg(long, value_enum, default_value_t = OnPhysicsLoss::Exit)]
    pub on_physics_loss: OnPhysicsLoss,
}

/// Why the estimator stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// Model loading.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// Filter settings.
    #[error("filter configuration: {0}")]
    Filter(#[from] FilterConfigError),
    /// Unknown `--wait` value.
    #[error("--wait {0}: expected block, spin or busy")]
    Wait(String),
    /// iceoryx2 set-up.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// A publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// A subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// Publishing failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Waiting failed.
    #[error(transparent)]
    Receive(#[from] WaitError),
    /// The ready file could not be written.
    #[error("cannot write ready file {path}: {source}")]
    Ready {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A second estimator on the same iceoryx2 instance.
    #[error(transparent)]
    Instance(#[from] InstanceError),
    /// The node registry could not be read.
    #[error(transparent)]
    NodeList(#[from] NodeListError),
    /// The physics process died (`--on-physics-loss exit`).
    #[error(
        "the physics process is gone (its iceoryx2 node '{PHYSICS_NODE}' is dead: killed or crashed; \
         last sensor sample seq {last_seq} at {last_sim_s:.3} s simulated, {silent_ms:.0} ms ago)"
    )]
    PhysicsLost {
        /// Seq of the last sensor sample.
        last_seq: u64,
        /// Its simulated time (s).
        last_sim_s: f64,
        /// Wall time since it arrived (ms).
        silent_ms: f64,
    },
}

/// Parses `--wait`.
pub fn wait_strategy(name: &str) -> Result<WaitStrategy, EstimatorError> {
    match name {
        "block" => Ok(WaitStrategy::Block),
        "spin" => Ok(WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(200),
        }),
        "busy" => Ok(WaitStrategy::BusyPoll),
        other => Err(EstimatorError::Wait(other.to_string())),
    }
}

/// The pure estimator: filters and model, sized once.
#[derive(Debug, Clone)]
pub struct Estimator {
    model: Model,
    contacts: ContactModel,
    data: Data,
    config: StateFilterConfig,
    filter: StateFilter<NQ>,
    seq: u64,
    last_sensor_seq: u64,
    restarts: u64,
}

impl Estimator {
    /// Builds the filters (validated) for the model.
    pub fn new(
        model: Model,
        contacts: ContactModel,
        config: &StateFilterConfig,
    ) -> Result<Self, FilterConfigError> {
        Ok(Estimator {
            data: Data::new(&model),
            model,
            contacts,
            config: *config,
            filter: StateFilter::new(config)?,
            seq: 1,
            last_sensor_seq: 0,
            restarts: 0,
        })
    }

    /// Times the filters restarted because the sensor seq went back (a new physics process).
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Filters one sensor sample into an estimate (header: own seq, 1 for the first, the
    /// sensor's sim time, `source_seq` = the sensor's seq; `wall_ns` is left for the publisher
    /// to stamp). A sensor seq at or below the previous one means a new physics process: the
    /// filters start again from this sample.
    pub fn update(&mut self, s: &SensorSample) -> StateEstimate {
        if self.last_sensor_seq != 0
            && s.header.seq <= self.last_sensor_seq
            && let Ok(fresh) = StateFilter::new(&self.config)
        {
            self.filter = fresh;
            self.restarts += 1;
        }
        self.last_sensor_seq = s.header.seq;
        let (q, v, a) = self.filter.update(&s.q, &s.v);
        let (q, v, a) = (*q, *v, *a);
        let com = center_of_mass(&self.model, &mut self.data, &q, &v, &a);
        let zmp_x = zmp(&self.model, &self.data);
        let support = contact_points(&self.contacts, &self.data).support_segment();
        let [_, com_vel, com_acc] = self.data.com;
        let mut flags = estimate_flags::VALID;
        if let Some(x) = zmp_x
            && x >= support[0]
            && x <= support[1]
        {
            flags |= estimate_flags::ZMP_INSIDE_SUPPORT;
        }
        let mut e = StateEstimate {
            q,
            v,
            a,
            com: [com.x, com.y],
            com_vel: [com_vel.x, com_vel.y],
            com_acc: [com_acc.x, com_acc.y],
            zmp_x: zmp_x.unwrap_or(f64::NAN),
            support,
            contact_force: s.contact_force,
            contact_flags: s.contact_flags,
            flags,
            ..StateEstimate::default()
        };
        e.header.seq = self.seq;
        e.header.sim_time_ns = s.header.sim_time_ns;
        e.header.source_seq = s.header.seq;
        self.seq += 1;
        e
    }
}

/// The QoS of every topic of the stack (all processes must agree on it).
pub fn qos() -> PubSubQos {
    PubSubQos::stack()
}

/// Runs the estimator until SIGINT/SIGTERM.
pub fn run(args: &Args) -> Result<(), EstimatorError> {
    let strategy = wait_strategy(&args.wait)?;
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let config = StateFilterConfig {
        rate_hz: args.rate_hz,
        q_corner_hz: args.q_corner_hz,
        v_corner_hz: args.v_corner_hz,
        a_corner_hz: args.a_corner_hz,
    };
    let mut estimator = Estimator::new(model, contacts, &config)?;
    apply_rt(&RtConfig {
        cpu: args.cpu,
        fifo_priority: args.fifo_priority,
        lock_memory: args.lock_memory,
    });
    let transport = Transport::open(&TransportConfig::new(NODE_NAME).with_wait(strategy))?;
    transport.ensure_single_instance()?;
    let mut sensor = transport.subscriber::<SensorSample>(topics::SENSOR, &qos())?;
    let mut estimate = transport.publisher::<StateEstimate>(topics::ESTIMATE, &qos())?;
    let mut heartbeat =
        HeartbeatPublisher::new(&transport, ProcessId::Estimator, HEARTBEAT_PERIOD, &qos())?;
    let mut physics = PeerWatch::new([PHYSICS_NODE], PHYSICS_CHECK);
    if let Some(path) = &args.ready_file {
        std::fs::write(path, b"ready\n").map_err(|source| EstimatorError::Ready {
            path: path.clone(),
            source,
        })?;
    }
    tracing::info!(
        "estimator ready: filters q {} Hz, v {} Hz, a {} Hz at {} Hz",
        args.q_corner_hz,
        args.v_corner_hz,
        args.a_corner_hz,
        args.rate_hz
    );
    let mut last: Option<(SensorSample, Instant)> = None;
    let mut state = ProcessState::Running;
    let result = loop {
        let now = Instant::now();
        let sim_ns = last.map_or(0, |(s, _)| s.header.sim_time_ns);
        if let Err(e) = heartbeat.tick(now, sim_ns, state) {
            tracing::warn!("heartbeat not published: {e}");
        }
        match sensor.wait_for(PHYSICS_CHECK, strategy) {
            Ok(Some(s)) => {
                let mut e = estimator.update(&s);
                e.header_mut().wall_ns = monotonic_ns();
                estimate.publish(&e)?;
                if last.is_none() {
                    // See the physics alive, so that its loss is recognised later.
                    physics.check(&transport, Instant::now(), true)?;
                }
                last = Some((s, Instant::now()));
                state = ProcessState::Running;
            }
            Ok(None) => {
                // Idle: is the physics still there? (A stalled lockstep — the controller
                // waiting for a plan — is not a loss.)
                state = ProcessState::Degraded;
                if physics.check(&transport, Instant::now(), false)?.is_some() {
                    let (last_seq, last_sim_s, silent_ms) = last.map_or((0, 0.0, 0.0), |(s, t)| {
                        (
                            s.header.seq,
                            s.header.sim_time_ns as f64 * 1e-9,
                            t.elapsed().as_secs_f64() * 1e3,
                        )
                    });
                    if physics.status()[0] == PeerStatus::Left {
                        // A physics that ends its run removes its node: nothing is wrong.
                        tracing::info!(
                            "the physics process has stopped (node removed) after sensor sample \
                             {last_seq} at {last_sim_s:.3} s; waiting to be stopped"
                        );
                        physics.forget(0);
                        continue;
                    }
                    let lost = EstimatorError::PhysicsLost {
                        last_seq,
                        last_sim_s,
                        silent_ms,
                    };
                    match args.on_physics_loss {
                        OnPhysicsLoss::Exit => {
                            // Report at once (log and a `Stopping` heartbeat the launcher sees),
                            // then leave.
                            tracing::error!("{lost}; exiting");
                            if let Err(e) =
                                heartbeat.beat((last_sim_s * 1e9) as u64, ProcessState::Stopping)
                            {
                                tracing::warn!("heartbeat not published: {e}");
                            }
                            break Err(lost);
                        }
                        OnPhysicsLoss::Wait => {
                            tracing::error!("{lost}; waiting for a new physics process");
                            physics.forget(0);
                        }
                    }
                }
            }
            Err(WaitError::Interrupted) => break Ok(()),
            Err(e) => break Err(e.into()),
        }
    };
    let sim_ns = last.map_or(0, |(s, _)| s.header.sim_time_ns);
    if let Err(e) = heartbeat.beat(sim_ns, ProcessState::Stopping) {
        tracing::warn!("heartbeat not published: {e}");
    }
    tracing::info!(
        "estimator stopped after {} samples ({} filter restarts)",
        sensor.received(),
        estimator.restarts()
    );
    result
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_model::aerobot::sitting_pose;

    fn estimator() -> (Estimator, [f64; NQ]) {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        let (model, contacts) = load_aerobot(&path).unwrap();
        let q = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        (
            Estimator::new(model, contacts, &StateFilterConfig::default()).unwrap(),
            q,
        )
    }

    #[test]
    fn a_static_pose_has_its_zmp_at_the_com_and_inside_the_support() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..Default::default()
        };
        let mut e = StateEstimate::default();
        for k in 0..10 {
            s.header.seq = k;
            e = est.update(&s);
        }
        assert!((e.zmp_x - e.com[0]).abs() < 1e-12);
        assert!(e.flags & estimate_flags::ZMP_INSIDE_SUPPORT != 0);
        assert!(e.support[0] < e.com[0] && e.com[0] < e.support[1]);
        assert_eq!(e.header.source_seq, 9);
        assert_eq!(e.header.seq, 10, "the first estimate has seq 1");
    }

    #[test]
    fn a_sensor_seq_that_goes_back_restarts_the_filters() {
        let (mut est, q) = estimator();
        let mut s = SensorSample {
            q,
            ..Default::default()
        };
        for k in 1..=20 {
            s.header.seq = k;
            est.update(&s);
        }
        // A new physics starts elsewhere: the first estimate is its first sample, unfiltered.
        let mut moved = q;
        moved[0] += 0.5;
        let s2 = SensorSample {
            q: moved,
            header: aerobot_msgs::Header {
                seq: 1,
                ..Default::default()
            },
            ..Default::default()
        };
        let e = est.update(&s2);
        assert_eq!(est.restarts(), 1);
        assert_eq!(e.q, moved);
        assert_eq!(e.v, [0.0; NQ]);
    }

    #[test]
    fn bad_settings_are_named() {
        let (est, _) = estimator();
        let bad = StateFilterConfig {
            a_corner_hz: -5.0,
            ..Default::default()
        };
        let err = Estimator::new(est.model.clone(), est.contacts.clone(), &bad).unwrap_err();
        assert!(err.to_string().contains("a_corner_hz"), "{err}");
        assert!(
            wait_strategy("sometimes")
                .unwrap_err()
                .to_string()
                .contains("expected block, spin or busy")
        );
    }
}
