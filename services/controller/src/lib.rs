//! The controller process. [`ControllerNode`] is the pure part: motion commands in, plan
//! requests out, plans in, one actuator command and one status per state estimate. [`run`] is
//! the iceoryx2 adapter.
//!
//! Determinism: a motion command carries the simulated time it starts at. When an estimate
//! reaches that time, the node asks the planner for a plan from that very estimate; in
//! `lockstep` the answer to that tick waits for the plan (the physics is blocked meanwhile, so
//! sim time does not advance and the run is reproducible); in `realtime` the robot keeps
//! holding and the motion starts when the plan arrives.

use aerobot_control::supervisor::{Mode, Supervisor, SupervisorOutput, SupervisorSettings};
use aerobot_control::tsid::controller::SolvePath;
use aerobot_model::{ContactModel, Model};
use aerobot_msgs::{
    ActuatorCommand, ControlMode, ControllerStatus, MotionCommand, MotionMethod, Plan, PlanKind,
    PlanRequest, PlanStatus, StateEstimate, controller_flags, topics,
};
use aerobot_runtime::{
    DEFAULT_URDF, LoadModelError, RtConfig, apply_rt, load_aerobot, monotonic_ns,
};
use aerobot_transport::{
    OpenError, PubSubQos, PublishError, PublisherError, ReceiveError, SubscriberError, Transport,
    TransportConfig, WaitError, WaitStrategy,
};
use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use std::time::{Duration, Instant};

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
    /// Plans that came back with an error status.
    pub failed_plans: u64,
    /// Motion commands rejected (queue full or malformed).
    pub rejected_motions: u64,
}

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
            status_seq: 0,
            command_seq: 0,
            request_seq: 0,
            failed_plans: 0,
            rejected_motions: 0,
        }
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
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let mut node = ControllerNode::new(model, contacts, SupervisorSettings::default());
    apply_rt(&RtConfig {
        cpu: args.cpu,
        fifo_priority: args.fifo_priority,
        lock_memory: args.lock_memory,
    });
    let transport = Transport::open(&TransportConfig::new("controller").with_wait(strategy))?;
    let mut estimates = transport.subscriber::<StateEstimate>(topics::ESTIMATE, &qos())?;
    let mut motions = transport.subscriber::<MotionCommand>(topics::MOTION, &qos())?;
    let mut plans = transport.subscriber::<Plan>(topics::PLAN, &qos())?;
    let mut commands = transport.publisher::<ActuatorCommand>(topics::COMMAND, &qos())?;
    let mut statuses =
        transport.publisher::<ControllerStatus>(topics::CONTROLLER_STATUS, &qos())?;
    let mut requests = transport.publisher::<PlanRequest>(topics::PLAN_REQUEST, &qos())?;
    if let Some(path) = &args.ready_file {
        std::fs::write(path, b"ready\n").map_err(|source| ControllerError::Ready {
            path: path.clone(),
            source,
        })?;
    }
    tracing::info!("controller ready ({:?})", args.clock);
    let plan_timeout = Duration::from_secs_f64(args.plan_timeout_s);
    loop {
        let e = match estimates.wait_for(Duration::from_millis(20), strategy) {
            Ok(Some(e)) => e,
            Ok(None) => {
                // No estimate yet (physics not started, or paused): take the motion commands
                // now, while their short-lived `aerobot-ctl` publishers are still alive.
                while let Some(m) = motions.try_receive()? {
                    node.queue_motion(m);
                }
                continue;
            }
            Err(WaitError::Interrupted) => break,
            Err(err) => return Err(err.into()),
        };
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
            if args.clock == Clock::Lockstep {
                let deadline = Instant::now() + plan_timeout;
                loop {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        return Err(ControllerError::NoPlan {
                            id: r.id,
                            timeout_s: args.plan_timeout_s,
                        });
                    }
                    match plans.wait_for(left.min(Duration::from_millis(100)), WaitStrategy::Block)
                    {
                        Ok(Some(p)) => {
                            node.on_plan(&p, t);
                            if node.awaiting_plan().is_none() {
                                break;
                            }
                        }
                        Ok(None) => {}
                        Err(WaitError::Interrupted) => return Ok(()),
                        Err(err) => return Err(err.into()),
                    }
                }
            }
        }
        let start = monotonic_ns();
        let (mut cmd, mut status) = node.command(&e)?;
        let solve = monotonic_ns().saturating_sub(start);
        status.solve_time_ns = solve;
        if solve > 1_000_000 {
            status.flags |= controller_flags::OVERRUN;
        }
        cmd.header.wall_ns = monotonic_ns();
        commands.publish(&cmd)?;
        status.header.wall_ns = cmd.header.wall_ns;
        statuses.publish(&status)?;
    }
    tracing::info!(
        "controller stopped after {} estimates ({} failed plans, {} rejected motions)",
        estimates.received(),
        node.failed_plans,
        node.rejected_motions
    );
    Ok(())
}
