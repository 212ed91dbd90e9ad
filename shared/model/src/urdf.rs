//! Building a [`Model`] from URDF text (parsing by `urdf-rs`).
//!
//! The model is planar: every moving joint must rotate about ±y, joint origins may only pitch
//! (their y offsets are projected away), and links joined by `fixed` joints are merged into one
//! body. Anything the planar model cannot represent is rejected with a [`UrdfError`] that names
//! the joint or link and says why. Reading the file is left to the caller (this crate does no
//! I/O); pass its path as `source` so errors can name it.

use crate::model::{
    Body, BodyInertia, Frame, Joint, JointKind, JointLimits, Model, RootJoint, STANDARD_GRAVITY,
};
use crate::spatial::Se2;
use nalgebra::{Matrix3, Rotation3, Vector2};
use std::collections::HashMap;

/// Why a URDF could not become a planar [`Model`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfError {
    /// The text is not a valid URDF document.
    #[error("{source_name}: not a valid URDF: {message}")]
    Parse {
        /// File name or other description of the text.
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// A link has no `<inertial>` element.
    #[error(
        "{source_name}: link '{link}' has no <inertial>: every link needs a mass and an inertia"
    )]
    MissingInertial {
        /// File name.
        source_name: String,
        /// Link name.
        link: String,
    },
    /// A link's mass is zero, negative or not finite.
    #[error("{source_name}: link '{link}' has mass {mass}: expected a finite mass > 0 kg")]
    NonPositiveMass {
        /// File name.
        source_name: String,
        /// Link name.
        link: String,
        /// The mass given.
        mass: f64,
    },
    /// A number is NaN or infinite where a finite value is needed, or an inertia is negative.
    #[error("{source_name}: {element} '{name}': {field} = {value} is invalid: expected {expected}")]
    InvalidValue {
        /// File name.
        source_name: String,
        /// `link` or `joint`.
        element: &'static str,
        /// Its name.
        name: String,
        /// The offending field, e.g. `inertial/inertia/iyy`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// A moving joint's axis is not along ±y.
    #[error(
        "{source_name}: joint '{joint}' has axis {axis:?}: a planar (sagittal) model needs every \
         moving joint to rotate about y (axis 0 1 0 or 0 -1 0)"
    )]
    AxisNotY {
        /// File name.
        source_name: String,
        /// Joint name.
        joint: String,
        /// The axis given.
        axis: [f64; 3],
    },
    /// A joint type the planar tree cannot hold (prismatic, floating, planar, spherical).
    #[error(
        "{source_name}: joint '{joint}' is of type {kind}: only revolute, continuous and fixed \
         joints are supported (the planar floating base is added by the model)"
    )]
    UnsupportedJoint {
        /// File name.
        source_name: String,
        /// Joint name.
        joint: String,
        /// The URDF type.
        kind: &'static str,
    },
    /// A joint origin rolls or yaws, which would take the child out of the sagittal plane.
    #[error(
        "{source_name}: joint '{joint}' has origin rpy {rpy:?}: only a pitch (rotation about y) \
         keeps the child in the sagittal plane, roll and yaw must be 0"
    )]
    NonPlanarOrigin {
        /// File name.
        source_name: String,
        /// Joint name.
        joint: String,
        /// The rpy given.
        rpy: [f64; 3],
    },
    /// A joint names a link that does not exist.
    #[error("{source_name}: joint '{joint}' names {role} link '{link}', which is not defined")]
    UnknownLink {
        /// File name.
        source_name: String,
        /// Joint name.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The missing link.
        link: String,
    },
    /// A link is the child of more than one joint (a closed loop).
    #[error(
        "{source_name}: link '{link}' is the child of joints '{first}' and '{second}': the \
         kinematic tree must not contain loops"
    )]
    MultipleParents {
        /// File name.
        source_name: String,
        /// Link name.
        link: String,
        /// First parent joint.
        first: String,
        /// Second parent joint.
        second: String,
    },
    /// Links that cannot be reached from the root: they form a loop among themselves.
    #[error(
        "{source_name}: link '{link}' is part of a kinematic loop (not reachable from the root)"
    )]
    Loop {
        /// File name.
        source_name: String,
        /// One link on the loop.
        link: String,
    },
    /// The URDF has no link without a parent joint, or more than one.
    #[error(
        "{source_name}: expected exactly one root link (a link that is no joint's child), found {found:?}"
    )]
    Root {
        /// File name.
        source_name: String,
        /// The root candidates found.
        found: Vec<String>,
    },
    /// A moving joint's limits are inconsistent.
    #[error("{source_name}: joint '{joint}': {reason}")]
    InvalidLimits {
        /// File name.
        source_name: String,
        /// Joint name.
        joint: String,
        /// What is wrong.
        reason: String,
    },
}

