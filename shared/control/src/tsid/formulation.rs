//! Assembles the TSID tasks and constraints into one dense QP, in place, every tick.

use super::constraints::{ConstraintSettings, ConstraintSettingsError, N_EQ, rows};
use super::tasks::{ComReference, ComTask, POSTURE_JOINTS, PostureTask, TorsoTask, WheelTask};
use super::{NX, X_LAMBDA, X_QDD, X_TAU};
use crate::solvers::{QpDims, QpProblem};
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ContactModel, Data, Model};
use nalgebra::{SMatrix, SVector};

/// Weights and switches of the formulation, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsidSettings {
    /// The COM task (always on: the paper's tasks).
    pub com: ComTask,
    /// The torso-orientation task; `None` in the paper's formulation.
    pub torso: Option<TorsoTask>,
    /// The posture task; in the paper's formulation only its damping (`K_p = 0`).
    pub posture: Option<PostureTask>,
    /// The wheel task (where the robot stands along the ground).
    pub wheel: Option<WheelTask>,
    /// Inequality settings.
    pub constraints: ConstraintSettings,
    /// Regularisation `λ_reg` on `q̈`, `τ`, `λ` (eq. 17), per block: they have different units,
    /// so the torque and force weights are far smaller: `τ` and `λ` are fixed by the dynamics once `q̈` is, and a larger weight on them would bias the torques away from the statics at rest. Defaults 1e-3, 1e-9, 1e-10.
    pub reg: [f64; 3],
}

impl TsidSettings {
    /// The paper's formulation as the `tsid` method runs it: [`Self::strict`] (the COM tasks
    /// with the paper's gains, no torso and no posture reference) plus the two least additions without which this robot falls in simulation,
    /// both regularisations rather than references to a pose:
    ///
    /// * joint damping, `q̈_j ≈ −10 q̇_j` on the actuated joints except the wheel (the posture
    ///   task with `K_p = 0`, weight 0.03: the smallest that keeps the fast descent upright in
    ///   our tests; larger weights make the COM lag its profile). The COM tasks fix 2 of the 6
    ///   closed-chain degrees of freedom and the paper's `λ_reg‖q̈‖²` damps accelerations, not velocities, so the other
    ///   four drift at whatever speed they had (the real robot's gearboxes damp them; the
    ///   simulated joints are frictionless). Without it the torso folds to its joint limit on
    ///   the fast descent and the robot tips;
    /// * the wheel task ([`WheelTask`]): without it the wheel rolls back under a still COM until
    ///   the castor sits on its 30 N floor, and the robot tips when `hold` brakes the wheel.
    ///
    /// What stays the paper's: nothing keeps the torso upright, and it is not (the paper's own
    /// observation).
    pub fn paper() -> Self {
        TsidSettings {
            com: ComTask::default(),
            torso: None,
            posture: Some(PostureTask {
                kp: 0.0,
                kd: 10.0,
                weight: 0.03,
            }),
            wheel: Some(WheelTask::default()),
            constraints: ConstraintSettings::default(),
            reg: [1e-3, 1e-9, 1e-10],
        }
    }

    /// The paper's eqs. 15–17 exactly: the COM tasks with the paper's gains (eq. 15–16) and the
    /// regularisation `λ_reg‖x‖²` (eq. 17), under the dynamics, contact, torque, friction and
    /// joint-limit constraints; nothing else (no joint damping, no wheel task, no torso or
    /// posture task). `λ_reg` is per block as in every formulation here (the paper gives no
    /// value; `q̈`, `τ` and `λ` have different units). The `tsid-strict-*` experiments run it:
    /// they are the evidence for what [`Self::paper`] adds.
    pub fn strict() -> Self {
        TsidSettings {
            posture: None,
            wheel: None,
            ..Self::paper()
        }
    }

    /// Beyond the paper: COM tasks plus the torso-orientation and posture tasks.
    pub fn improved() -> Self {
        TsidSettings {
            torso: Some(TorsoTask::default()),
            posture: Some(PostureTask::default()),
            wheel: Some(WheelTask::default()),
            ..Self::paper()
        }
    }

