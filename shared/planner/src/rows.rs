//! The inequality rows the TO and the final-pose optimiser both build from a sample's outputs
//! ([`crate::sample`]): the stability quantity inside the support segment, the contact rows
//! (minimum normal forces, wheel friction cone) and the torque rows (efforts), each
//! `Σ coef·out[idx] + constant ≤ 0`, normalised by the robot's weight or the effort. Built
//! once at set-up ([`ContactTorqueRows::new`]); each caller writes the groups in its own row
//! order.

use crate::sample::{OUT_LAMBDA, OUT_SUPPORT_MAX, OUT_SUPPORT_MIN, OUT_TAU};
use aerobot_model::{ContactModel, Model};
use nalgebra::{DMatrix, DVector};

/// One row `Σ coef·out[idx] + constant` over a sample's outputs (at most two terms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct OutputRow {
    terms: [(usize, f64); 2],
    n_terms: usize,
    constant: f64,
}

impl OutputRow {
    fn one(term: (usize, f64), constant: f64) -> Self {
        OutputRow {
            terms: [term, (0, 0.0)],
            n_terms: 1,
            constant,
        }
    }

    fn two(a: (usize, f64), b: (usize, f64), constant: f64) -> Self {
        OutputRow {
            terms: [a, b],
            n_terms: 2,
            constant,
        }
    }

    /// Writes the row's value at the outputs `out` into `g[row]` and, if asked, its Jacobian
    /// row from the outputs' Jacobian `oj` (`n_cols` columns).
    pub(crate) fn write(
        &self,
        out: &[f64],
        oj: &DMatrix<f64>,
        n_cols: usize,
        row: usize,
        g: &mut DVector<f64>,
        jac: &mut Option<&mut DMatrix<f64>>,
    ) {
        let terms = &self.terms[..self.n_terms];
        g[row] = self.constant + terms.iter().map(|&(k, c)| c * out[k]).sum::<f64>();
        if let Some(j) = jac.as_deref_mut() {
            for col in 0..n_cols {
                j[(row, col)] = terms.iter().map(|&(k, c)| c * oj[(k, col)]).sum();
            }
        }
    }
}

/// The stability quantity `out[xs]` (COM x or ZMP) at least `margin` inside the support
/// segment: `xs − max + margin ≤ 0`, `min − xs + margin ≤ 0`.
pub(crate) fn support_rows(xs: usize, margin: f64) -> [OutputRow; 2] {
    [
        OutputRow::two((xs, 1.0), (OUT_SUPPORT_MAX, -1.0), margin),
        OutputRow::two((OUT_SUPPORT_MIN, 1.0), (xs, -1.0), margin),
    ]
}

/// The contact and torque rows.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ContactTorqueRows {
    /// Wheel normal force ≥ its minimum, castor normal force ≥ its minimum, then the wheel's
    /// friction cone `±f_x ≤ μ f_z`; all divided by the weight `m g`.
    pub(crate) contact: [OutputRow; 4],
    /// Per actuator in `model.actuated` order, `τ / e ≤ 1` then `−τ / e ≤ 1`, with `e` the
    /// effort limit times `effort_fraction`.
    pub(crate) torque: Vec<OutputRow>,
}

impl ContactTorqueRows {
    /// The rows for minimum normal forces `min_wheel`, `min_castor` (N) and torques within
    /// `effort_fraction` of each URDF effort.
    pub(crate) fn new(
        model: &Model,
        contacts: &ContactModel,
        min_wheel: f64,
        min_castor: f64,
        effort_fraction: f64,
    ) -> Self {
        let weight = model.total_mass() * model.gravity;
        let mu = contacts.mu;
        let contact = [
            OutputRow::one((OUT_LAMBDA, -1.0 / weight), min_wheel / weight),
            OutputRow::one((OUT_LAMBDA + 2, -1.0 / weight), min_castor / weight),
            OutputRow::two(
                (OUT_LAMBDA + 1, 1.0 / weight),
                (OUT_LAMBDA, -mu / weight),
                0.0,
            ),
            OutputRow::two(
                (OUT_LAMBDA + 1, -1.0 / weight),
                (OUT_LAMBDA, -mu / weight),
                0.0,
            ),
        ];
        let mut torque = Vec::with_capacity(2 * model.actuated.len());
        for (k, &j) in model.actuated.iter().enumerate() {
            let e = effort_fraction * model.joints[j].limits.effort;
            torque.push(OutputRow::one((OUT_TAU + k, 1.0 / e), -1.0));
            torque.push(OutputRow::one((OUT_TAU + k, -1.0 / e), -1.0));
        }
        ContactTorqueRows { contact, torque }
    }
}