/// Options for [`model_from_str`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// How the root link is attached to the world.
    pub root: RootJoint,
    /// Gravity magnitude along −z (m/s²).
    pub gravity: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            root: RootJoint::Planar,
            gravity: STANDARD_GRAVITY,
        }
    }
}

/// Builds a planar [`Model`] from URDF text. `source_name` (typically the file path) is only
/// used in error messages.
///
/// Joints are numbered depth-first from the root in the URDF's declaration order; with
/// [`RootJoint::Planar`] three unactuated coordinates `base_x`, `base_z`, `base_pitch` come first.
pub fn model_from_str(
    xml: &str,
    source_name: &str,
    options: &LoadOptions,
) -> Result<Model, UrdfError> {
    let src = || source_name.to_string();
    let robot = urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Parse {
        source_name: src(),
        message: e.to_string(),
    })?;
    let with_inertial = links_with_inertial(xml).map_err(|message| UrdfError::Parse {
        source_name: src(),
        message,
    })?;

    // --- Tree structure -------------------------------------------------------------------
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let parent =
            *link_index
                .get(j.parent.link.as_str())
                .ok_or_else(|| UrdfError::UnknownLink {
                    source_name: src(),
                    joint: j.name.clone(),
                    role: "parent",
                    link: j.parent.link.clone(),
                })?;
        let child =
            *link_index
                .get(j.child.link.as_str())
                .ok_or_else(|| UrdfError::UnknownLink {
                    source_name: src(),
                    joint: j.name.clone(),
                    role: "child",
                    link: j.child.link.clone(),
                })?;
        if let Some(first) = parent_joint[child] {
            return Err(UrdfError::MultipleParents {
                source_name: src(),
                link: j.child.link.clone(),
                first: robot.joints[first].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_joint[child] = Some(ji);
        children[parent].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    if roots.len() != 1 {
        if roots.is_empty() && !robot.links.is_empty() {
            return Err(UrdfError::Loop {
                source_name: src(),
                link: robot.links[0].name.clone(),
            });
        }
        return Err(UrdfError::Root {
            source_name: src(),
            found: roots.iter().map(|&i| robot.links[i].name.clone()).collect(),
        });
    }
    let root = roots[0];

    // --- Per-link inertia, validated --------------------------------------------------------
    let mut link_inertia = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        if !with_inertial.iter().any(|n| n == &link.name) {
            return Err(UrdfError::MissingInertial {
                source_name: src(),
                link: link.name.clone(),
            });
        }
        link_inertia.push(link_inertia_in_link_frame(link, source_name)?);
    }

    // --- Depth-first numbering ---------------------------------------------------------------
    let mut model = Model {
        name: robot.name.clone(),
        root: options.root,
        joints: Vec::new(),
        bodies: Vec::new(),
        frames: Vec::new(),
        actuated: Vec::new(),
        gravity: options.gravity,
    };
    let root_body = match options.root {
        RootJoint::Planar => {
            let base = [
                ("base_x", JointKind::PrismaticX),
                ("base_z", JointKind::PrismaticZ),
            ];
            for (i, (name, kind)) in base.into_iter().enumerate() {
                model.joints.push(Joint {
                    name: name.into(),
                    kind,
                    parent: i.checked_sub(1),
                    placement: Se2::IDENTITY,
                    limits: JointLimits::UNBOUNDED,
                    actuated: false,
                });
                model.bodies.push(Body {
                    name: name.into(),
                    inertia: BodyInertia::default(),
                });
            }
            model.joints.push(Joint {
                name: "base_pitch".into(),
                kind: JointKind::Revolute { axis_sign: 1.0 },
                parent: Some(1),
                placement: Se2::IDENTITY,
                limits: JointLimits::UNBOUNDED,
                actuated: false,
            });
            model.bodies.push(Body {
                name: robot.links[root].name.clone(),
                inertia: BodyInertia::default(),
            });
            Some(2)
        }
        RootJoint::Fixed => None,
    };

    let mut visited = vec![false; robot.links.len()];
    let tree = Tree {
        robot: &robot,
        link_index: &link_index,
        children: &children,
        link_inertia: &link_inertia,
        source_name,
    };
    tree.visit(&mut model, &mut visited, root, root_body, Se2::IDENTITY)?;
    if let Some(l) = visited.iter().position(|v| !v) {
        return Err(UrdfError::Loop {
            source_name: src(),
            link: robot.links[l].name.clone(),
        });
    }
    model.actuated = (0..model.joints.len())
        .filter(|&i| model.joints[i].actuated)
        .collect();
    Ok(model)
}

/// The parsed URDF with its adjacency, walked depth-first to number joints and bodies.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    link_index: &'a HashMap<&'a str, usize>,
    children: &'a [Vec<usize>],
    link_inertia: &'a [BodyInertia],
    source_name: &'a str,
}

