//! The controller process. [`ControllerNode`] is the pure node: motion commands in, plan
//! requests out, plans in, one actuator command and one status per state estimate. [`run`] is
//! its loop in the service shell ([`aerobot_service::Shell`]).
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

use aerobot_control::balance::BalanceSettings;
use aerobot_control::supervisor::{SupervisorError, SupervisorSettings};
use aerobot_control::tsid::formulation::TsidSettings;
use aerobot_msgs::{
    ActuatorCommand, ControllerStatus, MotionCommand, Plan, PlanRequest, ProcessId, StateEstimate,
    controller_flags, topics,
};
use aerobot_process::{LoadModelError, load_aerobot, monotonic_ns};
use aerobot_service::{
    Next, NextError, Peer, PhysicsLossArgs, ReadyFileError, ServiceArgs, Shell, ShellConfig,
    ShellOpenError,
};
use aerobot_transport::{
    NodeListError, PeerStatus, PublishError, Publisher, PublisherError, ReceiveError, Subscriber,
    SubscriberError, WaitError, WaitStrategy,
};
use clap::{Parser, ValueEnum};
use std::time::{Duration, Instant};

pub use aerobot_nodes::controller::{ControllerNode, MOTION_QUEUE, PlanStart, RESYNC_GAP_NS};
pub use aerobot_service::{OnPhysicsLoss, PEER_CHECK};

/// iceoryx2 node name of this process.
pub const NODE_NAME: &str = "controller";
/// Index of the planner in [`peers`].
pub const PLANNER: usize = 2;

/// The peers this process watches: the physics (its loss ends the process or is waited out),
/// the estimator (its loss is reported) and the planner (an awaited plan is abandoned).
pub fn peers(on_physics_loss: OnPhysicsLoss) -> [Peer; 3] {
    [
        Peer::physics(on_physics_loss),
        Peer::upstream("estimator"),
        Peer::watched("planner"),
    ]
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
    /// `--urdf`, `--ready-file`, `--wait`.
    #[command(flatten)]
    pub service: ServiceArgs,
    /// `--on-physics-loss`.
    #[command(flatten)]
    pub loss: PhysicsLossArgs,
    /// Clock mode (must match the physics server's).
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    pub clock: Clock,
    /// Longest wait for a plan in lockstep (s).
    #[arg(long, default_value_t = 30.0)]
    pub plan_timeout_s: f64,
    /// Resynchronise (hold the current pose, fresh state) when the simulated time between two
    /// estimates jumps by more than this (ms).
    #[arg(long, default_value_t = 5.0)]
    pub resync_gap_ms: f64,
    /// The push response (beyond the paper): `on` feeds the estimator's external-force
    /// estimate into the controllers' dynamics and lets the wheel yield to a push and brake
    /// afterwards; `off` runs the paper's controllers as they are.
    #[arg(long, value_enum, default_value_t = Balance::On)]
    pub balance: Balance,
    /// How the push response's detector sets its thresholds (with `--balance on`): `noise`
    /// (the fixed 10 N / 5 N raised to 8 / 4 × the RMS of the observer's estimate along the
    /// ground over the first 0.3 s, [`BalanceSettings::ON`]) or `fixed` (10 N / 5 N, the
    /// detector of issue 13, [`BalanceSettings::FIXED_THRESHOLD`]).
    #[arg(long, value_enum, default_value_t = PushThreshold::Noise)]
    pub push_threshold: PushThreshold,
    /// The contact limits of the yielding and braking wheel (with `--balance on`): `model`
    /// (25 N on each contact and the model's μ, the response of issue 13, [`BalanceSettings::ON`])
    /// or `margin` (60 N on each contact over a push's first 50 ms, 0.7 of the model's μ; for a
    /// plant that is not the model, issue 19, [`BalanceSettings::MARGINS`]).
    #[arg(long, value_enum, default_value_t = PushLimits::Model)]
    pub push_limits: PushLimits,
    /// The state a plan request starts from: `rest` (a motion from `hold` with no push acting
    /// starts with q̇ = q̈ = 0, the paper's static start pose; re-plans keep the measured
    /// state: on noisy sensors the estimated q̈ of a standing robot is noise that can make a TO
    /// plan infeasible; issue 19, [`PlanStart::Rest`]) or `measured` (the estimate's q, q̇ and
    /// q̈ always; the only behaviour before 2026-12-17).
    #[arg(long, value_enum, default_value_t = PlanStartArg::Rest)]
    pub plan_start: PlanStartArg,
    /// The formulation the `tsid` method runs: `paper` (the paper's COM tasks plus joint
    /// damping and the wheel task, [`TsidSettings::paper`]) or `strict` (the paper's eqs. 15–17
    /// exactly, [`TsidSettings::strict`]).
    #[arg(long, value_enum, default_value_t = TsidFormulation::Paper)]
    pub tsid_formulation: TsidFormulation,
    /// Rate of the TO follower's feed-forward (Hz; the paper: 500, held between updates);
    /// without it the feed-forward is recomputed every tick.
    #[arg(long)]
    pub to_feedforward_hz: Option<f64>,
}

