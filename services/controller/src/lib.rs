//! The controller process. [`ControllerNode`] is the pure part: motion commands in, plan
//! requests out, plans in, one actuator command and one status per state estimate. [`run`] is
//! the iceoryx2 adapter.
//!
//! Determinism: a motion command carries the simulated time it starts at. When an estimate
//! reaches that time, the node asks the planner for a plan from that very estimate; in
//! `lockstep` the answer to that tick waits for the plan (the physics is blocked meanwhile, so
//! sim time does not advance and the run is reproducible); in `realtime` the robot keeps
//! holding and the motion starts when the plan arrives.
//!
//! Faults: the node *resynchronises* when the estimates it gets are not the continuation of
//! the previous ones — the estimate seq went back (a restarted estimator) or the simulated
//! time jumped by more than `--resync-gap-ms` (the physics stepped on without this
//! controller's commands, i.e. in safe mode): it drops the running motion and holds the pose
//! it is in now with a fresh supervisor (a restarted controller starts the same way). A plan
//! awaited in lockstep is abandoned if the planner process dies meanwhile. Like the
//! estimator, the process publishes a heartbeat every 100 ms of wall time and notices a dead
//! physics process within ~[`PEER_CHECK`] of silence (`--on-physics-loss exit|wait`).

use aerobot_control::supervisor::{Mode, Supervisor, SupervisorOutput, SupervisorSettings};
use aerobot_control::tsid::controller::SolvePath;
use aerobot_model::{ContactModel, Model};
use aerobot_msgs::{
    ActuatorCommand, ControlMode, ControllerStatus, MotionCommand, MotionMethod, Plan, PlanKind,
    PlanRequest, PlanStatus, StateEstimate, controller_flags, topics,
};
use aerobot_msgs::{ProcessId, ProcessState};
use aerobot_runtime::{
    DEFAULT_URDF, LoadModelError, RtConfig, apply_rt, load_aerobot, monotonic_ns,
};
use aerobot_transport::{
    HEARTBEAT_PERIOD, HeartbeatPublisher, InstanceError, NodeListError, OpenError, PeerStatus,
    PeerWatch, PubSubQos, PublishError, PublisherError, ReceiveError, SubscriberError, Transport,
    TransportConfig, WaitError, WaitStrategy,
};
use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// iceoryx2 node name of this process.
pub const NODE_NAME: &str = "controller";
/// Node names this process watches: the physics (its loss ends the process or is waited
/// out), the estimator (its loss is reported) and the planner (an awaited plan is abandoned).
pub const PEERS: [&str; 3] = ["physics", "estimator", "planner"];
/// Without an estimate for this long the peers' liveness is checked.
pub const PEER_CHECK: Duration = Duration::from_millis(10);

/// What to do when the physics process is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnPhysicsLoss {
    /// Report it and exit with code 1.
    Exit,
    /// Report it and wait for a new physics process.
    Wait,
}

/// How the loop is clocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Clock {
    /// Wait for each plan before answering the tick that asked for it (deterministic).
    Lockstep,
    /// Never block the loop; a plan starts when it arrives.
    Realtime,
}

/// Command line of `aerobot-controller`.
#[derive(Debug, Parser)]
#[command(
    name = "aerobot-controller",
    version,
    about = "Hold / TO (ID+PD) / TSID controller at the estimate rate"
)]
pub struct Args {
    /// Robot description.
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// Clock mode (must match the physics server's).
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    pub clock: Clock,
    /// Longest wait for a plan in lockstep (s).
    #[arg(long, default_value_t = 30.0)]
    pub plan_timeout_s: f64,
    /// File created once the process is ready.
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// How to wait for estimates: block, spin, busy.
    #[arg(long, default_value = "block")]
    pub wait: String,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority.
    #[arg(long)]
    pub fifo_priority: Option<i32>,
    /// Lock memory.
    #[arg(long)]
    pub lock_memory: bool,
    /// Resynchronise (hold the current pose, fresh state) when the simulated time between two
    /// estimates jumps by more than this (ms).
    #[arg(long, default_value_t = 5.0)]
    pub resync_gap_ms: f64,
    /// When the physics process dies: `exit` (code 1) or `wait` for a new one.
    #[arg(long, value_enum, default_value_t = OnPhysicsLoss::Exit)]
    pub on_physics_loss: OnPhysicsLoss,
}

