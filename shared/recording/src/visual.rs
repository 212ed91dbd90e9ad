//! The robot in 3D: `/tf` (`foxglove.FrameTransforms`) from the model's forward kinematics and
//! `/scene` (`foxglove.SceneUpdate`) with the COM, the ZMP, the support segment, the contact
//! forces and the push.
//!
//! # Frames
//!
//! * The estimate: `world` → the root link (`shank`, the planar floating base `q[0..3]`) → one
//!   transform per URDF joint, parent link → child link, as `robot_state_publisher` gives
//!   them, so Foxglove's URDF layer (`/robot_description`) draws the robot.
//! * The truth (the sensor sample's `q_true`): the same tree with every frame prefixed `truth/`,
//!   under its own root `truth`, which hangs from `world` by the identity: pick `truth` as
//!   the display frame to see it alone, or `world` to see both.
//!
//! Every transform comes from [`aerobot_model::forward_kinematics`]: a joint's transform is
//! `oMf(parent)⁻¹ · oMf(child)` in the sagittal plane, plus the URDF origin's lateral offset
//! (`y`, which the planar model projects away), so composing the chain from `world` gives back
//! each link's `oMf` exactly (a test checks it to 1e-9).
//!
//! `/tf` is written by [`Visuals::encode_tf`] straight into a reused buffer: the frame names
//! are encoded once in [`Visuals::new`], each message only adds the numbers (every field, so
//! every transform has the same length). That is the same `foxglove.FrameTransforms` message
//! prost would write, less the zero fields prost leaves out, at a sixth of prost's cost
//! (re-encoding 19 frame-name pairs and nested lengths per message was most of the recorder's
//! encoding time); a test decodes it with prost.

use std::collections::{BTreeMap, VecDeque};

use aerobot_model::{Data, LoadOptions, Model, UrdfError, forward_kinematics, model_from_str};
use aerobot_msgs::{SensorSample, StateEstimate, idx};
use foxglove::messages::{
    ArrowPrimitive, Color, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
    line_primitive::Type as LineType,
};

use crate::proto::{put_bytes, put_f64, put_key, put_varint};

/// Frame of the world (the estimate's root).
pub const WORLD_FRAME: &str = "world";
/// Root of the true pose's tree (its frames are `truth/<link>`).
pub const TRUTH_FRAME: &str = "truth";
/// Length of a force arrow per newton, m/N (300 N → 0.3 m).
pub const ARROW_M_PER_N: f64 = 0.001;

/// Failure of [`Visuals::new`].
#[derive(Debug, thiserror::Error)]
pub enum VisualError {
    /// The URDF text is not a model the stack can use.
    #[error("robot description: {0}")]
    Model(#[from] UrdfError),
    /// The URDF text could not be parsed for its joint tree.
    #[error("robot description: {0}")]
    Parse(String),
    /// A URDF link has no frame in the model.
    #[error("robot description: link {0:?} has no model frame")]
    Link(String),
}

struct JointTf {
    parent: usize,
    child: usize,
    /// Lateral offset of the joint origin (URDF `y`), m.
    y: f64,
}

/// One transform of the `/tf` message: its frame names, already encoded, and its numbers.
struct TfSlot {
    /// `parent_frame_id` (field 2) and `child_frame_id` (field 3), encoded.
    names: Vec<u8>,
    parent: String,
    child: String,
    /// The transform's timestamp, ns.
    stamp_ns: u64,
    /// Translation of the child in the parent, m.
    translation: [f64; 3],
    /// Rotation about y of the child in the parent, rad.
    angle: f64,
}

impl TfSlot {
    fn new(parent: &str, child: &str) -> Self {
        let mut names = Vec::with_capacity(4 + parent.len() + child.len());
        put_bytes(&mut names, 2, parent.as_bytes());
        put_bytes(&mut names, 3, child.as_bytes());
        TfSlot {
            names,
            parent: parent.to_owned(),
            child: child.to_owned(),
            stamp_ns: 0,
            translation: [0.0; 3],
            angle: 0.0,
        }
    }