/// `--tsid-formulation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TsidFormulation {
    /// [`TsidSettings::paper`].
    Paper,
    /// [`TsidSettings::strict`].
    Strict,
}

impl Args {
    /// The supervisor settings of `--balance`, `--tsid-formulation` and
    /// `--to-feedforward-hz` (validated by the supervisor).
    pub fn settings(&self) -> Result<SupervisorSettings, ControllerError> {
        let period = match self.to_feedforward_hz {
            None => 0.0,
            Some(hz) if hz.is_finite() && hz > 0.0 => 1.0 / hz,
            Some(hz) => return Err(ControllerError::FeedForwardRate(hz)),
        };
        let mut settings = SupervisorSettings {
            tsid_paper: match self.tsid_formulation {
                TsidFormulation::Paper => TsidSettings::paper(),
                TsidFormulation::Strict => TsidSettings::strict(),
            },
            to_feedforward_period: period,
            ..self.balance.settings_with(self.push_threshold)
        };
        if self.balance == Balance::On && self.push_limits == PushLimits::Margin {
            let margins = BalanceSettings::MARGINS;
            settings.balance.push_min_normal_force = margins.push_min_normal_force;
            settings.balance.push_margin_time = margins.push_margin_time;
            settings.balance.friction_margin = margins.friction_margin;
        }
        Ok(settings)
    }
}

/// `--balance`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Balance {
    /// Observer feed-forward and the yielding, braking wheel ([`BalanceSettings::ON`]).
    On,
    /// The paper's controllers ([`BalanceSettings::OFF`]).
    Off,
}

/// `--push-limits`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PushLimits {
    /// The model's limits ([`BalanceSettings::ON`]; the default).
    Model,
    /// The margins for a plant that is not the model ([`BalanceSettings::MARGINS`]).
    Margin,
}

/// `--plan-start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanStartArg {
    /// [`PlanStart::Measured`].
    Measured,
    /// [`PlanStart::Rest`] (the default).
    Rest,
}

impl From<PlanStartArg> for PlanStart {
    fn from(a: PlanStartArg) -> Self {
        match a {
            PlanStartArg::Measured => PlanStart::Measured,
            PlanStartArg::Rest => PlanStart::Rest,
        }
    }
}

/// `--push-threshold`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PushThreshold {
    /// The thresholds raised to the measured noise floor ([`BalanceSettings::ON`]).
    Noise,
    /// The fixed thresholds ([`BalanceSettings::FIXED_THRESHOLD`]).
    Fixed,
}

impl Balance {
    /// The supervisor settings of this choice with the default detector (`--push-threshold
    /// noise`).
    pub fn settings(self) -> SupervisorSettings {
        self.settings_with(PushThreshold::Noise)
    }

    /// The supervisor settings of this choice and the detector's `threshold`.
    pub fn settings_with(self, threshold: PushThreshold) -> SupervisorSettings {
        SupervisorSettings {
            balance: match (self, threshold) {
                (Balance::On, PushThreshold::Noise) => BalanceSettings::ON,
                (Balance::On, PushThreshold::Fixed) => BalanceSettings::FIXED_THRESHOLD,
                (Balance::Off, _) => BalanceSettings::OFF,
            },
            ..SupervisorSettings::default()
        }
    }
}

