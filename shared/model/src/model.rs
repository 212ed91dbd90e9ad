//! The immutable kinematic and inertial description of a planar robot (Pinocchio's `Model`).

use crate::spatial::Se2;
use nalgebra::Vector2;

/// How the URDF root link is attached to the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RootJoint {
    /// A planar floating base: three unactuated coordinates `(x, z, pitch)` of the root link
    /// frame in the world, added in front of the URDF's joints (Aerobot's case).
    #[default]
    Planar,
    /// The root link is welded to the world at the origin (fixed-base arms, test pendulums).
    Fixed,
}

/// The motion a joint allows between its parent body and its child body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Translation along the parent's x axis (first coordinate of the planar root).
    PrismaticX,
    /// Translation along the parent's z axis (second coordinate of the planar root).
    PrismaticZ,
    /// Rotation about ±y; `axis_sign` is +1 for a URDF axis `0 1 0` and −1 for `0 −1 0`.
    Revolute {
        /// +1 or −1.
        axis_sign: f64,
    },
}

/// Position, speed and torque limits of one joint, in the joint's own units (rad, rad/s, N m;
/// m, m/s, N for the base translations). Unbounded limits are ±∞.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest absolute effort (torque) the actuator can produce; 0 for unactuated coordinates.
    pub effort: f64,
    /// Largest absolute speed.
    pub velocity: f64,
}

impl JointLimits {
    /// No limit at all (the coordinates of a floating base).
    pub const UNBOUNDED: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        effort: 0.0,
        velocity: f64::INFINITY,
    };
}

/// One single-degree-of-freedom joint. Joint `i` moves body `i` and owns coordinate `q[i]`,
/// `v[i]` (so `nq = nv = number of joints`); its parent body always has a smaller index.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// URDF joint name (`base_x`, `base_z`, `base_pitch` for the planar root).
    pub name: String,
    /// Kind of motion.
    pub kind: JointKind,
    /// Parent body index, `None` for the world.
    pub parent: Option<usize>,
    /// Placement of the joint frame in the parent body frame (at zero joint position).
    pub placement: Se2,
    /// Limits.
    pub limits: JointLimits,
    /// Whether an actuator drives this joint.
    pub actuated: bool,
}

/// Mass properties of a rigid body, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m, x and z).
    pub com: Vector2<f64>,
    /// Rotational inertia about the COM around +y (kg m²).
    pub i_com: f64,
}

impl BodyInertia {
    /// Combines two mass distributions expressed in the same frame (parallel-axis theorem).
    pub fn merged(&self, other: &BodyInertia) -> BodyInertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return BodyInertia::default();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let i_com = self.i_com
            + self.mass * (self.com - com).norm_squared()
            + other.i_com
            + other.mass * (other.com - com).norm_squared();
        BodyInertia { mass, com, i_com }
    }
}

/// A rigid body: one URDF link together with every link welded to it by fixed joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name of the URDF link that carries the moving joint (or of the virtual base body).
    pub name: String,
    /// Mass properties of the merged body in the body frame.
    pub inertia: BodyInertia,
}

/// A named frame rigidly attached to a body: every URDF link has one (its link frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// URDF link name.
    pub name: String,
    /// Body the frame is attached to, `None` for the world (a fixed root).
    pub body: Option<usize>,
    /// Placement of the frame in the body frame.
    pub placement: Se2,
    /// The link's own mass properties, in the frame (used for per-link COMs and the ZMP).
    pub inertia: BodyInertia,
    /// Radius of the link's first cylinder or sphere collision geometry, if any (m).
    pub collision_radius: Option<f64>,
}

/// The immutable model: build once (see [`crate::urdf`]), share read-only, and pair with one
/// [`crate::Data`] per thread.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Robot name from the URDF.
    pub name: String,
    /// Root attachment.
    pub root: RootJoint,
    /// Joints in topological order (parents first).
    pub joints: Vec<Joint>,
    /// Bodies; body `i` is moved by joint `i`.
    pub bodies: Vec<Body>,
    /// One frame per URDF link, in URDF traversal order.
    pub frames: Vec<Frame>,
    /// Indices (into `q`/`v`) of the actuated joints, in order.
    pub actuated: Vec<usize>,
    /// Gravity magnitude along −z (m/s²).
    pub gravity: f64,
}

/// Standard gravity used by default (m/s²).
pub const STANDARD_GRAVITY: f64 = 9.81;

impl Model {
    /// Dimension of the configuration vector `q`.
    pub fn nq(&self) -> usize {
        self.joints.len()
    }

    /// Dimension of the velocity vector `v` (equal to `nq`: every coordinate is a scalar).
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// Number of actuated joints (`nu`).
    pub fn nu(&self) -> usize {
        self.actuated.len()
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Index of the joint called `name`.
    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of the frame (URDF link) called `name`.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Is body `ancestor` on the path from the root to body `body` (a body supports itself)?
    pub fn supports(&self, ancestor: usize, body: usize) -> bool {
        let mut b = Some(body);
        while let Some(i) = b {
            if i == ancestor {
                return true;
            }
            b = self.joints[i].parent;
        }
        false
    }
}
