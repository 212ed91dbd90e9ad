//! Typed iceoryx2 transport for the Aerobot processes: the only crate (besides
//! `aerobot-msgs`) that talks to iceoryx2.
//!
//! * [`Transport`] — one per process: loads `launch/iceoryx2.toml` (or its built-in copy),
//!   applies the isolation overrides ([`ENV_PREFIX`] = `AEROBOT_IOX_PREFIX`, [`ENV_ROOT`] =
//!   `AEROBOT_IOX_ROOT`), creates the iceoryx2 node, removes what dead processes left behind,
//!   and turns SIGINT/SIGTERM into [`Stop`] / [`WaitError::Interrupted`].
//! * [`Publisher<T>`] / [`Subscriber<T>`] — one topic each, for any
//!   [`aerobot_msgs::WireMessage`]. Every topic is a publish-subscribe service *plus* an event
//!   service named `topic + "/event"`: `publish` sends and then notifies, so a subscriber can
//!   sleep in the kernel ([`WaitStrategy::Block`]) instead of polling. Spinning and busy
//!   polling are there for latency comparisons.
//! * Every service carries the attribute `aerobot.layout_hash` = [`aerobot_msgs::layout_hash`]:
//!   a process built against another wire layout cannot open it (error `Service { source:
//!   ...IncompatibleAttributes }`), iceoryx2 in addition compares type name, size and
//!   alignment.
//! * No allocation in `publish`/`publish_with`/`try_receive`/`receive_latest`/`wait_*` after
//!   construction (tested with a counting global allocator). Construction and node listing do
//!   allocate.
//!
//! # A process in ~20 lines
//!
//! ```no_run
//! use std::time::{Duration, Instant};
//! use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, topics};
//! use aerobot_transport::{PubSubQos, Transport, TransportConfig};
//!
//! const CYCLE: Duration = Duration::from_millis(100);
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let transport = Transport::open(&TransportConfig::new("example"))?;
//!     let mut heartbeat = transport.publisher::<Heartbeat>(topics::HEARTBEAT, &PubSubQos::default())?;
//!     let start = Instant::now();
//!     let mut seq = 0;
//!     // Ctrl-C / SIGTERM make `wait` return Err(Stop): leave the loop, exit 0.
//!     while transport.wait(CYCLE).is_ok() {
//!         seq += 1;
//!         heartbeat.publish_with(|hb| {
//!             hb.header.seq = seq;
//!             hb.header.sim_time_ns = start.elapsed().as_nanos() as u64;
//!             hb.process = ProcessId::Planner.into();
//!             hb.state = ProcessState::Running.into();
//!         })?;
//!     }
//!     Ok(())
//! }
//! ```
//!
//! The receiving side blocks on the topic's event listener:
//!
//! ```no_run
//! # use std::time::Duration;
//! # use aerobot_msgs::{SensorSample, topics};
//! # use aerobot_transport::{PubSubQos, Transport, TransportConfig, WaitError};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let transport = Transport::open(&TransportConfig::new("estimator"))?;
//! let mut sensor = transport.subscriber::<SensorSample>(topics::SENSOR, &PubSubQos::default())?;
//! loop {
//!     match sensor.wait_latest(Duration::from_millis(10), transport.wait_strategy()) {
//!         Ok(Some(sample)) => { /* estimate, publish */ let _ = sample; }
//!         Ok(None) => { /* 10 ms without a sample: physics stalled or died */ }
//!         Err(WaitError::Interrupted) => break, // exit 0
//!         Err(e) => return Err(e.into()),
//!     }
//! }
//! # Ok(())
//! # }
//! ```
//!
//! # Isolation and cleanup
//!
//! Nodes and services are files below the config's root path (`/tmp/aerobot-iceoryx2/`) and
//! shared-memory objects in `/dev/shm`, all named with the prefix (`aerobot_`). Processes
//! see each other only if root path and prefix match, so a launcher exports
//! `AEROBOT_IOX_PREFIX` = [`run_prefix`] (short whatever the run's name) to its children and tests use a unique prefix each.
//! Everything is removed when the last user of a resource drops it; after a SIGKILL the next
//! [`Transport::open`] or [`Transport::cleanup_stale`] removes the remains. [`leftovers`] lists
//! what of a prefix is still there (a finished run must leave nothing).

mod clock;
mod config;
mod error;
mod leftovers;
mod naming;
mod publisher;
mod service;
mod signal;
mod subscriber;
mod transport;
mod watch;

pub use clock::monotonic_ns;
pub use config::{
    EMBEDDED_CONFIG, ENV_CONFIG, ENV_PREFIX, ENV_ROOT, PubSubQos, STOP_POLL_PERIOD,
    TIMED_IDLE_AFTER, TIMED_RETRY, TransportConfig, WaitStrategy,
};
pub use error::{
    NodeListError, OpenError, PublishError, PublisherError, ReceiveError, RemoveSegmentError,
    SubscriberError, WaitError,
};
pub use leftovers::{IOX_ROOT, SHM_DIR, leftovers, leftovers_in};
pub use naming::{
    EVENT_SOCKET_SUFFIX_MAX, NAME_FRAGMENT_LEN, PrefixFitError, RUN_PREFIX_MAX_LEN, SUN_PATH_MAX,
    check_prefix_fits, run_prefix,
};
pub use publisher::Publisher;
pub use service::{LAYOUT_ATTRIBUTE_KEY, layout_attribute_value};
pub use signal::{Stop, stop_requested};
pub use subscriber::{MAX_DRAIN, Subscriber};
pub use transport::{CleanupReport, NodeInfo, NodeLiveness, Transport};
pub use watch::{HEARTBEAT_PERIOD, HeartbeatPublisher, InstanceError, PeerStatus, PeerWatch};