impl Tree<'_> {
    /// Adds `link` (attached to `body` at `placement`) and, recursively, its subtree.
    fn visit(
        &self,
        model: &mut Model,
        visited: &mut [bool],
        link: usize,
        body: Option<usize>,
        placement: Se2,
    ) -> Result<(), UrdfError> {
        visited[link] = true;
        let inertia = self.link_inertia[link];
        if let Some(b) = body {
            let in_body = BodyInertia {
                mass: inertia.mass,
                com: placement.act(inertia.com),
                i_com: inertia.i_com,
            };
            model.bodies[b].inertia = model.bodies[b].inertia.merged(&in_body);
        }
        model.frames.push(Frame {
            name: self.robot.links[link].name.clone(),
            body,
            placement,
            inertia,
            collision_radius: collision_radius(&self.robot.links[link]),
        });
        for &ji in &self.children[link] {
            let j = &self.robot.joints[ji];
            let origin = placement.compose(&joint_origin(j, self.source_name)?);
            let child = self.link_index[j.child.link.as_str()];
            match j.joint_type {
                urdf_rs::JointType::Fixed => self.visit(model, visited, child, body, origin)?,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let axis_sign = axis_sign(j, self.source_name)?;
                    let limits = joint_limits(j, self.source_name)?;
                    let index = model.joints.len();
                    model.joints.push(Joint {
                        name: j.name.clone(),
                        kind: JointKind::Revolute { axis_sign },
                        parent: body,
                        placement: origin,
                        limits,
                        actuated: true,
                    });
                    model.bodies.push(Body {
                        name: j.child.link.clone(),
                        inertia: BodyInertia::default(),
                    });
                    self.visit(model, visited, child, Some(index), Se2::IDENTITY)?;
                }
                ref other => {
                    return Err(UrdfError::UnsupportedJoint {
                        source_name: self.source_name.to_string(),
                        joint: j.name.clone(),
                        kind: joint_type_name(other),
                    });
                }
            }
        }
        Ok(())
    }
}

fn joint_type_name(t: &urdf_rs::JointType) -> &'static str {
    match t {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

fn finite(
    source_name: &str,
    element: &'static str,
    name: &str,
    field: &'static str,
    value: f64,
) -> Result<f64, UrdfError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(UrdfError::InvalidValue {
            source_name: source_name.to_string(),
            element,
            name: name.to_string(),
            field,
            value,
            expected: "a finite number",
        })
    }
}

/// The joint origin as a planar placement; roll and yaw must be zero.
fn joint_origin(j: &urdf_rs::Joint, source_name: &str) -> Result<Se2, UrdfError> {
    let xyz = j.origin.xyz.0;
    let rpy = j.origin.rpy.0;
    for (field, v) in [
        ("origin/xyz", xyz[0]),
        ("origin/xyz", xyz[1]),
        ("origin/xyz", xyz[2]),
        ("origin/rpy", rpy[0]),
        ("origin/rpy", rpy[1]),
        ("origin/rpy", rpy[2]),
    ] {
        finite(source_name, "joint", &j.name, field, v)?;
    }
    if rpy[0].abs() > 1e-12 || rpy[2].abs() > 1e-12 {
        return Err(UrdfError::NonPlanarOrigin {
            source_name: source_name.to_string(),
            joint: j.name.clone(),
            rpy,
        });
    }
    Ok(Se2::new(rpy[1], Vector2::new(xyz[0], xyz[2])))
}

/// +1 for an axis along +y, −1 along −y; anything else is an error.
fn axis_sign(j: &urdf_rs::Joint, source_name: &str) -> Result<f64, UrdfError> {
    let a = j.axis.xyz.0;
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let err = || UrdfError::AxisNotY {
        source_name: source_name.to_string(),
        joint: j.name.clone(),
        axis: a,
    };
    if !norm.is_finite() || norm == 0.0 {
        return Err(err());
    }
    let y = a[1] / norm;
    if (y.abs() - 1.0).abs() > 1e-9 {
        return Err(err());
    }
    Ok(y.signum())
}