    /// The joint's transform, parent link → child link, from the forward kinematics in `data`:
    /// `oMp⁻¹ · oMc` (the world offset rotated back by the parent's angle) plus the lateral
    /// offset.
    fn set_joint(&mut self, data: &Data, j: &JointTf) {
        let (p, c) = (&data.o_m_f[j.parent], &data.o_m_f[j.child]);
        let w = c.translation - p.translation;
        let d = nalgebra::Vector2::new(p.cos * w.x - p.sin * w.y, p.sin * w.x + p.cos * w.y);
        self.translation = [d.x, j.y, d.y];
        self.angle = c.angle - p.angle;
    }

    /// Seconds and nanoseconds of the timestamp (sim time from 0: u32 seconds last 136 years).
    fn stamp(&self) -> (u64, u64) {
        (self.stamp_ns / 1_000_000_000, self.stamp_ns % 1_000_000_000)
    }

    /// Length of the encoded `foxglove.Timestamp` body.
    fn stamp_len(&self) -> usize {
        let (sec, nsec) = self.stamp();
        2 + varint_len(sec) + varint_len(nsec)
    }

    /// The rotation as the quaternion's `[x, y, z, w]`.
    fn quaternion(&self) -> [f64; 4] {
        let q = quat_y(self.angle);
        [q.x, q.y, q.z, q.w]
    }

    /// Length of the encoded `foxglove.FrameTransform` body.
    fn body_len(&self, q: &[f64; 4]) -> usize {
        2 + self.stamp_len()
            + self.names.len()
            + 2
            + doubles_len(&self.translation)
            + 2
            + doubles_len(q)
    }

    /// Appends the transform as field 1 of a `FrameTransforms`.
    fn encode(&self, buf: &mut Vec<u8>) {
        let q = self.quaternion();
        put_key(buf, 1, 2);
        put_varint(buf, self.body_len(&q) as u64);
        let (sec, nsec) = self.stamp();
        put_key(buf, 1, 2);
        put_varint(buf, self.stamp_len() as u64);
        put_key(buf, 1, 0);
        put_varint(buf, sec);
        put_key(buf, 2, 0);
        put_varint(buf, nsec);
        buf.extend_from_slice(&self.names);
        put_key(buf, 4, 2);
        put_doubles(buf, &self.translation);
        put_key(buf, 5, 2);
        put_doubles(buf, &q);
    }

