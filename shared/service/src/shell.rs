//! [`Shell`]: what every 1 kHz service does around its node.

use crate::{NextError, OnPhysicsLoss, ReadyFileError, ServiceArgs, ShellOpenError};
use aerobot_msgs::{ProcessId, ProcessState, WireMessage};
use aerobot_transport::{
    HEARTBEAT_PERIOD, HeartbeatPublisher, NodeListError, PeerStatus, PeerWatch, PubSubQos,
    Publisher, PublisherError, Stop, Subscriber, SubscriberError, Transport, TransportConfig,
    WaitError, WaitStrategy,
};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// iceoryx2 node name of the physics process.
pub const PHYSICS_NODE: &str = "physics";

/// Default of [`ShellConfig::check`]: without a sample for this long a service is idle and
/// checks its peers (and again every period), so a killed physics is noticed within about
/// this time.
pub const PEER_CHECK: Duration = Duration::from_millis(10);

/// What the loss of a peer means to the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The physics process: its loss follows the [`OnPhysicsLoss`] policy. A physics that
    /// ends its run removes its node: that is logged and nothing else.
    Physics(OnPhysicsLoss),
    /// The producer of the samples the service waits for (the controller's estimator): its
    /// loss is logged once while idle; when samples return the shell looks at every peer
    /// again.
    Upstream,
    /// Only followed: the service reads [`Shell::peer_status`] itself (the controller's
    /// planner, while a plan is awaited).
    Watched,
}

/// A peer process the shell watches (by iceoryx2 node name) and what its loss means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    /// Its iceoryx2 node name.
    pub name: &'static str,
    /// What its loss means.
    pub role: Role,
}

impl Peer {
    /// The physics process ([`PHYSICS_NODE`]) with this loss policy.
    pub const fn physics(policy: OnPhysicsLoss) -> Peer {
        Peer {
            name: PHYSICS_NODE,
            role: Role::Physics(policy),
        }
    }

    /// The producer of the awaited samples.
    pub const fn upstream(name: &'static str) -> Peer {
        Peer {
            name,
            role: Role::Upstream,
        }
    }

    /// A peer that is only followed.
    pub const fn watched(name: &'static str) -> Peer {
        Peer {
            name,
            role: Role::Watched,
        }
    }
}

/// Options of [`Shell::open`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShellConfig {
    /// Transport: node name, wait strategy, iceoryx2 overrides.
    pub transport: TransportConfig,
    /// Publish a heartbeat as this process (`None`: none).
    pub heartbeat: Option<ProcessId>,
    /// File written by [`Shell::ready`].
    pub ready_file: Option<PathBuf>,
    /// Idle time of [`Shell::next`] and the period of the peer checks.
    pub check: Duration,
}

impl ShellConfig {
    /// The shell of node `node_name` with the common arguments (wait strategy, ready file),
    /// no heartbeat, peers checked every [`PEER_CHECK`].
    pub fn new(node_name: &'static str, args: &ServiceArgs) -> ShellConfig {
        ShellConfig {
            transport: TransportConfig::new(node_name).with_wait(args.wait_strategy()),
            heartbeat: None,
            ready_file: args.ready_file.clone(),
            check: PEER_CHECK,
        }
    }

    /// Publishes a heartbeat every [`HEARTBEAT_PERIOD`] as `process`.
    pub fn with_heartbeat(mut self, process: ProcessId) -> ShellConfig {
        self.heartbeat = Some(process);
        self
    }
}

/// What [`Shell::next_or_idle`] (and [`Shell::wait_for`]) hand the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next<T> {
    /// The next sample.
    Sample(T),
    /// No sample within the wait (the shell has checked the peers).
    Idle,
    /// SIGINT/SIGTERM: leave the loop, exit 0.
    Stop,
}

/// The newest sample the service received.
#[derive(Debug, Clone, Copy)]
struct Last {
    seq: u64,
    sim_time_ns: u64,
    at: Instant,
}

