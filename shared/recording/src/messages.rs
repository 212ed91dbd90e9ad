//! The JSON description of every wire sample (see [`crate::codec`]) and the recorded topics.

use aerobot_msgs::{
    ActuatorCommand, AppliedDisturbance, ControllerStatus, Disturbance, Header, Heartbeat,
    MotionCommand, PLAN_COEFFS, PLAN_JOINTS, Plan, PlanRequest, SensorSample, StateEstimate,
    WireMessage, topics,
};

use crate::codec::{JsonField, json_struct, text};

json_struct!(Header, "aerobot.Header", skip [], {
    seq: "sequence number assigned by the publisher (1 = first sample of a run)",
    sim_time_ns: "simulation time the sample refers to, ns since the start of the run",
    source_seq: "seq of the sample this one answers (0 = none)",
    wall_ns: "CLOCK_MONOTONIC at publication, ns",
});

json_struct!(AppliedDisturbance, "aerobot.AppliedDisturbance", skip [], {
    force: "applied force in the world frame [f_x, f_z], N",
    point: "application point in the world frame [x, z], m",
    active: "1 while a disturbance is applied",
    id: "id of the Disturbance request being applied (0 = none)",
});

json_struct!(SensorSample, "aerobot.SensorSample", skip [_pad0, _pad1], {
    header: "common header; source_seq = seq of the command applied during this tick",
    q: "generalised positions [base_x, base_z, base_pitch, wheel, stabiliser, thigh, torso, left_shoulder, right_shoulder], m / rad",
    v: "generalised velocities, m/s / rad/s",
    tau_applied: "joint torques applied after saturation [wheel, stabiliser, thigh, torso, left_shoulder, right_shoulder], N m",
    contact_force: "contact forces [wheel f_z, wheel f_x, castor f_z], N",
    contact_flags: "bits: 1 wheel in contact, 2 castor in contact, 4 wheel slipping",
    disturbance: "disturbance applied during this tick",
    status_flags: "bits: 1 safe mode, 2 command missing, 4 command rejected",
    missed_commands: "ticks since start without a fresh command",
    rejected_commands: "commands rejected since start",
    q_true: "ground truth: the simulated robot's generalised positions (q is what the sensors read), m / rad",
    v_true: "ground truth: the simulated robot's generalised velocities, m/s / rad/s",
    com_true: "ground truth: the simulated robot's centre of mass [x, z], m",
    zmp_true: "ground truth: centre of pressure of the contact forces, world x, m",
});

json_struct!(StateEstimate, "aerobot.StateEstimate", skip [], {
    header: "common header; source_seq = seq of the SensorSample it was computed from",
    q: "estimated generalised positions, m / rad",
    v: "estimated generalised velocities, m/s / rad/s",
    a: "estimated generalised accelerations, m/s^2 / rad/s^2",
    com: "whole-body centre of mass in the world frame [x, z], m",
    com_vel: "COM velocity [x, z], m/s",
    com_acc: "COM acceleration [x, z], m/s^2",
    zmp_x: "zero-moment point on the ground, world x, m",
    support: "support interval [x_min (castor), x_max (wheel)], world x, m",
    contact_force: "estimated contact forces [wheel f_z, wheel f_x, castor f_z], N",
    contact_flags: "bits: 1 wheel in contact, 2 castor in contact, 4 wheel slipping",
    flags: "bits: 1 valid, 2 ZMP inside support, 4 extrapolated, 8 observer valid",
    external_force: "observer's external generalized force estimate [NV], N / N m (base x = horizontal force)",
    push_estimate: "observer's estimate as a force at the hip [f_x, f_z], N",
});

json_struct!(ActuatorCommand, "aerobot.ActuatorCommand", skip [], {
    header: "common header; source_seq = seq of the sensor sample the command answers",
    tau: "desired joint torques [wheel, stabiliser, thigh, torso, left_shoulder, right_shoulder], N m",
    mode: "ControlMode: 0 hold, 1 track-to, 2 track-com, 3 fallback",
    flags: "reserved command flags",
});