    /// The transform as the SDK's message type.
    fn message(&self) -> FrameTransform {
        FrameTransform {
            timestamp: Some(stamp(self.stamp_ns)),
            parent_frame_id: self.parent.clone(),
            child_frame_id: self.child.clone(),
            translation: Some(Vector3 {
                x: self.translation[0],
                y: self.translation[1],
                z: self.translation[2],
            }),
            rotation: Some(quat_y(self.angle)),
        }
    }
}

/// Length of a message of `double` fields 1, 2, … holding `values`, the zeros left out as
/// prost leaves them out (`+0.0` only: `-0.0` is written, so its sign survives).
fn doubles_len(values: &[f64]) -> usize {
    9 * values.iter().filter(|v| v.to_bits() != 0).count()
}

/// Appends the length and the body of a message of `double` fields 1, 2, … ([`doubles_len`]).
fn put_doubles(buf: &mut Vec<u8>, values: &[f64]) {
    put_varint(buf, doubles_len(values) as u64);
    for (k, v) in values.iter().enumerate() {
        if v.to_bits() != 0 {
            put_f64(buf, k as u32 + 1, *v);
        }
    }
}

fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Builds the `/tf` and `/scene` messages of every sample; sized once from the URDF (the
/// messages' frame names and entity ids are allocated in [`Visuals::new`] and reused).
pub struct Visuals {
    model: Model,
    data: Data,
    root: usize,
    joints: Vec<JointTf>,
    wheel: Option<usize>,
    castor: Option<usize>,
    /// The `/tf` transforms: the estimate's tree, then the truth's, moving joints only.
    tf: Vec<TfSlot>,
    /// The `/tf_static` transforms: `world` → `truth`, the fixed joints of both trees.
    tf_static: Vec<TfSlot>,
    scene: SceneUpdate,
    /// The push of the estimate being drawn (from its tick's sensor sample): force and point,
    /// or none.
    push: Option<([f64; 2], [f64; 2])>,
    /// Sensor samples not yet matched to an estimate, oldest first: in lockstep the writer
    /// receives the sensor stream in bursts ahead of the estimates, so each estimate takes the
    /// truth and push of *its* tick (same sim time), not the latest sample's. Capacity
    /// [`TRUTH_QUEUE`], reserved once; when full the oldest is dropped.
    truth_queue: VecDeque<Truth>,
}

/// A sensor sample's part in the visuals.
#[derive(Debug, Clone, Copy)]
struct Truth {
    sim_time_ns: u64,
    q: [f64; aerobot_msgs::NQ],
    push: Option<([f64; 2], [f64; 2])>,
}

/// Sensor samples kept waiting for their estimate (4 s at 1 kHz; lockstep bursts measured
/// at ~330).
pub const TRUTH_QUEUE: usize = 4096;

impl core::fmt::Debug for Visuals {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Visuals")
            .field("model", &self.model.name)
            .field("transforms", &self.tf.len())
            .finish_non_exhaustive()
    }
}

fn quat_y(angle: f64) -> Quaternion {
    let (s, c) = (0.5 * angle).sin_cos();
    Quaternion {
        x: 0.0,
        y: s,
        z: 0.0,
        w: c,
    }
}

fn stamp(ns: u64) -> Timestamp {
    // Sim time from 0: fits u32 seconds for 136 years.
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn color(r: f64, g: f64, b: f64) -> Option<Color> {
    Some(Color { r, g, b, a: 1.0 })
}

fn pose(x: f64, z: f64, angle: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y: 0.0, z }),
        orientation: Some(quat_y(angle)),
    })
}

fn sphere(d: f64, c: Option<Color>) -> SpherePrimitive {
    SpherePrimitive {
        pose: pose(0.0, 0.0, 0.0),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color: c,
    }
}

fn arrow(c: Option<Color>) -> ArrowPrimitive {
    ArrowPrimitive {
        pose: pose(0.0, 0.0, 0.0),
        shaft_length: 0.0,
        shaft_diameter: 0.015,
        head_length: 0.04,
        head_diameter: 0.035,
        color: c,
    }
}

fn entity(id: &str) -> SceneEntity {
    SceneEntity {
        frame_id: WORLD_FRAME.to_owned(),
        id: id.to_owned(),
        frame_locked: false,
        ..Default::default()
    }
}

/// Points `a` (an arrow along its pose's +x) from `(x, z)` along `(fx, fz)`; hides it (zero
/// length) for a force below 1 N.
fn aim(a: &mut ArrowPrimitive, x: f64, z: f64, fx: f64, fz: f64) {
    let n = fx.hypot(fz);
    a.shaft_length = if n.is_finite() && n >= 1.0 {
        (n * ARROW_M_PER_N - a.head_length).max(0.0)
    } else {
        0.0
    };
    // R_y(α) maps +x to (cos α, 0, −sin α).
    a.pose = pose(x, z, (-fz).atan2(fx));
}

const SCENE_COM: usize = 0;
const SCENE_ZMP: usize = 1;
const SCENE_SUPPORT: usize = 2;
const SCENE_CONTACTS: usize = 3;
const SCENE_PUSH: usize = 4;

