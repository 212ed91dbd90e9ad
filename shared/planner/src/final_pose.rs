//! The final-pose optimiser (the paper's "independent SQP solver"): the static pose a motion
//! ends in.
//!
//! Variables: the five TO joint angles; the base follows from the closed contact chain and the
//! wheel keeps the start angle. Two targets:
//! - [`PoseTarget::Tallest`]: the highest hip (torso joint origin) — by straightening the legs,
//!   not by raising the arms, which hang (arm world angle 0);
//! - [`PoseTarget::HipHeight`]: the most stable pose at a given hip height (COM x at the centre
//!   of the support segment), for intermediate heights.
//!
//! Constraints: torso upright and arms hanging (equalities); static contact forces with a
//! reserve at the castor (decelerating the COM at the end of a stand-up shifts load off the
//! castor, so a pose that leaves it at exactly the dynamic minimum makes the motion
//! infeasible) and the wheel friction cone; the COM inside the support segment with a margin;
//! static torques within the efforts; joint limits; and reachability from the start pose
//! within the motion's duration at the joints' speed limits.

use crate::rows::{ContactTorqueRows, OutputRow, support_rows};
use crate::sample::{
    NJ, NY, OUT_COM_X, OUT_HIP_Z, OUT_LAMBDA, OUT_SUPPORT_MAX, OUT_SUPPORT_MIN, OUT_TORSO,
    SampleEvaluator, TO_JOINTS, n_outputs,
};
use crate::sqp::{
    EvalError, HessianApprox, NlpDims, NlpProblem, SqpError, SqpReport, SqpSettings,
    SqpSettingsError, SqpSolver,
};
use aerobot_model::aerobot::{LEFT_SHOULDER, NQ, RIGHT_SHOULDER};
use aerobot_model::{ClosedChain, ClosureError, ContactModel, Model};
use nalgebra::{DMatrix, DVector};

/// What the final pose should be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PoseTarget {
    /// As tall as possible (hip height).
    Tallest,
    /// The most stable pose with the hip at this height (m).
    HipHeight(f64),
}

/// Settings of [`optimise_final_pose`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalPoseSettings {
    /// Duration of the motion that must reach the pose (s). Default 0.9 s.
    pub duration: f64,
    /// Reachability: `|q_j − q0_j| ≤ reach_fraction · v_max_j · T / 1.875` (1.875 is the peak
    /// speed factor of the minimum-jerk profile, the TO's initial guess). Default 0.95.
    pub reach_fraction: f64,
    /// Margin of the COM inside the support segment (m). Default 0.05 m.
    pub support_margin: f64,
    /// Minimum static wheel normal force (N). Default 30 N.
    pub min_wheel_force: f64,
    /// Minimum static castor normal force (N). Default 80 N (see the module docs).
    pub min_castor_force: f64,
    /// Fraction of each effort the static torques may use. Default 0.9.
    pub effort_fraction: f64,
    /// Weight of the regularisation toward the start joints (keeps the problem well posed).
    /// Default 1e-3.
    pub regularisation: f64,
    /// SQP settings (BFGS is not needed: the objective is a sum of squares).
    pub sqp: SqpSettings,
}

impl Default for FinalPoseSettings {
    fn default() -> Self {
        FinalPoseSettings {
            duration: 0.9,
            reach_fraction: 0.95,
            support_margin: 0.05,
            min_wheel_force: 30.0,
            min_castor_force: 80.0,
            effort_fraction: 0.9,
            regularisation: 1e-3,
            sqp: SqpSettings {
                hessian: HessianApprox::GaussNewton,
                max_iter: 100,
                tol_kkt: 1e-6,
                acceptable_kkt: 1e-4,
                ..SqpSettings::default()
            },
        }
    }
}