/// Why the controller stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// Model loading.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// Controller construction.
    #[error("controller set-up: {0}")]
    Setup(#[from] SupervisorError),
    /// `--plan-timeout-s` not a positive finite number.
    #[error("--plan-timeout-s {0}: expected a finite time > 0 s")]
    PlanTimeout(f64),
    /// `--to-feedforward-hz` not a positive finite number.
    #[error("--to-feedforward-hz {0}: expected a finite rate > 0 Hz")]
    FeedForwardRate(f64),
    /// `--resync-gap-ms` not a positive finite number.
    #[error("--resync-gap-ms {0}: expected a finite time > 0 ms")]
    ResyncGap(f64),
    /// The shell (transport, single instance, heartbeat) could not be opened.
    #[error(transparent)]
    Open(#[from] ShellOpenError),
    /// Publisher creation.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// Subscriber creation.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// The ready file could not be written.
    #[error(transparent)]
    Ready(#[from] ReadyFileError),
    /// Publishing.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Receiving.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// Waiting for an estimate failed, or the physics process died (`--on-physics-loss exit`).
    #[error(transparent)]
    Next(#[from] NextError),
    /// Waiting for a plan failed.
    #[error(transparent)]
    WaitFailed(#[from] WaitError),
    /// The node registry could not be read (the planner's liveness).
    #[error(transparent)]
    NodeList(#[from] NodeListError),
    /// The planner did not answer in time (lockstep).
    #[error("no plan for request {id} within {timeout_s} s: is aerobot-planner running?")]
    NoPlan {
        /// Request id.
        id: u32,
        /// Timeout.
        timeout_s: f64,
    },
}

/// Runs the controller until SIGINT/SIGTERM (or the physics' loss, see the crate docs).
pub fn run(args: &Args) -> Result<(), ControllerError> {
    if !(args.plan_timeout_s.is_finite() && args.plan_timeout_s > 0.0) {
        return Err(ControllerError::PlanTimeout(args.plan_timeout_s));
    }
    if !(args.resync_gap_ms.is_finite() && args.resync_gap_ms > 0.0) {
        return Err(ControllerError::ResyncGap(args.resync_gap_ms));
    }
    let (model, contacts) = load_aerobot(&args.service.urdf)?;
    let settings = args.settings()?;
    if args.service.print_settings {
        print!(
            "{}",
            aerobot_service::settings_text(&[("args", args), ("supervisor", &settings)])
        );
        return Ok(());
    }
    let mut node = ControllerNode::new(model, contacts, settings);
    tracing::info!(
        "push response {:?}, detection thresholds {:?}",
        args.balance,
        args.push_threshold
    );
    node.set_resync_gap_ns((args.resync_gap_ms * 1e6).round() as u64);
    node.set_plan_start(args.plan_start.into());
    tracing::info!("plan requests start from {:?}", args.plan_start);
    let shell_config =
        ShellConfig::new(NODE_NAME, &args.service).with_heartbeat(ProcessId::Controller);
    let mut shell = Shell::open(shell_config, peers(args.loss.on_physics_loss))?;
    let mut ports = Ports {
        estimates: shell.input_subscriber(topics::ESTIMATE)?,
        motions: shell.subscriber(topics::MOTION)?,
        plans: shell.subscriber(topics::PLAN)?,
        commands: shell.publisher(topics::COMMAND)?,
        statuses: shell.publisher(topics::CONTROLLER_STATUS)?,
        requests: shell.publisher(topics::PLAN_REQUEST)?,
    };
    shell.ready()?;
    tracing::info!("controller ready ({:?})", args.clock);
    let lockstep = args.clock == Clock::Lockstep;
    let plan_timeout = Duration::from_secs_f64(args.plan_timeout_s);
    let result = serve(
        &mut shell,
        &mut ports,
        &mut node,
        lockstep.then_some(plan_timeout),
    );
    tracing::info!(
        "controller stopped after {} estimates ({} failed plans, {} rejected motions, {} resyncs)",
        ports.estimates.received(),
        node.failed_plans,
        node.rejected_motions,
        node.resyncs
    );
    result
}

/// The ports of the process.
struct Ports {
    estimates: Subscriber<StateEstimate>,
    motions: Subscriber<MotionCommand>,
    plans: Subscriber<Plan>,
    commands: Publisher<ActuatorCommand>,
    statuses: Publisher<ControllerStatus>,
    requests: Publisher<PlanRequest>,
}

/// The loop: one command and one status per estimate, until a stop signal. `plan_timeout`:
/// lockstep, the tick that asks for a plan waits for it that long.
fn serve(
    shell: &mut Shell<3>,
    ports: &mut Ports,
    node: &mut ControllerNode,
    plan_timeout: Option<Duration>,
) -> Result<(), ControllerError> {
    loop {
        let e = match shell.next_or_idle(&mut ports.estimates)? {
            Next::Sample(e) => e,
            Next::Idle => {
                // No estimate (physics not started, or paused): take the motion commands now,
                // while their short-lived `aerobot-ctl` publishers are still alive.
                take_motions(node, &mut ports.motions)?;
                continue;
            }
            Next::Stop => return Ok(()),
        };
        node.resync_if_needed(&e);
        take_motions(node, &mut ports.motions)?;
        take_plans(node, &mut ports.plans, &e)?;
        if let Some(r) = node.due_request(&e) {
            ports.requests.publish(&r)?;
            if let Some(timeout) = plan_timeout
                && !await_plan(shell, node, &mut ports.plans, &r, timeout)?
            {
                return Ok(());
            }
        }
        let (command, status) = answer(node, &e)?;
        ports.commands.publish(&command)?;
        ports.statuses.publish(&status)?;
    }
}

/// Queues the motion commands that arrived.
fn take_motions(
    node: &mut ControllerNode,
    motions: &mut Subscriber<MotionCommand>,
) -> Result<(), ReceiveError> {
    while let Some(m) = motions.try_receive()? {
        node.queue_motion(m);
    }
    Ok(())
}

/// Offers the plans that arrived (a motion starts at the time of `e`).
fn take_plans(
    node: &mut ControllerNode,
    plans: &mut Subscriber<Plan>,
    e: &StateEstimate,
) -> Result<(), ReceiveError> {
    let t = e.header.sim_time_ns as f64 * 1e-9;
    while let Some(p) = plans.try_receive()? {
        node.on_plan(&p, t);
    }
    Ok(())
}

/// The node's answer to `e`, with its solve time in the status (flagged `OVERRUN` past 1 ms).
fn answer(
    node: &mut ControllerNode,
    e: &StateEstimate,
) -> Result<(ActuatorCommand, ControllerStatus), SupervisorError> {
    let start = monotonic_ns();
    let (command, mut status) = node.update(e)?;
    let solve = monotonic_ns().saturating_sub(start);
    status.solve_time_ns = solve;
    if solve > 1_000_000 {
        status.flags |= controller_flags::OVERRUN;
    }
    Ok((command, status))
}

/// Lockstep: waits for the plan answering `request` (the physics is blocked meanwhile),
/// publishing heartbeats; gives the plan up if the planner process dies. `Ok(false)`:
/// SIGINT/SIGTERM.
fn await_plan(
    shell: &mut Shell<3>,
    node: &mut ControllerNode,
    plans: &mut Subscriber<Plan>,
    request: &PlanRequest,
    timeout: Duration,
) -> Result<bool, ControllerError> {
    let t = request.header.sim_time_ns as f64 * 1e-9;
    let deadline = Instant::now() + timeout;
    // See the planner alive now, so that its death while planning is recognised.
    shell.check_peers(true)?;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(ControllerError::NoPlan {
                id: request.id,
                timeout_s: timeout.as_secs_f64(),
            });
        }
        shell.beat();
        match shell.wait_with(plans, left.min(PEER_CHECK), WaitStrategy::Block)? {
            Next::Sample(p) => {
                node.on_plan(&p, t);
                if node.awaiting_plan().is_none() {
                    return Ok(true);
                }
            }
            Next::Idle => {
                shell.check_peers(false)?;
                if shell.peer_status(PLANNER) != PeerStatus::Alive {
                    node.abandon_plan();
                    return Ok(true);
                }
            }
            Next::Stop => return Ok(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_command_line_runs_the_nodes_default_settings() {
        let args = Args::parse_from(["aerobot-controller"]);
        let settings = args.settings().expect("the default command line is valid");
        assert_eq!(settings, aerobot_nodes::controller::default_settings());
        assert_eq!(PlanStart::from(args.plan_start), PlanStart::default());
    }
}
