//! Configuration of a [`crate::Transport`] and of its services.

use std::path::PathBuf;
use std::time::Duration;

/// Environment variable overriding the iceoryx2 file prefix (the `prefix` key of
/// `launch/iceoryx2.toml`). Processes with different prefixes never see each other's nodes or
/// services, so a launcher sets it per run and tests set a unique one per test. Must be a valid
/// file-name fragment (e.g. `aerobot_run42_`). [`TransportConfig::prefix`] wins over it.
pub const ENV_PREFIX: &str = "AEROBOT_IOX_PREFIX";
/// Environment variable overriding the iceoryx2 root directory (`root-path`). Absolute path.
/// [`TransportConfig::root_path`] wins over it.
pub const ENV_ROOT: &str = "AEROBOT_IOX_ROOT";
/// Environment variable naming the iceoryx2 config file to load when
/// [`TransportConfig::config_file`] is `None`. Unset: the copy of `launch/iceoryx2.toml`
/// compiled into this crate ([`EMBEDDED_CONFIG`]) is used.
pub const ENV_CONFIG: &str = "AEROBOT_IOX_CONFIG";

/// Contents of `launch/iceoryx2.toml` at build time; the configuration used when neither
/// [`TransportConfig::config_file`] nor [`ENV_CONFIG`] names a file.
pub const EMBEDDED_CONFIG: &str = include_str!("../../../launch/iceoryx2.toml");

/// How a [`crate::Subscriber`] waits for the next sample.
///
/// All strategies return [`crate::WaitError::Interrupted`] within
/// [`STOP_POLL_PERIOD`] of SIGINT/SIGTERM, whichever thread the signal hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitStrategy {
    /// Sleep in the kernel on the topic's event listener (unix datagram socket) until the
    /// publisher's notification arrives. Lowest CPU use; wake-up latency = scheduler latency.
    #[default]
    Block,
    /// Poll the subscriber queue for `spin`, then [`WaitStrategy::Block`] for the rest of the
    /// timeout. Cuts wake-up latency when the sample is expected within `spin`.
    SpinThenBlock {
        /// How long to poll before blocking.
        spin: Duration,
    },
    /// Poll the subscriber queue until a sample arrives or the timeout passes. Lowest latency,
    /// burns a core.
    BusyPoll,
    /// For periodic samples: block on the listener until `lead` before the next sample is due
    /// (the last sample's publication time, [`aerobot_msgs::Header::wall_ns`], plus `period`),
    /// then poll the queue until `poll` after it is due, then block for the rest of the
    /// timeout. A sample that comes early still wakes the wait at once (the first phase is a
    /// blocking wait); one that comes on time is picked up by the poll, so its publisher's
    /// notification finds nobody asleep and the receiver pays no wake-up. Before the first
    /// sample it is [`WaitStrategy::Block`].
    PreWake {
        /// Expected period of the samples.
        period: Duration,
        /// How long before the due time polling starts (covers the timer's lateness).
        lead: Duration,
        /// How long after the due time polling goes on before blocking.
        poll: Duration,
    },
    /// For periodic samples on a subscriber that no publisher wakes
    /// ([`crate::Transport::input_subscriber`] under this strategy): sleep on the clock
    /// (`clock_nanosleep`) until `lead` before the next sample is due (the last sample's
    /// publication time plus `period`), poll the queue until `poll` after it is due, then look
    /// again every [`TIMED_RETRY`] (every [`crate::subscriber::POLLED_SLEEP`] after
    /// [`TIMED_IDLE_AFTER`] without a sample). Neither side makes a system call for the sample:
    /// no notification, no socket to drain, only the sleep. Meant for a loop whose producers
    /// preempt their consumers (one CPU, SCHED_FIFO priorities falling along the chain): the
    /// consumer's timer then fires while its producer still computes, and it runs as soon as
    /// the producer has published and slept. On a subscriber with a listener it is
    /// [`WaitStrategy::PreWake`] with the same timing.
    Timed {
        /// Expected period of the samples.
        period: Duration,
        /// How long before the due time the sleep ends.
        lead: Duration,
        /// How long after the due time polling goes on before the retries.
        poll: Duration,
    },
}

/// How often a [`WaitStrategy::Timed`] wait looks at its queue once a sample is overdue (and
/// before the first one).
pub const TIMED_RETRY: Duration = Duration::from_micros(100);

/// Silence after which a [`WaitStrategy::Timed`] wait looks only every
/// [`crate::subscriber::POLLED_SLEEP`] (a stopped producer).
pub const TIMED_IDLE_AFTER: Duration = Duration::from_secs(1);

impl WaitStrategy {
    /// Short name, as in benchmark reports (`block`, `spin`, `busy`, `prewake`, `timed`).
    pub fn name(self) -> &'static str {
        match self {
            WaitStrategy::Block => "block",
            WaitStrategy::SpinThenBlock { .. } => "spin",
            WaitStrategy::BusyPoll => "busy",
            WaitStrategy::PreWake { .. } => "prewake",
            WaitStrategy::Timed { .. } => "timed",
        }
    }

    /// `true` for [`WaitStrategy::Timed`]: the subscribers waited on with it need no listener.
    pub fn is_timed(self) -> bool {
        matches!(self, WaitStrategy::Timed { .. })
    }
}

