//! Static equilibrium with contacts: the actuator torques and contact forces that hold a pose.

use super::contact::{ContactModel, contact_jacobian};
use super::dynamics::generalized_gravity;
use crate::data::{CONTACT_ROWS, Data};
use crate::model::Model;
use nalgebra::{DMatrix, DVector, Vector3};

/// Torques and contact forces that hold a configuration at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticEquilibrium {
    /// Actuator torques (nu), in the order of `model.actuated` (N m).
    pub tau: DVector<f64>,
    /// Contact forces `[wheel f_z, wheel f_x, castor f_z]` (N).
    pub lambda: Vector3<f64>,
}

/// Why [`static_equilibrium`] has no unique answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticsError {
    /// The model does not have as many actuators + contact rows as coordinates.
    #[error("static equilibrium needs nu + 3 = nv, the model has nu = {nu}, nv = {nv}")]
    NotSquare {
        /// Actuated joints.
        nu: usize,
        /// Coordinates.
        nv: usize,
    },
    /// `[Sᵀ J_cᵀ]` is singular at this configuration (contacts cannot hold the base).
    #[error("the contacts and actuators cannot hold this configuration ([S^T J_c^T] is singular)")]
    Singular,
    /// A non-finite value in `q`.
    #[error("q[{0}] is not finite")]
    NonFinite(usize),
}

/// Solves `g(q) = Sᵀ τ + J_cᵀ λ` for `(τ, λ)`: the joint torques and contact forces that keep
/// configuration `q` at rest (`v = 0`, `q̈ = 0`). The contacts are taken as bilateral here; a
/// negative normal force in the answer means the pose cannot be held on the ground.
pub fn static_equilibrium(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    q: &[f64],
) -> Result<StaticEquilibrium, StaticsError> {
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        return Err(StaticsError::NonFinite(i));
    }
    let (nv, nu) = (model.nv(), model.nu());
    if nu + CONTACT_ROWS != nv {
        return Err(StaticsError::NotSquare { nu, nv });
    }
    let g = generalized_gravity(model, data, q).clone();
    contact_jacobian(model, contacts, data);
    let mut a = DMatrix::zeros(nv, nv);
    for (k, &j) in model.actuated.iter().enumerate() {
        a[(j, k)] = 1.0;
    }
    for r in 0..CONTACT_ROWS {
        for i in 0..nv {
            a[(i, nu + r)] = data.jc[(r, i)];
        }
    }
    let x = a.lu().solve(&g).ok_or(StaticsError::Singular)?;
    Ok(StaticEquilibrium {
        tau: x.rows(0, nu).into_owned(),
        lambda: Vector3::new(x[nu], x[nu + 1], x[nu + 2]),
    })
}
