//! The state estimator: the paper's first-order low-pass filters on `q` (980 Hz), `v` (500 Hz)
//! and `a` (100 Hz, from the filtered `v`), then COM position/velocity/acceleration, ZMP and the
//! support segment from the filtered state. [`Estimator::update`] is the pure part (called by
//! tests with recorded inputs); [`run`] is the iceoryx2 adapter.

use aerobot_filters::{FilterConfigError, StateFilter, StateFilterConfig};
use aerobot_model::{ContactModel, Data, Model, center_of_mass, contact_points, zmp};
use aerobot_msgs::{NQ, SensorSample, StateEstimate, WireMessage, estimate_flags, topics};
use aerobot_runtime::{
    DEFAULT_URDF, LoadModelError, RtConfig, apply_rt, load_aerobot, monotonic_ns,
};
use aerobot_transport::{
    OpenError, PubSubQos, PublishError, PublisherError, SubscriberError, Transport,
    TransportConfig, WaitError, WaitStrategy,
};
use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;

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
    filter: StateFilter<NQ>,
    seq: u64,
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
            filter: StateFilter::new(config)?,
            seq: 0,
        })
    }

    /// Filters one sensor sample into an estimate (header: own seq, the sensor's sim time,
    /// `source_seq` = the sensor's seq; `wall_ns` is left for the publisher to stamp).
    pub fn update(&mut self, s: &SensorSample) -> StateEstimate {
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
    let transport = Transport::open(&TransportConfig::new("estimator").with_wait(strategy))?;
    let mut sensor = transport.subscriber::<SensorSample>(topics::SENSOR, &qos())?;
    let mut estimate = transport.publisher::<StateEstimate>(topics::ESTIMATE, &qos())?;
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
    loop {
        match sensor.wait_for(Duration::from_millis(100), strategy) {
            Ok(Some(s)) => {
                let mut e = estimator.update(&s);
                e.header_mut().wall_ns = monotonic_ns();
                estimate.publish(&e)?;
            }
            Ok(None) => {}
            Err(WaitError::Interrupted) => break,
            Err(e) => return Err(e.into()),
        }
    }
    tracing::info!("estimator stopped after {} samples", sensor.received());
    Ok(())
}

#[cfg(test)]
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
        assert_eq!(e.header.seq, 9);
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
