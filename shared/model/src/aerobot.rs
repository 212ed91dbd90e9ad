//! Aerobot's fixed vector layout and its named poses.

use crate::algorithms::contact::{ContactModel, contact_points};
use crate::algorithms::kinematics::forward_kinematics;
use crate::data::Data;
use crate::model::Model;
use std::f64::consts::FRAC_PI_2;

// The coordinate layout is [`aerobot_joints`]'s one table (the wire samples re-export it too).
pub use aerobot_joints::idx::{
    BASE_PITCH, BASE_X, BASE_Z, LEFT_SHOULDER, RIGHT_SHOULDER, STABILISER, THIGH, TORSO, WHEEL,
};
pub use aerobot_joints::{ACTUATED, BODY_JOINTS, JOINT_NAMES, NQ, NU};
/// The frame of the "hip": the torso joint's origin (the torso link frame).
pub const HIP_FRAME: &str = "torso";

/// The loaded URDF does not have Aerobot's layout (the samples on the wire assume it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    /// Wrong number of coordinates.
    #[error("the model has nq = {found}, the Aerobot sample layout needs nq = {expected}")]
    Dimension {
        /// Expected nq.
        expected: usize,
        /// Found nq.
        found: usize,
    },
    /// A coordinate has another name than the layout expects.
    #[error("q[{index}] is '{found}' in the model, the Aerobot sample layout expects '{expected}'")]
    Name {
        /// Coordinate index.
        index: usize,
        /// Expected name.
        expected: &'static str,
        /// Name in the model.
        found: String,
    },
}

/// Checks that `model` has exactly Aerobot's coordinates in Aerobot's order.
pub fn check_layout(model: &Model) -> Result<(), LayoutError> {
    if model.nq() != NQ {
        return Err(LayoutError::Dimension {
            expected: NQ,
            found: model.nq(),
        });
    }
    for (index, (joint, expected)) in model.joints.iter().zip(JOINT_NAMES).enumerate() {
        if joint.name != expected {
            return Err(LayoutError::Name {
                index,
                expected,
                found: joint.name.clone(),
            });
        }
    }
    Ok(())
}

/// The stabiliser angle could not be solved to put the castor on the ground.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "no stabiliser angle puts the castor on the ground from this pose (castor gap {gap} m after {iterations} Newton steps)"
)]
pub struct CastorContactError {
    /// Remaining castor height above the ground (m).
    pub gap: f64,
    /// Newton steps taken.
    pub iterations: usize,
}

/// Adjusts `q[STABILISER]` (Newton, numerical derivative) so that the castor touches the ground.
pub fn solve_castor_contact(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    q: &mut [f64],
) -> Result<(), CastorContactError> {
    let gap = |data: &mut Data, q: &[f64]| {
        forward_kinematics(model, data, q);
        contact_points(contacts, data).castor_gap
    };
    let mut g = gap(data, q);
    for it in 0..50 {
        if g.abs() < 1e-13 {
            return Ok(());
        }
        let h = 1e-7;
        q[STABILISER] += h;
        let gp = gap(data, q);
        q[STABILISER] -= h;
        let d = (gp - g) / h;
        if !d.is_finite() || d.abs() < 1e-9 {
            return Err(CastorContactError {
                gap: g,
                iterations: it,
            });
        }
        q[STABILISER] -= g / d;
        g = gap(data, q);
    }
    if g.abs() < 1e-10 {
        Ok(())
    } else {
        Err(CastorContactError {
            gap: g,
            iterations: 50,
        })
    }
}

/// The sitting pose every experiment starts from: shank leaning forward by 0.52 rad, thigh
/// horizontal pointing back, torso upright, arms down, the wheel on the ground at the origin and
/// the stabiliser solved so that the castor touches the ground (≈ −0.82 rad).
pub fn sitting_pose(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
) -> Result<[f64; NQ], CastorContactError> {
    let mut q = [0.0; NQ];
    q[BASE_Z] = contacts.wheel_radius;
    q[BASE_PITCH] = 0.52;
    q[THIGH] = -FRAC_PI_2 - 0.52;
    q[TORSO] = FRAC_PI_2;
    q[STABILISER] = -0.8;
    solve_castor_contact(model, contacts, data, &mut q)?;
    Ok(q)
}
