//! The JSON of a remote request, as `aerobot-ctl --remote` / `aerobot-disturb --remote` send
//! it over Zenoh and `aerobot-bridge` reads it: who sent it, its sequence number at the
//! sender (so a repeated delivery is applied once), and the request as the local tools take
//! it (a [`PushSpec`] or a [`MotionSpec`]), validated by the same functions.

use serde::{Deserialize, Serialize};

use crate::motion::MotionSpec;
use crate::push::PushSpec;

/// Key (below `aerobot/<instance>/`) on which the bridge takes push requests.
pub const PUSH_KEY: &str = "cmd/disturbance";
/// Key (below `aerobot/<instance>/`) on which the bridge takes motion requests.
pub const MOTION_KEY: &str = "cmd/motion";
/// The stack topics a bridge can forward, as named below `aerobot/<instance>/`.
pub const FORWARDABLE_TOPICS: [&str; 5] = [
    "estimate",
    "controller_status",
    "heartbeat",
    "sensor",
    "events",
];
/// The request types a bridge can take (`[bridge] accept`, `--accept`).
pub const REQUEST_KINDS: [&str; 2] = ["disturbance", "motion"];

/// Longest remote payload the bridge decodes, bytes.
pub const MAX_PAYLOAD: usize = 4096;

/// One remote request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope<T> {
    /// Who sent it (`user@host:pid` by default), logged by the bridge.
    pub origin: String,
    /// Sequence number at the sender (≥ 1, increasing): with `origin`, what makes a request
    /// unique.
    pub seq: u64,
    /// The request.
    pub request: T,
}

/// A remote push.
pub type PushEnvelope = Envelope<PushSpec>;
/// A remote motion.
pub type MotionEnvelope = Envelope<MotionSpec>;

/// Why a payload is not a request.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnvelopeError {
    /// Longer than [`MAX_PAYLOAD`].
    #[error("payload of {len} bytes, more than {MAX_PAYLOAD}")]
    TooLong {
        /// Its length.
        len: usize,
    },
    /// Not the JSON of a request.
    #[error("not a request: {0}")]
    Json(String),
    /// `seq` is 0.
    #[error("seq = 0: expected >= 1")]
    ZeroSeq,
}

/// Decodes a payload (length, JSON, fields, `seq`).
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<Envelope<T>, EnvelopeError> {
    if bytes.len() > MAX_PAYLOAD {
        return Err(EnvelopeError::TooLong { len: bytes.len() });
    }
    let e: Envelope<T> =
        serde_json::from_slice(bytes).map_err(|e| EnvelopeError::Json(e.to_string()))?;
    if e.seq == 0 {
        return Err(EnvelopeError::ZeroSeq);
    }
    Ok(e)
}

/// The default origin of this process: `$USER@$HOSTNAME:pid`.
pub fn default_origin() -> String {
    let user = std::env::var("USER").unwrap_or_else(|_| "?".into());
    let host = std::fs::read_to_string("/etc/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "?".into());
    format!("{user}@{host}:{}", std::process::id())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_push_round_trips_and_bad_payloads_are_named() {
        let text = br#"{"origin":"b","seq":3,"request":{"link":"torso","point":"hip","fx":80,"duration":0.2}}"#;
        let e: PushEnvelope = decode(text).unwrap();
        assert_eq!((e.origin.as_str(), e.seq, e.request.fx), ("b", 3, 80.0));
        let again: PushEnvelope = decode(&serde_json::to_vec(&e).unwrap()).unwrap();
        assert_eq!(again, e);
        assert!(matches!(
            decode::<PushSpec>(b"{nonsense"),
            Err(EnvelopeError::Json(_))
        ));
        let unknown = br#"{"origin":"b","seq":1,"request":{"link":"torso","point":"hip","fx":1,"duration":0.2,"force":9}}"#;
        let err = decode::<PushSpec>(unknown).unwrap_err().to_string();
        assert!(err.contains("force"), "{err}");
        let zero = br#"{"origin":"b","seq":0,"request":{"goal":"stand","method":"to","profile":"slow","id":1}}"#;
        assert_eq!(
            decode::<MotionSpec>(zero).unwrap_err(),
            EnvelopeError::ZeroSeq
        );
        assert!(matches!(
            decode::<MotionSpec>(&vec![b' '; MAX_PAYLOAD + 1]),
            Err(EnvelopeError::TooLong { .. })
        ));
    }
}