/// The shell of a service process: its transport, the single-instance check, the ready file,
/// the heartbeat (`Running`, `Degraded` while idle, `Stopping` on the way out — also when the
/// shell is dropped on an error), the peer watchdog and the physics-loss policy. The service
/// keeps its own ports and its pure node:
///
/// ```no_run
/// # use aerobot_msgs::{ProcessId, SensorSample, StateEstimate, topics};
/// # use aerobot_service::{OnPhysicsLoss, Peer, ServiceArgs, Shell, ShellConfig};
/// # fn update(s: &SensorSample) -> StateEstimate { StateEstimate::default() }
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let config = ShellConfig::new("estimator", &ServiceArgs::default())
///     .with_heartbeat(ProcessId::Estimator);
/// let mut shell = Shell::open(config, [Peer::physics(OnPhysicsLoss::Exit)])?;
/// let mut sensor = shell.subscriber::<SensorSample>(topics::SENSOR)?;
/// let mut estimate = shell.publisher::<StateEstimate>(topics::ESTIMATE)?;
/// shell.ready()?;
/// while let Some(s) = shell.next(&mut sensor)? {
///     estimate.publish(&update(&s))?;
/// }
/// # Ok(())
/// # }
/// ```
///
/// On a healthy tick [`Shell::next`] adds two clock reads to the wait (the heartbeat's and
/// the sample's arrival) and allocates nothing itself (a heartbeat publish, every 100 ms,
/// costs iceoryx2's one `Rc` per loan like any publish); the node registry is read only while
/// idle, on the first sample, and when samples return after an upstream loss.
#[derive(Debug)]
pub struct Shell<const N: usize> {
    transport: Transport,
    wait: WaitStrategy,
    heartbeat: Option<HeartbeatPublisher>,
    peers: PeerWatch<N>,
    roles: [Role; N],
    ready_file: Option<PathBuf>,
    check: Duration,
    state: ProcessState,
    last: Option<Last>,
    upstream_lost: bool,
}

impl<const N: usize> Shell<N> {
    /// Opens the transport, refuses to run next to another live process of the same name,
    /// and creates the heartbeat publisher and the watch of `peers`.
    pub fn open(config: ShellConfig, peers: [Peer; N]) -> Result<Shell<N>, ShellOpenError> {
        let transport = Transport::open(&config.transport)?;
        transport.ensure_single_instance()?;
        let heartbeat = match config.heartbeat {
            Some(process) => Some(HeartbeatPublisher::new(
                &transport,
                process,
                HEARTBEAT_PERIOD,
                &qos(),
            )?),
            None => None,
        };
        Ok(Shell {
            wait: transport.wait_strategy(),
            transport,
            heartbeat,
            peers: PeerWatch::new(peers.map(|p| p.name), config.check),
            roles: peers.map(|p| p.role),
            ready_file: config.ready_file,
            check: config.check,
            state: ProcessState::Running,
            last: None,
            upstream_lost: false,
        })
    }

    /// A publisher of `T` on `topic` with the stack's QoS.
    pub fn publisher<T: WireMessage>(
        &self,
        topic: &'static str,
    ) -> Result<Publisher<T>, PublisherError> {
        self.transport.publisher(topic, &qos())
    }

    /// A subscriber of `T` on `topic` with the stack's QoS.
    pub fn subscriber<T: WireMessage>(
        &self,
        topic: &'static str,
    ) -> Result<Subscriber<T>, SubscriberError> {
        self.transport.subscriber(topic, &qos())
    }

    /// The subscriber the service's loop waits on with its `--wait` strategy: without a
    /// listener under [`WaitStrategy::Timed`] (nobody notifies it), else as
    /// [`Self::subscriber`] ([`Transport::input_subscriber`]).
    pub fn input_subscriber<T: WireMessage>(
        &self,
        topic: &'static str,
    ) -> Result<Subscriber<T>, SubscriberError> {
        self.transport.input_subscriber(topic, &qos())
    }

