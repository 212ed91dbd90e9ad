//! Stack topics out to Zenoh: one polled subscriber per chosen topic (no listener, so the
//! 1 kHz publishers notify nobody on the bridge's behalf), drained every cycle; the newest
//! sample (or, at full rate, every sample) goes to `aerobot/<instance>/<topic>` as JSON
//! `{"bridge_seq": n, "sample": {…}}`. `bridge_seq` counts the puts of that key, so a
//! receiver counts what it lost; the sample's own `header.seq` says what the bridge skipped
//! by decimation. The topic `events` is the launcher's run events (`<run>/events.jsonl`:
//! start, ready, kill, death, drain, cleanup, restart, physics loss), every line as
//! `{"bridge_seq": n, "event": {…}}`.

use std::path::Path;

use aerobot_msgs::{ControllerStatus, Heartbeat, SensorSample, StateEstimate, WireMessage, topics};
use aerobot_process::tail::FileTail;
use aerobot_recording::codec::JsonField;
use aerobot_transport::{PubSubQos, Subscriber, SubscriberError, Transport};
use zenoh::Wait;

pub use aerobot_requests::remote::FORWARDABLE_TOPICS as FORWARDABLE;

/// Why a topic cannot be forwarded.
#[derive(Debug, thiserror::Error)]
pub enum ForwardError {
    /// Not one of [`FORWARDABLE`].
    #[error("--topics: unknown topic {0:?}; expected one of {FORWARDABLE:?}")]
    Unknown(String),
    /// `events` without the file to follow.
    #[error("--topics events needs --events FILE (the launcher's <run>/events.jsonl)")]
    NoEventsFile,
    /// Its subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// Its Zenoh publisher could not be declared.
    #[error("zenoh publisher on {key}: {reason}")]
    Publisher {
        /// Key.
        key: String,
        /// Why.
        reason: String,
    },
}

/// One forwarded topic.
pub trait Forward {
    /// Drains the topic; puts the newest sample (`every`: each sample). Returns the newest
    /// simulated time seen (ns), if any sample came.
    fn pump(&mut self, every: bool) -> Option<u64>;
    /// Its Zenoh key and counters.
    fn outlet(&self) -> &Outlet;
    /// The key.
    fn key(&self) -> &str {
        &self.outlet().key
    }
    /// Samples put so far.
    fn forwarded(&self) -> u64 {
        self.outlet().seq - self.outlet().failed
    }
    /// Puts that failed.
    fn failed(&self) -> u64 {
        self.outlet().failed
    }
}

/// One Zenoh key: its publisher, the puts numbered (`bridge_seq`) and the failed ones counted.
#[derive(Debug)]
pub struct Outlet {
    publisher: zenoh::pubsub::Publisher<'static>,
    key: String,
    seq: u64,
    failed: u64,
}

impl Outlet {
    fn declare(session: &zenoh::Session, key: String) -> Result<Outlet, ForwardError> {
        let publisher =
            session
                .declare_publisher(key.clone())
                .wait()
                .map_err(|e| ForwardError::Publisher {
                    key: key.clone(),
                    reason: e.to_string(),
                })?;
        Ok(Outlet {
            publisher,
            key,
            seq: 0,
            failed: 0,
        })
    }

    /// Puts `{"bridge_seq": n, <field>: value}` with the next `n`.
    fn put(&mut self, field: &str, value: serde_json::Value, buf: &mut Vec<u8>) {
        self.seq += 1;
        let mut v = serde_json::json!({"bridge_seq": self.seq});
        v[field] = value;
        buf.clear();
        if serde_json::to_writer(&mut *buf, &v).is_err()
            || self.publisher.put(buf.clone()).wait().is_err()
        {
            self.failed += 1;
        }
    }
}

struct Topic<T: WireMessage> {
    sub: Subscriber<T>,
    outlet: Outlet,
    /// Reused between puts.
    buf: Vec<u8>,
}

impl<T: WireMessage + JsonField> Topic<T> {
    fn put(&mut self, s: &T) {
        self.outlet.put("sample", s.to_json(), &mut self.buf);
    }
}

impl<T: WireMessage + JsonField> Forward for Topic<T> {
    fn pump(&mut self, every: bool) -> Option<u64> {
        // Several processes beat on one heartbeat topic: the newest alone would hide the others.
        let every = every || self.sub.topic() == topics::HEARTBEAT;
        let mut newest: Option<T> = None;
        while let Ok(Some(s)) = self.sub.try_receive() {
            if every {
                self.put(&s);
            }
            newest = Some(s);
        }
        let s = newest?;
        if !every {
            self.put(&s);
        }
        Some(s.header().sim_time_ns)
    }
    fn outlet(&self) -> &Outlet {
        &self.outlet
    }
}

/// The launcher's events file, every new line put on the key.
struct Events {
    tail: FileTail,
    outlet: Outlet,
    buf: Vec<u8>,
}

impl Forward for Events {
    fn pump(&mut self, _every: bool) -> Option<u64> {
        let (outlet, buf) = (&mut self.outlet, &mut self.buf);
        self.tail.poll(|line| {
            // A line that is not JSON (a foreign file) goes as a string.
            let event = serde_json::from_str::<serde_json::Value>(line)
                .unwrap_or_else(|_| serde_json::Value::String(line.to_owned()));
            outlet.put("event", event, buf);
        });
        None
    }
    fn outlet(&self) -> &Outlet {
        &self.outlet
    }
}

fn topic<T: WireMessage + JsonField>(
    transport: &Transport,
    session: &zenoh::Session,
    stack_topic: &'static str,
    key: String,
) -> Result<Box<dyn Forward>, ForwardError> {
    let sub = transport.polled_subscriber::<T>(stack_topic, &PubSubQos::stack())?;
    Ok(Box::new(Topic {
        sub,
        outlet: Outlet::declare(session, key)?,
        buf: Vec::with_capacity(4096),
    }))
}

/// The forwarder of topic `name` ([`FORWARDABLE`]) for `instance`; `events` follows the file
/// `events`.
pub fn open(
    transport: &Transport,
    session: &zenoh::Session,
    instance: &str,
    name: &str,
    events: Option<&Path>,
) -> Result<Box<dyn Forward>, ForwardError> {
    let key = aerobot_remote::key(instance, name);
    match name {
        "estimate" => topic::<StateEstimate>(transport, session, topics::ESTIMATE, key),
        "controller_status" => {
            topic::<ControllerStatus>(transport, session, topics::CONTROLLER_STATUS, key)
        }
        "heartbeat" => topic::<Heartbeat>(transport, session, topics::HEARTBEAT, key),
        "sensor" => topic::<SensorSample>(transport, session, topics::SENSOR, key),
        "events" => {
            let path = events.ok_or(ForwardError::NoEventsFile)?;
            Ok(Box::new(Events {
                tail: FileTail::new(path),
                outlet: Outlet::declare(session, key)?,
                buf: Vec::with_capacity(1024),
            }))
        }
        other => Err(ForwardError::Unknown(other.to_string())),
    }
}