/// Why the controller stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// Model loading.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// Controller construction.
    #[error("controller set-up: {0}")]
    Setup(#[from] aerobot_control::supervisor::SupervisorError),
    /// Unknown `--wait`.
    #[error("--wait {0}: expected block, spin or busy")]
    Wait(String),
    /// `--plan-timeout-s` not a positive finite number.
    #[error("--plan-timeout-s {0}: expected a finite time > 0 s")]
    PlanTimeout(f64),
    /// iceoryx2 set-up.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Publisher creation.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// Subscriber creation.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// Publishing.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Receiving.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// Waiting.
    #[error(transparent)]
    WaitFailed(#[from] WaitError),
    /// The planner did not answer in time (lockstep).
    #[error("no plan for request {id} within {timeout_s} s: is aerobot-planner running?")]
    NoPlan {
        /// Request id.
        id: u32,
        /// Timeout.
        timeout_s: f64,
    },
    /// The ready file could not be written.
    #[error("cannot write ready file {path}: {source}")]
    Ready {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `--resync-gap-ms` not a positive finite number.
    #[error("--resync-gap-ms {0}: expected a finite time > 0 ms")]
    ResyncGap(f64),
    /// A second controller on the same iceoryx2 instance.
    #[error(transparent)]
    Instance(#[from] InstanceError),
    /// The node registry could not be read.
    #[error(transparent)]
    NodeList(#[from] NodeListError),
    /// The physics process died (`--on-physics-loss exit`).
    #[error(
        "the physics process is gone (its iceoryx2 node 'physics' is dead: killed or crashed; last \
         estimate at {last_sim_s:.3} s simulated, {silent_ms:.0} ms ago)"
    )]
    PhysicsLost {
        /// Simulated time of the last estimate (s).
        last_sim_s: f64,
        /// Wall time since it arrived (ms).
        silent_ms: f64,
    },
}

/// Capacity of the queue of motion commands waiting for their start time.
pub const MOTION_QUEUE: usize = 32;

/// The pure controller node.
#[derive(Debug)]
pub struct ControllerNode {
    model: Model,
    contacts: ContactModel,
    settings: SupervisorSettings,
    supervisor: Option<Supervisor>,
    queue: Vec<MotionCommand>,
    awaiting: Option<(u32, MotionCommand)>,
    next_request: u32,
    status_seq: u64,
    command_seq: u64,
    request_seq: u64,
    /// `(header.seq, sim_time_ns)` of the previous estimate.
    last_estimate: Option<(u64, u64)>,
    resync_gap_ns: u64,
    /// Plans that came back with an error status.
    pub failed_plans: u64,
    /// Motion commands rejected (queue full or malformed).
    pub rejected_motions: u64,
    /// Resynchronisations (estimate seq went back or sim time jumped).
    pub resyncs: u64,
}

/// Default `--resync-gap-ms`: the physics' default safe-mode timeout.
pub const RESYNC_GAP_NS: u64 = 5_000_000;

impl ControllerNode {
    /// A node for the model; the supervisor is built on the first estimate (holding it).
    pub fn new(model: Model, contacts: ContactModel, settings: SupervisorSettings) -> Self {
        ControllerNode {
            model,
            contacts,
            settings,
            supervisor: None,
            queue: Vec::with_capacity(MOTION_QUEUE),
            awaiting: None,
            next_request: 1,
            status_seq: 1,
            command_seq: 1,
            request_seq: 1,
            last_estimate: None,
            resync_gap_ns: RESYNC_GAP_NS,
            failed_plans: 0,
            rejected_motions: 0,
            resyncs: 0,
        }
    }

    /// Sets the simulated-time jump between estimates that triggers a resynchronisation (ns).
    pub fn set_resync_gap_ns(&mut self, gap_ns: u64) {
        self.resync_gap_ns = gap_ns;
    }

    /// Gives up the awaited plan (its planner died); the robot keeps its current mode.
    pub fn abandon_plan(&mut self) -> Option<u32> {
        let (id, m) = self.awaiting.take()?;
        self.failed_plans += 1;
        tracing::warn!(
            "plan {id} for motion {} abandoned: the planner is gone",
            m.id
        );
        Some(id)
    }

    /// Checks that `e` continues the previous estimates; if not (estimate seq went back: a
    /// restarted estimator; sim time jumped past the resync gap: the physics stepped on
    /// without us), drops the motion and the supervisor, so that the next command holds the
    /// pose of `e` from a fresh state. Returns whether it resynchronised.
    pub fn resync_if_needed(&mut self, e: &StateEstimate) -> bool {
        let (seq, t) = (e.header.seq, e.header.sim_time_ns);
        let prev = self.last_estimate.replace((seq, t));
        let Some((prev_seq, prev_t)) = prev else {
            return false;
        };
        if (prev_seq, prev_t) == (seq, t) {
            // The same estimate again (checked before planning and again in `command`).
            return false;
        }
        let restarted = seq <= prev_seq;
        let jumped = t > prev_t.saturating_add(self.resync_gap_ns);
        if !(restarted || jumped) || self.supervisor.is_none() {
            return false;
        }
        tracing::warn!(
            "resynchronising at {:.3} s ({}): holding the current pose",
            t as f64 * 1e-9,
            if restarted {
                format!("estimate seq {seq} after {prev_seq}: the estimator restarted")
            } else {
                format!(
                    "{:.1} ms of simulated time without estimates",
                    (t - prev_t) as f64 * 1e-6
                )
            }
        );
        // Allocates (the supervisor's workspaces): a fault path, not a tick of a healthy loop.
        self.supervisor = Supervisor::new(&self.model, &self.contacts, &e.q, self.settings).ok();
        if self.awaiting.take().is_some() {
            self.failed_plans += 1;
        }
        self.resyncs += 1;
        true
    }

    /// Queues a motion command (executed when an estimate reaches its start time).
    pub fn queue_motion(&mut self, m: MotionCommand) {
        let valid = MotionMethod::try_from(m.method).is_ok()
            && aerobot_msgs::MotionTarget::try_from(m.target).is_ok();
        if !valid || self.queue.len() >= MOTION_QUEUE {
            self.rejected_motions += 1;
            tracing::warn!(
                "motion command {} rejected ({})",
                m.id,
                if valid {
                    "queue full"
                } else {
                    "unknown target or method"
                }
            );
            return;
        }
        self.queue.push(m);
    }

    /// The id of the plan request waiting for its answer, if any.
    pub fn awaiting_plan(&self) -> Option<u32> {
        self.awaiting.map(|(id, _)| id)
    }

    /// If a queued motion is due at this estimate (and no plan is awaited), the plan request
    /// to send.
    pub fn due_request(&mut self, e: &StateEstimate) -> Option<PlanRequest> {
        if self.awaiting.is_some() {
            return None;
        }
        let t = e.header.sim_time_ns;
        let idx = self.queue.iter().position(|m| m.at_sim_ns <= t)?;
        let m = self.queue.remove(idx);
        let id = self.next_request;
        self.next_request = self.next_request.wrapping_add(1);
        self.awaiting = Some((id, m));
        let mut r = PlanRequest {
            id,
            target: m.target,
            method: m.method,
            profile: m.profile,
            height: m.height,
            q0: e.q,
            v0: e.v,
            a0: e.a,
            ..PlanRequest::default()
        };
        r.header.seq = self.request_seq;
        r.header.sim_time_ns = t;
        r.header.source_seq = e.header.seq;
        self.request_seq += 1;
        tracing::info!(
            "motion {} due at {:.3} s: plan request {id}",
            m.id,
            t as f64 * 1e-9
        );
        Some(r)
    }

    /// Takes a plan: if it answers the awaited request and is valid, the motion starts at `t`.
    /// Returns whether a motion started.
    pub fn on_plan(&mut self, p: &Plan, t: f64) -> bool {
        let Some((id, _)) = self.awaiting else {
            return false;
        };
        if p.id != id {
            return false;
        }
        self.awaiting = None;
        if PlanStatus::try_from(p.status) != Ok(PlanStatus::Ok) {
            self.failed_plans += 1;
            tracing::warn!(
                "plan {id} failed ({:?}): {}; keeping the current mode",
                PlanStatus::try_from(p.status),
                p.message()
            );
            return false;
        }
        let Some(sup) = self.supervisor.as_mut() else {
            return false;
        };
        match PlanKind::try_from(p.kind) {
            Ok(PlanKind::Joint) => match aerobot_wire::decode_joint_plan(p) {
                Ok(plan) => {
                    sup.start_joint_plan(plan, t);
                    true
                }
                Err(e) => {
                    self.failed_plans += 1;
                    tracing::warn!("plan {id} unusable: {e}");
                    false
                }
            },
            Ok(PlanKind::Com) => match aerobot_wire::decode_com_profile(p) {
                Ok(profile) => {
                    let improved = p.method == u32::from(MotionMethod::TsidImproved);
                    sup.start_com_profile(profile, p.q0, p.qn, improved, t);
                    true
                }
                Err(e) => {
                    self.failed_plans += 1;
                    tracing::warn!("plan {id} unusable: {e}");
                    false
                }
            },
            Err(_) => {
                self.failed_plans += 1;
                false
            }
        }
    }

    /// The command and status answering estimate `e`. `solve_time_ns` is measured by the
    /// caller (this function reads no clock) and written into the status afterwards.
    pub fn command(
        &mut self,
        e: &StateEstimate,
    ) -> Result<(ActuatorCommand, ControllerStatus), ControllerError> {
        self.resync_if_needed(e);
        let t = e.header.sim_time_ns as f64 * 1e-9;
        let sup = match &mut self.supervisor {
            Some(s) => s,
            slot @ None => slot.insert(Supervisor::new(
                &self.model,
                &self.contacts,
                &e.q,
                self.settings,
            )?),
        };
        let out: SupervisorOutput = sup.update(t, &e.q, &e.v);
        let mut cmd = ActuatorCommand {
            tau: out.tau,
            mode: u32::from(match (out.fault, out.mode) {
                (true, _) => ControlMode::Fallback,
                (false, Mode::Hold) => ControlMode::Hold,
                (false, Mode::TrackTo) => ControlMode::TrackTo,
                (false, Mode::TrackCom) => ControlMode::TrackCom,
            }),
            ..ActuatorCommand::default()
        };
        cmd.header.seq = self.command_seq;
        cmd.header.sim_time_ns = e.header.sim_time_ns;
        cmd.header.source_seq = e.header.source_seq;
        self.command_seq += 1;
        let mut status = ControllerStatus {
            mode: cmd.mode,
            ..ControllerStatus::default()
        };
        status.header.seq = self.status_seq;
        status.header.sim_time_ns = e.header.sim_time_ns;
        status.header.source_seq = e.header.source_seq;
        self.status_seq += 1;
        status.task_errors[4] = out.progress;
        for (k, &j) in [4usize, 5, 6].iter().enumerate() {
            status.task_errors[5 + k] = out.q_d[j] - e.q[j];
        }
        if let Some(ts) = out.tsid {
            status.qp_status = ts.path as u32;
            status.iterations = ts.iterations;
            status.active_constraints = ts.active;
            status.active_set_size = ts.active.count_ones();
            status.task_errors[0] = ts.errors.com[0];
            status.task_errors[1] = ts.errors.com[1];
            status.task_errors[2] = ts.errors.torso;
            status.task_errors[3] = ts.errors.posture;
            if ts.path == SolvePath::Fallback {
                status.flags |= controller_flags::FALLBACK;
            }
        }
        if out.fault {
            status.flags |= controller_flags::FALLBACK;
        }
        Ok((cmd, status))
    }
}

/// The QoS of every topic of the stack (all processes must agree on it).
pub fn qos() -> PubSubQos {
    PubSubQos::stack()
}

fn wait_strategy(name: &str) -> Result<WaitStrategy, ControllerError> {
    match name {
        "block" => Ok(WaitStrategy::Block),
        "spin" => Ok(WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(200),
        }),
        "busy" => Ok(WaitStrategy::BusyPoll),
        other => Err(ControllerError::Wait(other.to_string())),
    }
}

/// Runs the controller until SIGINT/SIGTERM.
pub fn run(args: &Args) -> Result<(), ControllerError> {
    let strategy = wait_strategy(&args.wait)?;
    if !(args.plan_timeout_s.is_finite() && args.plan_timeout_s > 0.0) {
        return Err(ControllerError::PlanTimeout(args.plan_timeout_s));
    }
    if !(args.resync_gap_ms.is_finite() && args.resync_gap_ms > 0.0) {
        return Err(ControllerError::ResyncGap(args.resync_gap_ms));
    }
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let mut node = ControllerNode::new(model, contacts, SupervisorSettings::default());
    node.set_resync_gap_ns((args.resync_gap_ms * 1e6).round() as u64);
    apply_rt(&RtConfig {
        cpu: args.cpu,
        fifo_priority: args.fifo_priority,
        lock_memory: args.lock_memory,
    });
    let transport = Transport::open(&TransportConfig::new(NODE_NAME).with_wait(strategy))?;
    transport.ensure_single_instance()?;
    let mut estimates = transport.subscriber::<StateEstimate>(topics::ESTIMATE, &qos())?;
    let mut motions = transport.subscriber::<MotionCommand>(topics::MOTION, &qos())?;
    let mut plans = transport.subscriber::<Plan>(topics::PLAN, &qos())?;
    let mut commands = transport.publisher::<ActuatorCommand>(topics::COMMAND, &qos())?;
    let mut statuses =
        transport.publisher::<ControllerStatus>(topics::CONTROLLER_STATUS, &qos())?;
    let mut requests = transport.publisher::<PlanRequest>(topics::PLAN_REQUEST, &qos())?;
    let mut heartbeat =
        HeartbeatPublisher::new(&transport, ProcessId::Controller, HEARTBEAT_PERIOD, &qos())?;
    let mut peers = PeerWatch::new(PEERS, PEER_CHECK);
    if let Some(path) = &args.ready_file {
        std::fs::write(path, b"ready\n").map_err(|source| ControllerError::Ready {
            path: path.clone(),
            source,
        })?;
    }
    tracing::info!("controller ready ({:?})", args.clock);
    let plan_timeout = Duration::from_secs_f64(args.plan_timeout_s);
    let mut last: Option<(u64, Instant)> = None;
    let mut state = ProcessState::Running;
    let mut estimator_lost = false;
    let beat = |hb: &mut HeartbeatPublisher, sim_ns: u64, state: ProcessState| {
        if let Err(e) = hb.tick(Instant::now(), sim_ns, state) {
            tracing::warn!("heartbeat not published: {e}");
        }
    };
    let result = loop {
        let sim_ns = last.map_or(0, |(t, _)| t);
        beat(&mut heartbeat, sim_ns, state);
        let e = match estimates.wait_for(PEER_CHECK, strategy) {
            Ok(Some(e)) => e,
            Ok(None) => {
                // No estimate yet (physics not started, or paused): take the motion commands
                // now, while their short-lived `aerobot-ctl` publishers are still alive.
                while let Some(m) = motions.try_receive()? {
                    node.queue_motion(m);
                }
                state = ProcessState::Degraded;
                match peers.check(&transport, Instant::now(), false)? {
                    Some(0) if peers.status()[0] == PeerStatus::Left => {
                        // A physics that ends its run removes its node: nothing is wrong.
                        tracing::info!(
                            "the physics process has stopped (node removed) at {:.3} s; \
                             waiting to be stopped",
                            sim_ns as f64 * 1e-9
                        );
                        peers.forget(0);
                    }
                    Some(0) => {
                        let lost = ControllerError::PhysicsLost {
                            last_sim_s: sim_ns as f64 * 1e-9,
                            silent_ms: last.map_or(0.0, |(_, t)| t.elapsed().as_secs_f64() * 1e3),
                        };
                        match args.on_physics_loss {
                            OnPhysicsLoss::Exit => {
                                // Report at once (log and a `Stopping` heartbeat the launcher
                                // sees), then leave.
                                tracing::error!("{lost}; exiting");
                                if let Err(e) = heartbeat.beat(sim_ns, ProcessState::Stopping) {
                                    tracing::warn!("heartbeat not published: {e}");
                                }
                                break Err(lost);
                            }
                            OnPhysicsLoss::Wait => {
                                tracing::error!("{lost}; waiting for a new physics process");
                                peers.forget(0);
                            }
                        }
                    }
                    Some(_) if !estimator_lost && peers.status()[1].is_gone() => {
                        estimator_lost = true;
                        tracing::error!(
                            "the estimator is gone (its iceoryx2 node is dead or removed): \
                             holding on until estimates return, then resynchronising"
                        );
                    }
                    _ => {}
                }
                continue;
            }
            Err(WaitError::Interrupted) => break Ok(()),
            Err(err) => break Err(err.into()),
        };
        if last.is_none() || estimator_lost {
            // See the peers alive (again), so that a later loss is recognised.
            peers.check(&transport, Instant::now(), true)?;
            estimator_lost = false;
        }
        last = Some((e.header.sim_time_ns, Instant::now()));
        state = ProcessState::Running;
        node.resync_if_needed(&e);
        while let Some(m) = motions.try_receive()? {
            node.queue_motion(m);
        }
        let t = e.header.sim_time_ns as f64 * 1e-9;
        while let Some(p) = plans.try_receive()? {
            node.on_plan(&p, t);
        }
        if let Some(mut r) = node.due_request(&e) {
            r.header.wall_ns = monotonic_ns();
            requests.publish(&r)?;
            if args.clock == Clock::Lockstep
                && let Err(err) = await_plan(
                    &mut node,
                    &mut plans,
                    &mut peers,
                    &transport,
                    &mut heartbeat,
                    (r.id, t, plan_timeout, args.plan_timeout_s),
                )
            {
                match err {
                    ControllerError::WaitFailed(WaitError::Interrupted) => break Ok(()),
                    err => break Err(err),
                }
            }
        }
        let start = monotonic_ns();
        let (mut cmd, mut status) = match node.command(&e) {
            Ok(c) => c,
            Err(err) => break Err(err),
        };
        let solve = monotonic_ns().saturating_sub(start);
        status.solve_time_ns = solve;
        if solve > 1_000_000 {
            status.flags |= controller_flags::OVERRUN;
        }
        cmd.header.wall_ns = monotonic_ns();
        commands.publish(&cmd)?;
        status.header.wall_ns = cmd.header.wall_ns;
        statuses.publish(&status)?;
    };
    let sim_ns = last.map_or(0, |(t, _)| t);
    if let Err(e) = heartbeat.beat(sim_ns, ProcessState::Stopping) {
        tracing::warn!("heartbeat not published: {e}");
    }
    tracing::info!(
        "controller stopped after {} estimates ({} failed plans, {} rejected motions, {} resyncs)",
        estimates.received(),
        node.failed_plans,
        node.rejected_motions,
        node.resyncs
    );
    result
}

/// Lockstep: waits for the plan answering request `id` (the physics is blocked meanwhile),
/// publishing heartbeats; gives the plan up if the planner process dies. The tuple is
/// `(id, t, timeout, timeout_s)`.
fn await_plan(
    node: &mut ControllerNode,
    plans: &mut aerobot_transport::Subscriber<Plan>,
    peers: &mut PeerWatch<3>,
    transport: &Transport,
    heartbeat: &mut HeartbeatPublisher,
    (id, t, timeout, timeout_s): (u32, f64, Duration, f64),
) -> Result<(), ControllerError> {
    let deadline = Instant::now() + timeout;
    // See the planner alive now, so that its death while planning is recognised.
    peers.check(transport, Instant::now(), true)?;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(ControllerError::NoPlan { id, timeout_s });
        }
        if let Err(e) = heartbeat.tick(Instant::now(), (t * 1e9) as u64, ProcessState::Running) {
            tracing::warn!("heartbeat not published: {e}");
        }
        match plans.wait_for(left.min(PEER_CHECK), WaitStrategy::Block) {
            Ok(Some(p)) => {
                node.on_plan(&p, t);
                if node.awaiting_plan().is_none() {
                    return Ok(());
                }
            }
            Ok(None) => {
                peers.check(transport, Instant::now(), false)?;
                if peers.status()[2] != PeerStatus::Alive {
                    node.abandon_plan();
                    return Ok(());
                }
            }
            Err(e) => return Err(e.into()),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_model::Data;
    use aerobot_model::aerobot::sitting_pose;

    fn node() -> (ControllerNode, [f64; 9]) {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        let (model, contacts) = load_aerobot(&path).unwrap();
        let q = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        (
            ControllerNode::new(model, contacts, SupervisorSettings::default()),
            q,
        )
    }

    fn estimate(seq: u64, t_ms: u64, q: [f64; 9]) -> StateEstimate {
        let mut e = StateEstimate {
            q,
            ..StateEstimate::default()
        };
        e.header.seq = seq;
        e.header.sim_time_ns = t_ms * 1_000_000;
        e.header.source_seq = t_ms + 1;
        e
    }

    #[test]
    fn a_restarted_estimator_or_a_time_jump_resynchronises_to_hold_the_current_pose() {
        let (mut node, q) = node();
        for k in 1..=10 {
            let (cmd, _) = node.command(&estimate(k, k - 1, q)).unwrap();
            assert_eq!(cmd.header.seq, k, "commands are numbered from 1");
        }
        assert_eq!(node.resyncs, 0);
        // The estimator restarted: its seq is 1 again; the robot sagged meanwhile.
        let mut sagged = q;
        sagged[5] -= 0.02;
        let (cmd, _) = node.command(&estimate(1, 60, sagged)).unwrap();
        assert_eq!(node.resyncs, 1);
        assert_eq!(cmd.control_mode(), Ok(ControlMode::Hold));
        let sup = node.supervisor.as_ref().unwrap();
        assert_eq!(sup.hold_pose(), &sagged, "holds the pose it is in now");
        // The same estimate again (checked twice per tick) is not a second resync.
        assert!(!node.resync_if_needed(&estimate(1, 60, sagged)));
        // Continuous estimates: nothing; a jump of more than 5 ms of sim time: resync.
        node.command(&estimate(2, 61, sagged)).unwrap();
        node.command(&estimate(3, 66, sagged)).unwrap();
        assert_eq!(node.resyncs, 1, "5 ms is within the gap");
        node.command(&estimate(4, 72, sagged)).unwrap();
        assert_eq!(node.resyncs, 2);
    }
}
