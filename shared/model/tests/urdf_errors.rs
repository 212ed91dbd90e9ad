//! Every URDF the planar model cannot represent gives its own named error, never a panic.

#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::{LoadOptions, UrdfError, model_from_str};
use common::AEROBOT_URDF;

fn load(xml: &str) -> Result<aerobot_model::Model, UrdfError> {
    model_from_str(xml, "bad.urdf", &LoadOptions::default())
}

/// Replaces the first `from` after the element whose opening tag contains `anchor`.
fn edit_after(anchor: &str, from: &str, to: &str) -> String {
    let start = AEROBOT_URDF.find(anchor).expect("anchor");
    let rel = AEROBOT_URDF[start..].find(from).expect("pattern");
    let mut s = AEROBOT_URDF.to_string();
    s.replace_range(start + rel..start + rel + from.len(), to);
    s
}

fn message(e: &UrdfError) -> String {
    e.to_string()
}

#[test]
fn the_shipped_urdf_loads() {
    let m = load(AEROBOT_URDF).unwrap();
    assert_eq!(m.nq(), 9);
    assert_eq!(m.nu(), 6);
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, aerobot_model::aerobot::JOINT_NAMES);
    // castor and head are merged into their parents: 9 bodies, 9 link frames.
    assert_eq!(m.bodies.len(), 9);
    assert_eq!(m.frames.len(), 9);
}

#[test]
fn axis_not_along_y() {
    let xml = edit_after(
        r#"name="thigh_joint""#,
        r#"<axis xyz="0 1 0"/>"#,
        r#"<axis xyz="1 0 0"/>"#,
    );
    let e = load(&xml).unwrap_err();
    assert!(
        matches!(&e, UrdfError::AxisNotY { joint, .. } if joint == "thigh_joint"),
        "{e:?}"
    );
    assert!(message(&e).contains("thigh_joint") && message(&e).contains("bad.urdf"));
    let tilted = edit_after(
        r#"name="torso_joint""#,
        r#"<axis xyz="0 1 0"/>"#,
        r#"<axis xyz="0 1 0.1"/>"#,
    );
    assert!(
        matches!(load(&tilted), Err(UrdfError::AxisNotY { joint, .. }) if joint == "torso_joint")
    );
}

#[test]
fn floating_and_prismatic_joints_are_rejected() {
    for kind in ["floating", "prismatic", "planar"] {
        let xml = AEROBOT_URDF.replace(
            r#"<joint name="stabiliser_joint" type="revolute">"#,
            &format!(r#"<joint name="stabiliser_joint" type="{kind}">"#),
        );
        let e = load(&xml).unwrap_err();
        assert!(
            matches!(&e, UrdfError::UnsupportedJoint { joint, kind: k, .. } if joint == "stabiliser_joint" && *k == kind),
            "{e:?}"
        );
        assert!(message(&e).contains(kind));
    }
}

#[test]
fn missing_inertial() {
    let start = AEROBOT_URDF.find(r#"<link name="head">"#).unwrap();
    let a = start + AEROBOT_URDF[start..].find("<inertial>").unwrap();
    let b = start + AEROBOT_URDF[start..].find("</inertial>").unwrap() + "</inertial>".len();
    let mut xml = AEROBOT_URDF.to_string();
    xml.replace_range(a..b, "");
    let e = load(&xml).unwrap_err();
    assert!(
        matches!(&e, UrdfError::MissingInertial { link, .. } if link == "head"),
        "{e:?}"
    );
    assert!(message(&e).contains("'head'"));
    // A self-closing link has no inertial either.
    let xml = AEROBOT_URDF.replace("</robot>", r#"<link name="marker"/><joint name="m" type="fixed"><parent link="torso"/><child link="marker"/></joint></robot>"#);
    assert!(matches!(load(&xml), Err(UrdfError::MissingInertial { link, .. }) if link == "marker"));
}

#[test]
fn non_positive_or_non_finite_mass() {
    for bad in ["0", "-2.5", "inf", "NaN"] {
        let xml = edit_after(
            r#"<link name="head">"#,
            r#"<mass value="2.5"/>"#,
            &format!(r#"<mass value="{bad}"/>"#),
        );
        let e = load(&xml).unwrap_err();
        assert!(
            matches!(&e, UrdfError::NonPositiveMass { link, .. } if link == "head"),
            "{bad}: {e:?}"
        );
    }
}

#[test]
fn non_finite_inertia_and_negative_iyy() {
    let xml = edit_after(r#"<link name="thigh">"#, r#"iyy="0.085""#, r#"iyy="nan""#);
    assert!(
        matches!(load(&xml), Err(UrdfError::InvalidValue { name, field, .. }) if name == "thigh" && field.ends_with("iyy"))
    );
    let xml = edit_after(r#"<link name="thigh">"#, r#"iyy="0.085""#, r#"iyy="-1""#);
    assert!(matches!(load(&xml), Err(UrdfError::InvalidValue { name, .. }) if name == "thigh"));
}

#[test]
fn loops_are_rejected() {
    // A second parent for the torso closes a loop shank -> thigh -> torso <- shank.
    let xml = AEROBOT_URDF.replace(
        "</robot>",
        r#"<joint name="shortcut" type="revolute"><parent link="shank"/><child link="torso"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    let e = load(&xml).unwrap_err();
    assert!(
        matches!(&e, UrdfError::MultipleParents { link, .. } if link == "torso"),
        "{e:?}"
    );
    assert!(message(&e).contains("loop"));
    // Two links parenting each other, detached from the root.
    let xml = AEROBOT_URDF.replace(
        "</robot>",
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
           <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
           <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    let e = load(&xml).unwrap_err();
    assert!(
        matches!(&e, UrdfError::Loop { link, .. } if link == "a" || link == "b"),
        "{e:?}"
    );
}

#[test]
fn non_planar_origin_and_unknown_links() {
    let xml = edit_after(
        r#"name="torso_joint""#,
        r#"rpy="0 0 0""#,
        r#"rpy="0.1 0 0""#,
    );
    assert!(
        matches!(load(&xml), Err(UrdfError::NonPlanarOrigin { joint, .. }) if joint == "torso_joint")
    );
    let xml = edit_after(
        r#"name="torso_joint""#,
        r#"<parent link="thigh"/>"#,
        r#"<parent link="thighh"/>"#,
    );
    let e = load(&xml).unwrap_err();
    assert!(
        matches!(&e, UrdfError::UnknownLink { link, role: "parent", .. } if link == "thighh"),
        "{e:?}"
    );
}

#[test]
fn bad_limits_and_garbage() {
    let xml = edit_after(r#"name="thigh_joint""#, r#"effort="250""#, r#"effort="0""#);
    let e = load(&xml).unwrap_err();
    assert!(matches!(&e, UrdfError::InvalidLimits { joint, .. } if joint == "thigh_joint"));
    assert!(message(&e).contains("effort"));
    let xml = edit_after(r#"name="thigh_joint""#, r#"lower="-2.3""#, r#"lower="0.9""#);
    assert!(matches!(load(&xml), Err(UrdfError::InvalidLimits { .. })));
    let e = load("this is not xml <robot").unwrap_err();
    assert!(matches!(e, UrdfError::Parse { .. }));
    let e = load(r#"<robot name="x"></robot>"#).unwrap_err();
    assert!(matches!(e, UrdfError::Root { .. }), "{e:?}");
}