fn joint_limits(j: &urdf_rs::Joint, source_name: &str) -> Result<JointLimits, UrdfError> {
    let invalid = |reason: String| UrdfError::InvalidLimits {
        source_name: source_name.to_string(),
        joint: j.name.clone(),
        reason,
    };
    let l = &j.limit;
    let (lower, upper) = match j.joint_type {
        urdf_rs::JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => {
            if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                return Err(invalid(format!(
                    "limit lower = {} and upper = {}: expected finite values with lower < upper",
                    l.lower, l.upper
                )));
            }
            (l.lower, l.upper)
        }
    };
    if !(l.effort.is_finite() && l.effort > 0.0) {
        return Err(invalid(format!(
            "limit effort = {}: expected a finite value > 0 N m",
            l.effort
        )));
    }
    if !(l.velocity.is_finite() && l.velocity > 0.0) {
        return Err(invalid(format!(
            "limit velocity = {}: expected a finite value > 0 rad/s",
            l.velocity
        )));
    }
    Ok(JointLimits {
        lower,
        upper,
        effort: l.effort,
        velocity: l.velocity,
    })
}

/// Mass, COM (x, z) and the inertia about +y through the COM, in the link frame.
fn link_inertia_in_link_frame(
    link: &urdf_rs::Link,
    source_name: &str,
) -> Result<BodyInertia, UrdfError> {
    let inertial = &link.inertial;
    let mass = inertial.mass.value;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(UrdfError::NonPositiveMass {
            source_name: source_name.to_string(),
            link: link.name.clone(),
            mass,
        });
    }
    let i = &inertial.inertia;
    let fields = [
        ("inertial/inertia/ixx", i.ixx),
        ("inertial/inertia/ixy", i.ixy),
        ("inertial/inertia/ixz", i.ixz),
        ("inertial/inertia/iyy", i.iyy),
        ("inertial/inertia/iyz", i.iyz),
        ("inertial/inertia/izz", i.izz),
        ("inertial/origin/xyz", inertial.origin.xyz.0[0]),
        ("inertial/origin/xyz", inertial.origin.xyz.0[1]),
        ("inertial/origin/xyz", inertial.origin.xyz.0[2]),
        ("inertial/origin/rpy", inertial.origin.rpy.0[0]),
        ("inertial/origin/rpy", inertial.origin.rpy.0[1]),
        ("inertial/origin/rpy", inertial.origin.rpy.0[2]),
    ];
    for (field, v) in fields {
        finite(source_name, "link", &link.name, field, v)?;
    }
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let [r, p, y] = inertial.origin.rpy.0;
    let rot = Rotation3::from_euler_angles(r, p, y);
    let in_link = rot.matrix() * tensor * rot.matrix().transpose();
    let iyy = in_link[(1, 1)];
    if iyy < 0.0 {
        return Err(UrdfError::InvalidValue {
            source_name: source_name.to_string(),
            element: "link",
            name: link.name.clone(),
            field: "inertial/inertia/iyy",
            value: iyy,
            expected: "a rotational inertia >= 0 kg m^2",
        });
    }
    let xyz = inertial.origin.xyz.0;
    Ok(BodyInertia {
        mass,
        com: Vector2::new(xyz[0], xyz[2]),
        i_com: iyy,
    })
}

/// Radius of the first cylinder or sphere collision geometry (the contact wheels).
fn collision_radius(link: &urdf_rs::Link) -> Option<f64> {
    link.collision.iter().find_map(|c| match c.geometry {
        urdf_rs::Geometry::Cylinder { radius, .. } | urdf_rs::Geometry::Sphere { radius } => {
            Some(radius)
        }
        _ => None,
    })
}

/// Names of the links that carry an `<inertial>` element. `urdf-rs` fills a missing one with
/// zeros, so its absence is read from the XML itself.
fn links_with_inertial(xml: &str) -> Result<Vec<String>, String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut current: Option<String> = None;
    let mut found = Vec::new();
    loop {
        match reader.read_event().map_err(|e| e.to_string())? {
            Event::Start(e) if e.local_name().as_ref() == b"link" => {
                current = link_name(&e);
            }
            Event::Start(e) | Event::Empty(e) if e.local_name().as_ref() == b"inertial" => {
                if let Some(name) = current.take() {
                    found.push(name);
                }
            }
            Event::End(e) if e.local_name().as_ref() == b"link" => current = None,
            Event::Eof => break,
            _ => {}
        }
    }
    Ok(found)
}

fn link_name(e: &quick_xml::events::BytesStart<'_>) -> Option<String> {
    e.attributes()
        .flatten()
        .find(|a| a.key.local_name().as_ref() == b"name")
        .map(|a| String::from_utf8_lossy(&a.value).into_owned())
}