json_struct!(Disturbance, "aerobot.Disturbance", skip [_pad], {
    header: "common header",
    id: "request id, echoed in SensorSample.disturbance.id",
    profile: "DisturbanceProfile: 0 step, 1 ramp, 2 sine, 3 impulse",
    link with text: "URDF link the force acts on",
    point: "application point in the link frame [x, z], m",
    force: "peak force in the world frame [f_x, f_z], N",
    start: "StartMode: 0 at absolute sim time, 1 after receipt",
    start_ns: "start: absolute sim time or delay after receipt, ns",
    duration_ns: "how long the force acts, ns",
    frequency_hz: "frequency of the sine profile, Hz",
});

json_struct!(ControllerStatus, "aerobot.ControllerStatus", skip [_pad], {
    header: "common header; source_seq = seq of the estimate answered",
    mode: "ControlMode: 0 hold, 1 track-to, 2 track-com, 3 fallback",
    qp_status: "QP solver status code (0 = solved)",
    solve_time_ns: "QP solve wall time, ns",
    iterations: "QP solver iterations",
    active_set_size: "number of active inequality constraints",
    com_desired: "desired COM [x, z]: TSID's reference on track-com ticks, the COM of q_desired otherwise, m",
    com_velocity_desired: "desired COM velocity [x, z], m/s",
    com_error: "TSID's COM error [x, z] (reference - estimate), m; 0 on other ticks",
    torso_error: "TSID's torso-angle error, rad; 0 on other ticks",
    posture_error: "TSID's largest posture error, rad; 0 on other ticks",
    wheel_error: "TSID's wheel-angle error, rad; 0 on other ticks",
    progress: "progress of the current motion in [0, 1] (1 when holding)",
    q_desired: "desired configuration [NQ] (hold pose, plan state or posture reference), m / rad",
    joint_error: "q_desired - q of stabiliser, thigh, torso, rad",
    active_constraints: "bitmask of active constraints",
    flags: "bits: 1 fallback, 2 non-finite rejected, 4 overrun, 8 re-planned after a push",
    disturbance: "push response: 0 nominal, 1 pushed (wheel yields), 2 braking",
    pushes: "pushes detected since start",
    shift_x: "distance pushes rolled the robot since the motion or hold began, m",
});

json_struct!(Heartbeat, "aerobot.Heartbeat", skip [], {
    header: "common header (seq counts heartbeats)",
    process: "ProcessId: 0 physics, 1 estimator, 2 controller, 3 planner, 4 recorder, 5 disturb",
    state: "ProcessState: 0 starting, 1 running, 2 degraded, 3 stopping",
});

json_struct!(MotionCommand, "aerobot.MotionCommand", skip [], {
    header: "common header",
    id: "caller's id of the motion",
    target: "MotionTarget: 0 stand, 1 sit, 2 height, 3 pose (qn)",
    method: "MotionMethod: 0 TO, 1 TSID, 2 TSID improved",
    profile: "ProfileName: 0 slow, 1 fast",
    height: "hip height for the height target, m",
    at_sim_ns: "start at this simulated time, ns (0 = on receipt)",
});

json_struct!(PlanRequest, "aerobot.PlanRequest", skip [], {
    header: "common header; source_seq = the estimate the state comes from",
    id: "request id, echoed by the plan",
    target: "MotionTarget: 0 stand, 1 sit, 2 height, 3 pose (qn)",
    method: "MotionMethod: 0 TO, 1 TSID, 2 TSID improved",
    profile: "ProfileName: 0 slow, 1 fast",
    height: "hip height for the height target, m",
    q0: "start configuration",
    v0: "start velocity",
    a0: "start acceleration",
    qn: "end pose for the pose target",
});

json_struct!(Plan, "aerobot.Plan", skip [_pad], {
    header: "common header",
    id: "id of the request answered",
    status: "PlanStatus: 0 ok, 1 invalid request, 2 infeasible, 3 solver failure",
    kind: "PlanKind: 0 joint plan (coeffs), 1 COM profile (snap)",
    method: "MotionMethod requested",
    duration: "horizon, s",
    coeffs with joint_coeffs: "joint plan: 8 normalised-time polynomial coefficients per TO joint",
    q0: "start configuration",
    qn: "end configuration (the final pose)",
    profile: "COM profile: ProfileName",
    n_segments: "COM profile: number of segments used in snap",
    com_x0: "COM profile: horizontal COM held, m",
    com_z0: "COM profile: start height, m",
    snap: "COM profile: snap per segment, m/s^4",
    iterations: "solver iterations",
    solve_time_ns: "wall time of the solve, ns",
    objective: "objective value",
    worst_ratio: "worst relative bound use on the dense check",
    message with text: "human-readable detail",
});

