//! [`ControllerNode`]: the pure controller — motion commands in, plan requests out, plans in,
//! one actuator command and one status per state estimate. No transport, no clock.

use aerobot_control::balance::{BalanceSettings, DisturbancePhase};
use aerobot_control::supervisor::{
    Mode, Supervisor, SupervisorError, SupervisorOutput, SupervisorSettings,
};
use aerobot_control::tsid::controller::SolvePath;
use aerobot_model::{ContactModel, Data, Model, center_of_mass};
use aerobot_msgs::{
    ActuatorCommand, ControlMode, ControllerStatus, JOINT_ERROR_JOINTS, MotionCommand,
    MotionMethod, Plan, PlanKind, PlanRequest, PlanStatus, StateEstimate, controller_flags,
    estimate_flags,
};

/// While the physics is in safe mode, a joint this far (rad) from the hold pose moves the
/// hold pose to where the robot is.
const SAFE_MODE_HOLD_TOLERANCE: f64 = 0.01;

/// Capacity of the queue of motion commands waiting for their start time.
pub const MOTION_QUEUE: usize = 32;

/// The state a plan request starts from (`aerobot-controller --plan-start`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlanStart {
    /// The estimate's `q`, `q̇` and `q̈`, whatever the robot is doing (the only behaviour
    /// before 2026-12-17).
    Measured,
    /// The default: a motion that starts from `hold` with no push acting starts from rest,
    /// the estimate's `q` with `q̇ = q̈ = 0` (the paper's static start pose). On noisy
    /// sensors the estimated `q̈` of a standing robot is noise of a few rad/s², and a TO plan
    /// forced to start with that acceleration can be infeasible (issue 19: on 6 of 10 plants of
    /// `launch/mc.sh --plants 10` a TO plan failed, 5 of them the sit-down's). A motion due while another one runs, a re-plan
    /// after a push and any request while a push acts keep the measured state.
    #[default]
    Rest,
}

/// The pure controller node.
#[derive(Debug)]
pub struct ControllerNode {
    model: Model,
    /// Kinematics of the desired configuration (the status's desired COM).
    data: Data,
    contacts: ContactModel,
    settings: SupervisorSettings,
    supervisor: Option<Supervisor>,
    queue: Vec<MotionCommand>,
    awaiting: Option<(u32, MotionCommand)>,
    /// The motion command whose plan runs now and the plan's end pose (re-planned to that
    /// pose after a push interrupts it).
    current: Option<(MotionCommand, [f64; 9])>,
    /// A re-plan due at the next estimate.
    replan: Option<(MotionCommand, [f64; 9])>,
    /// Motions re-planned after a push.
    pub replans: u64,
    last_phase: DisturbancePhase,
    /// The push thresholds last logged (detect, release; N).
    logged_thresholds: (f64, f64),
    next_request: u32,
    status_seq: u64,
    command_seq: u64,
    request_seq: u64,
    /// `(header.seq, sim_time_ns)` of the previous estimate.
    last_estimate: Option<(u64, u64)>,
    resync_gap_ns: u64,
    plan_start: PlanStart,
    /// Plans that came back with an error status.
    pub failed_plans: u64,
    /// Motion commands rejected (queue full or malformed).
    pub rejected_motions: u64,
    /// Resynchronisations (estimate seq went back or sim time jumped).
    pub resyncs: u64,
}

/// The supervisor settings `aerobot-controller` runs with by default: the paper's controllers
/// with the push response on (its detector's thresholds raised to the noise floor). The
/// controller's command line has these defaults (a test of `aerobot-controller` keeps them
/// equal), so that a caller of the node (the latency floor) runs what the stack runs.
pub fn default_settings() -> SupervisorSettings {
    SupervisorSettings {
        balance: BalanceSettings::ON,
        ..SupervisorSettings::default()
    }
}

/// Default `--resync-gap-ms`: the physics' default safe-mode timeout.
pub const RESYNC_GAP_NS: u64 = 5_000_000;

impl ControllerNode {
    /// A node for the model; the supervisor is built on the first estimate (holding it).
    pub fn new(model: Model, contacts: ContactModel, settings: SupervisorSettings) -> Self {
        ControllerNode {
            data: Data::new(&model),
            model,
            contacts,
            settings,
            supervisor: None,
            queue: Vec::with_capacity(MOTION_QUEUE),
            awaiting: None,
            current: None,
            replan: None,
            replans: 0,
            last_phase: DisturbancePhase::Nominal,
            logged_thresholds: (f64::NAN, f64::NAN),
            next_request: 1,
            status_seq: 1,
            command_seq: 1,
            request_seq: 1,
            last_estimate: None,
            resync_gap_ns: RESYNC_GAP_NS,
            plan_start: PlanStart::default(),
            failed_plans: 0,
            rejected_motions: 0,
            resyncs: 0,
        }
    }

