//! The preallocated workspace of the algorithms (Pinocchio's `Data`).

use crate::model::Model;
use crate::scalar::Real;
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
pub struct Data<T: Real = f64> {
    /// Body placements in the world (`oMi`); [`crate::forward_kinematics`].
    pub o_m_i: Vec<Se2<T>>,
    /// Joint motion subspaces in the world; [`crate::forward_kinematics`].
    pub s: Vec<Motion<T>>,
    /// Body spatial velocities; [`crate::forward_kinematics_with_velocity`].
    pub v: Vec<Motion<T>>,
    /// Body spatial accelerations of `q̇` alone (`q̈ = 0`, no gravity): the `J̇ q̇` terms;
    /// [`crate::forward_kinematics_with_velocity`].
    pub a_drift: Vec<Motion<T>>,
    /// Body spatial accelerations (no gravity); [`crate::forward_kinematics_with_acceleration`].
    pub a: Vec<Motion<T>>,
    /// Body inertias in the world; [`crate::forward_kinematics`].
    pub o_inertia: Vec<Inertia<T>>,
    /// Frame placements in the world (`oMf`); [`crate::forward_kinematics`].
    pub o_m_f: Vec<Se2<T>>,

    /// Joint-space inertia matrix `M(q)` (nv × nv, symmetric); [`crate::crba`].
    pub m: DMatrix<T>,
    /// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` (nv); [`crate::nonlinear_effects`].
    pub nle: DVector<T>,
    /// Generalized gravity `g(q)` (nv); [`crate::generalized_gravity`].
    pub g: DVector<T>,
    /// Joint forces of [`crate::rnea`] (nv).
    pub tau: DVector<T>,
    /// Joint accelerations of [`crate::aba`] (nv).
    pub ddq: DVector<T>,

    /// Centre of mass position, velocity and acceleration (m, m/s, m/s²);
    /// [`crate::center_of_mass`].
    pub com: [Vector2<T>; 3],
    /// Each frame's (URDF link's) own COM position, velocity and acceleration in the world;
    /// [`crate::center_of_mass`].
    pub link_com: Vec<[Vector2<T>; 3]>,
    /// COM Jacobian (2 × nv, rows x and z); [`crate::jacobian_center_of_mass`].
    pub j_com: DMatrix<T>,
    /// Contact Jacobian (3 × nv); [`crate::contact_jacobian`].
    pub jc: DMatrix<T>,
    /// `J̇_c q̇` (3); [`crate::contact_jacobian`].
    pub jc_dot_v: Vector3<T>,

    // Workspaces.
    pub(crate) f: Vec<Force<T>>,
    pub(crate) ycrb: Vec<Inertia<T>>,
    pub(crate) aba_ia: Vec<Inertia<T>>,
    pub(crate) aba_pa: Vec<Force<T>>,
    pub(crate) aba_u: Vec<Force<T>>,
    pub(crate) aba_d: Vec<T>,
    pub(crate) aba_uu: Vec<T>,
}

impl Data<f64> {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Data {
        Data::for_scalar(model)
    }
}

impl<T: Real> Data<T> {
    /// Allocates every buffer for `model`, in scalar `T` (e.g. a [`crate::scalar::Dual`] to
    /// differentiate the generic algorithms).
    pub fn for_scalar(model: &Model) -> Data<T> {
        let z = T::zero();
        let v2 = Vector2::new(z, z);
        let nb = model.joints.len();
        let nv = model.nv();
        let nf = model.frames.len();
        Data {
            o_m_i: vec![Se2::identity(); nb],
            s: vec![Motion::zero(); nb],
            v: vec![Motion::zero(); nb],
            a_drift: vec![Motion::zero(); nb],
            a: vec![Motion::zero(); nb],
            o_inertia: vec![Inertia::zero(); nb],
            o_m_f: vec![Se2::identity(); nf],
            m: DMatrix::zeros(nv, nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            tau: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            com: [v2; 3],
            link_com: vec![[v2; 3]; nf],
            j_com: DMatrix::zeros(2, nv),
            jc: DMatrix::zeros(CONTACT_ROWS, nv),
            jc_dot_v: Vector3::zeros(),
            f: vec![Force::zero(); nb],
            ycrb: vec![Inertia::zero(); nb],
            aba_ia: vec![Inertia::zero(); nb],
            aba_pa: vec![Force::zero(); nb],
            aba_u: vec![Force::zero(); nb],
            aba_d: vec![z; nb],
            aba_uu: vec![z; nb],
        }
    }
}
