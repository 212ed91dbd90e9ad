//! Publishing validated pushes to the physics server.

use std::io::Write;
use std::time::{Duration, Instant};

use aerobot_msgs::{Disturbance, SensorSample, topics};
use aerobot_transport::{
    PubSubQos, PublishError, Publisher, PublisherError, Subscriber, Transport, WaitStrategy,
};

use crate::push::describe;

/// iceoryx2 node name of the physics process (only used for a warning when it is absent).
pub const PHYSICS_NODE: &str = "physics";
/// Default time to wait for a subscriber on [`topics::DISTURBANCE`].
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// Pause between two pushes of a schedule: physics drains its (4-sample, overwriting)
/// disturbance queue every 1 ms tick, so spacing the requests makes sure none is overwritten.
pub const PUSH_SPACING: Duration = Duration::from_millis(10);
/// How long the publisher stays alive after the last push, so physics has connected to it and
/// taken the sample before the process (and its shared memory) goes away.
pub const LINGER: Duration = Duration::from_millis(200);
/// How long to wait for a sensor sample to stamp the requests with the current simulated time.
pub const SENSOR_WAIT: Duration = Duration::from_millis(50);
/// Poll period while waiting for a subscriber.
const CONNECT_POLL: Duration = Duration::from_millis(10);
/// Subscriber-queue limits tried for the disturbance topic, deepest first.
///
/// The process that creates a topic fixes the deepest queue any subscriber may ask for, and
/// every process opening it must ask for no more. If this injector happens to create the topic
/// (physics not up yet), it must leave room for physics (64) and the recorder (256); if the
/// topic exists, the deepest limit it accepts is taken.
pub const DISTURBANCE_QUEUE_LIMITS: [usize; 4] = [256, 64, 16, 4];

fn open_publisher(transport: &Transport) -> Result<Publisher<Disturbance>, PublisherError> {
    let mut last = None;
    for buffer in DISTURBANCE_QUEUE_LIMITS {
        let qos = PubSubQos {
            subscriber_max_buffer_size: buffer,
            ..PubSubQos::default()
        };
        match transport.publisher(topics::DISTURBANCE, &qos) {
            Ok(p) => return Ok(p),
            Err(e @ PublisherError::Service { .. }) => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or(PublisherError::InvalidQos {
        topic: topics::DISTURBANCE,
        field: "subscriber_max_buffer_size",
        value: 0,
        expected: ">= 1",
    }))
}

/// Options of [`send`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SendOptions {
    /// Longest wait for a subscriber on the disturbance topic.
    pub connect_timeout: Duration,
    /// Pause between pushes.
    pub spacing: Duration,
    /// Stay alive this long after the last push.
    pub linger: Duration,
}

impl Default for SendOptions {
    fn default() -> Self {
        SendOptions {
            connect_timeout: CONNECT_TIMEOUT,
            spacing: PUSH_SPACING,
            linger: LINGER,
        }
    }
}

/// Failure of [`send`].
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// The disturbance publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// Nobody subscribed to the disturbance topic within the timeout.
    #[error("no physics server is listening on {topic} (waited {waited_s} s)")]
    NoListener {
        /// The topic.
        topic: &'static str,
        /// How long it waited, s.
        waited_s: f64,
    },
    /// Publishing failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Printing the sent request failed.
    #[error("cannot write to stdout: {0}")]
    Stdout(std::io::Error),
}

/// How [`send`] ended without an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SendOutcome {
    /// Every push was published.
    Sent(usize),
    /// SIGINT/SIGTERM arrived first; `sent` of `total` pushes were published.
    Interrupted {
        /// Pushes published.
        sent: usize,
        /// Pushes requested.
        total: usize,
    },
}

/// Publishes `pushes` on [`topics::DISTURBANCE`], in order, [`SendOptions::spacing`] apart.
///
/// Waits (up to `connect_timeout`) until the topic has a subscriber, so a push is never sent
/// into the void; warns when no live node called [`PHYSICS_NODE`] exists (a recorder also
/// subscribes to the topic). Each request gets `header.seq = 1, 2, ...` and, if a sensor
/// sample arrives within [`SENSOR_WAIT`], the newest sample's `sim_time_ns` (and its seq as
/// `source_seq`). One JSON line per push ([`describe`]) goes to `out` once it is published.
pub fn send(
    transport: &Transport,
    pushes: &[Disturbance],
    opts: &SendOptions,
    out: &mut dyn Write,
) -> Result<SendOutcome, SendError> {
    let total = pushes.len();
    let interrupted = |sent| Ok(SendOutcome::Interrupted { sent, total });
    let mut publisher = open_publisher(transport)?;

    let start = Instant::now();
    while publisher.subscriber_count() == 0 {
        if start.elapsed() >= opts.connect_timeout {
            return Err(SendError::NoListener {
                topic: topics::DISTURBANCE,
                waited_s: opts.connect_timeout.as_secs_f64(),
            });
        }
        if transport.wait(CONNECT_POLL).is_err() {
            return interrupted(0);
        }
    }
    match transport.is_node_alive(PHYSICS_NODE) {
        Ok(true) => {}
        Ok(false) => tracing::warn!(
            "{} has a subscriber but no live node is called {PHYSICS_NODE:?}: the push may only \
             be recorded, not applied",
            topics::DISTURBANCE
        ),
        Err(e) => tracing::warn!(error = %e, "cannot list nodes"),
    }

    // Subscribed only now that physics is up (and has created the sensor topic with its own
    // limits): a 4-sample queue is enough to read the newest sample.
    let mut sensor: Option<Subscriber<SensorSample>> =
        match transport.subscriber(topics::SENSOR, &PubSubQos::default()) {
            Ok(s) => Some(s),
            Err(e) => {
                tracing::warn!(error = %e, "no sensor subscription: requests carry sim_time_ns 0");
                None
            }
        };

    let mut latest = None;
    if let Some(s) = sensor.as_mut() {
        match s.wait_latest(SENSOR_WAIT, WaitStrategy::Block) {
            Ok(sample) => latest = sample,
            Err(aerobot_transport::WaitError::Interrupted) => return interrupted(0),
            Err(e) => tracing::warn!(error = %e, "sensor sample not received"),
        }
    }

    for (i, push) in pushes.iter().enumerate() {
        if i > 0 && transport.wait(opts.spacing).is_err() {
            return interrupted(i);
        }
        if let Some(s) = sensor.as_mut()
            && let Ok(Some(sample)) = s.receive_latest()
        {
            latest = Some(sample);
        }
        let mut d = *push;
        d.header.seq = i as u64 + 1;
        d.header.sim_time_ns = latest.map_or(0, |s| s.header.sim_time_ns);
        d.header.source_seq = latest.map_or(0, |s| s.header.seq);
        publisher.publish(&d)?;
        writeln!(out, "{}", describe(&d)).map_err(SendError::Stdout)?;
    }
    // A stop during the linger changes nothing: everything was sent.
    let _ = transport.wait(opts.linger);
    Ok(SendOutcome::Sent(total))
}
