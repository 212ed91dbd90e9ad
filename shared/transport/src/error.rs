//! One error enum per operation. All are `Copy`, matchable and name the topic (or the
//! configuration source) they concern; the iceoryx2 cause is kept as `source`.

use iceoryx2::config::ConfigCreationError;
use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::listener::{ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::{LoanError, ReceiveError as IoxReceiveError, SendError};
use iceoryx2::prelude::SemanticStringError;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::service_name::ServiceNameError;
use iceoryx2_cal::named_concept::NamedConceptRemoveError;
use thiserror::Error;

/// Failure of [`crate::Transport::open`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum OpenError {
    /// The config file path is not a valid iceoryx2 file path (too long or invalid bytes).
    #[error("iceoryx2 config file path from {origin} is invalid: {source}")]
    InvalidConfigPath {
        /// Where the path came from: `"TransportConfig::config_file"` or `"AEROBOT_IOX_CONFIG"`.
        origin: &'static str,
        /// Why iceoryx2 rejected it.
        source: SemanticStringError,
    },
    /// The config file could not be loaded (missing, unreadable, not valid iceoryx2 TOML).
    #[error("iceoryx2 config file from {origin} could not be loaded: {source}")]
    ConfigFile {
        /// Where the path came from.
        origin: &'static str,
        /// iceoryx2's reason.
        source: ConfigCreationError,
    },
    /// The copy of `launch/iceoryx2.toml` compiled into the crate does not parse (a build with
    /// a broken launch file; the crate's tests catch this).
    #[error("the built-in copy of launch/iceoryx2.toml is not a valid iceoryx2 config")]
    EmbeddedConfig,
    /// An environment variable is set but not valid Unicode.
    #[error("environment variable {var} is not valid Unicode")]
    EnvNotUnicode {
        /// The variable name.
        var: &'static str,
    },
    /// The root path override is not a valid absolute directory path.
    #[error("iceoryx2 root path from {origin} is invalid (expected an absolute path): {source}")]
    InvalidRootPath {
        /// `"TransportConfig::root_path"` or `"AEROBOT_IOX_ROOT"`.
        origin: &'static str,
        /// Why iceoryx2 rejected it.
        source: SemanticStringError,
    },
    /// The prefix override is not a valid file-name prefix.
    #[error("iceoryx2 prefix from {origin} is invalid (expected a file-name fragment): {source}")]
    InvalidPrefix {
        /// `"TransportConfig::prefix"` or `"AEROBOT_IOX_PREFIX"`.
        origin: &'static str,
        /// Why iceoryx2 rejected it.
        source: SemanticStringError,
    },
    /// The layout-hash service attribute could not be built (attribute key/value rejected by
    /// iceoryx2; a build error, never input-dependent).
    #[error("the aerobot.layout_hash service attribute could not be built")]
    LayoutAttribute,
    /// `TransportConfig::node_name` is not a valid iceoryx2 node name.
    #[error("TransportConfig::node_name is invalid: {source}")]
    InvalidNodeName {
        /// Why iceoryx2 rejected it.
        source: SemanticStringError,
    },
    /// iceoryx2 could not create the node.
    #[error("iceoryx2 node could not be created: {source}")]
    Node {
        /// iceoryx2's reason.
        source: NodeCreationFailure,
    },
}

/// Failure of [`crate::Transport::nodes`], [`crate::Transport::dead_nodes`] and
/// [`crate::Transport::is_node_alive`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("listing iceoryx2 nodes failed: {source}")]
pub struct NodeListError {
    /// iceoryx2's reason.
    pub source: NodeListFailure,
}

/// Failure of [`crate::Transport::remove_instance_segment`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RemoveSegmentError {
    /// The config (root path, prefix) could not be resolved.
    #[error(transparent)]
    Config(OpenError),
    /// iceoryx2 could not remove the segment.
    #[error("removing the iceoryx2 node-counter segment failed: {source}")]
    Remove {
        /// iceoryx2's reason.
        source: NamedConceptRemoveError,
    },
}