/// Codec of [`Plan::coeffs`] (`[[f64; PLAN_COEFFS]; PLAN_JOINTS]`): an object with one
/// `PLAN_COEFFS`-array per TO joint, keyed by the joint's name, because Foxglove's schema
/// parser does not accept arrays of arrays. CSV columns `coeffs.thigh[3]`.
pub mod joint_coeffs {
    use super::{JsonField, PLAN_COEFFS, PLAN_JOINTS};
    use crate::codec::FieldError;
    use serde_json::{Map, Value};

    /// Names of the TO joints in the order of the plan's rows.
    pub const JOINTS: [&str; PLAN_JOINTS] = [
        "stabiliser",
        "thigh",
        "torso",
        "left_shoulder",
        "right_shoulder",
    ];

    type Coeffs = [[f64; PLAN_COEFFS]; PLAN_JOINTS];

    /// Encodes the rows as `{"stabiliser": [..], ...}`.
    pub fn to_json(c: &Coeffs) -> Value {
        let mut m = Map::new();
        for (name, row) in JOINTS.iter().zip(c) {
            m.insert((*name).to_owned(), row.to_json());
        }
        Value::Object(m)
    }

    /// Decodes what [`to_json`] wrote.
    pub fn from_json(value: &Value) -> Result<Coeffs, FieldError> {
        let obj = value
            .as_object()
            .ok_or_else(|| FieldError::new("an object with one array per TO joint", value))?;
        let mut out = [[0.0; PLAN_COEFFS]; PLAN_JOINTS];
        for (name, row) in JOINTS.iter().zip(out.iter_mut()) {
            let v = obj.get(*name).ok_or_else(|| FieldError {
                path: (*name).to_owned(),
                expected: "the field to be present",
                found: "no such key".to_owned(),
            })?;
            *row = <[f64; PLAN_COEFFS]>::from_json(v).map_err(|e| e.within_field(name))?;
        }
        Ok(out)
    }

    /// An object schema with one fixed-length number array per joint.
    pub fn schema(c: &Coeffs) -> Value {
        let mut props = Map::new();
        for (name, row) in JOINTS.iter().zip(c) {
            props.insert((*name).to_owned(), row.schema());
        }
        let mut m = Map::new();
        m.insert("type".to_owned(), Value::from("object"));
        m.insert("properties".to_owned(), Value::Object(props));
        m.insert("required".to_owned(), Value::from(JOINTS.to_vec()));
        Value::Object(m)
    }

    /// `coeffs.<joint>[i]`.
    pub fn columns(c: &Coeffs, prefix: &str, out: &mut Vec<String>) {
        for (name, row) in JOINTS.iter().zip(c) {
            row.columns(&format!("{prefix}.{name}"), out);
        }
    }

    /// Row by row.
    pub fn cells(c: &Coeffs, out: &mut Vec<String>) {
        for row in c {
            row.cells(out);
        }
    }
}

/// A sample type recorded on one topic.
pub trait TopicMessage: WireMessage + JsonField + PartialEq {
    /// Its topic.
    const TOPIC: Topic;

    /// Tells apart publishers that share the topic with their own seq numbering (the
    /// heartbeat's process id); 0 on single-publisher topics.
    fn stream_key(&self) -> usize {
        0
    }
}

/// One of the recorded topics (every topic in [`aerobot_msgs::topics::ALL`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// [`SensorSample`] on [`topics::SENSOR`].
    Sensor = 0,
    /// [`StateEstimate`] on [`topics::ESTIMATE`].
    Estimate = 1,
    /// [`ActuatorCommand`] on [`topics::COMMAND`].
    Command = 2,
    /// [`Disturbance`] on [`topics::DISTURBANCE`].
    Disturbance = 3,
    /// [`ControllerStatus`] on [`topics::CONTROLLER_STATUS`].
    ControllerStatus = 4,
    /// [`Heartbeat`] on [`topics::HEARTBEAT`].
    Heartbeat = 5,
    /// [`PlanRequest`] on [`topics::PLAN_REQUEST`].
    PlanRequest = 6,
    /// [`Plan`] on [`topics::PLAN`].
    Plan = 7,
    /// [`MotionCommand`] on [`topics::MOTION`].
    Motion = 8,
}

