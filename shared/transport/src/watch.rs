//! Watchdog helpers: who else is alive (iceoryx2's node registry, which tells a SIGKILLed
//! process apart from a live one at once), a single-instance check, and a fixed-rate
//! [`Heartbeat`] publisher.
//!
//! Node listing reads the instance's node directory and allocates: these helpers are meant for
//! idle and fault paths at ≤ 200 Hz (a subscriber wait that timed out, a watchdog loop), never
//! for every tick of a healthy loop.

use std::time::{Duration, Instant};

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, topics};
use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::{CallbackProgression, ipc};

use crate::{NodeListError, PubSubQos, PublishError, Publisher, PublisherError, Transport};

/// Failure of [`Transport::ensure_single_instance`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceError {
    /// Another live process already runs a node of this name on the same iceoryx2 instance.
    #[error(
        "another {name:?} process (pid {pid}) is already running with iceoryx2 prefix {prefix:?}: \
         stop it first, or give this one its own AEROBOT_IOX_PREFIX"
    )]
    AlreadyRunning {
        /// The node name.
        name: String,
        /// Process id of the other one (0 if unknown).
        pid: i32,
        /// The iceoryx2 prefix both use.
        prefix: String,
    },
    /// The node registry could not be read.
    #[error(transparent)]
    List(#[from] NodeListError),
}

impl Transport {
    /// For each of `names`, whether a live node of that name exists on this instance (this
    /// process's own node included). A node of a process killed with SIGKILL is reported not
    /// alive once the kernel has torn the process down (its monitor lock is gone).
    pub fn peers_alive<const N: usize>(
        &self,
        names: &[&str; N],
    ) -> Result<[bool; N], NodeListError> {
        Ok(self
            .peers_liveness(names)?
            .map(|l| matches!(l, Some((crate::NodeLiveness::Alive, _)))))
    }

    /// For each of `names`: `Some((Alive, node id))` if a live node of that name exists, else
    /// `Some((Dead, id))` if a dead one does (its process was killed and nobody has cleaned it
    /// up yet), else `None` (no such node: never started, exited cleanly, or already cleaned
    /// up).
    pub fn peers_liveness<const N: usize>(
        &self,
        names: &[&str; N],
    ) -> Result<[Option<(crate::NodeLiveness, u128)>; N], NodeListError> {
        use crate::NodeLiveness::{Alive, Dead};
        let mut out = [None; N];
        Node::<ipc::Service>::list(self.iceoryx_config(), |state| {
            let (details, liveness, id) = match &state {
                NodeState::Alive(view) => (view.details().as_ref(), Alive, view.id().value()),
                NodeState::Dead(view) => (view.details().as_ref(), Dead, view.id().value()),
                _ => (None, Dead, 0),
            };
            if let Some(details) = details {
                let name = details.name().as_str();
                for (slot, want) in out.iter_mut().zip(names.iter()) {
                    if name == *want && !matches!(slot, Some((Alive, _))) {
                        *slot = Some((liveness, id));
                    }
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|source| NodeListError { source })?;
        Ok(out)
    }

    /// Fails if another live node with this transport's node name exists on the instance: a
    /// second copy of a service started by mistake (two estimators would both answer every
    /// sensor sample). Call it right after [`Transport::open`].
    pub fn ensure_single_instance(&self) -> Result<(), InstanceError> {
        let own = self.node_name().to_owned();
        let other = self
            .nodes()?
            .into_iter()
            .find(|n| !n.is_self && n.name == own && n.liveness == crate::NodeLiveness::Alive);
        match other {
            None => Ok(()),
            Some(n) => Err(InstanceError::AlreadyRunning {
                name: own,
                pid: n.pid,
                prefix: self.iceoryx_config().global.prefix.to_string(),
            }),
        }
    }
}

/// What [`PeerWatch::check`] knows about one peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerStatus {
    /// Never seen alive yet (still starting, or not part of this run).
    NotSeen,
    /// Alive at the last check, the same process as before.
    Alive,
    /// Seen alive before; now its node is dead: the process was killed (SIGKILL) or crashed
    /// without unwinding.
    Dead,
    /// Seen alive before; now its node is gone: the process exited and removed it (or a
    /// dead node was already cleaned up by someone).
    Left,
    /// A node of that name is alive, but not the one seen before: the process died and was
    /// restarted between two checks (reported once; `Alive` again at the next check).
    Replaced,
}

impl PeerStatus {
    /// `Dead`, `Left` or `Replaced`: the process seen before is no longer there.
    pub fn is_gone(self) -> bool {
        matches!(
            self,
            PeerStatus::Dead | PeerStatus::Left | PeerStatus::Replaced
        )
    }
}

/// Follows the liveness of `N` named peers (e.g. `["estimator", "controller"]`), checking the
/// node registry at most once per `period`. Peers are told apart by iceoryx2 node id, so a
/// peer killed and restarted between two checks is still noticed ([`PeerStatus::Replaced`]).
#[derive(Debug, Clone)]
pub struct PeerWatch<const N: usize> {
    names: [&'static str; N],
    status: [PeerStatus; N],
    ids: [Option<u128>; N],
    period: Duration,
    last: Option<Instant>,
}

impl<const N: usize> PeerWatch<N> {
    /// Watches `names`; [`Self::check`] lists nodes at most once per `period`.
    pub fn new(names: [&'static str; N], period: Duration) -> Self {
        PeerWatch {
            names,
            status: [PeerStatus::NotSeen; N],
            ids: [None; N],
            period,
            last: None,
        }
    }

    /// The watched names.
    pub fn names(&self) -> &[&'static str; N] {
        &self.names
    }

    /// The status of every peer as of the last check.
    pub fn status(&self) -> &[PeerStatus; N] {
        &self.status
    }

    /// Re-reads the registry if `period` has passed since the last check (or `force`), and
    /// returns the index of the first peer that is gone ([`PeerStatus::is_gone`]), if any. A
    /// peer that comes back (restarted) is `Alive` again.
    pub fn check(
        &mut self,
        transport: &Transport,
        now: Instant,
        force: bool,
    ) -> Result<Option<usize>, NodeListError> {
        let due = force
            || self
                .last
                .is_none_or(|t| now.saturating_duration_since(t) >= self.period);
        if due {
            self.last = Some(now);
            use crate::NodeLiveness::{Alive, Dead};
            let liveness = transport.peers_liveness(&self.names)?;
            for ((s, known), l) in self
                .status
                .iter_mut()
                .zip(self.ids.iter_mut())
                .zip(liveness)
            {
                *s = match (*s, l) {
                    (PeerStatus::NotSeen, Some((Alive, id))) => {
                        *known = Some(id);
                        PeerStatus::Alive
                    }
                    (PeerStatus::NotSeen, _) => PeerStatus::NotSeen,
                    (previous, Some((Alive, id))) => {
                        let same = *known == Some(id);
                        *known = Some(id);
                        match previous {
                            // Reported as gone already: this is the replacement, alive.
                            PeerStatus::Dead | PeerStatus::Left | PeerStatus::Replaced => {
                                PeerStatus::Alive
                            }
                            _ if same => PeerStatus::Alive,
                            _ => PeerStatus::Replaced,
                        }
                    }
                    (_, Some((Dead, _))) => PeerStatus::Dead,
                    // Dead stays dead once seen, even after someone cleaned the node up.
                    (PeerStatus::Dead, _) => PeerStatus::Dead,
                    (_, _) => PeerStatus::Left,
                };
            }
        }
        Ok(self.status.iter().position(|s| s.is_gone()))
    }

    /// Forgets that peer `index` was ever seen (after reporting its loss, to wait for a new
    /// one without reporting it again).
    pub fn forget(&mut self, index: usize) {
        if let Some(s) = self.status.get_mut(index) {
            *s = PeerStatus::NotSeen;
        }
        if let Some(id) = self.ids.get_mut(index) {
            *id = None;
        }
    }
}

/// iceoryx2 0.10 creates the instance's persistent node counter
/// (`/dev/shm/<prefix>…_node.<version>.global_mgmt`) readable and writable by everybody
/// (0666), unlike every other resource (0600/0400 files, 0755 directories). The Aerobot
/// processes all run as one user, so [`Transport::open`] narrows it to the owner (0600). A
/// failure (e.g. the segment belongs to another user) is logged, not fatal.
pub(crate) fn restrict_instance_segment(config: &iceoryx2::config::Config) {
    use std::os::unix::fs::PermissionsExt;
    let prefix = config.global.prefix.to_string();
    let Ok(entries) = std::fs::read_dir("/dev/shm") else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(&prefix) && name.ends_with("global_mgmt")) {
            continue;
        }
        let path = e.path();
        match std::fs::metadata(&path) {
            Ok(m) if m.permissions().mode() & 0o077 != 0 => {
                if let Err(err) =
                    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600))
                {
                    tracing::warn!(file = %path.display(), "cannot make the node counter owner-only: {err}");
                }
            }
            _ => {}
        }
    }
}

