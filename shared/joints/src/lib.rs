//! Aerobot's coordinate layout: the one table of it, with no dependencies, so that the wire
//! samples ([`aerobot_msgs`](../aerobot_msgs/index.html)) and the model
//! ([`aerobot_model::aerobot`](../aerobot_model/aerobot/index.html)) re-export the same
//! constants instead of defining them twice.
//!
//! `q = [base_x, base_z, base_pitch, wheel, stabiliser, thigh, torso, left_shoulder,
//! right_shoulder]`, `nq = nv = 9`, the first 3 unactuated (the planar floating base); `tau`
//! holds the 6 actuated joints in the same order; contact-force arrays are
//! `[wheel f_z, wheel f_x, castor f_z]`. The model checks a loaded URDF against
//! [`JOINT_NAMES`] (`aerobot_model::aerobot::check_layout`).

#![cfg_attr(not(test), no_std)]

/// Number of generalised position coordinates (`q`).
pub const NQ: usize = 9;
/// Number of generalised velocity coordinates (`v`, `a`).
pub const NV: usize = 9;
/// Number of actuated joints (`tau`): wheel, stabiliser, thigh, torso, left/right shoulder.
pub const NU: usize = 6;
/// Number of contact force components: `[wheel f_z, wheel f_x, castor f_z]`.
pub const NC: usize = 3;
/// Index of the first actuated coordinate in `q`/`v` (the first 3 are the floating base).
pub const ACTUATED_OFFSET: usize = NV - NU;

/// Coordinate names in `q` order, as the URDF names the joints (the base's three are the
/// planar root joint's).
pub const JOINT_NAMES: [&str; NQ] = [
    "base_x",
    "base_z",
    "base_pitch",
    "wheel_joint",
    "stabiliser_joint",
    "thigh_joint",
    "torso_joint",
    "left_shoulder_joint",
    "right_shoulder_joint",
];

/// Indices into `q`, `v`, `a` (generalised coordinates) and into contact-force arrays.
pub mod idx {
    /// Floating-base x position (m) / velocity (m/s).
    pub const BASE_X: usize = 0;
    /// Floating-base z position (m) / velocity (m/s).
    pub const BASE_Z: usize = 1;
    /// Floating-base pitch about +y (rad) / rate (rad/s).
    pub const BASE_PITCH: usize = 2;
    /// Drive wheel joint.
    pub const WHEEL: usize = 3;
    /// Stabiliser arm (carries the castor).
    pub const STABILISER: usize = 4;
    /// Thigh joint.
    pub const THIGH: usize = 5;
    /// Torso joint.
    pub const TORSO: usize = 6;
    /// Left shoulder joint.
    pub const LEFT_SHOULDER: usize = 7;
    /// Right shoulder joint.
    pub const RIGHT_SHOULDER: usize = 8;

    /// Index into a `[f64; NC]` contact-force array: wheel normal force (N).
    pub const WHEEL_FZ: usize = 0;
    /// Index into a `[f64; NC]` contact-force array: wheel tangential (friction) force (N).
    pub const WHEEL_FX: usize = 1;
    /// Index into a `[f64; NC]` contact-force array: castor normal force (N).
    pub const CASTOR_FZ: usize = 2;
}

/// The actuated coordinates in `q`, in actuated (`tau`) order: `tau[k]` drives
/// `q[ACTUATED[k]]`.
pub const ACTUATED: [usize; NU] = [
    idx::WHEEL,
    idx::STABILISER,
    idx::THIGH,
    idx::TORSO,
    idx::LEFT_SHOULDER,
    idx::RIGHT_SHOULDER,
];

/// The actuated joints without the drive wheel (stabiliser, thigh, torso, shoulders): the
/// joints a TO plan moves and the posture task holds.
pub const BODY_JOINTS: [usize; 5] = [
    idx::STABILISER,
    idx::THIGH,
    idx::TORSO,
    idx::LEFT_SHOULDER,
    idx::RIGHT_SHOULDER,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_actuated_joints_follow_the_base_in_q_order() {
        for (k, &i) in ACTUATED.iter().enumerate() {
            assert_eq!(i, ACTUATED_OFFSET + k);
        }
        assert_eq!(BODY_JOINTS, [4, 5, 6, 7, 8]);
        assert_eq!(JOINT_NAMES[idx::WHEEL], "wheel_joint");
        assert_eq!(JOINT_NAMES[idx::RIGHT_SHOULDER], "right_shoulder_joint");
    }
}