/// Why no final pose was returned.
#[derive(Debug, thiserror::Error)]
pub enum FinalPoseError {
    /// A setting out of range (NaN included).
    #[error("final-pose setting `{field}` = {value}: expected {expected}")]
    Settings {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// Expected.
        expected: &'static str,
    },
    /// SQP settings.
    #[error(transparent)]
    SqpSettings(#[from] SqpSettingsError),
    /// The start pose cannot keep both contacts on the ground.
    #[error("final pose: the start pose cannot keep both contacts on the ground: {0}")]
    Start(#[from] ClosureError),
    /// The SQP failed: typically no pose meets every constraint (e.g. a height out of reach).
    #[error("final-pose optimisation failed: {0}")]
    Sqp(#[from] SqpError),
}

/// The optimised pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalPose {
    /// The configuration (closed chain).
    pub q: [f64; NQ],
    /// Hip height (m).
    pub hip_height: f64,
    /// COM `(x, z)` (m).
    pub com: [f64; 2],
    /// Static contact forces `[wheel f_z, wheel f_x, castor f_z]` (N).
    pub lambda: [f64; 3],
    /// SQP statistics.
    pub report: SqpReport,
}

struct PoseProblem<'a> {
    ev: SampleEvaluator<NJ>,
    settings: &'a FinalPoseSettings,
    target: PoseTarget,
    start: [f64; NJ],
    bounds: [(f64, f64); NJ],
    cache: Option<(DVector<f64>, bool)>,
    /// The COM inside the support, then the contact and torque rows (written contacts first).
    support: [OutputRow; 2],
    rows: ContactTorqueRows,
    out: Vec<f64>,
    jac: DMatrix<f64>,
}

/// The derivative directions of a static pose: the five joint angles (`dy/du`).
const POSE_SEED: [[f64; NJ]; NY] = {
    let mut s = [[0.0; NJ]; NY];
    let mut k = 0;
    while k < NJ {
        s[k][k] = 1.0;
        k += 1;
    }
    s
};

/// Hip height used as the unreachable "ceiling" of [`PoseTarget::Tallest`] (m): the objective
/// `(z_hip − ceiling)²` pulls the hip up.
const CEILING: f64 = 2.0;

impl PoseProblem<'_> {
    fn ensure(&mut self, u: &DVector<f64>, with_jac: bool) -> Result<(), EvalError> {
        if let Some((c, j)) = &self.cache
            && c == u
            && (*j || !with_jac)
        {
            return Ok(());
        }
        let mut y = [0.0; NY];
        y[..NJ].copy_from_slice(u.as_slice());
        let r = if with_jac {
            self.ev
                .eval_with_derivatives(&y, &POSE_SEED, &mut self.out, &mut self.jac)
        } else {
            self.ev.eval(&y, &mut self.out)
        };
        r.map_err(|e| EvalError::source("pose", e))?;
        self.cache = Some((u.clone(), with_jac));
        Ok(())
    }

    /// Writes `Σ coef·out[idx] + constant` into `v[row]` and its Jacobian row.
    fn row(
        &self,
        terms: &[(usize, f64)],
        constant: f64,
        row: usize,
        v: &mut DVector<f64>,
        jac: &mut Option<&mut DMatrix<f64>>,
    ) {
        v[row] = constant + terms.iter().map(|&(k, c)| c * self.out[k]).sum::<f64>();
        if let Some(j) = jac.as_deref_mut() {
            for col in 0..NJ {
                j[(row, col)] = terms.iter().map(|&(k, c)| c * self.jac[(k, col)]).sum();
            }
        }
    }
}

impl NlpProblem for PoseProblem<'_> {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n: NJ,
            n_res: 1 + NJ,
            n_eq: 3 + usize::from(matches!(self.target, PoseTarget::HipHeight(_))),
            n_ineq: 2 + 2 + 2 + 2 * 6,
        }
    }

    fn residuals(
        &mut self,
        x: &DVector<f64>,
        r: &mut DVector<f64>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        self.ensure(x, jac.is_some())?;
        match self.target {
            PoseTarget::Tallest => self.row(&[(OUT_HIP_Z, 1.0)], -CEILING, 0, r, &mut jac),
            PoseTarget::HipHeight(_) => self.row(
                &[
                    (OUT_COM_X, 1.0),
                    (OUT_SUPPORT_MIN, -0.5),
                    (OUT_SUPPORT_MAX, -0.5),
                ],
                0.0,
                0,
                r,
                &mut jac,
            ),
        }
        let w = self.settings.regularisation.sqrt();
        for k in 0..NJ {
            r[1 + k] = w * (x[k] - self.start[k]);
            if let Some(j) = jac.as_deref_mut() {
                j[(1 + k, k)] = w;
            }
        }
        Ok(())
    }

    fn equalities(
        &mut self,
        x: &DVector<f64>,
        c: &mut DVector<f64>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        self.ensure(x, jac.is_some())?;
        // Torso upright; each arm's world angle (torso angle + shoulder) zero.
        self.row(&[(OUT_TORSO, 1.0)], 0.0, 0, c, &mut jac);
        for (row, joint) in [(1, LEFT_SHOULDER), (2, RIGHT_SHOULDER)] {
            let k = TO_JOINTS.iter().position(|&j| j == joint).unwrap_or(0);
            self.row(&[(OUT_TORSO, 1.0)], x[k], row, c, &mut jac);
            if let Some(j) = jac.as_deref_mut() {
                j[(row, k)] += 1.0;
            }
        }
        if let PoseTarget::HipHeight(h) = self.target {
            self.row(&[(OUT_HIP_Z, 1.0)], -h, 3, c, &mut jac);
        }
        Ok(())
    }

    fn inequalities(
        &mut self,
        x: &DVector<f64>,
        g: &mut DVector<f64>,
        mut jac: Option<&mut DMatrix<f64>>,
    ) -> Result<(), EvalError> {
        self.ensure(x, jac.is_some())?;
        let rows = self
            .support
            .iter()
            .chain(&self.rows.contact)
            .chain(&self.rows.torque);
        for (row, r) in rows.enumerate() {
            r.write(&self.out, &self.jac, NJ, row, g, &mut jac);
        }
        Ok(())
    }

    fn variable_bounds(&self, lower: &mut DVector<f64>, upper: &mut DVector<f64>) {
        for k in 0..NJ {
            lower[k] = self.bounds[k].0;
            upper[k] = self.bounds[k].1;
        }
    }
}

