//! [`Outlet`]: every channel of a recording on one Foxglove [`Context`], and the one code path
//! that logs a sample to them. The MCAP file and the live view are two contexts with an outlet
//! each (the file at the full rate, the live view decimated); whatever sinks a context has
//! (an MCAP writer, a WebSocket server) receive the same messages.

use std::sync::Arc;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate, Timestamp};
use foxglove::{Channel, Context, PartialMetadata, RawChannel, Schema};

use crate::messages::{Sample, Topic};
use crate::proto::records;
use crate::visual::Visuals;

/// Channel of the robot's transforms (`foxglove.FrameTransforms`).
pub const TF_TOPIC: &str = "/tf";
/// Channel of the markers (`foxglove.SceneUpdate`).
pub const SCENE_TOPIC: &str = "/scene";
/// Channel of the URDF text (`std_msgs/String`, JSON `{"data": URDF}`, which Foxglove's URDF
/// layer reads from a topic).
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
/// Channel of the processes' log lines (`foxglove.Log`).
pub const LOG_TOPIC: &str = "/log";
/// Message encoding of the stack's topics.
pub const MESSAGE_ENCODING: &str = "protobuf";
/// Channel metadata key holding the wire type name (`aerobot::SensorSample`).
pub const META_TYPE_NAME: &str = "aerobot.type_name";
/// Channel metadata key holding [`aerobot_msgs::layout_hash`] (16 hex digits) of the
/// writer's build.
pub const META_LAYOUT_HASH: &str = "aerobot.layout_hash";

/// Every channel of a recording on one context.
pub struct Outlet {
    sensor: Channel<records::SensorSample>,
    estimate: Channel<records::StateEstimate>,
    command: Channel<records::ActuatorCommand>,
    disturbance: Channel<records::Disturbance>,
    controller_status: Channel<records::ControllerStatus>,
    heartbeat: Channel<records::Heartbeat>,
    plan_request: Channel<records::PlanRequest>,
    plan: Channel<records::Plan>,
    motion: Channel<records::MotionCommand>,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    robot_description: Arc<RawChannel>,
    log: Channel<Log>,
}

impl core::fmt::Debug for Outlet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Outlet").finish_non_exhaustive()
    }
}

fn at(ns: u64) -> PartialMetadata {
    PartialMetadata::with_log_time(ns)
}

fn stack_channel<T: foxglove::Encode>(ctx: &Arc<Context>, topic: Topic) -> Channel<T> {
    let layout = format!("{:016x}", aerobot_msgs::layout_hash());
    ctx.channel_builder(topic.channel())
        .add_metadata(META_TYPE_NAME, topic.type_name())
        .add_metadata(META_LAYOUT_HASH, &layout)
        .build::<T>()
}

/// The JSON Schema of `/robot_description`'s `{"data": "<URDF>"}`.
const STRING_SCHEMA: &[u8] =
    br#"{"type":"object","properties":{"data":{"type":"string","description":"URDF text"}}}"#;

impl Outlet {
    /// Creates the channels on `ctx`.
    pub fn new(ctx: &Arc<Context>) -> Self {
        // `build_raw` fails only without a message encoding, which is given.
        let robot_description = ctx
            .channel_builder(ROBOT_DESCRIPTION_TOPIC)
            .message_encoding("json")
            .schema(Schema::new("std_msgs/String", "jsonschema", STRING_SCHEMA))
            .build_raw();
        Outlet {
            sensor: stack_channel(ctx, Topic::Sensor),
            estimate: stack_channel(ctx, Topic::Estimate),
            command: stack_channel(ctx, Topic::Command),
            disturbance: stack_channel(ctx, Topic::Disturbance),
            controller_status: stack_channel(ctx, Topic::ControllerStatus),
            heartbeat: stack_channel(ctx, Topic::Heartbeat),
            plan_request: stack_channel(ctx, Topic::PlanRequest),
            plan: stack_channel(ctx, Topic::Plan),
            motion: stack_channel(ctx, Topic::Motion),
            tf: ctx.channel_builder(TF_TOPIC).build(),
            scene: ctx.channel_builder(SCENE_TOPIC).build(),
            robot_description: robot_description
                .unwrap_or_else(|_| unreachable!("the message encoding is set")),
            log: ctx.channel_builder(LOG_TOPIC).build(),
        }
    }

    /// Logs `sample` on its topic at its sim time; with `visuals`, a sensor sample updates the
    /// true pose and an estimate also logs `/tf` (both trees) and, if `scene` is due, `/scene`.
    pub fn log_sample(&self, sample: &Sample, visuals: Option<&mut Visuals>, scene: bool) {
        let t = at(sample.header().sim_time_ns);
        match sample {
            Sample::Sensor(s) => {
                self.sensor.log_with_meta(&s.into(), t);
                if let Some(v) = visuals {
                    v.truth(s);
                }
            }
            Sample::Estimate(e) => {
                self.estimate.log_with_meta(&e.into(), t);
                if let Some(v) = visuals {
                    self.tf.log_with_meta(v.estimate(e), t);
                    if scene {
                        self.scene.log_with_meta(v.scene(e), t);
                    }
                }
            }
            Sample::Command(s) => self.command.log_with_meta(&s.into(), t),
            Sample::Disturbance(s) => self.disturbance.log_with_meta(&s.into(), t),
            Sample::ControllerStatus(s) => self.controller_status.log_with_meta(&s.into(), t),
            Sample::Heartbeat(s) => self.heartbeat.log_with_meta(&s.into(), t),
            Sample::PlanRequest(s) => self.plan_request.log_with_meta(&s.into(), t),
            Sample::Plan(s) => self.plan.log_with_meta(&(&**s).into(), t),
            Sample::Motion(s) => self.motion.log_with_meta(&s.into(), t),
        }
    }

    /// Logs the URDF text on `/robot_description` at `t_ns`.
    pub fn log_robot_description(&self, urdf: &str, t_ns: u64) {
        let body = serde_json::json!({ "data": urdf }).to_string();
        self.robot_description
            .log_with_meta(body.as_bytes(), at(t_ns));
    }

    /// Logs one line on `/log`.
    pub fn log_line(&self, line: &Log, t_ns: u64) {
        self.log.log_with_meta(line, at(t_ns));
    }

    /// Whether any sink (an MCAP file, a connected live client) takes `/tf`.
    pub fn has_sinks(&self) -> bool {
        self.tf.has_sinks() || self.sensor.has_sinks()
    }
}

/// A [`Timestamp`] of `ns` since the start of the run (or since the epoch).
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// Decodes a `/log` message body.
pub fn decode_log(body: &[u8]) -> Result<Log, crate::visual::ProtoDecodeError> {
    <Log as foxglove::Decode>::decode(body)
        .map_err(|e| crate::visual::ProtoDecodeError(e.to_string()))
}
