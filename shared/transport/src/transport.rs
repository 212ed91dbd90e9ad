//! [`Transport`]: one iceoryx2 node per process plus typed ports.

use std::ffi::OsStr;
use std::os::unix::ffi::OsStrExt;
use std::path::Path as StdPath;
use std::time::{Duration, Instant};

use aerobot_msgs::WireMessage;
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeState, NodeView, NodeWaitFailure};
use iceoryx2::prelude::{
    AttributeVerifier, CallbackProgression, FileName, FilePath, LogLevel, NodeBuilder, NodeName,
    Path, SemanticString, SemanticStringError, SignalHandlingMode, ipc, set_log_level_from_env_or,
};

use crate::config::{EMBEDDED_CONFIG, ENV_CONFIG, ENV_PREFIX, ENV_ROOT};
use crate::service::{LAYOUT_ATTRIBUTE_KEY, TopicFailure, layout_attribute_value, open_topic};
use crate::signal::{install_handlers, latch_stop, stop_latched, stop_requested};
use crate::{
    NodeListError, OpenError, PubSubQos, Publisher, PublisherError, RemoveSegmentError, Stop,
    Subscriber, SubscriberError, TransportConfig, WaitStrategy,
};

/// How long [`Transport::cleanup_stale`] waits for another process that is cleaning up the
/// same dead node.
const CLEANUP_WAIT: Duration = Duration::from_millis(500);

/// Liveness of a node found by [`Transport::nodes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeLiveness {
    /// Its process holds the node's monitor token.
    Alive,
    /// Its process died without cleaning up (e.g. SIGKILL); stale resources remain until
    /// [`Transport::cleanup_stale`].
    Dead,
    /// This process lacks the permissions to inspect it.
    Inaccessible,
    /// Being created or removed right now.
    Undefined,
}

/// One node found by [`Transport::nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// iceoryx2's unique node id.
    pub id: u128,
    /// Node name (`TransportConfig::node_name` of its process); empty if unknown.
    pub name: String,
    /// Process id; 0 if unknown.
    pub pid: i32,
    /// Executable file name; empty if unknown.
    pub executable: String,
    /// Liveness.
    pub liveness: NodeLiveness,
    /// `true` for this transport's own node.
    pub is_self: bool,
}

/// Result of [`Transport::cleanup_stale`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose stale resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be cleaned (permissions, or another process busy with them).
    pub failed: u64,
}

/// A process's connection to the Aerobot iceoryx2 instance: one node, the resolved config,
/// and factories for typed publishers and subscribers.
#[derive(Debug)]
pub struct Transport {
    node: Node<ipc::Service>,
    layout: AttributeVerifier,
    wait: WaitStrategy,
    startup_cleanup: CleanupReport,
}

fn env_str(var: &'static str) -> Result<Option<String>, OpenError> {
    match std::env::var_os(var) {
        None => Ok(None),
        Some(v) if v.is_empty() => Ok(None),
        Some(v) => v
            .into_string()
            .map(Some)
            .map_err(|_| OpenError::EnvNotUnicode { var }),
    }
}

fn load_file(path: &OsStr, origin: &'static str) -> Result<Config, OpenError> {
    let file = FilePath::new(path.as_bytes())
        .map_err(|source| OpenError::InvalidConfigPath { origin, source })?;
    Config::from_file(&file).map_err(|source| OpenError::ConfigFile { origin, source })
}

/// Resolves the iceoryx2 config of `cfg`: file (explicit, [`ENV_CONFIG`] or built-in), then
/// root/prefix overrides (explicit, then environment).
pub(crate) fn resolve_config(cfg: &TransportConfig) -> Result<Config, OpenError> {
    let mut config = if let Some(path) = &cfg.config_file {
        load_file(path.as_os_str(), "TransportConfig::config_file")?
    } else if let Some(path) = env_str(ENV_CONFIG)? {
        load_file(OsStr::new(&path), ENV_CONFIG)?
    } else {
        toml::from_str::<Config>(EMBEDDED_CONFIG).map_err(|_| OpenError::EmbeddedConfig)?
    };

    let root = match &cfg.root_path {
        Some(p) => Some((p.as_os_str().to_owned(), "TransportConfig::root_path")),
        None => env_str(ENV_ROOT)?.map(|p| (p.into(), ENV_ROOT)),
    };
    if let Some((root, origin)) = root {
        if !StdPath::new(&root).is_absolute() {
            return Err(OpenError::InvalidRootPath {
                origin,
                source: SemanticStringError::InvalidContent,
            });
        }
        let path = Path::new(root.as_bytes())
            .map_err(|source| OpenError::InvalidRootPath { origin, source })?;
        config.global.set_root_path(&path);
    }

    let prefix = match &cfg.prefix {
        Some(p) => Some((p.clone(), "TransportConfig::prefix")),
        None => env_str(ENV_PREFIX)?.map(|p| (p, ENV_PREFIX)),
    };
    if let Some((prefix, origin)) = prefix {
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|source| OpenError::InvalidPrefix { origin, source })?;
    }
    Ok(config)
}