impl Visuals {
    /// Loads `urdf` (the robot description) into the model and sizes the messages.
    pub fn new(urdf: &str) -> Result<Self, VisualError> {
        let model = model_from_str(urdf, "robot_description", &LoadOptions::default())?;
        let robot =
            urdf_rs::read_from_string(urdf).map_err(|e| VisualError::Parse(e.to_string()))?;
        let frame = |name: &str| {
            model
                .frame_id(name)
                .ok_or_else(|| VisualError::Link(name.to_owned()))
        };
        let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let root_name = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .find(|l| !children.contains(l))
            .ok_or_else(|| VisualError::Parse("no root link".to_owned()))?;
        let root = frame(root_name)?;
        // The moving joints go on `/tf` with every estimate, the fixed ones on `/tf_static`.
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut fixed = Vec::new();
        let mut names = vec![(WORLD_FRAME.to_owned(), root_name.to_owned())];
        for j in &robot.joints {
            let tf = JointTf {
                parent: frame(&j.parent.link)?,
                child: frame(&j.child.link)?,
                y: j.origin.xyz[1],
            };
            let pair = (j.parent.link.clone(), j.child.link.clone());
            if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                fixed.push((tf, pair));
            } else {
                joints.push(tf);
                names.push(pair);
            }
        }
        let truth_names = |i: usize, (p, c): &(String, String)| {
            let parent = if i == 0 {
                TRUTH_FRAME.to_owned()
            } else {
                format!("{TRUTH_FRAME}/{p}")
            };
            (parent, format!("{TRUTH_FRAME}/{c}"))
        };
        let mut transforms = Vec::with_capacity(2 * names.len());
        for (p, c) in &names {
            transforms.push(TfSlot::new(p, c));
        }
        for (i, pair) in names.iter().enumerate() {
            let (p, c) = truth_names(i, pair);
            transforms.push(TfSlot::new(&p, &c));
        }
        // The fixed joints' transforms, from any configuration (they do not depend on q).
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &vec![0.0; model.nq()]);
        let mut statics = vec![TfSlot::new(WORLD_FRAME, TRUTH_FRAME)];
        for (j, (p, c)) in &fixed {
            let (parent, child) = truth_names(1, &(p.clone(), c.clone()));
            for (p, c) in [(p.clone(), c.clone()), (parent, child)] {
                let mut slot = TfSlot::new(&p, &c);
                slot.set_joint(&data, j);
                statics.push(slot);
            }
        }
        let mut com = entity("com");
        com.spheres.push(sphere(0.06, color(0.1, 0.35, 0.95)));
        let mut zmp = entity("zmp");
        zmp.spheres.push(sphere(0.04, color(0.9, 0.1, 0.1)));
        let mut support = entity("support");
        support.lines.push(LinePrimitive {
            r#type: LineType::LineStrip as i32,
            pose: pose(0.0, 0.0, 0.0),
            thickness: 0.012,
            scale_invariant: false,
            points: vec![Point3::default(), Point3::default()],
            color: color(0.1, 0.75, 0.2),
            colors: Vec::new(),
            indices: Vec::new(),
        });
        let mut contacts = entity("contact_forces");
        contacts.arrows.push(arrow(color(0.95, 0.6, 0.1)));
        contacts.arrows.push(arrow(color(0.95, 0.6, 0.1)));
        let mut push = entity("push");
        push.arrows.push(arrow(color(0.85, 0.1, 0.75)));
        Ok(Visuals {
            wheel: model.frame_id("drive_wheel"),
            castor: model.frame_id("castor"),
            model,
            data,
            root,
            joints,
            tf: transforms,
            tf_static: statics,
            scene: SceneUpdate {
                deletions: Vec::new(),
                entities: vec![com, zmp, support, contacts, push],
            },
            push: None,
            truth_queue: VecDeque::with_capacity(TRUTH_QUEUE),
        })
    }

    /// The model the transforms come from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of `/tf` transforms of one tree (the root's plus one per moving URDF joint; the
    /// fixed joints are on `/tf_static`).
    pub fn tree_len(&self) -> usize {
        self.joints.len() + 1
    }

    /// Fills the transforms of one tree (`offset` into the message) for `q` at `t_ns`.
    fn fill_tree(&mut self, offset: usize, q: &[f64], t_ns: u64) {
        if q.len() != self.model.nq() || q.iter().any(|v| !v.is_finite()) {
            return;
        }
        forward_kinematics(&self.model, &mut self.data, q);
        let o_m_f = &self.data.o_m_f;
        let root = &o_m_f[self.root];
        let t = &mut self.tf[offset];
        t.stamp_ns = t_ns;
        t.translation = [root.translation.x, 0.0, root.translation.y];
        t.angle = root.angle;
        for (k, j) in self.joints.iter().enumerate() {
            let t = &mut self.tf[offset + 1 + k];
            t.stamp_ns = t_ns;
            t.set_joint(&self.data, j);
        }
    }

    /// Both trees: the estimate's for `e.q` (the first [`Self::tree_len`] transforms), the
    /// truth's (the rest) from the sensor sample of the estimate's tick (the latest one at or
    /// before its sim time; the truth tree is kept as it was if none has arrived yet). Then
    /// [`Self::encode_tf`] writes them, [`Self::frame_transforms`] gives them as a message.
    pub fn estimate(&mut self, e: &StateEstimate) {
        let t = e.header.sim_time_ns;
        // Drop what is older than this tick's sample; keep later ones for later estimates.
        while self.truth_queue.len() > 1 && self.truth_queue[1].sim_time_ns <= t {
            self.truth_queue.pop_front();
        }
        if let Some(truth) = self
            .truth_queue
            .front()
            .copied()
            .filter(|s| s.sim_time_ns <= t)
        {
            self.truth_queue.pop_front();
            let n = self.tree_len();
            self.fill_tree(n, &truth.q, truth.sim_time_ns);
            self.push = truth.push;
        }
        // Last, so `data` holds the estimate's kinematics for [`Self::scene`].
        self.fill_tree(0, &e.q, t);
    }

    /// Appends the `foxglove.FrameTransforms` message of the last [`Self::estimate`] to `buf`.
    pub fn encode_tf(&self, buf: &mut Vec<u8>) {
        for t in &self.tf {
            t.encode(buf);
        }
    }

    /// The transforms of the last [`Self::estimate`] as the SDK's message (what
    /// [`Self::encode_tf`] encodes; allocates).
    pub fn frame_transforms(&self) -> FrameTransforms {
        FrameTransforms {
            transforms: self.tf.iter().map(TfSlot::message).collect(),
        }
    }

    /// Appends the `/tf_static` message: `world` → `truth` (the identity) and the fixed joints
    /// of both trees, stamped 0 (valid from the start of the run).
    pub fn encode_tf_static(&self, buf: &mut Vec<u8>) {
        for t in &self.tf_static {
            t.encode(buf);
        }
    }

    /// The `/tf_static` transforms as the SDK's message.
    pub fn static_transforms(&self) -> FrameTransforms {
        FrameTransforms {
            transforms: self.tf_static.iter().map(TfSlot::message).collect(),
        }
    }

    /// Queues the sensor sample's true pose and the push it applies, for the estimate of the
    /// same tick ([`Self::estimate`]).
    pub fn truth(&mut self, s: &SensorSample) {
        if self.truth_queue.len() == TRUTH_QUEUE {
            self.truth_queue.pop_front();
        }
        self.truth_queue.push_back(Truth {
            sim_time_ns: s.header.sim_time_ns,
            q: s.q_true,
            push: (s.disturbance.active != 0).then_some((s.disturbance.force, s.disturbance.point)),
        });
    }

    /// The scene for the estimate `e` and its tick's push; the contact points come from the
    /// forward kinematics of the last [`Self::estimate`] (call it first with the same `e`).
    pub fn scene(&mut self, e: &StateEstimate) -> &SceneUpdate {
        let ts = Some(stamp(e.header.sim_time_ns));
        for ent in &mut self.scene.entities {
            ent.timestamp = ts;
        }
        let ents = &mut self.scene.entities;
        ents[SCENE_COM].spheres[0].pose = pose(e.com[0], e.com[1], 0.0);
        ents[SCENE_ZMP].spheres[0].pose = pose(e.zmp_x, 0.0, 0.0);
        let line = &mut ents[SCENE_SUPPORT].lines[0];
        line.points[0].x = e.support[0];
        line.points[1].x = e.support[1];
        let x_of = |f: Option<usize>| f.map_or(f64::NAN, |f| self.data.o_m_f[f].translation.x);
        let (wx, cx) = (x_of(self.wheel), x_of(self.castor));
        let arrows = &mut ents[SCENE_CONTACTS].arrows;
        let cf = e.contact_force;
        aim(
            &mut arrows[0],
            wx,
            0.0,
            cf[idx::WHEEL_FX],
            cf[idx::WHEEL_FZ],
        );
        aim(&mut arrows[1], cx, 0.0, 0.0, cf[idx::CASTOR_FZ]);
        let push = &mut ents[SCENE_PUSH].arrows[0];
        match self.push {
            Some((f, p)) => aim(push, p[0], p[1], f[0], f[1]),
            None => aim(push, 0.0, 0.0, 0.0, 0.0),
        }
        &self.scene
    }
}