    /// Writes the ready file, if one was asked for: call it once the service's ports are open.
    pub fn ready(&self) -> Result<(), ReadyFileError> {
        match &self.ready_file {
            None => Ok(()),
            Some(path) => std::fs::write(path, b"ready\n").map_err(|source| ReadyFileError {
                path: path.clone(),
                source,
            }),
        }
    }

    /// The next sample on `sub`; `None` on SIGINT/SIGTERM. Idle waits are handled here (see
    /// [`Self::next_or_idle`]).
    pub fn next<T: WireMessage>(
        &mut self,
        sub: &mut Subscriber<T>,
    ) -> Result<Option<T>, NextError> {
        loop {
            match self.next_or_idle(sub)? {
                Next::Sample(s) => return Ok(Some(s)),
                Next::Idle => {}
                Next::Stop => return Ok(None),
            }
        }
    }

    /// Beats the heartbeat if one is due, then waits up to [`ShellConfig::check`] for the next
    /// sample on `sub` (FIFO). Without one the process is `Degraded` and the peers are
    /// checked: a gone physics follows the policy (with [`OnPhysicsLoss::Exit`]: logged, a
    /// `Stopping` heartbeat, then [`NextError::PhysicsLost`]), a gone upstream is logged once.
    pub fn next_or_idle<T: WireMessage>(
        &mut self,
        sub: &mut Subscriber<T>,
    ) -> Result<Next<T>, NextError> {
        self.beat();
        match self.wait_for(sub, self.check)? {
            Next::Sample(s) => {
                if self.last.is_none() || self.upstream_lost {
                    // See the peers alive (again), so that a later loss is recognised.
                    self.peers.check(&self.transport, Instant::now(), true)?;
                    self.upstream_lost = false;
                }
                let h = s.header();
                self.last = Some(Last {
                    seq: h.seq,
                    sim_time_ns: h.sim_time_ns,
                    at: Instant::now(),
                });
                self.state = ProcessState::Running;
                Ok(Next::Sample(s))
            }
            Next::Idle => {
                self.state = ProcessState::Degraded;
                self.on_idle(sub.topic())?;
                Ok(Next::Idle)
            }
            Next::Stop => Ok(Next::Stop),
        }
    }

    /// Waits up to `timeout` for the next sample on `sub` with the service's wait strategy:
    /// no heartbeat, no peer check (for loops that pace themselves, like the physics').
    pub fn wait_for<T: WireMessage>(
        &self,
        sub: &mut Subscriber<T>,
        timeout: Duration,
    ) -> Result<Next<T>, WaitError> {
        wait(sub, timeout, self.wait)
    }

    /// [`Self::wait_for`] with an explicit strategy.
    pub fn wait_with<T: WireMessage>(
        &self,
        sub: &mut Subscriber<T>,
        timeout: Duration,
        strategy: WaitStrategy,
    ) -> Result<Next<T>, WaitError> {
        wait(sub, timeout, strategy)
    }

    /// Publishes a heartbeat if one is due (a failure is a warning).
    pub fn beat(&mut self) {
        if let Some(hb) = &mut self.heartbeat {
            let sim_time_ns = self.last.map_or(0, |l| l.sim_time_ns);
            if let Err(e) = hb.tick(Instant::now(), sim_time_ns, self.state) {
                tracing::warn!("heartbeat not published: {e}");
            }
        }
    }

    /// Re-reads the node registry if the check period has passed (or `force`); the index of
    /// the first peer that is gone, if any.
    pub fn check_peers(&mut self, force: bool) -> Result<Option<usize>, NodeListError> {
        self.peers.check(&self.transport, Instant::now(), force)
    }

    /// Status of peer `index` as of the last check.
    pub fn peer_status(&self, index: usize) -> PeerStatus {
        self.peers
            .status()
            .get(index)
            .copied()
            .unwrap_or(PeerStatus::NotSeen)
    }

