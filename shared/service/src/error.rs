//! The errors of the shell, one enum per operation.

use aerobot_transport::{InstanceError, NodeListError, OpenError, PublisherError, WaitError};
use std::path::PathBuf;

/// Why [`crate::Shell::open`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ShellOpenError {
    /// The iceoryx2 transport could not be opened.
    #[error("iceoryx2 transport: {0}")]
    Transport(#[from] OpenError),
    /// Another process of the same name runs on this iceoryx2 instance.
    #[error(transparent)]
    Instance(#[from] InstanceError),
    /// The heartbeat publisher could not be created.
    #[error(transparent)]
    Heartbeat(#[from] PublisherError),
}

/// [`crate::Shell::ready`]: the ready file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("--ready-file {path}: cannot write: {source}")]
pub struct ReadyFileError {
    /// The file.
    pub path: PathBuf,
    /// The I/O error.
    pub source: std::io::Error,
}

/// Why [`crate::Shell::next`] / [`crate::Shell::next_or_idle`] ended the loop with an error.
#[derive(Debug, thiserror::Error)]
pub enum NextError {
    /// Waiting for a sample failed.
    #[error(transparent)]
    Wait(#[from] WaitError),
    /// The node registry could not be read (peer liveness).
    #[error(transparent)]
    NodeList(#[from] NodeListError),
    /// The physics process died and the policy is [`crate::OnPhysicsLoss::Exit`].
    #[error(
        "the physics process is gone (its iceoryx2 node '{node}' is dead: killed or crashed; last \
         sample on {topic} seq {last_seq} at {last_sim_s:.3} s simulated, {silent_ms:.0} ms ago)"
    )]
    PhysicsLost {
        /// The physics node's name.
        node: &'static str,
        /// The topic the service waits on.
        topic: &'static str,
        /// Seq of the last sample received on it (0: none).
        last_seq: u64,
        /// Its simulated time (s).
        last_sim_s: f64,
        /// Wall time since it arrived (ms).
        silent_ms: f64,
    },
}