/// Number of recorded topics.
pub const TOPIC_COUNT: usize = 9;

impl Topic {
    /// Every topic, in index order.
    pub const ALL: [Topic; TOPIC_COUNT] = [
        Topic::Sensor,
        Topic::Estimate,
        Topic::Command,
        Topic::Disturbance,
        Topic::ControllerStatus,
        Topic::Heartbeat,
        Topic::PlanRequest,
        Topic::Plan,
        Topic::Motion,
    ];

    /// Index into per-topic arrays, `0..TOPIC_COUNT`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The iceoryx2 service name, e.g. `aerobot/sensor`.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Sensor => topics::SENSOR,
            Topic::Estimate => topics::ESTIMATE,
            Topic::Command => topics::COMMAND,
            Topic::Disturbance => topics::DISTURBANCE,
            Topic::ControllerStatus => topics::CONTROLLER_STATUS,
            Topic::Heartbeat => topics::HEARTBEAT,
            Topic::PlanRequest => topics::PLAN_REQUEST,
            Topic::Plan => topics::PLAN,
            Topic::Motion => topics::MOTION,
        }
    }

    /// The MCAP channel topic: the service name with a leading `/`, e.g. `/aerobot/sensor`.
    pub fn channel(self) -> &'static str {
        match self {
            Topic::Sensor => "/aerobot/sensor",
            Topic::Estimate => "/aerobot/estimate",
            Topic::Command => "/aerobot/command",
            Topic::Disturbance => "/aerobot/disturbance",
            Topic::ControllerStatus => "/aerobot/controller_status",
            Topic::Heartbeat => "/aerobot/heartbeat",
            Topic::PlanRequest => "/aerobot/plan_request",
            Topic::Plan => "/aerobot/plan",
            Topic::Motion => "/aerobot/motion",
        }
    }

    /// The topic whose MCAP channel is `channel`.
    pub fn from_channel(channel: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.channel() == channel)
    }

    /// File stem of the topic's CSV export: the service name without `aerobot/`.
    pub fn csv_stem(self) -> &'static str {
        let name = self.name();
        name.strip_prefix("aerobot/").unwrap_or(name)
    }

    /// The wire type name, e.g. `aerobot::SensorSample`.
    pub fn type_name(self) -> &'static str {
        match self {
            Topic::Sensor => SensorSample::TYPE_NAME,
            Topic::Estimate => StateEstimate::TYPE_NAME,
            Topic::Command => ActuatorCommand::TYPE_NAME,
            Topic::Disturbance => Disturbance::TYPE_NAME,
            Topic::ControllerStatus => ControllerStatus::TYPE_NAME,
            Topic::Heartbeat => Heartbeat::TYPE_NAME,
            Topic::PlanRequest => PlanRequest::TYPE_NAME,
            Topic::Plan => Plan::TYPE_NAME,
            Topic::Motion => MotionCommand::TYPE_NAME,
        }
    }

    /// The MCAP schema name, e.g. `aerobot.SensorSample`.
    pub fn schema_name(self) -> String {
        self.type_name().replace("::", ".")
    }

    /// The JSON Schema of the topic's samples.
    pub fn json_schema(self) -> serde_json::Value {
        let mut schema = match self {
            Topic::Sensor => SensorSample::default().schema(),
            Topic::Estimate => StateEstimate::default().schema(),
            Topic::Command => ActuatorCommand::default().schema(),
            Topic::Disturbance => Disturbance::default().schema(),
            Topic::ControllerStatus => ControllerStatus::default().schema(),
            Topic::Heartbeat => Heartbeat::default().schema(),
            Topic::PlanRequest => PlanRequest::default().schema(),
            Topic::Plan => Plan::default().schema(),
            Topic::Motion => MotionCommand::default().schema(),
        };
        if let Some(o) = schema.as_object_mut() {
            o.insert(
                "$schema".to_owned(),
                serde_json::Value::from("https://json-schema.org/draft/2020-12/schema"),
            );
            o.insert(
                "description".to_owned(),
                serde_json::Value::from(format!(
                    "{} recorded from {}. Non-finite numbers are written as the strings \
                     \"NaN\", \"Infinity\", \"-Infinity\".",
                    self.type_name(),
                    self.name()
                )),
            );
        }
        schema
    }

    /// The flattened CSV column names of the topic's samples.
    pub fn csv_columns(self) -> Vec<String> {
        let mut cols = Vec::new();
        match self {
            Topic::Sensor => SensorSample::default().columns("", &mut cols),
            Topic::Estimate => StateEstimate::default().columns("", &mut cols),
            Topic::Command => ActuatorCommand::default().columns("", &mut cols),
            Topic::Disturbance => Disturbance::default().columns("", &mut cols),
            Topic::ControllerStatus => ControllerStatus::default().columns("", &mut cols),
            Topic::Heartbeat => Heartbeat::default().columns("", &mut cols),
            Topic::PlanRequest => PlanRequest::default().columns("", &mut cols),
            Topic::Plan => Plan::default().columns("", &mut cols),
            Topic::Motion => MotionCommand::default().columns("", &mut cols),
        }
        cols
    }
}