impl Transport {
    /// Opens the transport of this process:
    /// 1. sets iceoryx2's log level to `Warn` unless `IOX2_LOG_LEVEL` says otherwise;
    /// 2. loads the iceoryx2 config ([`TransportConfig::config_file`], else the file named by
    ///    `AEROBOT_IOX_CONFIG`, else the built-in copy of `launch/iceoryx2.toml`) and applies
    ///    the root-path/prefix overrides (`TransportConfig` fields, else `AEROBOT_IOX_ROOT` /
    ///    `AEROBOT_IOX_PREFIX`);
    /// 3. installs the SIGINT/SIGTERM handlers
    ///    ([`SignalHandlingMode::HandleTerminationRequests`]): the signals no longer kill the
    ///    process, they make [`Transport::wait`] return [`Stop`] and subscriber waits return
    ///    [`crate::WaitError::Interrupted`];
    /// 4. creates the node and removes the stale resources of dead nodes (logged with
    ///    `tracing`, see [`Transport::startup_cleanup`]).
    pub fn open(cfg: &TransportConfig) -> Result<Transport, OpenError> {
        set_log_level_from_env_or(LogLevel::Warn);
        let mut config = resolve_config(cfg)?;
        // Run the dead-node cleanup ourselves (below) so we can report it.
        config.global.node.cleanup_dead_nodes_on_creation = false;

        let name = NodeName::new(&cfg.node_name)
            .map_err(|source| OpenError::InvalidNodeName { source })?;
        let layout = layout_verifier().ok_or(OpenError::LayoutAttribute)?;

        install_handlers();
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|source| OpenError::Node { source })?;

