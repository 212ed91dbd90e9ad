//! A synthetic run whose metrics are known by construction.
#![allow(dead_code, clippy::unwrap_used)]

use aerobot_analysis::RecordingView;
use aerobot_model::aerobot::{BASE_Z, NQ, sitting_pose};
use aerobot_model::{ContactModel, Data, LoadOptions, Model, model_from_str};
use aerobot_msgs::*;

pub const AEROBOT_URDF: &str = include_str!("../../../../launch/aerobot.urdf");

pub fn aerobot() -> Model {
    model_from_str(AEROBOT_URDF, "launch/aerobot.urdf", &LoadOptions::default()).unwrap()
}

/// The sitting pose (torso exactly upright: pitch + thigh + torso = 0).
pub fn sitting(model: &Model) -> [f64; NQ] {
    let contacts = ContactModel::aerobot(model).unwrap();
    sitting_pose(model, &contacts, &mut Data::new(model)).unwrap()
}

pub const MS: u64 = 1_000_000;

/// `n` ticks of 1 ms (tick `k` at `k` ms, sensor seq `k + 1`): sitting still, both contacts
/// loaded (wheel 300 N, castor 160 N), COM x = -0.10, ZMP = COM x, support [-0.40, 0.02],
/// controller in hold with solve times 1..=100 µs cycling, no motion, no push.
#[derive(Debug, Clone)]
pub struct Run {
    pub sensor: Vec<SensorSample>,
    pub estimate: Vec<StateEstimate>,
    pub status: Vec<ControllerStatus>,
    pub motion: Vec<MotionCommand>,
    pub plan_request: Vec<PlanRequest>,
    pub plan: Vec<Plan>,
}

impl Run {
    pub fn still(model: &Model, n: usize) -> Run {
        let q = sitting(model);
        let mut run = Run {
            sensor: Vec::with_capacity(n),
            estimate: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
            motion: Vec::new(),
            plan_request: Vec::new(),
            plan: Vec::new(),
        };
        for k in 0..n {
            let t = k as u64 * MS;
            let mut s = SensorSample {
                q,
                contact_force: [300.0, 5.0, 160.0],
                contact_flags: contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT,
                tau_applied: [1.0, -20.0, 100.0, 10.0, 0.5, 0.5],
                ..Default::default()
            };
            s.header.seq = k as u64 + 1;
            s.header.sim_time_ns = t;
            let mut e = StateEstimate {
                q,
                com: [-0.10, 0.53],
                zmp_x: -0.10,
                support: [-0.40, 0.02],
                contact_flags: s.contact_flags,
                flags: estimate_flags::VALID | estimate_flags::ZMP_INSIDE_SUPPORT,
                ..Default::default()
            };
            e.header.seq = k as u64 + 1;
            e.header.sim_time_ns = t;
            e.header.source_seq = s.header.seq;
            let mut c = ControllerStatus {
                mode: ControlMode::Hold.into(),
                solve_time_ns: (k as u64 % 100 + 1) * 1000,
                ..Default::default()
            };
            c.header.sim_time_ns = t;
            c.header.seq = k as u64;
            run.sensor.push(s);
            run.estimate.push(e);
            run.status.push(c);
        }
        run
    }

    pub fn view(&self) -> RecordingView<'_> {
        RecordingView {
            sensor: &self.sensor,
            estimate: &self.estimate,
            controller_status: &self.status,
            motion: &self.motion,
            plan_request: &self.plan_request,
            plan: &self.plan,
        }
    }

    /// A `to` stand-up commanded at tick `at`, requested and planned at the same tick, tracked
    /// (mode track-to) from tick `at + 1` to `at + ramp`: the base rises linearly by `rise` m
    /// over ticks `at + 1 ..= at + ramp` and stays. The plan's final pose is the risen pose.
    pub fn stand_up(&mut self, at: usize, ramp: usize, rise: f64, joint_error: f64) {
        let q0 = self.sensor[at].q;
        for k in at + 1..self.sensor.len() {
            let frac = ((k - at) as f64 / ramp as f64).min(1.0);
            self.sensor[k].q[BASE_Z] = q0[BASE_Z] + rise * frac;
            if k <= at + ramp {
                self.status[k].mode = ControlMode::TrackTo.into();
                self.status[k].joint_error[0] = joint_error;
            }
        }
        let t = at as u64 * MS;
        let mut m = MotionCommand {
            id: 7,
            target: MotionTarget::Stand.into(),
            method: MotionMethod::To.into(),
            profile: ProfileName::Slow.into(),
            at_sim_ns: t,
            ..Default::default()
        };
        m.header.seq = 1;
        self.motion.push(m);
        let mut r = PlanRequest {
            id: 1,
            target: m.target,
            method: m.method,
            profile: m.profile,
            q0,
            ..Default::default()
        };
        r.header.sim_time_ns = t;
        self.plan_request.push(r);
        let mut qn = q0;
        qn[BASE_Z] += rise;
        let mut p = Plan {
            id: 1,
            status: PlanStatus::Ok.into(),
            kind: PlanKind::Joint.into(),
            duration: ramp as f64 * 1e-3,
            q0,
            qn,
            ..Default::default()
        };
        p.header.sim_time_ns = t;
        self.plan.push(p);
    }

    /// A push of `fx` N applied on ticks `from..to` (request id `id`).
    pub fn push(&mut self, from: usize, to: usize, fx: f64, id: u32) {
        for s in &mut self.sensor[from..to] {
            s.disturbance = AppliedDisturbance {
                force: [fx, 0.0],
                point: [0.0, 0.9],
                active: 1,
                id,
            };
        }
    }
}