/// Link → world pose `(x, z, pitch)` of every frame named in `transforms`, composed from
/// `root` down (the check of the `/tf` trees against the forward kinematics). Frames whose
/// chain does not reach `root` are left out.
pub fn compose_to_root(transforms: &[FrameTransform], root: &str) -> BTreeMap<String, [f64; 4]> {
    // [x, y, z, angle about y]
    let mut out: BTreeMap<String, [f64; 4]> = BTreeMap::new();
    out.insert(root.to_owned(), [0.0; 4]);
    let mut changed = true;
    while changed {
        changed = false;
        for t in transforms {
            if out.contains_key(&t.child_frame_id) {
                continue;
            }
            let Some(p) = out.get(&t.parent_frame_id).copied() else {
                continue;
            };
            let tr = t.translation.unwrap_or_default();
            let r = t.rotation.unwrap_or_default();
            let angle = 2.0 * r.y.atan2(r.w);
            let (s, c) = p[3].sin_cos();
            // R_y(θ) (x, z) = (c x + s z, −s x + c z).
            let x = p[0] + c * tr.x + s * tr.z;
            let z = p[2] - s * tr.x + c * tr.z;
            out.insert(t.child_frame_id.clone(), [x, p[1] + tr.y, z, p[3] + angle]);
            changed = true;
        }
    }
    out
}