/// Failure of [`crate::Transport::publisher`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PublisherError {
    /// A [`crate::PubSubQos`] field is out of range.
    #[error("topic `{topic}`: PubSubQos::{field} is {value}; expected {expected}")]
    InvalidQos {
        /// The topic.
        topic: &'static str,
        /// The QoS field.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// The topic is not a valid iceoryx2 service name.
    #[error("topic `{topic}` is not a valid iceoryx2 service name: {source}")]
    InvalidTopic {
        /// The topic.
        topic: &'static str,
        /// Why iceoryx2 rejected it.
        source: ServiceNameError,
    },
    /// The publish-subscribe service could not be opened or created (e.g. another process
    /// created it with a different payload type, layout hash or QoS).
    #[error("topic `{topic}`: publish-subscribe service could not be opened or created: {source}")]
    Service {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The paired event service (`topic + "/event"`) could not be opened or created.
    #[error("topic `{topic}`: event service could not be opened or created: {source}")]
    EventService {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// The publisher port could not be created (e.g. `max_publishers` reached).
    #[error("topic `{topic}`: publisher port could not be created: {source}")]
    Port {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: PublisherCreateError,
    },
    /// The notifier port could not be created.
    #[error("topic `{topic}`: notifier port could not be created: {source}")]
    Notifier {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: NotifierCreateError,
    },
}

/// Failure of [`crate::Transport::subscriber`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SubscriberError {
    /// A [`crate::PubSubQos`] field is out of range.
    #[error("topic `{topic}`: PubSubQos::{field} is {value}; expected {expected}")]
    InvalidQos {
        /// The topic.
        topic: &'static str,
        /// The QoS field.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// The topic is not a valid iceoryx2 service name.
    #[error("topic `{topic}` is not a valid iceoryx2 service name: {source}")]
    InvalidTopic {
        /// The topic.
        topic: &'static str,
        /// Why iceoryx2 rejected it.
        source: ServiceNameError,
    },
    /// The publish-subscribe service could not be opened or created.
    #[error("topic `{topic}`: publish-subscribe service could not be opened or created: {source}")]
    Service {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The paired event service could not be opened or created.
    #[error("topic `{topic}`: event service could not be opened or created: {source}")]
    EventService {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// The subscriber port could not be created (e.g. `max_subscribers` reached).
    #[error("topic `{topic}`: subscriber port could not be created: {source}")]
    Port {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: SubscriberCreateError,
    },
    /// The listener port could not be created.
    #[error("topic `{topic}`: listener port could not be created: {source}")]
    Listener {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: ListenerCreateError,
    },
}

/// Failure of [`crate::Publisher::publish`] / [`crate::Publisher::publish_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PublishError {
    /// No sample memory could be loaned (nothing was sent).
    #[error("topic `{topic}`: sample loan failed: {source}")]
    Loan {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: LoanError,
    },
    /// The sample could not be delivered.
    #[error("topic `{topic}`: send failed: {source}")]
    Send {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: SendError,
    },
    /// The sample was delivered but the wake-up notification failed: subscribers that block in
    /// [`crate::Subscriber::wait_for`] see it at their next wake-up (timeout or next sample).
    #[error("topic `{topic}`: sample sent but notification failed: {source}")]
    Notify {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: NotifierNotifyError,
    },
}

/// Failure of [`crate::Subscriber::try_receive`] / [`crate::Subscriber::receive_latest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ReceiveError {
    /// iceoryx2 could not receive (connection to a publisher failed, too many borrows).
    #[error("topic `{topic}`: receive failed: {source}")]
    Receive {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: IoxReceiveError,
    },
}

/// Failure of [`crate::Subscriber::wait_for`] / [`crate::Subscriber::wait_latest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum WaitError {
    /// SIGINT or SIGTERM was received: leave the main loop and exit 0.
    #[error("wait interrupted: termination requested (SIGINT/SIGTERM)")]
    Interrupted,
    /// Receiving failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// `ppoll(2)` on the topic's event-listener socket failed.
    #[error("topic `{topic}`: ppoll on the event listener failed with errno {errno}")]
    Poll {
        /// The topic.
        topic: &'static str,
        /// The OS error number.
        errno: i32,
    },
    /// Draining the topic's event listener failed.
    #[error("topic `{topic}`: waiting on the event listener failed: {source}")]
    Listener {
        /// The topic.
        topic: &'static str,
        /// iceoryx2's reason.
        source: ListenerWaitError,
    },
}