/// Optimises the static pose a motion from `q0` (closed chain) ends in.
pub fn optimise_final_pose(
    model: &Model,
    contacts: &ContactModel,
    q0: &[f64; NQ],
    target: PoseTarget,
    settings: &FinalPoseSettings,
) -> Result<FinalPose, FinalPoseError> {
    let check = |ok: bool, field: &'static str, value: f64, expected: &'static str| {
        if ok {
            Ok(())
        } else {
            Err(FinalPoseError::Settings {
                field,
                value,
                expected,
            })
        }
    };
    let s = settings;
    check(
        s.duration.is_finite() && s.duration > 0.0,
        "duration",
        s.duration,
        "a finite duration > 0 s",
    )?;
    check(
        s.reach_fraction.is_finite() && s.reach_fraction > 0.0,
        "reach_fraction",
        s.reach_fraction,
        "a finite fraction > 0",
    )?;
    check(
        s.support_margin.is_finite() && s.support_margin >= 0.0,
        "support_margin",
        s.support_margin,
        "a finite margin >= 0 m",
    )?;
    check(
        s.min_wheel_force.is_finite() && s.min_wheel_force >= 0.0,
        "min_wheel_force",
        s.min_wheel_force,
        "a finite force >= 0 N",
    )?;
    check(
        s.min_castor_force.is_finite() && s.min_castor_force >= 0.0,
        "min_castor_force",
        s.min_castor_force,
        "a finite force >= 0 N",
    )?;
    check(
        s.effort_fraction.is_finite() && s.effort_fraction > 0.0 && s.effort_fraction <= 1.0,
        "effort_fraction",
        s.effort_fraction,
        "a fraction in (0, 1]",
    )?;
    check(
        s.regularisation.is_finite() && s.regularisation > 0.0,
        "regularisation",
        s.regularisation,
        "a finite weight > 0",
    )?;
    if let PoseTarget::HipHeight(h) = target {
        check(
            h.is_finite() && h > 0.0,
            "target hip height",
            h,
            "a finite height > 0 m",
        )?;
    }
    let mut q_start = *q0;
    let mut chain = ClosedChain::new(model, contacts, q0);
    chain.solve_position(model, contacts, &mut q_start)?;
    let mut start = [0.0; NJ];
    let mut bounds = [(0.0, 0.0); NJ];
    for (k, &j) in TO_JOINTS.iter().enumerate() {
        start[k] = q_start[j];
        let l = model.joints[j].limits;
        let reach = s.reach_fraction * l.velocity * s.duration / 1.875;
        bounds[k] = (l.lower.max(start[k] - reach), l.upper.min(start[k] + reach));
    }
    let mut problem = PoseProblem {
        ev: SampleEvaluator::new(model, contacts, &q_start),
        settings,
        target,
        start,
        bounds,
        cache: None,
        support: support_rows(OUT_COM_X, s.support_margin),
        rows: ContactTorqueRows::new(
            model,
            contacts,
            s.min_wheel_force,
            s.min_castor_force,
            s.effort_fraction,
        ),
        out: vec![0.0; n_outputs(model)],
        jac: DMatrix::zeros(n_outputs(model), NJ),
    };
    let mut solver = SqpSolver::new(settings.sqp)?;
    let solution = solver.solve(&mut problem, &DVector::from_column_slice(&start))?;
    let mut y = [0.0; NY];
    y[..NJ].copy_from_slice(solution.x.as_slice());
    problem
        .ev
        .eval(&y, &mut problem.out)
        .map_err(FinalPoseError::Start)?;
    let (q, _, _) = problem.ev.state();
    let out = &problem.out;
    Ok(FinalPose {
        q: *q,
        hip_height: out[OUT_HIP_Z],
        com: [out[OUT_COM_X], out[crate::sample::OUT_COM_Z]],
        lambda: [out[OUT_LAMBDA], out[OUT_LAMBDA + 1], out[OUT_LAMBDA + 2]],
        report: solution.report,
    })
}
