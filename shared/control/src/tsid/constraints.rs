//! Constraints of the TSID QP over `x = (q̈, τ, λ)`.
//!
//! Equalities (12 rows): the floating-base dynamics `M q̈ − Sᵀ τ − J_cᵀ λ = −h` (9) and the
//! contact condition `J_c q̈ = −J̇_c q̇` (3). Inequalities (`C x ≥ d`, 26 rows): torque limits
//! (12), contact normal forces ≥ `min_normal_force` (2), the wheel friction cone
//! `μ f_z ± f_x ≥ 0` (2), and joint-position limits through acceleration bounds over a
//! prediction horizon δt (10): `q + q̇ δt + ½ q̈ δt² ∈ [lower, upper]`.

/// Inequality row offsets.
pub mod rows {
    /// First of 12 torque-limit rows (`τ_k ≥ −e_k`, then `−τ_k ≥ −e_k`).
    pub const TORQUE: usize = 0;
    /// Wheel normal force row.
    pub const WHEEL_NORMAL: usize = 12;
    /// Castor normal force row.
    pub const CASTOR_NORMAL: usize = 13;
    /// First of 2 friction-cone rows.
    pub const FRICTION: usize = 14;
    /// First of 10 joint-limit rows (lower then upper for each of 5 joints).
    pub const JOINT_LIMIT: usize = 16;
    /// Number of inequality rows.
    pub const COUNT: usize = 26;
}

/// Number of equality rows.
pub const N_EQ: usize = 12;

/// Settings of the inequality constraints, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintSettings {
    /// Minimum contact normal force at each contact (N). Default 30 N (the paper).
    pub min_normal_force: f64,
    /// Prediction horizon of the joint-limit acceleration bounds (s). Default 0.05 s.
    pub limit_horizon: f64,
    /// Clamp of the joint-limit acceleration bounds (rad/s²), so that a joint near its limit
    /// is not asked for an impossible deceleration. Default 200 rad/s².
    pub limit_accel_clamp: f64,
}

impl Default for ConstraintSettings {
    fn default() -> Self {
        ConstraintSettings {
            min_normal_force: 30.0,
            limit_horizon: 0.05,
            limit_accel_clamp: 200.0,
        }
    }
}

/// An invalid constraint setting.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("constraint setting `{field}` = {value}: expected {expected}")]
pub struct ConstraintSettingsError {
    /// Field.
    pub field: &'static str,
    /// Value.
    pub value: f64,
    /// Expected.
    pub expected: &'static str,
}

impl ConstraintSettings {
    /// Checks the fields (NaN fails), naming the first bad one.
    pub fn validate(&self) -> Result<(), ConstraintSettingsError> {
        let check = |ok: bool, field, value, expected| {
            if ok {
                Ok(())
            } else {
                Err(ConstraintSettingsError {
                    field,
                    value,
                    expected,
                })
            }
        };
        check(
            self.min_normal_force.is_finite() && self.min_normal_force >= 0.0,
            "min_normal_force",
            self.min_normal_force,
            "a finite force >= 0 N",
        )?;
        check(
            self.limit_horizon.is_finite() && self.limit_horizon > 0.0,
            "limit_horizon",
            self.limit_horizon,
            "a finite horizon > 0 s",
        )?;
        check(
            self.limit_accel_clamp.is_finite() && self.limit_accel_clamp > 0.0,
            "limit_accel_clamp",
            self.limit_accel_clamp,
            "a finite acceleration > 0 rad/s^2",
        )
    }

    /// The acceleration bounds `[lo, hi]` that keep `q + q̇ δt + ½ q̈ δt²` inside
    /// `[lower, upper]`, clamped to `±limit_accel_clamp` (and ordered).
    pub fn acceleration_bounds(&self, q: f64, v: f64, lower: f64, upper: f64) -> (f64, f64) {
        let dt = self.limit_horizon;
        let k = 2.0 / (dt * dt);
        let c = self.limit_accel_clamp;
        let lo = (k * (lower - q - v * dt)).clamp(-c, c);
        let hi = (k * (upper - q - v * dt)).clamp(-c, c);
        (lo.min(hi), hi.max(lo))
    }
}