/// Longest time a blocking wait sleeps before re-checking for SIGINT/SIGTERM. A signal
/// interrupts the wait at once when it is delivered to the waiting thread; in a multi-threaded
/// process it may hit another thread, and then this bounds the reaction time.
pub const STOP_POLL_PERIOD: Duration = Duration::from_millis(50);

/// Options of [`crate::Transport::open`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TransportConfig {
    /// iceoryx2 config file (normally `launch/iceoryx2.toml`). `None`: the file named by
    /// [`ENV_CONFIG`], else the built-in copy [`EMBEDDED_CONFIG`].
    pub config_file: Option<PathBuf>,
    /// Override of the config's `root-path` (absolute directory). `None`: [`ENV_ROOT`], else
    /// the file's value.
    pub root_path: Option<PathBuf>,
    /// Override of the config's `prefix`. `None`: [`ENV_PREFIX`], else the file's value.
    pub prefix: Option<String>,
    /// iceoryx2 node name of this process, e.g. `"physics"` (shown by node listings).
    pub node_name: String,
    /// Default wait strategy, see [`crate::Transport::wait_strategy`].
    pub wait: WaitStrategy,
}

impl TransportConfig {
    /// Defaults for a process called `node_name`: built-in config (or [`ENV_CONFIG`]), no
    /// overrides besides the environment, [`WaitStrategy::Block`].
    pub fn new(node_name: impl Into<String>) -> Self {
        Self {
            config_file: None,
            root_path: None,
            prefix: None,
            node_name: node_name.into(),
            wait: WaitStrategy::Block,
        }
    }

    /// Sets [`Self::config_file`].
    pub fn with_config_file(mut self, path: impl Into<PathBuf>) -> Self {
        self.config_file = Some(path.into());
        self
    }

    /// Sets [`Self::root_path`].
    pub fn with_root_path(mut self, path: impl Into<PathBuf>) -> Self {
        self.root_path = Some(path.into());
        self
    }

    /// Sets [`Self::prefix`].
    pub fn with_prefix(mut self, prefix: impl Into<String>) -> Self {
        self.prefix = Some(prefix.into());
        self
    }

    /// Sets [`Self::wait`].
    pub fn with_wait(mut self, wait: WaitStrategy) -> Self {
        self.wait = wait;
        self
    }
}

/// Quality of service of one topic: the publish-subscribe service and its paired event
/// service are created with these limits.
///
/// iceoryx2 treats them as requirements when a process opens an existing service: every
/// process must use compatible values for a topic (same `enable_safe_overflow`, limits not
/// larger than the creator's). Use [`PubSubQos::default`] everywhere unless a topic needs
/// otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PubSubQos {
    /// Maximum number of publishers on the topic (≥ 1).
    pub max_publishers: usize,
    /// Maximum number of subscribers on the topic (≥ 1).
    pub max_subscribers: usize,
    /// Samples each subscriber queues before the oldest is overwritten (safe overflow) or the
    /// publisher's back-pressure strategy applies (≥ 1).
    pub subscriber_max_buffer_size: usize,
    /// Samples a late-joining subscriber receives from the publisher's history
    /// (≤ `subscriber_max_buffer_size`).
    pub history_size: usize,
    /// `true`: a full subscriber queue drops its oldest sample; the publisher never blocks.
    pub enable_safe_overflow: bool,
    /// Maximum number of nodes (processes) that may open the topic (≥ 1).
    pub max_nodes: usize,
}

impl PubSubQos {
    /// The QoS every process of the Aerobot stack opens its topics with: the default with a
    /// 64-sample subscriber queue. iceoryx2 refuses a process asking for a deeper queue than
    /// the topic's creator, so all processes share this one value (the recorder, started
    /// first, creates the topics with deeper queues for itself).
    pub fn stack() -> Self {
        Self {
            subscriber_max_buffer_size: 64,
            ..Self::default()
        }
    }
}

impl Default for PubSubQos {
    /// 8 publishers (every process can publish a heartbeat), 8 subscribers, a 4-sample queue,
    /// no history, safe overflow, 16 nodes — the defaults of `launch/iceoryx2.toml`.
    fn default() -> Self {
        Self {
            max_publishers: 8,
            max_subscribers: 8,
            subscriber_max_buffer_size: 4,
            history_size: 0,
            enable_safe_overflow: true,
            max_nodes: 16,
        }
    }
}

impl PubSubQos {
    /// Checks the ranges documented on the fields; returns `(field, value, expected)` of the
    /// first violation.
    pub(crate) fn check(&self) -> Result<(), (&'static str, usize, &'static str)> {
        let at_least_one = [
            ("max_publishers", self.max_publishers),
            ("max_subscribers", self.max_subscribers),
            (
                "subscriber_max_buffer_size",
                self.subscriber_max_buffer_size,
            ),
            ("max_nodes", self.max_nodes),
        ];
        for (field, value) in at_least_one {
            if value == 0 {
                return Err((field, value, ">= 1"));
            }
        }
        if self.history_size > self.subscriber_max_buffer_size {
            return Err((
                "history_size",
                self.history_size,
                "<= subscriber_max_buffer_size",
            ));
        }
        Ok(())
    }
}