    /// Sets the simulated-time jump between estimates that triggers a resynchronisation (ns).
    pub fn set_resync_gap_ns(&mut self, gap_ns: u64) {
        self.resync_gap_ns = gap_ns;
    }

    /// Sets the state plan requests start from (default [`PlanStart::Rest`]).
    pub fn set_plan_start(&mut self, start: PlanStart) {
        self.plan_start = start;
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
        // The push detector's noise floor is the sensors' and stays: a fresh one would measure
        // for 0.3 s again, detecting nothing and feeding the raw observer estimate forward,
        // which on noisy sensors swung the commanded torques from tick to tick (the
        // stabiliser's between -93 and +57 N m) and lifted the castor 8 ms after the safe stop
        // handed the robot back to a restarted estimator on the realistic plant
        // (`tests/tests/realistic_plant.rs`, docs/FAULTS.md).
        let mut fresh = Supervisor::new(&self.model, &self.contacts, &e.q, self.settings).ok();
        if let (Some(new), Some(old)) = (fresh.as_mut(), self.supervisor.as_ref()) {
            new.inherit_noise_floor(old);
        }
        self.supervisor = fresh;
        if self.awaiting.take().is_some() {
            self.failed_plans += 1;
        }
        self.replan = None;
        self.current = None;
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
        let (m, target, qn, replan) = match self.replan.take() {
            Some((m, qn)) => (m, u32::from(aerobot_msgs::MotionTarget::Pose), qn, true),
            None => {
                // The earliest due motion (then the lowest id): the order in which the
                // commands arrived does not matter.
                let idx = self
                    .queue
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| m.at_sim_ns <= t)
                    .min_by_key(|(_, m)| (m.at_sim_ns, m.id))
                    .map(|(i, _)| i)?;
                let m = self.queue.remove(idx);
                (m, m.target, [0.0; 9], false)
            }
        };
        let at_rest = self.plan_start == PlanStart::Rest
            && !replan
            && self.supervisor.as_ref().is_some_and(|s| {
                s.mode() == Mode::Hold && s.disturbance() == DisturbancePhase::Nominal
            });
        let (v0, a0) = if at_rest {
            ([0.0; 9], [0.0; 9])
        } else {
            (e.v, e.a)
        };
        let id = self.next_request;
        self.next_request = self.next_request.wrapping_add(1);
        self.awaiting = Some((id, m));
        let mut r = PlanRequest {
            id,
            target,
            method: m.method,
            profile: m.profile,
            height: m.height,
            q0: e.q,
            v0,
            a0,
            qn,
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
        let Some((id, motion)) = self.awaiting else {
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
        self.current = Some((motion, p.qn));
        match PlanKind::try_from(p.kind) {
            Ok(PlanKind::Joint) => match aerobot_plan_codec::decode_joint_plan(p) {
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
            Ok(PlanKind::Com) => match aerobot_plan_codec::decode_com_profile(p) {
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

    /// The command and status answering estimate `e` (resynchronising first if needed, see
    /// [`Self::resync_if_needed`]). `solve_time_ns` is measured by the caller (this function
    /// reads no clock) and written into the status afterwards. Allocation-free except on
    /// the first estimate and on a resynchronisation (the supervisor's workspaces).
    pub fn update(
        &mut self,
        e: &StateEstimate,
    ) -> Result<(ActuatorCommand, ControllerStatus), SupervisorError> {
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
        if e.flags & estimate_flags::PHYSICS_SAFE_MODE != 0 {
            // The drivers are stopping the robot (they ignore commands until the stop is
            // over): hold where it is now, so that hold takes over at rest, where the stop
            // ended, not at a pose the robot has braked past. Drops the motion. A robot that
            // has not moved from the hold pose keeps its hold (and the push response's state).
            let moved = sup.hold_pose()[3..]
                .iter()
                .zip(&e.q[3..])
                .any(|(a, b)| (a - b).abs() > SAFE_MODE_HOLD_TOLERANCE);
            if sup.mode() != Mode::Hold || moved {
                sup.hold(&e.q, t);
            }
        }
        let external = if e.flags & estimate_flags::OBSERVER_VALID != 0 {
            e.external_force
        } else {
            [0.0; 9]
        };
        let out: SupervisorOutput = sup.update_with(t, &e.q, &e.v, &external);
        let (detect, release, rms) = sup.push_thresholds();
        if (detect, release) != self.logged_thresholds {
            tracing::info!(
                "push detection at {t:.3} s: above {detect:.1} N, released below {release:.1} N \
                 (noise RMS along the ground {rms:.2} N)"
            );
            self.logged_thresholds = (detect, release);
        }
        if out.disturbance != self.last_phase {
            // A few lines per push, not per tick.
            match out.disturbance {
                DisturbancePhase::Pushed => tracing::info!(
                    "push detected at {t:.3} s: estimated {:.0} N along the ground; the wheel yields",
                    external[0]
                ),
                DisturbancePhase::Braking => {
                    tracing::info!("push over at {t:.3} s: braking to rest")
                }
                DisturbancePhase::Nominal => tracing::info!(
                    "at rest at {t:.3} s, {:+.3} m from where the motion or hold began",
                    out.shift_x
                ),
            }
            self.last_phase = out.disturbance;
        }
        let mut flags = 0;
        if out.replan
            && let Some((m, qn)) = self.current
        {
            // The push response interrupted this motion: plan it again, to the end pose it was
            // going to, from the state the robot came to rest in (the next tick's request).
            self.replan = Some((m, qn));
            self.replans += 1;
            flags |= controller_flags::REPLANNED;
            tracing::info!(
                "motion {} interrupted by a push at {:.3} s: re-planning from the measured state",
                m.id,
                t
            );
        }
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
            flags,
            disturbance: out.disturbance as u32,
            pushes: sup.pushes(),
            shift_x: out.shift_x,
            ..ControllerStatus::default()
        };
        status.header.seq = self.status_seq;
        status.header.sim_time_ns = e.header.sim_time_ns;
        status.header.source_seq = e.header.source_seq;
        self.status_seq += 1;
        status.progress = out.progress;
        status.q_desired = out.q_d;
        for (k, &j) in JOINT_ERROR_JOINTS.iter().enumerate() {
            status.joint_error[k] = out.q_d[j] - e.q[j];
        }
        match out.com_d {
            Some(c) => {
                status.com_desired = c.pos;
                status.com_velocity_desired = c.vel;
            }
            None => {
                let zero = [0.0; 9];
                let c = center_of_mass(&self.model, &mut self.data, &out.q_d, &out.v_d, &zero);
                status.com_desired = [c.x, c.y];
                let cv = self.data.com[1];
                status.com_velocity_desired = [cv.x, cv.y];
            }
        }
        if let Some(ts) = out.tsid {
            status.qp_status = ts.path as u32;
            status.iterations = ts.iterations;
            status.active_constraints = ts.active;
            status.active_set_size = ts.active.count_ones();
            status.com_error = ts.errors.com;
            status.torso_error = ts.errors.torso;
            status.posture_error = ts.errors.posture;
            status.wheel_error = ts.errors.wheel;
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

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_model::Data;
    use aerobot_model::aerobot::sitting_pose;
    use aerobot_process::load_aerobot;

    fn node() -> (ControllerNode, [f64; 9]) {
        let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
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
            let (cmd, _) = node.update(&estimate(k, k - 1, q)).unwrap();
            assert_eq!(cmd.header.seq, k, "commands are numbered from 1");
        }
        assert_eq!(node.resyncs, 0);
        // The estimator restarted: its seq is 1 again; the robot sagged meanwhile.
        let mut sagged = q;
        sagged[5] -= 0.02;
        let (cmd, _) = node.update(&estimate(1, 60, sagged)).unwrap();
        assert_eq!(node.resyncs, 1);
        assert_eq!(cmd.control_mode(), Ok(ControlMode::Hold));
        let sup = node.supervisor.as_ref().unwrap();
        assert_eq!(sup.hold_pose(), &sagged, "holds the pose it is in now");
        // The same estimate again (checked twice per tick) is not a second resync.
        assert!(!node.resync_if_needed(&estimate(1, 60, sagged)));
        // Continuous estimates: nothing; a jump of more than 5 ms of sim time: resync.
        node.update(&estimate(2, 61, sagged)).unwrap();
        node.update(&estimate(3, 66, sagged)).unwrap();
        assert_eq!(node.resyncs, 1, "5 ms is within the gap");
        node.update(&estimate(4, 72, sagged)).unwrap();
        assert_eq!(node.resyncs, 2);
    }

    /// `PlanStart::Rest` (the default): a motion from `hold` asks for a plan from rest,
    /// whatever noise the estimate's velocities and accelerations carry; a re-plan keeps the
    /// measured state. `PlanStart::Measured` always sends the measured state.
    #[test]
    fn a_motion_from_hold_plans_from_rest_with_plan_start_rest() {
        use aerobot_msgs::MotionTarget;
        for start in [PlanStart::Measured, PlanStart::Rest] {
            let (mut node, q) = node();
            node.set_plan_start(start);
            node.update(&estimate(1, 0, q)).unwrap();
            let motion = MotionCommand {
                id: 7,
                target: MotionTarget::Stand.into(),
                method: MotionMethod::To.into(),
                at_sim_ns: 1_000_000,
                ..MotionCommand::default()
            };
            node.queue_motion(motion);
            let mut e = estimate(2, 1, q);
            e.v[aerobot_msgs::idx::THIGH] = 0.004;
            e.a[aerobot_msgs::idx::THIGH] = 2.5;
            let r = node.due_request(&e).unwrap();
            assert_eq!(r.q0, q, "{start:?}: the measured pose");
            let (v0, a0) = match start {
                PlanStart::Measured => (e.v, e.a),
                PlanStart::Rest => ([0.0; 9], [0.0; 9]),
            };
            assert_eq!((r.v0, r.a0), (v0, a0), "{start:?}");
            // A re-plan (after a push) starts from the moving state in either mode.
            node.awaiting = None;
            node.replan = Some((motion, q));
            let r = node.due_request(&e).unwrap();
            assert_eq!((r.v0, r.a0), (e.v, e.a), "{start:?}: a re-plan");
        }
    }

    /// The status carries the references by name: holding, the desired configuration is the
    /// hold pose, the desired COM its COM at rest, and the joint errors `q_desired − q`.
    #[test]
    fn the_status_publishes_the_references_it_tracks() {
        let (mut node, q) = node();
        node.update(&estimate(1, 0, q)).unwrap();
        let mut moved = q;
        moved[aerobot_msgs::idx::THIGH] += 0.01;
        let (_, st) = node.update(&estimate(2, 1, moved)).unwrap();
        assert_eq!(st.mode, ControlMode::Hold as u32);
        assert_eq!(st.q_desired, q, "holds the first pose");
        assert_eq!(st.progress, 1.0);
        let mut data = Data::new(&node.model);
        let com = aerobot_model::center_of_mass_position(&node.model, &mut data, &q);
        assert!(
            (st.com_desired[0] - com.x).abs() < 1e-12,
            "{:?}",
            st.com_desired
        );
        assert!(
            (st.com_desired[1] - com.y).abs() < 1e-12,
            "{:?}",
            st.com_desired
        );
        assert_eq!(st.com_velocity_desired, [0.0, 0.0], "at rest");
        assert!(
            (st.joint_error[1] + 0.01).abs() < 1e-12,
            "{:?}",
            st.joint_error
        );
        assert_eq!(st.joint_error[0], 0.0);
        assert_eq!(st.joint_error[2], 0.0);
        assert_eq!(st.com_error, [0.0, 0.0], "no TSID tick");
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod safe_mode_tests {
    use super::*;
    use aerobot_model::Data;
    use aerobot_model::aerobot::sitting_pose;
    use aerobot_process::load_aerobot;

    fn estimate(seq: u64, q: [f64; 9], safe: bool) -> StateEstimate {
        let mut e = StateEstimate {
            q,
            ..StateEstimate::default()
        };
        e.header.seq = seq;
        e.header.sim_time_ns = seq * 1_000_000;
        e.header.source_seq = seq + 1;
        if safe {
            e.flags |= estimate_flags::PHYSICS_SAFE_MODE;
        }
        e
    }

    #[test]
    fn while_the_physics_stops_the_robot_the_hold_pose_follows_it() {
        let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
        let (model, contacts) = load_aerobot(&path).unwrap();
        let q = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
        let mut node = ControllerNode::new(model, contacts, SupervisorSettings::default());
        node.update(&estimate(1, q, false)).unwrap();
        let hold = |n: &ControllerNode| *n.supervisor.as_ref().unwrap().hold_pose();
        assert_eq!(hold(&node), q);
        // The drivers brake the robot: within the tolerance the hold stays, beyond it follows.
        let mut moved = q;
        moved[5] += 0.5 * SAFE_MODE_HOLD_TOLERANCE;
        node.update(&estimate(2, moved, true)).unwrap();
        assert_eq!(hold(&node), q, "a robot that has not moved keeps its hold");
        moved[5] += SAFE_MODE_HOLD_TOLERANCE;
        node.update(&estimate(3, moved, true)).unwrap();
        assert_eq!(hold(&node), moved, "the hold follows the braked robot");
        // Out of safe mode the hold pose stays where the stop ended.
        let mut later = moved;
        later[5] += 0.1;
        node.update(&estimate(4, later, false)).unwrap();
        assert_eq!(hold(&node), moved);
        assert_eq!(node.resyncs, 0, "no resynchronisation needed");
    }
}
