//! [`Outlet`]: every channel of a recording on one Foxglove [`Context`], and the one code path
//! that logs a sample to them. The MCAP file and the live view are two contexts with an outlet
//! each (the file at the full rate, the live view decimated); whatever sinks a context has
//! (an MCAP writer, a WebSocket server) receive the same messages.
//!
//! The stack's topics and `/tf` are raw channels with the schema of their SDK type (the
//! derived record's, `foxglove.FrameTransforms`): the outlet encodes each message itself into
//! one reused buffer ([`crate::proto::ProtoEncode`], [`Visuals::encode_tf`]) and logs the bytes.

use std::sync::Arc;

use foxglove::messages::{FrameTransforms, Log, SceneUpdate, Timestamp};
use foxglove::{Channel, Context, PartialMetadata, RawChannel, Schema};

use crate::messages::{Sample, Topic};
use crate::proto::{ProtoEncode, records};
use crate::visual::Visuals;

/// Channel of the robot's transforms (`foxglove.FrameTransforms`).
pub const TF_TOPIC: &str = "/tf";
/// Channel of the transforms that never change (`foxglove.FrameTransforms`, stamped 0):
/// `world` → `truth` and the URDF's fixed joints; logged once at the start of a recording and
/// with the robot description in the live view.
pub const TF_STATIC_TOPIC: &str = "/tf_static";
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
    /// The stack's topics, indexed by [`Topic::index`] (schema: the derived record's).
    stack: [Arc<RawChannel>; crate::TOPIC_COUNT],
    /// `foxglove.FrameTransforms`.
    tf: Arc<RawChannel>,
    /// `foxglove.FrameTransforms`, the fixed ones.
    tf_static: Arc<RawChannel>,
    scene: Channel<SceneUpdate>,
    robot_description: Arc<RawChannel>,
    log: Channel<Log>,
    /// The message being encoded (reused: no allocation once it has grown to the largest).
    buf: Vec<u8>,
}

impl core::fmt::Debug for Outlet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Outlet").finish_non_exhaustive()
    }
}

fn at(ns: u64) -> PartialMetadata {
    PartialMetadata::with_log_time(ns)
}

fn stack_channel<T: foxglove::Encode>(ctx: &Arc<Context>, topic: Topic) -> Arc<RawChannel> {
    let layout = format!("{:016x}", aerobot_msgs::layout_hash());
    ctx.channel_builder(topic.channel())
        .add_metadata(META_TYPE_NAME, topic.type_name())
        .add_metadata(META_LAYOUT_HASH, &layout)
        .build::<T>()
        .into_inner()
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
        let stack = Topic::ALL.map(|t| match t {
            Topic::Sensor => stack_channel::<records::SensorSample>(ctx, t),
            Topic::Estimate => stack_channel::<records::StateEstimate>(ctx, t),
            Topic::Command => stack_channel::<records::ActuatorCommand>(ctx, t),
            Topic::Disturbance => stack_channel::<records::Disturbance>(ctx, t),
            Topic::ControllerStatus => stack_channel::<records::ControllerStatus>(ctx, t),
            Topic::Heartbeat => stack_channel::<records::Heartbeat>(ctx, t),
            Topic::PlanRequest => stack_channel::<records::PlanRequest>(ctx, t),
            Topic::Plan => stack_channel::<records::Plan>(ctx, t),
            Topic::Motion => stack_channel::<records::MotionCommand>(ctx, t),
        });
        Outlet {
            stack,
            tf: ctx
                .channel_builder(TF_TOPIC)
                .build::<FrameTransforms>()
                .into_inner(),
            tf_static: ctx
                .channel_builder(TF_STATIC_TOPIC)
                .build::<FrameTransforms>()
                .into_inner(),
            scene: ctx.channel_builder(SCENE_TOPIC).build(),
            robot_description: robot_description
                .unwrap_or_else(|_| unreachable!("the message encoding is set")),
            log: ctx.channel_builder(LOG_TOPIC).build(),
            buf: Vec::with_capacity(4096),
        }
    }

    /// Logs `sample` on its topic at its sim time; with `visuals`, a sensor sample updates the
    /// true pose and an estimate also logs `/tf` (both trees) and, if `scene` is due, `/scene`.
    /// A channel nobody takes (a live view without clients) costs no encoding.
    pub fn log_sample(&mut self, sample: &Sample, visuals: Option<&mut Visuals>, scene: bool) {
        let t = sample.header().sim_time_ns;
        let channel = &self.stack[sample.topic().index()];
        if channel.has_sinks() {
            self.buf.clear();
            match sample {
                Sample::Sensor(s) => s.encode_proto(&mut self.buf),
                Sample::Estimate(s) => s.encode_proto(&mut self.buf),
                Sample::Command(s) => s.encode_proto(&mut self.buf),
                Sample::Disturbance(s) => s.encode_proto(&mut self.buf),
                Sample::ControllerStatus(s) => s.encode_proto(&mut self.buf),
                Sample::Heartbeat(s) => s.encode_proto(&mut self.buf),
                Sample::PlanRequest(s) => s.encode_proto(&mut self.buf),
                Sample::Plan(s) => s.encode_proto(&mut self.buf),
                Sample::Motion(s) => s.encode_proto(&mut self.buf),
            }
            channel.log_with_meta(&self.buf, at(t));
        }
        let Some(v) = visuals else { return };
        match sample {
            Sample::Sensor(s) => v.truth(s),
            Sample::Estimate(e) => {
                if !(self.tf.has_sinks() || (scene && self.scene.has_sinks())) {
                    return;
                }
                v.estimate(e);
                if self.tf.has_sinks() {
                    self.buf.clear();
                    v.encode_tf(&mut self.buf);
                    self.tf.log_with_meta(&self.buf, at(t));
                }
                if scene {
                    self.scene.log_with_meta(v.scene(e), at(t));
                }
            }
            _ => {}
        }
    }

    /// Logs the fixed transforms of `visuals` on `/tf_static` at `t_ns`.
    pub fn log_tf_static(&mut self, visuals: &Visuals, t_ns: u64) {
        self.buf.clear();
        visuals.encode_tf_static(&mut self.buf);
        self.tf_static.log_with_meta(&self.buf, at(t_ns));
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
        self.tf.has_sinks() || self.stack[Topic::Sensor.index()].has_sinks()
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