/// Default heartbeat period of the stack's processes (10 Hz).
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(100);

/// Publishes this process's [`Heartbeat`] on [`topics::HEARTBEAT`] every `period` of wall
/// time. [`Self::tick`] is cheap when no beat is due (one clock read) and allocation-free.
#[derive(Debug)]
pub struct HeartbeatPublisher {
    publisher: Publisher<Heartbeat>,
    process: ProcessId,
    period: Duration,
    seq: u64,
    next: Instant,
}

impl HeartbeatPublisher {
    /// A heartbeat publisher for `process` (topic opened with `qos`); the first beat is due at
    /// once.
    pub fn new(
        transport: &Transport,
        process: ProcessId,
        period: Duration,
        qos: &PubSubQos,
    ) -> Result<Self, PublisherError> {
        Ok(HeartbeatPublisher {
            publisher: transport.publisher(topics::HEARTBEAT, qos)?,
            process,
            period,
            seq: 0,
            next: Instant::now(),
        })
    }

    /// Publishes a beat (seq 1, 2, …; `sim_time_ns` = the newest simulated time the process
    /// has handled) if one is due at `now`. Returns whether it published.
    pub fn tick(
        &mut self,
        now: Instant,
        sim_time_ns: u64,
        state: ProcessState,
    ) -> Result<bool, PublishError> {
        if now < self.next {
            return Ok(false);
        }
        self.next += self.period;
        if self.next < now {
            self.next = now + self.period;
        }
        self.beat(sim_time_ns, state)?;
        Ok(true)
    }

    /// Publishes a beat now (e.g. [`ProcessState::Stopping`] on the way out).
    pub fn beat(&mut self, sim_time_ns: u64, state: ProcessState) -> Result<(), PublishError> {
        self.seq += 1;
        let (seq, process) = (self.seq, self.process);
        self.publisher.publish_with(|hb| {
            hb.header.seq = seq;
            hb.header.sim_time_ns = sim_time_ns;
            hb.process = process.into();
            hb.state = state.into();
        })
    }

    /// Beats published.
    pub fn seq(&self) -> u64 {
        self.seq
    }
}