    /// Sleeps for `d`; `Err(Stop)` once SIGINT/SIGTERM was received.
    pub fn sleep(&self, d: Duration) -> Result<(), Stop> {
        self.transport.wait(d)
    }

    /// `true` once SIGINT/SIGTERM was received.
    pub fn stop_requested(&self) -> bool {
        self.transport.stop_requested()
    }

    /// The transport.
    pub fn transport(&self) -> &Transport {
        &self.transport
    }

    /// The service's wait strategy (`--wait`).
    pub fn wait_strategy(&self) -> WaitStrategy {
        self.wait
    }

    fn on_idle(&mut self, topic: &'static str) -> Result<(), NextError> {
        if self
            .peers
            .check(&self.transport, Instant::now(), false)?
            .is_none()
        {
            return Ok(());
        }
        for i in 0..N {
            let status = self.peers.status()[i];
            if !status.is_gone() {
                continue;
            }
            let name = self.peers.names()[i];
            match self.roles[i] {
                Role::Physics(policy) => return self.physics_gone(i, status, policy, topic),
                Role::Upstream if !self.upstream_lost => {
                    self.upstream_lost = true;
                    tracing::error!(
                        "the {name} is gone (its iceoryx2 node is dead or removed): holding on \
                         until its samples return"
                    );
                }
                Role::Upstream | Role::Watched => {}
            }
        }
        Ok(())
    }

    fn physics_gone(
        &mut self,
        index: usize,
        status: PeerStatus,
        policy: OnPhysicsLoss,
        topic: &'static str,
    ) -> Result<(), NextError> {
        let (last_seq, sim_time_ns, silent_ms) = self.last.map_or((0, 0, 0.0), |l| {
            (l.seq, l.sim_time_ns, l.at.elapsed().as_secs_f64() * 1e3)
        });
        let last_sim_s = sim_time_ns as f64 * 1e-9;
        if status == PeerStatus::Left {
            // A physics that ends its run removes its node: nothing is wrong.
            tracing::info!(
                "the physics process has stopped (node removed) after sample {last_seq} on \
                 {topic} at {last_sim_s:.3} s; waiting to be stopped"
            );
            self.peers.forget(index);
            return Ok(());
        }
        let lost = NextError::PhysicsLost {
            node: self.peers.names()[index],
            topic,
            last_seq,
            last_sim_s,
            silent_ms,
        };
        match policy {
            OnPhysicsLoss::Exit => {
                // Report at once (log and a `Stopping` heartbeat the launcher sees), then leave.
                tracing::error!("{lost}; exiting");
                self.beat_now(ProcessState::Stopping);
                Err(lost)
            }
            OnPhysicsLoss::Wait => {
                tracing::error!("{lost}; waiting for a new physics process");
                self.peers.forget(index);
                Ok(())
            }
        }
    }

    fn beat_now(&mut self, state: ProcessState) {
        if let Some(hb) = &mut self.heartbeat {
            let sim_time_ns = self.last.map_or(0, |l| l.sim_time_ns);
            if let Err(e) = hb.beat(sim_time_ns, state) {
                tracing::warn!("heartbeat not published: {e}");
            }
        }
    }
}

impl<const N: usize> Drop for Shell<N> {
    /// The `Stopping` heartbeat on the way out, whatever ended the loop.
    fn drop(&mut self) {
        self.beat_now(ProcessState::Stopping);
    }
}

/// The QoS of every topic of the stack (all processes must agree on it).
pub fn qos() -> PubSubQos {
    PubSubQos::stack()
}

fn wait<T: WireMessage>(
    sub: &mut Subscriber<T>,
    timeout: Duration,
    strategy: WaitStrategy,
) -> Result<Next<T>, WaitError> {
    match sub.wait_for(timeout, strategy) {
        Ok(Some(s)) => Ok(Next::Sample(s)),
        Ok(None) => Ok(Next::Idle),
        Err(WaitError::Interrupted) => Ok(Next::Stop),
        Err(e) => Err(e),
    }
}
