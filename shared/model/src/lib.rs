//! Planar (sagittal) rigid-body model of Aerobot, in the style of Pinocchio.
//!
//! - [`Model`]: immutable, built once from a URDF by [`urdf::model_from_str`]
//!   (planar floating base `x, z, pitch` + the revolute/continuous tree; fixed links merged).
//! - [`Data`]: every buffer the algorithms need, allocated once by [`Data::new`]; after that no
//!   algorithm allocates.
//! - Algorithms are free functions with the canonical names: [`forward_kinematics`],
//!   [`crba`] (`M`), [`rnea`] (inverse dynamics), [`nonlinear_effects`] (`h`),
//!   [`generalized_gravity`] (`g`), [`aba`] (forward dynamics), [`center_of_mass`],
//!   [`jacobian_center_of_mass`], [`frame_jacobian`], [`contact_jacobian`] (`J_c`,
//!   `J̇_c q̇`), [`zmp`], [`static_equilibrium`].
//!
//! Dimensions: `nq = nv` (every coordinate is a scalar; the base pitch is an angle), `nu`
//! actuated joints. For Aerobot nq = nv = 9, nu = 6, see [`aerobot`]. Units are SI; spatial
//! quantities are in the world frame at the world origin (see [`spatial`]).
//!
//! The kinematics, [`rnea`], [`center_of_mass`], [`zmp`], [`contact_points`] and
//! [`contact_jacobian`] are generic over the scalar ([`scalar::Real`]: `f64`, the default of
//! [`Data`], or the forward-mode dual number [`scalar::Dual`]), so a caller can take their exact
//! derivatives (the planner does); [`crba`], [`aba`] and the statics stay `f64`.
//!
//! The crate does no I/O and reads no clock: the caller reads the URDF file and passes its text.

pub mod aerobot;
pub mod algorithms;
pub mod closed_chain;
pub mod data;
pub mod linalg;
pub mod model;
pub mod scalar;
pub mod spatial;
pub mod urdf;

pub use algorithms::com::{
    center_of_mass, center_of_mass_from_kinematics, center_of_mass_position,
    jacobian_center_of_mass, jacobian_center_of_mass_from_kinematics, zmp,
};
pub use algorithms::contact::{
    ContactModel, ContactModelError, ContactPoints, contact_jacobian, contact_points,
};
pub use algorithms::dynamics::{
    aba, crba, crba_from_kinematics, generalized_gravity, nonlinear_effects,
    nonlinear_effects_from_kinematics, rnea, rnea_from_kinematics,
};
pub use algorithms::kinematics::{
    acceleration_pass, forward_kinematics, forward_kinematics_with_acceleration,
    forward_kinematics_with_velocity, frame_classical_acceleration_drift, frame_jacobian,
    point_classical_acceleration, point_jacobian, point_velocity, velocity_pass,
};
pub use algorithms::statics::{StaticEquilibrium, StaticsError, static_equilibrium};
pub use closed_chain::{ClosedChain, ClosureError};
pub use data::{CONTACT_ROWS, Data};
pub use model::{Body, BodyInertia, Frame, Joint, JointKind, JointLimits, Model, RootJoint};
pub use scalar::{Dual, Real};
pub use urdf::{LoadOptions, UrdfError, model_from_str};

/// Every term a 1 kHz controller needs at one state, from one kinematics pass: `M` (`data.m`),
/// `h` (`data.nle`), the COM and its `J̇ q̇` drift (`data.com`), `J_com` (`data.j_com`), and
/// `J_c`, `J̇_c q̇` (`data.jc`, `data.jc_dot_v`). Pinocchio's `computeAllTerms`.
pub fn compute_all_terms(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) {
    forward_kinematics_with_velocity(model, data, q, v);
    crba_from_kinematics(model, data);
    nonlinear_effects_from_kinematics(model, data);
    center_of_mass_from_kinematics(model, data, true);
    jacobian_center_of_mass_from_kinematics(model, data);
    contact_jacobian(model, contacts, data);
}
