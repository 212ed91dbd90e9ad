//! The Zenoh side of the Aerobot stack, shared by `aerobot-bridge` and the `--remote` of
//! `aerobot-ctl` / `aerobot-disturb`:
//!
//! * key expressions: `aerobot/<instance>/<topic>` for the forwarded topics (e.g.
//!   `aerobot/hold/estimate`), `aerobot/<instance>/cmd/motion` and `…/cmd/disturbance` for
//!   requests ([`key`]);
//! * the session configuration ([`ZenohSettings`]: mode, listen and connect endpoints, or a
//!   Zenoh JSON5 file), never written in code;
//! * [`send_request`]: a remote request is a Zenoh query whose payload is the JSON
//!   [`aerobot_requests::remote::Envelope`]; the bridge answers `accepted: …` or an error
//!   reply `rejected: …`, so the sender learns the outcome. A query that finds no bridge yet
//!   (declarations still propagating after connect) is sent again with the same `seq`; the
//!   bridge applies a `(origin, seq)` once and answers a repeat `duplicate`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use zenoh::Wait;

pub use zenoh;

/// First segment of every Aerobot key expression.
pub const KEY_ROOT: &str = "aerobot";

/// `aerobot/<instance>/<suffix>`.
pub fn key(instance: &str, suffix: &str) -> String {
    format!("{KEY_ROOT}/{instance}/{suffix}")
}

/// How a Zenoh session is set up.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohSettings {
    /// A Zenoh JSON5 configuration file; the fields below are applied on top of it.
    pub config_file: Option<PathBuf>,
    /// `peer`, `client` or `router` (`None`: the file's, else Zenoh's default `peer`).
    pub mode: Option<String>,
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `tcp/192.168.1.20:7447`.
    pub connect: Vec<String>,
    /// Multicast scouting (discovering peers on the LAN); off unless asked for, so a bridge
    /// talks only to the endpoints it is given.
    pub multicast_scouting: bool,
}

/// Why a Zenoh operation failed.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// The configuration was refused (names the key or file).
    #[error("zenoh configuration {what}: {reason}")]
    Config {
        /// The file or key.
        what: String,
        /// Zenoh's message.
        reason: String,
    },
    /// The session could not be opened (e.g. an endpoint cannot be listened on).
    #[error("cannot open the zenoh session: {0}")]
    Open(String),
    /// A query could not be sent.
    #[error("zenoh query on {key}: {reason}")]
    Query {
        /// The key.
        key: String,
        /// Why.
        reason: String,
    },
    /// No bridge answered.
    #[error(
        "no aerobot-bridge answered on {key} within {timeout_s} s (is the bridge of instance {instance:?} running, and {endpoints} reachable?)"
    )]
    NoBridge {
        /// The key.
        key: String,
        /// The instance.
        instance: String,
        /// The endpoints connected to.
        endpoints: String,
        /// How long we waited.
        timeout_s: f64,
    },
    /// The bridge refused the request.
    #[error("the bridge rejected the request: {0}")]
    Rejected(String),
}

impl ZenohSettings {
    /// A peer that connects to `endpoint` (what `--remote ENDPOINT` means).
    pub fn connect_to(endpoint: &str) -> Self {
        Self {
            mode: Some("peer".into()),
            connect: vec![endpoint.to_string()],
            ..Self::default()
        }
    }

    /// The Zenoh configuration.
    pub fn config(&self) -> Result<zenoh::Config, RemoteError> {
        let mut c = match &self.config_file {
            Some(f) => zenoh::Config::from_file(f).map_err(|e| RemoteError::Config {
                what: f.display().to_string(),
                reason: e.to_string(),
            })?,
            None => zenoh::Config::default(),
        };
        let mut set = |k: &str, v: String| {
            c.insert_json5(k, &v).map_err(|e| RemoteError::Config {
                what: format!("{k} = {v}"),
                reason: e.to_string(),
            })
        };
        if let Some(m) = &self.mode {
            set("mode", json_string(m))?;
        }
        if !self.listen.is_empty() {
            set("listen/endpoints", json_list(&self.listen))?;
        }
        if !self.connect.is_empty() {
            set("connect/endpoints", json_list(&self.connect))?;
        }
        if self.config_file.is_none() || self.multicast_scouting {
            set(
                "scouting/multicast/enabled",
                self.multicast_scouting.to_string(),
            )?;
        }
        Ok(c)
    }

    /// Opens a session.
    pub fn open(&self) -> Result<zenoh::Session, RemoteError> {
        zenoh::open(self.config()?)
            .wait()
            .map_err(|e| RemoteError::Open(e.to_string()))
    }
}

fn json_string(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

fn json_list(items: &[String]) -> String {
    serde_json::Value::Array(
        items
            .iter()
            .map(|s| serde_json::Value::String(s.clone()))
            .collect(),
    )
    .to_string()
}

/// How long one query waits for the bridge's answer before it is sent again.
pub const QUERY_RETRY: Duration = Duration::from_millis(250);

/// Sends `payload` as a query on `aerobot/<instance>/<suffix>` and returns the bridge's
/// answer (`accepted: …`, or `duplicate: …` for a repeat of an applied request). Sends again
/// every [`QUERY_RETRY`] while nobody answers, until `timeout`.
pub fn send_request(
    session: &zenoh::Session,
    instance: &str,
    suffix: &str,
    payload: &[u8],
    endpoints: &str,
    timeout: Duration,
) -> Result<String, RemoteError> {
    let key = key(instance, suffix);
    let deadline = Instant::now() + timeout;
    loop {
        let replies = session
            .get(key.as_str())
            .payload(payload.to_vec())
            .timeout(QUERY_RETRY)
            .wait()
            .map_err(|e| RemoteError::Query {
                key: key.clone(),
                reason: e.to_string(),
            })?;
        if let Ok(reply) = replies.recv() {
            return match reply.result() {
                Ok(sample) => Ok(String::from_utf8_lossy(&sample.payload().to_bytes()).into()),
                Err(e) => Err(RemoteError::Rejected(
                    String::from_utf8_lossy(&e.payload().to_bytes()).into(),
                )),
            };
        }
        if Instant::now() >= deadline {
            return Err(RemoteError::NoBridge {
                key,
                instance: instance.to_string(),
                endpoints: endpoints.to_string(),
                timeout_s: timeout.as_secs_f64(),
            });
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn settings_become_zenoh_configuration_and_bad_ones_are_named() {
        let s = ZenohSettings {
            listen: vec!["tcp/127.0.0.1:0".into()],
            ..ZenohSettings::connect_to("tcp/127.0.0.1:7447")
        };
        s.config().unwrap();
        let bad = ZenohSettings {
            mode: Some("sideways".into()),
            ..ZenohSettings::default()
        };
        let e = bad.config().unwrap_err().to_string();
        assert!(e.contains("mode"), "{e}");
        let missing = ZenohSettings {
            config_file: Some("/no/such/zenoh.json5".into()),
            ..ZenohSettings::default()
        };
        let e = missing.config().unwrap_err().to_string();
        assert!(e.contains("/no/such/zenoh.json5"), "{e}");
        assert_eq!(key("hold", "estimate"), "aerobot/hold/estimate");
    }
}