macro_rules! topic_message {
    ($($ty:ty => $topic:ident),* $(,)?) => {
        $(impl TopicMessage for $ty {
            const TOPIC: Topic = Topic::$topic;
        })*
    };
}

topic_message! {
    SensorSample => Sensor,
    StateEstimate => Estimate,
    ActuatorCommand => Command,
    Disturbance => Disturbance,
    ControllerStatus => ControllerStatus,
    PlanRequest => PlanRequest,
    Plan => Plan,
    MotionCommand => Motion,
}

impl TopicMessage for Heartbeat {
    const TOPIC: Topic = Topic::Heartbeat;

    fn stream_key(&self) -> usize {
        self.process as usize
    }
}

/// One received sample of any topic, as it travels from the receiving loop to the writer
/// thread. [`Plan`] (≈ 2.9 kB, a few per run) is boxed so the channel's slots stay the size of
/// the largest 1 kHz sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Sample {
    /// See [`Topic::Sensor`].
    Sensor(SensorSample),
    /// See [`Topic::Estimate`].
    Estimate(StateEstimate),
    /// See [`Topic::Command`].
    Command(ActuatorCommand),
    /// See [`Topic::Disturbance`].
    Disturbance(Disturbance),
    /// See [`Topic::ControllerStatus`].
    ControllerStatus(ControllerStatus),
    /// See [`Topic::Heartbeat`].
    Heartbeat(Heartbeat),
    /// See [`Topic::PlanRequest`].
    PlanRequest(PlanRequest),
    /// See [`Topic::Plan`].
    Plan(Box<Plan>),
    /// See [`Topic::Motion`].
    Motion(MotionCommand),
}

impl Sample {
    /// The sample's topic.
    pub fn topic(&self) -> Topic {
        match self {
            Sample::Sensor(_) => Topic::Sensor,
            Sample::Estimate(_) => Topic::Estimate,
            Sample::Command(_) => Topic::Command,
            Sample::Disturbance(_) => Topic::Disturbance,
            Sample::ControllerStatus(_) => Topic::ControllerStatus,
            Sample::Heartbeat(_) => Topic::Heartbeat,
            Sample::PlanRequest(_) => Topic::PlanRequest,
            Sample::Plan(_) => Topic::Plan,
            Sample::Motion(_) => Topic::Motion,
        }
    }

    /// The sample's header.
    pub fn header(&self) -> &Header {
        match self {
            Sample::Sensor(s) => &s.header,
            Sample::Estimate(s) => &s.header,
            Sample::Command(s) => &s.header,
            Sample::Disturbance(s) => &s.header,
            Sample::ControllerStatus(s) => &s.header,
            Sample::Heartbeat(s) => &s.header,
            Sample::PlanRequest(s) => &s.header,
            Sample::Plan(s) => &s.header,
            Sample::Motion(s) => &s.header,
        }
    }

