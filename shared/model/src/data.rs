//! The preallocated workspace of the algorithms (Pinocchio's `Data`).

use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Se2};
use nalgebra::{DMatrix, DVector, Vector2, Vector3};

/// Number of contact constraint rows of Aerobot: wheel normal, wheel rolling, castor normal.
pub const CONTACT_ROWS: usize = 3;

/// Everything the algorithms compute, sized once from a [`Model`]. After [`Data::new`] no
/// algorithm of this crate allocates.
///
/// Spatial quantities are in the world frame at the world origin. Each field says which
/// algorithm fills it.
#[derive(Debug, Clone)]
pub struct Data {
    /// Body placements in the world (`oMi`); [`crate::forward_kinematics`].
    pub o_m_i: Vec<Se2>,
    /// Joint motion subspaces in the world; [`crate::forward_kinematics`].
    pub s: Vec<Motion>,
    /// Body spatial velocities; [`crate::forward_kinematics_with_velocity`].
    pub v: Vec<Motion>,
    /// Body spatial accelerations of `q̇` alone (`q̈ = 0`, no gravity): the `J̇ q̇` terms;
    /// [`crate::forward_kinematics_with_velocity`].
    pub a_drift: Vec<Motion>,
    /// Body spatial accelerations (no gravity); [`crate::forward_kinematics_with_acceleration`].
    pub a: Vec<Motion>,
    /// Body inertias in the world; [`crate::forward_kinematics`].
    pub o_inertia: Vec<Inertia>,
    /// Frame placements in the world (`oMf`); [`crate::forward_kinematics`].
    pub o_m_f: Vec<Se2>,

    /// Joint-space inertia matrix `M(q)` (nv × nv, symmetric); [`crate::crba`].
    pub m: DMatrix<f64>,
    /// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` (nv); [`crate::nonlinear_effects`].
    pub nle: DVector<f64>,
    /// Generalized gravity `g(q)` (nv); [`crate::generalized_gravity`].
    pub g: DVector<f64>,
    /// Joint forces of [`crate::rnea`] (nv).
    pub tau: DVector<f64>,
    /// Joint accelerations of [`crate::aba`] (nv).
    pub ddq: DVector<f64>,

    /// Centre of mass position, velocity and acceleration (m, m/s, m/s²);
    /// [`crate::center_of_mass`].
    pub com: [Vector2<f64>; 3],
    /// Each frame's (URDF link's) own COM position, velocity and acceleration in the world;
    /// [`crate::center_of_mass`].
    pub link_com: Vec<[Vector2<f64>; 3]>,
    /// COM Jacobian (2 × nv, rows x and z); [`crate::jacobian_center_of_mass`].
    pub j_com: DMatrix<f64>,
    /// Contact Jacobian (3 × nv); [`crate::contact_jacobian`].
    pub jc: DMatrix<f64>,
    /// `J̇_c q̇` (3); [`crate::contact_jacobian`].
    pub jc_dot_v: Vector3<f64>,

    // Workspaces.
    pub(crate) f: Vec<Force>,
    pub(crate) ycrb: Vec<Inertia>,
    pub(crate) aba_ia: Vec<Inertia>,
    pub(crate) aba_pa: Vec<Force>,
    pub(crate) aba_u: Vec<Force>,
    pub(crate) aba_d: Vec<f64>,
    pub(crate) aba_uu: Vec<f64>,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Data {
        let nb = model.joints.len();
        let nv = model.nv();
        let nf = model.frames.len();
        Data {
            o_m_i: vec![Se2::IDENTITY; nb],
            s: vec![Motion::ZERO; nb],
            v: vec![Motion::ZERO; nb],
            a_drift: vec![Motion::ZERO; nb],
            a: vec![Motion::ZERO; nb],
            o_inertia: vec![Inertia::zero(); nb],
            o_m_f: vec![Se2::IDENTITY; nf],
            m: DMatrix::zeros(nv, nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            tau: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            com: [Vector2::zeros(); 3],
            link_com: vec![[Vector2::zeros(); 3]; nf],
            j_com: DMatrix::zeros(2, nv),
            jc: DMatrix::zeros(CONTACT_ROWS, nv),
            jc_dot_v: Vector3::zeros(),
            f: vec![Force::ZERO; nb],
            ycrb: vec![Inertia::zero(); nb],
            aba_ia: vec![Inertia::zero(); nb],
            aba_pa: vec![Force::ZERO; nb],
            aba_u: vec![Force::ZERO; nb],
            aba_d: vec![0.0; nb],
            aba_uu: vec![0.0; nb],
        }
    }
}
