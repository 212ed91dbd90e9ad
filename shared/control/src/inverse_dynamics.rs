//! Inverse dynamics by orthogonal decomposition of the contact Jacobian (the paper's eq. 13–14,
//! after Mistry, Buchli & Schaal 2010), plus the joint PD of the TO follower and the `hold`
//! mode.
//!
//! With `J_cᵀ = Q [R; 0]` (QR, `Q` 9 × 9 orthogonal), premultiplying the floating-base dynamics
//! `M q̈ + h = Sᵀ τ + J_cᵀ λ` by `Qᵀ` splits it into 3 rows that contain the contact forces and
//! `nv − 3 = 6` rows `S_u Qᵀ (M q̈ + h) = S_u Qᵀ Sᵀ τ` (`S_u = [0 I]`) that do not. The
//! feed-forward torque is therefore
//! `τ = (S_u Qᵀ Sᵀ)⁺ S_u Qᵀ (M q̈_d + h)`, and the contact forces it implies follow from the
//! first rows, `λ = R⁻¹ [I 0] Qᵀ (M q̈_d + h − Sᵀ τ)`.
//! Everything is fixed-size (stack) linear algebra: no allocation per call.

use aerobot_model::aerobot::{NQ, NU};
use nalgebra::{SMatrix, SVector};

/// 9 × 9 matrix.
pub type Mat9 = SMatrix<f64, NQ, NQ>;
/// 9-vector.
pub type Vec9 = SVector<f64, NQ>;
/// 3 × 9 contact Jacobian.
pub type Mat3x9 = SMatrix<f64, 3, NQ>;
/// Actuator vector.
pub type VecU = SVector<f64, NU>;

/// Why the projected inverse dynamics has no answer.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IdError {
    /// The contact Jacobian does not have full row rank (a contact constraint is redundant).
    #[error("the contact Jacobian is rank deficient (|R_ii| = {0:.3e})")]
    RankDeficientContacts(f64),
    /// `S_u Qᵀ Sᵀ` is singular: the actuators cannot act on the unconstrained directions.
    #[error("the actuators cannot span the contact null space (S_u Q^T S^T singular)")]
    Underactuated,
    /// A non-finite input or result.
    #[error("non-finite {0} in the inverse dynamics")]
    NonFinite(&'static str),
}

/// Torques and the contact forces they imply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdSolution {
    /// Actuator torques (N m), in `model.actuated` order.
    pub tau: VecU,
    /// Contact forces `[wheel f_z, wheel f_x, castor f_z]` (N).
    pub lambda: SVector<f64, 3>,
}

/// `τ = (S_u Qᵀ Sᵀ)⁺ S_u Qᵀ (M q̈_d + h)` and the implied `λ` (see the module docs).
/// `actuated[k]` is the coordinate index of actuator `k`.
pub fn projected_inverse_dynamics(
    m: &Mat9,
    h: &Vec9,
    jc: &Mat3x9,
    qdd_des: &Vec9,
    actuated: &[usize; NU],
) -> Result<IdSolution, IdError> {
    let b = m * qdd_des + h;
    if !b.iter().all(|x| x.is_finite()) || !jc.iter().all(|x| x.is_finite()) {
        return Err(IdError::NonFinite("input"));
    }
    let qr = jc.transpose().qr();
    let r = qr.r();
    let rmin = (0..3)
        .map(|i| r[(i, i)].abs())
        .fold(f64::INFINITY, f64::min);
    let scale = jc.norm().max(1.0);
    if rmin <= 1e-12 * scale {
        return Err(IdError::RankDeficientContacts(rmin));
    }
    let mut qt_b = b;
    qr.q_tr_mul(&mut qt_b);
    let mut qt_st = SMatrix::<f64, NQ, NU>::zeros();
    for (k, &j) in actuated.iter().enumerate() {
        qt_st[(j, k)] = 1.0;
    }
    qr.q_tr_mul(&mut qt_st);
    let a: SMatrix<f64, NU, NU> = qt_st.fixed_rows::<NU>(3).into_owned();
    let rhs: VecU = qt_b.fixed_rows::<NU>(3).into_owned();
    let tau = a.lu().solve(&rhs).ok_or(IdError::Underactuated)?;
    // λ from the constrained rows: R λ = [I 0] Qᵀ (b − Sᵀ τ).
    let top = qt_b.fixed_rows::<3>(0) - qt_st.fixed_rows::<3>(0) * tau;
    let lambda = r
        .solve_upper_triangular(&top)
        .ok_or(IdError::RankDeficientContacts(rmin))?;
    if !tau.iter().chain(lambda.iter()).all(|x| x.is_finite()) {
        return Err(IdError::NonFinite("torque"));
    }
    Ok(IdSolution { tau, lambda })
}

/// Joint PD gains on the actuators, `u = τ + P (q_d − q) + D (q̇_d − q̇)`.
///
/// The paper prints `P (q − q_d)`; with positive gains that sign destabilises, so the
/// stabilising `P (q_d − q)` is used here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    /// Proportional gains (N m / rad), actuator order.
    pub p: [f64; NU],
    /// Derivative gains (N m s / rad), actuator order.
    pub d: [f64; NU],
}

impl PdGains {
    /// The paper's gains: P = diag(60, 75, 40, 40, 40), D = diag(55, 55, 33, 35, 35) for
    /// stabiliser, thigh, torso, left and right shoulder; the wheel (first actuator) is held by
    /// its own PD, P = 40, D = 4 (ours: the paper gives none).
    pub const PAPER: PdGains = PdGains {
        p: [40.0, 60.0, 75.0, 40.0, 40.0, 40.0],
        d: [4.0, 55.0, 55.0, 33.0, 35.0, 35.0],
    };

    /// Checks the gains are finite and non-negative, naming the first bad one.
    pub fn validate(&self) -> Result<(), GainError> {
        for (name, gains) in [("p", &self.p), ("d", &self.d)] {
            if let Some(index) = gains.iter().position(|g| !(g.is_finite() && *g >= 0.0)) {
                return Err(GainError {
                    field: name,
                    index,
                    value: gains[index],
                });
            }
        }
        Ok(())
    }

    /// `P (q_d − q) + D (q̇_d − q̇)` on the actuated coordinates.
    pub fn feedback(
        &self,
        actuated: &[usize; NU],
        q_d: &[f64; NQ],
        q: &[f64; NQ],
        v_d: &[f64; NQ],
        v: &[f64; NQ],
    ) -> VecU {
        VecU::from_fn(|k, _| {
            let j = actuated[k];
            self.p[k] * (q_d[j] - q[j]) + self.d[k] * (v_d[j] - v[j])
        })
    }
}

/// An invalid gain.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("gain {field}[{index}] = {value}: expected a finite value >= 0")]
pub struct GainError {
    /// `p` or `d`.
    pub field: &'static str,
    /// Actuator index.
    pub index: usize,
    /// Value.
    pub value: f64,
}