/// Decodes a `/tf` message body.
pub fn decode_frame_transforms(body: &[u8]) -> Result<FrameTransforms, ProtoDecodeError> {
    <FrameTransforms as foxglove::Decode>::decode(body).map_err(|e| ProtoDecodeError(e.to_string()))
}

/// Decodes a `/scene` message body.
pub fn decode_scene_update(body: &[u8]) -> Result<SceneUpdate, ProtoDecodeError> {
    <SceneUpdate as foxglove::Decode>::decode(body).map_err(|e| ProtoDecodeError(e.to_string()))
}

/// A `/tf` or `/scene` body that is not its message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cannot decode the well-known message: {0}")]
pub struct ProtoDecodeError(pub String);

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_msgs::idx::BASE_PITCH;

    /// In lockstep the sensor samples of many ticks arrive before their estimates: each
    /// estimate must still draw its own tick's truth and push, not the burst's last.
    #[test]
    fn a_burst_of_sensor_samples_is_matched_to_the_estimates_by_sim_time() {
        let mut v = Visuals::new(include_str!("../../../launch/aerobot.urdf")).unwrap();
        let ms = 1_000_000u64;
        let mut sensors = Vec::new();
        for k in 1..=10u64 {
            let mut s = SensorSample::default();
            s.header.sim_time_ns = k * ms;
            s.q_true[BASE_PITCH] = 0.01 * k as f64;
            if k == 5 {
                s.disturbance.active = 1;
                s.disturbance.force = [300.0, 0.0];
            }
            sensors.push(s);
        }
        for s in &sensors {
            v.truth(s);
        }
        let n = v.tree_len();
        for k in 1..=10u64 {
            let mut e = StateEstimate::default();
            e.header.sim_time_ns = k * ms;
            v.estimate(&e);
            let tf = v.frame_transforms();
            assert_eq!(tf.transforms[n].timestamp, Some(stamp(k * ms)), "tick {k}");
            let shaft = v.scene(&e).entities[SCENE_PUSH].arrows[0].shaft_length;
            assert_eq!(shaft > 0.0, k == 5, "tick {k}: push shaft {shaft}");
        }
        // An estimate ahead of every sensor sample keeps the last truth drawn.
        let mut e = StateEstimate::default();
        e.header.sim_time_ns = 20 * ms;
        v.estimate(&e);
        assert_eq!(
            v.frame_transforms().transforms[n].timestamp,
            Some(stamp(10 * ms))
        );
    }

    /// What `encode_tf` writes is the message `frame_transforms` holds, as prost decodes it,
    /// and the same as prost's own encoding of it decodes to.
    #[test]
    fn the_hand_encoded_tf_is_the_prost_message() {
        use foxglove::Encode;
        let mut v = Visuals::new(include_str!("../../../launch/aerobot.urdf")).unwrap();
        let mut s = SensorSample::default();
        s.header.sim_time_ns = 2_999_999_999;
        s.q_true = [0.0, 0.1, 0.52, 0.0, -0.82, -2.09, 1.57, 0.0, 0.0];
        s.q_true[BASE_PITCH] = -0.25;
        v.truth(&s);
        let mut e = StateEstimate::default();
        e.header.sim_time_ns = 3_000_000_000 + 17;
        e.q = s.q_true;
        e.q[0] = 1.5;
        v.estimate(&e);
        let mut buf = Vec::new();
        v.encode_tf(&mut buf);
        let ours = decode_frame_transforms(&buf).unwrap();
        let expected = v.frame_transforms();
        assert_eq!(ours, expected);
        assert_eq!(ours.transforms.len(), 2 * v.tree_len());
        assert_eq!(ours.transforms[0].parent_frame_id, WORLD_FRAME);
        assert_eq!(ours.transforms[v.tree_len()].parent_frame_id, TRUTH_FRAME);
        let mut prost = Vec::new();
        expected.encode(&mut prost).unwrap();
        assert_eq!(decode_frame_transforms(&prost).unwrap(), ours);
        // The zeros prost leaves out are left out here too: the same bytes.
        assert_eq!(prost, buf);

        // /tf with /tf_static gives every link of both trees where the forward kinematics
        // puts it.
        let mut st = Vec::new();
        v.encode_tf_static(&mut st);
        let statics = decode_frame_transforms(&st).unwrap();
        assert_eq!(statics, v.static_transforms());
        assert_eq!(statics.transforms[0].child_frame_id, TRUTH_FRAME);
        let mut all = ours.transforms.clone();
        all.extend(statics.transforms);
        let poses = compose_to_root(&all, WORLD_FRAME);
        let model = v.model().clone();
        let mut data = Data::new(&model);
        for (q, prefix) in [(e.q, ""), (s.q_true, "truth/")] {
            forward_kinematics(&model, &mut data, &q);
            for (k, f) in model.frames.iter().enumerate() {
                let p = poses[&format!("{prefix}{}", f.name)];
                let m = &data.o_m_f[k];
                let d = (p[0] - m.translation.x)
                    .abs()
                    .max((p[2] - m.translation.y).abs())
                    .max((p[3] - m.angle).abs());
                assert!(d < 1e-9, "{prefix}{}: {d}", f.name);
            }
        }
        assert_eq!(varint_len(0), 1);
        assert_eq!(varint_len(127), 1);
        assert_eq!(varint_len(128), 2);
        assert_eq!(varint_len(999_999_999), 5);
    }
}