        let mut transport = Transport {
            node,
            layout,
            wait: cfg.wait,
            startup_cleanup: CleanupReport::default(),
        };
        transport.startup_cleanup = transport.cleanup_stale();
        crate::watch::restrict_instance_segment(transport.node.config());
        tracing::debug!(
            node = %cfg.node_name,
            root = %transport.node.config().global.root_path(),
            prefix = %transport.node.config().global.prefix,
            layout_hash = %layout_attribute_value(),
            "iceoryx2 transport open"
        );
        Ok(transport)
    }

    /// Sleeps for `cycle` ([`Node::wait`]). `Err(Stop)` once SIGINT/SIGTERM was received:
    /// leave the main loop and exit 0. Another signal (e.g. SIGCONT) only shortens the sleep.
    pub fn wait(&self, cycle: Duration) -> Result<(), Stop> {
        if stop_latched() {
            return Err(Stop);
        }
        match self.node.wait(cycle) {
            Ok(()) => Ok(()),
            Err(NodeWaitFailure::TerminationRequest) => {
                latch_stop();
                Err(Stop)
            }
            Err(NodeWaitFailure::Interrupt) => {
                if stop_requested() {
                    Err(Stop)
                } else {
                    Ok(())
                }
            }
        }
    }

    /// [`Transport::wait`] until `deadline` (returns at once, still checking for a stop, if it
    /// has passed). Use it for a fixed-rate loop: `deadline += period`.
    pub fn wait_until(&self, deadline: Instant) -> Result<(), Stop> {
        self.wait(deadline.saturating_duration_since(Instant::now()))
    }

    /// `true` once SIGINT/SIGTERM was received (same as [`crate::stop_requested`]).
    pub fn stop_requested(&self) -> bool {
        stop_requested()
    }

    /// Creates a publisher of `T` on `topic` (publish-subscribe service `topic` and event
    /// service `topic + "/event"`, opened or created with `qos`).
    pub fn publisher<T: WireMessage>(
        &self,
        topic: &'static str,
        qos: &PubSubQos,
    ) -> Result<Publisher<T>, PublisherError> {
        let t = open_topic::<T>(&self.node, &self.layout, topic, qos).map_err(|f| match f {
            TopicFailure::Qos(field, value, expected) => PublisherError::InvalidQos {
                topic,
                field,
                value,
                expected,
            },
            TopicFailure::Name(source) => PublisherError::InvalidTopic { topic, source },
            TopicFailure::PubSub(source) => PublisherError::Service { topic, source },
            TopicFailure::Event(source) => PublisherError::EventService { topic, source },
        })?;
        let port = t
            .pubsub
            .publisher_builder()
            .create()
            .map_err(|source| PublisherError::Port { topic, source })?;
        let notifier = t
            .event
            .notifier_builder()
            .create()
            .map_err(|source| PublisherError::Notifier { topic, source })?;
        Ok(Publisher {
            topic,
            port,
            notifier,
            service: t.pubsub,
            published: 0,
        })
    }

    /// Creates a subscriber of `T` on `topic` (queue of `qos.subscriber_max_buffer_size`
    /// samples) with a listener on the paired event service.
    pub fn subscriber<T: WireMessage>(
        &self,
        topic: &'static str,
        qos: &PubSubQos,
    ) -> Result<Subscriber<T>, SubscriberError> {
        self.subscriber_impl(topic, qos, true)
    }

    /// A subscriber without a listener: publishers do not notify it (no system call, no
    /// wake-up on their side), and its waits look at the queue every
    /// [`crate::subscriber::POLLED_SLEEP`]. For a consumer that drains its queues
    /// periodically and must not add to the loop's cost, like the recorder.
    pub fn polled_subscriber<T: WireMessage>(
        &self,
        topic: &'static str,
        qos: &PubSubQos,
    ) -> Result<Subscriber<T>, SubscriberError> {
        self.subscriber_impl(topic, qos, false)
    }

    /// The subscriber a loop waits on with this transport's strategy
    /// ([`Self::wait_strategy`]): [`Self::polled_subscriber`] under [`WaitStrategy::Timed`]
    /// (its waits sleep on the clock, so nobody needs to notify them), else
    /// [`Self::subscriber`].
    pub fn input_subscriber<T: WireMessage>(
        &self,
        topic: &'static str,
        qos: &PubSubQos,
    ) -> Result<Subscriber<T>, SubscriberError> {
        self.subscriber_impl(topic, qos, !self.wait.is_timed())
    }

    fn subscriber_impl<T: WireMessage>(
        &self,
        topic: &'static str,
        qos: &PubSubQos,
        listen: bool,
    ) -> Result<Subscriber<T>, SubscriberError> {
        let t = open_topic::<T>(&self.node, &self.layout, topic, qos).map_err(|f| match f {
            TopicFailure::Qos(field, value, expected) => SubscriberError::InvalidQos {
                topic,
                field,
                value,
                expected,
            },
            TopicFailure::Name(source) => SubscriberError::InvalidTopic { topic, source },
            TopicFailure::PubSub(source) => SubscriberError::Service { topic, source },
            TopicFailure::Event(source) => SubscriberError::EventService { topic, source },
        })?;
        let listener = if listen {
            let l = t
                .event
                .listener_builder()
                .create()
                .map_err(|source| SubscriberError::Listener { topic, source })?;
            let fd = crate::subscriber::listener_fd(&l);
            Some((l, fd))
        } else {
            None
        };
        let port = t
            .pubsub
            .subscriber_builder()
            .buffer_size(qos.subscriber_max_buffer_size)
            .create()
            .map_err(|source| SubscriberError::Port { topic, source })?;
        Ok(Subscriber {
            topic,
            port,
            listener,
            service: t.pubsub,
            received: 0,
            dropped: 0,
            last_publish_ns: 0,
            schedule: crate::subscriber::Schedule::default(),
        })
    }

    /// Every node of this iceoryx2 instance (same root path and prefix), including this one.
    /// Reads the node directory: call it at a watchdog rate (≤ 10 Hz), not every tick.
    pub fn nodes(&self) -> Result<Vec<NodeInfo>, NodeListError> {
        let own = self.node.id().value();
        let mut out = Vec::new();
        Node::<ipc::Service>::list(self.node.config(), |state| {
            out.push(node_info(&state, own));
            CallbackProgression::Continue
        })
        .map_err(|source| NodeListError { source })?;
        Ok(out)
    }

    /// Nodes whose process died without cleaning up (e.g. SIGKILL, crash). Such a node stays
    /// listed until [`Transport::cleanup_stale`] (or another process's `open`) removes it.
    pub fn dead_nodes(&self) -> Result<Vec<NodeInfo>, NodeListError> {
        let mut nodes = self.nodes()?;
        nodes.retain(|n| n.liveness == NodeLiveness::Dead);
        Ok(nodes)
    }

    /// `true` if a live node called `name` exists (e.g. `"estimator"`); how physics notices
    /// that a peer died.
    pub fn is_node_alive(&self, name: &str) -> Result<bool, NodeListError> {
        Ok(self
            .nodes()?
            .iter()
            .any(|n| n.liveness == NodeLiveness::Alive && n.name == name))
    }

    /// Removes the stale resources (shared memory, sockets, service registrations) of every
    /// dead node; used by the launcher before (re)starting a process. Logs the counts with
    /// `tracing` when there was anything to do.
    pub fn cleanup_stale(&self) -> CleanupReport {
        let state = self.node.blocking_cleanup_dead_nodes(CLEANUP_WAIT);
        let report = CleanupReport {
            cleaned: state.cleanups,
            failed: state.failed_cleanups,
        };
        if report.failed > 0 {
            tracing::warn!(
                cleaned = report.cleaned,
                failed = report.failed,
                "could not remove the stale iceoryx2 resources of some dead nodes"
            );
        } else if report.cleaned > 0 {
            tracing::info!(
                cleaned = report.cleaned,
                "removed stale iceoryx2 resources of dead nodes"
            );
        }
        report
    }

    /// What the dead-node cleanup during [`Transport::open`] did.
    pub fn startup_cleanup(&self) -> CleanupReport {
        self.startup_cleanup
    }

    /// The default wait strategy ([`TransportConfig::wait`]), to pass to
    /// [`Subscriber::wait_for`].
    pub fn wait_strategy(&self) -> WaitStrategy {
        self.wait
    }

    /// The resolved iceoryx2 config (root path, prefix, defaults).
    pub fn iceoryx_config(&self) -> &Config {
        self.node.config()
    }

    /// This node's name.
    pub fn node_name(&self) -> &str {
        self.node.name().as_str()
    }

    /// This node's iceoryx2 id.
    pub fn node_id(&self) -> u128 {
        self.node.id().value()
    }

    /// Removes the one resource iceoryx2 keeps for an instance (root path + prefix) after
    /// all its nodes are gone: a 4-byte persistent node counter in `/dev/shm`
    /// (`<prefix>…_node.<version>.global_mgmt`). Call it when a run with its own prefix has
    /// ended (launcher, tests) so that per-run prefixes do not accumulate files.
    /// `Ok(true)`: removed, `Ok(false)`: there was none.
    ///
    /// Only call it when no process uses that root path and prefix any more. If one still
    /// does, the next node created there restarts the counter at 0; node ids stay unique
    /// (they also contain the pid and the creation time), nothing else is affected.
    pub fn remove_instance_segment(cfg: &TransportConfig) -> Result<bool, RemoveSegmentError> {
        let config = resolve_config(cfg).map_err(RemoveSegmentError::Config)?;
        // SAFETY: iceoryx2's contract here is logical, not about memory: the counter segment
        // is opened, incremented and closed during node creation only, and unlinking a POSIX
        // shared-memory object never invalidates existing mappings. Violating "no other
        // process uses the instance" therefore only resets the counter (see above).
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }
            .map_err(|source| RemoveSegmentError::Remove { source })
    }
}

fn layout_verifier() -> Option<AttributeVerifier> {
    let key = LAYOUT_ATTRIBUTE_KEY.try_into().ok()?;
    let value = layout_attribute_value().as_str().try_into().ok()?;
    AttributeVerifier::new().require(&key, &value).ok()
}

fn node_info(state: &NodeState<ipc::Service>, own: u128) -> NodeInfo {
    let (id, details, liveness) = match state {
        NodeState::Alive(v) => (v.id().value(), v.details().as_ref(), NodeLiveness::Alive),
        NodeState::Dead(v) => (v.id().value(), v.details().as_ref(), NodeLiveness::Dead),
        NodeState::Inaccessible(id) => (id.value(), None, NodeLiveness::Inaccessible),
        NodeState::Undefined(id) => (id.value(), None, NodeLiveness::Undefined),
    };
    NodeInfo {
        id,
        name: details
            .map(|d| d.name().as_str().to_owned())
            .unwrap_or_default(),
        pid: details.map(|d| d.process_id().value()).unwrap_or(0),
        executable: details
            .map(|d| d.executable().to_string())
            .unwrap_or_default(),
        liveness,
        is_self: id == own,
    }
}