    /// Checks every number (NaN fails), naming the first bad one.
    pub fn validate(&self) -> Result<(), ConstraintSettingsError> {
        self.constraints.validate()?;
        let bad = |field, value| ConstraintSettingsError {
            field,
            value,
            expected: "a finite value >= 0",
        };
        let c = &self.com;
        for (field, v) in [
            ("com.kp", c.kp[0]),
            ("com.kp", c.kp[1]),
            ("com.kd", c.kd[0]),
            ("com.kd", c.kd[1]),
            ("com.weight", c.weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, v));
            }
        }
        if let Some(t) = &self.torso {
            for (field, v) in [
                ("torso.kp", t.kp),
                ("torso.kd", t.kd),
                ("torso.weight", t.weight),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(field, v));
                }
            }
        }
        if let Some(p) = &self.posture {
            for (field, v) in [
                ("posture.kp", p.kp),
                ("posture.kd", p.kd),
                ("posture.weight", p.weight),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(field, v));
                }
            }
        }
        if let Some(w) = &self.wheel {
            for (field, v) in [
                ("wheel.kp", w.kp),
                ("wheel.kd", w.kd),
                ("wheel.weight", w.weight),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(field, v));
                }
            }
        }
        for v in self.reg {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConstraintSettingsError {
                    field: "reg",
                    value: v,
                    expected: "a finite value > 0",
                });
            }
        }
        Ok(())
    }
}

/// What the tasks track this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsidReference {
    /// COM reference.
    pub com: ComReference,
    /// Torso world angle reference (rad, 0 = upright).
    pub torso_angle: f64,
    /// Posture reference (its actuated joints are used).
    pub posture: [f64; NQ],
}

/// Task errors of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskErrors {
    /// COM position error `[x, z]` (m).
    pub com: [f64; 2],
    /// Torso angle error (rad).
    pub torso: f64,
    /// Largest posture error (rad).
    pub posture: f64,
    /// Wheel angle error (rad).
    pub wheel: f64,
}

/// The QP of one tick and the buffers to build it.
#[derive(Debug, Clone)]
pub struct TsidFormulation {
    /// The QP (dimensions fixed: 18 variables, 12 equalities, 26 inequalities).
    pub problem: QpProblem,
    settings: TsidSettings,
    actuated: [usize; NU],
    effort: [f64; NU],
    limits: [(f64, f64); 5],
    mu: f64,
    com_a: SMatrix<f64, 2, NQ>,
    com_b: SVector<f64, 2>,
    /// Scratch row of the one-row tasks (torso, wheel).
    row_a: SMatrix<f64, 1, NQ>,
    posture_a: SMatrix<f64, 5, NQ>,
    posture_b: SVector<f64, 5>,
}

/// The QP dimensions of the formulation.
pub fn dims() -> QpDims {
    // 18 >= 12 and 18 >= 1: always valid.
    match QpDims::new(NX, N_EQ, rows::COUNT) {
        Ok(d) => d,
        Err(_) => unreachable!("constant TSID dimensions are valid"),
    }
}

