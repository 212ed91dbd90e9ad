//! Aerobot's ground contacts: the drive wheel (rolling with Coulomb friction) and the castor
//! (frictionless), their constraint Jacobian `J_c` and `J̇_c q̇`.

use super::kinematics::point_classical_acceleration;
use crate::data::Data;
use crate::model::Model;
use crate::scalar::Real;
use nalgebra::{Vector2, Vector3};

/// Row of the wheel normal constraint (axle height stays at the wheel radius).
pub const ROW_WHEEL_NORMAL: usize = 0;
/// Row of the wheel rolling constraint (the material contact point does not slide).
pub const ROW_WHEEL_ROLLING: usize = 1;
/// Row of the castor normal constraint (castor centre height stays at its radius).
pub const ROW_CASTOR_NORMAL: usize = 2;

/// Default Coulomb friction coefficient of the drive wheel on the floor.
pub const DEFAULT_WHEEL_FRICTION: f64 = 0.8;

/// Where the contacts are on the model, and their parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactModel {
    /// Frame (URDF link) of the drive wheel; the wheel centre is its origin.
    pub wheel_frame: usize,
    /// Body the wheel frame is attached to (the wheel, which spins).
    pub wheel_body: usize,
    /// Drive-wheel radius (m), from its collision cylinder.
    pub wheel_radius: f64,
    /// Frame (URDF link) of the castor; its centre is its origin.
    pub castor_frame: usize,
    /// Body the castor frame is attached to.
    pub castor_body: usize,
    /// Castor radius (m), from its collision cylinder.
    pub castor_radius: f64,
    /// Coulomb friction coefficient at the drive wheel.
    pub mu: f64,
}

/// Why a [`ContactModel`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactModelError {
    /// The contact link does not exist in the model.
    #[error("contact link '{0}' is not a link of the model")]
    MissingLink(String),
    /// The contact link has no cylinder/sphere collision geometry to take its radius from.
    #[error("contact link '{0}' has no cylinder or sphere <collision> geometry to give its radius")]
    MissingRadius(String),
    /// The contact link is welded to the world.
    #[error("contact link '{0}' is fixed to the world")]
    FixedToWorld(String),
    /// Invalid friction coefficient.
    #[error("wheel friction coefficient mu = {0}: expected a finite value >= 0")]
    Friction(f64),
}

impl ContactModel {
    /// Contacts at links `wheel` and `castor`, with friction coefficient `mu` at the wheel.
    pub fn new(
        model: &Model,
        wheel: &str,
        castor: &str,
        mu: f64,
    ) -> Result<Self, ContactModelError> {
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(ContactModelError::Friction(mu));
        }
        let find = |name: &str| -> Result<(usize, usize, f64), ContactModelError> {
            let f = model
                .frame_id(name)
                .ok_or_else(|| ContactModelError::MissingLink(name.into()))?;
            let frame = &model.frames[f];
            let body = frame
                .body
                .ok_or_else(|| ContactModelError::FixedToWorld(name.into()))?;
            let r = frame
                .collision_radius
                .filter(|r| r.is_finite() && *r > 0.0)
                .ok_or_else(|| ContactModelError::MissingRadius(name.into()))?;
            Ok((f, body, r))
        };
        let (wheel_frame, wheel_body, wheel_radius) = find(wheel)?;
        let (castor_frame, castor_body, castor_radius) = find(castor)?;
        Ok(ContactModel {
            wheel_frame,
            wheel_body,
            wheel_radius,
            castor_frame,
            castor_body,
            castor_radius,
            mu,
        })
    }

    /// Aerobot's contacts: links `drive_wheel` and `castor`, mu = 0.8.
    pub fn aerobot(model: &Model) -> Result<Self, ContactModelError> {
        Self::new(model, "drive_wheel", "castor", DEFAULT_WHEEL_FRICTION)
    }
}

/// Contact geometry of the current configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoints<T: Real = f64> {
    /// Drive-wheel centre (axle) in the world (m).
    pub wheel_centre: Vector2<T>,
    /// Castor centre in the world (m).
    pub castor_centre: Vector2<T>,
    /// Absolute wheel angle in the world (rad): rolling without slip keeps
    /// `wheel_centre.x − r·wheel_angle` constant.
    pub wheel_angle: T,
    /// Wheel-centre height above its rolling height, `z − r` (m); negative = penetration.
    pub wheel_gap: T,
    /// Castor-centre height above its rolling height, `z − r` (m).
    pub castor_gap: T,
}

impl<T: Real> ContactPoints<T> {
    /// The support segment on the ground, `[x_min, x_max]` between the two contact points.
    pub fn support_segment(&self) -> [T; 2] {
        let (a, b) = (self.castor_centre.x, self.wheel_centre.x);
        if a.re() <= b.re() { [a, b] } else { [b, a] }
    }
}

/// Contact points from the placements in `data` (after any forward-kinematics call).
pub fn contact_points<T: Real>(contacts: &ContactModel, data: &Data<T>) -> ContactPoints<T> {
    let w = data.o_m_f[contacts.wheel_frame];
    let c = data.o_m_f[contacts.castor_frame];
    ContactPoints {
        wheel_centre: w.translation,
        castor_centre: c.translation,
        wheel_angle: w.angle,
        wheel_gap: w.translation.y - T::from_f64(contacts.wheel_radius),
        castor_gap: c.translation.y - T::from_f64(contacts.castor_radius),
    }
}

/// The contact Jacobian `J_c` (3 × nv) into `data.jc` and `J̇_c q̇` into `data.jc_dot_v`, in
/// row order wheel normal, wheel rolling, castor normal. Needs
/// [`crate::forward_kinematics_with_velocity`] for `J̇_c q̇` (plain
/// [`crate::forward_kinematics`] suffices for `J_c` alone).
///
/// Rows: (1) the axle's vertical velocity; (2) the horizontal velocity of the wheel's material
/// contact point, `ẋ_axle − r ω_wheel`; (3) the castor centre's vertical velocity. `J̇_c q̇`
/// differentiates those same rows, so the normal rows carry no centripetal `r ω²` term.
pub fn contact_jacobian<T: Real>(model: &Model, contacts: &ContactModel, data: &mut Data<T>) {
    let wheel = data.o_m_f[contacts.wheel_frame].translation;
    let castor = data.o_m_f[contacts.castor_frame].translation;
    let r = contacts.wheel_radius;
    data.jc.fill(T::zero());
    let mut j = Some(contacts.wheel_body);
    while let Some(i) = j {
        let s = data.s[i];
        let lin = s.linear_at(wheel);
        data.jc[(ROW_WHEEL_NORMAL, i)] = lin.y;
        data.jc[(ROW_WHEEL_ROLLING, i)] = lin.x - s.w.scale(r);
        j = model.joints[i].parent;
    }
    let mut j = Some(contacts.castor_body);
    while let Some(i) = j {
        data.jc[(ROW_CASTOR_NORMAL, i)] = data.s[i].linear_at(castor).y;
        j = model.joints[i].parent;
    }
    let (alpha_w, acc_w) =
        point_classical_acceleration(data, Some(contacts.wheel_body), wheel, true);
    let (_, acc_c) = point_classical_acceleration(data, Some(contacts.castor_body), castor, true);
    data.jc_dot_v = Vector3::new(acc_w.y, acc_w.x - alpha_w.scale(r), acc_c.y);
}
