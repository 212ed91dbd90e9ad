//! Tasks: rows `A q̈ ≈ b` with a weight, from a reference and the current state.
//!
//! Every task is a PD on a task-space error, `b = ä_ref + K_p e + K_d ė − J̇ q̇`.

use aerobot_model::Data;
use aerobot_model::aerobot::{BASE_PITCH, NQ, THIGH, TORSO, WHEEL};
use nalgebra::{SMatrix, SVector};

/// COM task gains and weight. Paper: `K_p = diag(200, 300)`, `K_d = diag(120, 50)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComTask {
    /// Proportional gains (x, z) (1/s²).
    pub kp: [f64; 2],
    /// Derivative gains (x, z) (1/s).
    pub kd: [f64; 2],
    /// Task weight.
    pub weight: f64,
}

impl Default for ComTask {
    fn default() -> Self {
        ComTask {
            kp: [200.0, 300.0],
            kd: [120.0, 50.0],
            weight: 1.0,
        }
    }
}

/// A COM reference: position, velocity, acceleration (m, m/s, m/s²), `[x, z]` each.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComReference {
    /// Position.
    pub pos: [f64; 2],
    /// Velocity.
    pub vel: [f64; 2],
    /// Acceleration.
    pub acc: [f64; 2],
}

impl ComTask {
    /// Fills the two rows (x, z) from `data` after [`aerobot_model::compute_all_terms`]
    /// (`data.com` holds the COM and its `J̇ q̇` drift, `data.j_com` its Jacobian). Returns the
    /// position error.
    pub fn compute(
        &self,
        _t: f64,
        reference: &ComReference,
        data: &Data,
        a: &mut SMatrix<f64, 2, NQ>,
        b: &mut SVector<f64, 2>,
    ) -> [f64; 2] {
        let [c, cd, drift] = data.com;
        let mut err = [0.0; 2];
        for r in 0..2 {
            for i in 0..NQ {
                a[(r, i)] = data.j_com[(r, i)];
            }
            let e = reference.pos[r] - c[r];
            let ed = reference.vel[r] - cd[r];
            b[r] = reference.acc[r] + self.kp[r] * e + self.kd[r] * ed - drift[r];
            err[r] = e;
        }
        err
    }
}

/// Torso world-orientation task (beyond the paper): keeps `θ_torso = pitch + thigh + torso`
/// at a reference (0 = upright).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorsoTask {
    /// Proportional gain (1/s²).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// Task weight.
    pub weight: f64,
}

impl Default for TorsoTask {
    fn default() -> Self {
        TorsoTask {
            kp: 100.0,
            kd: 20.0,
            weight: 0.5,
        }
    }
}

impl TorsoTask {
    /// The torso world angle and rate from a state.
    pub fn angle(q: &[f64; NQ], v: &[f64; NQ]) -> (f64, f64) {
        (
            q[BASE_PITCH] + q[THIGH] + q[TORSO],
            v[BASE_PITCH] + v[THIGH] + v[TORSO],
        )
    }

    /// Fills the row (the angle is linear in `q`, so `J̇ = 0`). Returns the error.
    pub fn compute(
        &self,
        _t: f64,
        reference: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        a: &mut SMatrix<f64, 1, NQ>,
        b: &mut f64,
    ) -> f64 {
        a.fill(0.0);
        a[BASE_PITCH] = 1.0;
        a[THIGH] = 1.0;
        a[TORSO] = 1.0;
        let (th, thd) = Self::angle(q, v);
        let e = reference - th;
        *b = self.kp * e - self.kd * thd;
        e
    }
}

/// Joint posture regularisation (beyond the paper): `q̈_j ≈ K_p (q_ref − q) − K_d q̇` on the
/// actuated joints except the wheel, which stays free to balance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostureTask {
    /// Proportional gain (1/s²).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// Task weight.
    pub weight: f64,
}

impl Default for PostureTask {
    fn default() -> Self {
        PostureTask {
            kp: 30.0,
            kd: 10.0,
            weight: 0.01,
        }
    }
}

/// Joints the posture task acts on (stabiliser, thigh, torso, shoulders).
pub const POSTURE_JOINTS: [usize; 5] = aerobot_model::aerobot::BODY_JOINTS;

impl PostureTask {
    /// Fills the rows (one per posture joint). Returns the largest absolute error.
    pub fn compute(
        &self,
        _t: f64,
        q_ref: &[f64; NQ],
        q: &[f64; NQ],
        v: &[f64; NQ],
        a: &mut SMatrix<f64, 5, NQ>,
        b: &mut SVector<f64, 5>,
    ) -> f64 {
        a.fill(0.0);
        let mut worst: f64 = 0.0;
        for (r, &j) in POSTURE_JOINTS.iter().enumerate() {
            a[(r, j)] = 1.0;
            let e = q_ref[j] - q[j];
            b[r] = self.kp * e - self.kd * v[j];
            worst = worst.max(e.abs());
        }
        worst
    }
}

/// Wheel task (beyond the paper): `q̈_w ≈ K_p (q_ref,w − q_w) − K_d q̇_w` on the drive wheel's
/// angle, i.e. on where the robot stands along the ground. With both contacts closed the COM
/// task alone leaves the rolling direction free: the robot can keep its COM still while the
/// wheel rolls back under it and unloads the castor, which is how the fast profile ended on the
/// castor's 30 N floor and tipped when `hold` braked the rolling wheel. The reference is the
/// posture reference's wheel angle, consistent with the COM-x reference of the end pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelTask {
    /// Proportional gain (1/s²).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// Task weight.
    pub weight: f64,
}

impl Default for WheelTask {
    fn default() -> Self {
        WheelTask {
            kp: 20.0,
            kd: 10.0,
            weight: 0.05,
        }
    }
}

impl WheelTask {
    /// Fills the row. Returns the wheel angle error (rad).
    pub fn compute(
        &self,
        _t: f64,
        q_ref: &[f64; NQ],
        q: &[f64; NQ],
        v: &[f64; NQ],
        a: &mut SMatrix<f64, 1, NQ>,
        b: &mut f64,
    ) -> f64 {
        a.fill(0.0);
        a[WHEEL] = 1.0;
        let e = q_ref[WHEEL] - q[WHEEL];
        *b = self.kp * e - self.kd * v[WHEEL];
        e
    }
}