    /// The JSON message body.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Sample::Sensor(s) => s.to_json(),
            Sample::Estimate(s) => s.to_json(),
            Sample::Command(s) => s.to_json(),
            Sample::Disturbance(s) => s.to_json(),
            Sample::ControllerStatus(s) => s.to_json(),
            Sample::Heartbeat(s) => s.to_json(),
            Sample::PlanRequest(s) => s.to_json(),
            Sample::Plan(s) => s.to_json(),
            Sample::Motion(s) => s.to_json(),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn topics_match_the_wire_topic_list() {
        let names: Vec<&str> = Topic::ALL.iter().map(|t| t.name()).collect();
        assert_eq!(names, topics::ALL.to_vec());
        for (i, t) in Topic::ALL.iter().enumerate() {
            assert_eq!(t.index(), i);
            assert_eq!(t.channel(), format!("/{}", t.name()));
            assert_eq!(Topic::from_channel(t.channel()), Some(*t));
        }
        assert_eq!(Topic::Sensor.csv_stem(), "sensor");
        assert_eq!(Topic::ControllerStatus.csv_stem(), "controller_status");
        assert_eq!(Topic::from_channel("aerobot/sensor"), None);
    }

    /// Checks the subset of JSON Schema Foxglove's parser accepts: objects with `properties`,
    /// every property with one `type` string, arrays of scalars or objects only.
    fn check_foxglove_compatible(schema: &serde_json::Value, path: &str) {
        assert_eq!(schema["type"], "object", "{path}");
        let props = schema["properties"].as_object().unwrap();
        assert!(!props.is_empty(), "{path}");
        for (name, p) in props {
            let at = format!("{path}.{name}");
            match p["type"].as_str() {
                Some("number" | "integer" | "string" | "boolean") => {}
                Some("object") => check_foxglove_compatible(p, &at),
                Some("array") => match p["items"]["type"].as_str() {
                    Some("number" | "integer" | "string" | "boolean") => {}
                    Some("object") => check_foxglove_compatible(&p["items"], &at),
                    other => panic!("{at}: array items of type {other:?}"),
                },
                other => panic!("{at}: type {other:?}"),
            }
        }
    }

    #[test]
    fn every_schema_is_in_the_foxglove_subset_and_lists_every_column() {
        for t in Topic::ALL {
            let schema = t.json_schema();
            check_foxglove_compatible(&schema, t.name());
            assert_eq!(schema["title"], t.schema_name());
            let cols = t.csv_columns();
            assert!(cols.iter().all(|c| !c.contains("_pad")), "{t:?}");
            let unique: std::collections::BTreeSet<_> = cols.iter().collect();
            assert_eq!(unique.len(), cols.len(), "{t:?}: duplicate columns");
        }
        let sensor = Topic::Sensor.json_schema();
        assert_eq!(sensor["properties"]["q"]["maxItems"], 9);
        assert_eq!(
            sensor["properties"]["header"]["properties"]["seq"]["type"],
            "integer"
        );
        let plan = Topic::Plan.json_schema();
        assert_eq!(
            plan["properties"]["coeffs"]["properties"]["thigh"]["maxItems"],
            PLAN_COEFFS
        );
    }

    #[test]
    fn sensor_columns_are_flattened_in_field_order() {
        let cols = Topic::Sensor.csv_columns();
        assert_eq!(
            &cols[..5],
            [
                "header.seq",
                "header.sim_time_ns",
                "header.source_seq",
                "header.wall_ns",
                "q[0]"
            ]
        );
        assert!(cols.contains(&"contact_force[2]".to_owned()));
        assert!(cols.contains(&"disturbance.force[1]".to_owned()));
        assert_eq!(cols.last().map(String::as_str), Some("zmp_true"));
        // 4 header + 9 q + 9 v + 6 tau + 3 lambda + flags + (2+2+1+1) disturbance + status
        // + 2 counters + the truth (9 q + 9 v + 2 COM + 1 ZMP).
        assert_eq!(cols.len(), 4 + 9 + 9 + 6 + 3 + 1 + 6 + 1 + 2 + 21);
        let plan = Topic::Plan.csv_columns();
        assert!(plan.contains(&"coeffs.right_shoulder[7]".to_owned()));
        assert!(plan.contains(&"snap[255]".to_owned()));
    }
}