impl TsidFormulation {
    /// Sizes the formulation for Aerobot's `model`.
    pub fn new(
        model: &Model,
        contacts: &ContactModel,
        settings: TsidSettings,
    ) -> Result<Self, ConstraintSettingsError> {
        settings.validate()?;
        let mut actuated = [0; NU];
        let mut effort = [0.0; NU];
        for (k, &j) in model.actuated.iter().take(NU).enumerate() {
            actuated[k] = j;
            effort[k] = model.joints[j].limits.effort;
        }
        let mut limits = [(0.0, 0.0); 5];
        for (k, &j) in POSTURE_JOINTS.iter().enumerate() {
            limits[k] = (model.joints[j].limits.lower, model.joints[j].limits.upper);
        }
        Ok(TsidFormulation {
            problem: QpProblem::new(dims()),
            settings,
            actuated,
            effort,
            limits,
            mu: contacts.mu,
            com_a: SMatrix::zeros(),
            com_b: SVector::zeros(),
            row_a: SMatrix::zeros(),
            posture_a: SMatrix::zeros(),
            posture_b: SVector::zeros(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &TsidSettings {
        &self.settings
    }

    /// Adds `w ½‖A q̈ − b‖²` to the objective (on the `q̈` block).
    fn add_task<const R: usize>(&mut self, w: f64, a: &SMatrix<f64, R, NQ>, b: &SVector<f64, R>) {
        let p = &mut self.problem;
        for i in 0..NQ {
            for j in 0..NQ {
                let mut s = 0.0;
                for r in 0..R {
                    s += a[(r, i)] * a[(r, j)];
                }
                p.h[(X_QDD + i, X_QDD + j)] += w * s;
            }
            let mut s = 0.0;
            for r in 0..R {
                s += a[(r, i)] * b[r];
            }
            p.g[X_QDD + i] -= w * s;
        }
    }

    /// Fills the QP for the state `(q, v)`; `data` must hold
    /// [`aerobot_model::compute_all_terms`] of that state. `t` is the controller time (s);
    /// `external` is the external generalized force in the dynamics (zeros: the paper's
    /// `M q̈ + h = Sᵀ τ + J_cᵀ λ`; the observer's estimate: `M q̈ + h = Sᵀ τ + J_cᵀ λ + τ_ext`).
    pub fn update(
        &mut self,
        t: f64,
        data: &Data,
        q: &[f64; NQ],
        v: &[f64; NQ],
        reference: &TsidReference,
        external: &[f64; NQ],
    ) -> TaskErrors {
        let s = self.settings;
        let mut errors = TaskErrors::default();
        // Objective: regularisation, then tasks.
        {
            let p = &mut self.problem;
            p.h.fill(0.0);
            p.g.fill(0.0);
            for i in 0..NX {
                let block = if i < X_TAU {
                    0
                } else if i < X_LAMBDA {
                    1
                } else {
                    2
                };
                p.h[(i, i)] = 2.0 * s.reg[block];
            }
        }
        errors.com = s
            .com
            .compute(t, &reference.com, data, &mut self.com_a, &mut self.com_b);
        let (ca, cb) = (self.com_a, self.com_b);
        self.add_task(s.com.weight, &ca, &cb);
        if let Some(torso) = s.torso {
            let mut b = 0.0;
            errors.torso = torso.compute(t, reference.torso_angle, q, v, &mut self.row_a, &mut b);
            let a = self.row_a;
            self.add_task(torso.weight, &a, &SVector::<f64, 1>::new(b));
        } else {
            errors.torso = reference.torso_angle - super::tasks::TorsoTask::angle(q, v).0;
        }
        if let Some(posture) = s.posture {
            errors.posture = posture.compute(
                t,
                &reference.posture,
                q,
                v,
                &mut self.posture_a,
                &mut self.posture_b,
            );
            let (a, b) = (self.posture_a, self.posture_b);
            self.add_task(posture.weight, &a, &b);
        }
        if let Some(wheel) = s.wheel {
            let mut b = 0.0;
            errors.wheel = wheel.compute(t, &reference.posture, q, v, &mut self.row_a, &mut b);
            let a = self.row_a;
            self.add_task(wheel.weight, &a, &SVector::<f64, 1>::new(b));
        }

        let p = &mut self.problem;
        // Equalities: M q̈ − Sᵀ τ − J_cᵀ λ = −h + τ_ext ; J_c q̈ = −J̇_c q̇.
        p.a_eq.fill(0.0);
        for r in 0..NQ {
            for c in 0..NQ {
                p.a_eq[(r, X_QDD + c)] = data.m[(r, c)];
            }
            for k in 0..3 {
                p.a_eq[(r, X_LAMBDA + k)] = -data.jc[(k, r)];
            }
            p.b_eq[r] = -data.nle[r] + external[r];
        }
        for (k, &j) in self.actuated.iter().enumerate() {
            p.a_eq[(j, X_TAU + k)] = -1.0;
        }
        for k in 0..3 {
            for c in 0..NQ {
                p.a_eq[(NQ + k, X_QDD + c)] = data.jc[(k, c)];
            }
            p.b_eq[NQ + k] = -data.jc_dot_v[k];
        }
        // Inequalities C x >= d.
        p.c_ineq.fill(0.0);
        for k in 0..NU {
            p.c_ineq[(rows::TORQUE + 2 * k, X_TAU + k)] = 1.0;
            p.d_ineq[rows::TORQUE + 2 * k] = -self.effort[k];
            p.c_ineq[(rows::TORQUE + 2 * k + 1, X_TAU + k)] = -1.0;
            p.d_ineq[rows::TORQUE + 2 * k + 1] = -self.effort[k];
        }
        let fmin = s.constraints.min_normal_force;
        p.c_ineq[(rows::WHEEL_NORMAL, X_LAMBDA)] = 1.0;
        p.d_ineq[rows::WHEEL_NORMAL] = fmin;
        p.c_ineq[(rows::CASTOR_NORMAL, X_LAMBDA + 2)] = 1.0;
        p.d_ineq[rows::CASTOR_NORMAL] = fmin;
        for (r, sign) in [(rows::FRICTION, -1.0), (rows::FRICTION + 1, 1.0)] {
            p.c_ineq[(r, X_LAMBDA)] = self.mu;
            p.c_ineq[(r, X_LAMBDA + 1)] = sign;
            p.d_ineq[r] = 0.0;
        }
        for (k, &j) in POSTURE_JOINTS.iter().enumerate() {
            let (lower, upper) = self.limits[k];
            let (lo, hi) = s.constraints.acceleration_bounds(q[j], v[j], lower, upper);
            let r = rows::JOINT_LIMIT + 2 * k;
            p.c_ineq[(r, X_QDD + j)] = 1.0;
            p.d_ineq[r] = lo;
            p.c_ineq[(r + 1, X_QDD + j)] = -1.0;
            p.d_ineq[r + 1] = -hi;
        }
        errors
    }
}
