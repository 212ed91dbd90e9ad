//! Aerobot's closed kinematic chain on flat ground.
//!
//! With the drive wheel rolling without slip and the castor on the ground, the three base
//! coordinates `(x, z, pitch)` follow from the joint angles: the three contact constraints of
//! [`crate::contact_jacobian`] (wheel height, rolling, castor height) are holonomic in the plane,
//! `c(q) = [z_axle − r_w, (x_axle − r_w θ_wheel) − x_ref, z_castor − r_c] = 0`, and their
//! Jacobian is exactly `J_c`. [`ClosedChain`] solves them for the base by Newton's method on
//! `J_c`'s base block, then completes velocities (`J_c v = 0`) and accelerations
//! (`J_c a + J̇_c v = 0`) so that a joint trajectory becomes a contact-consistent full-state
//! trajectory.

use crate::algorithms::contact::{ContactModel, contact_jacobian, contact_points};
use crate::algorithms::kinematics::{
    forward_kinematics, forward_kinematics_with_velocity, velocity_pass,
};
use crate::data::Data;
use crate::model::Model;
use nalgebra::{Matrix3, Vector3};

/// Number of base coordinates solved by the chain.
pub const NB: usize = 3;

/// Why the chain could not be closed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ClosureError {
    /// Newton did not converge (the joints put the castor out of reach of the ground).
    #[error(
        "the contact chain cannot be closed: residual {residual:.3e} after {iterations} Newton steps"
    )]
    NoConvergence {
        /// Final max-norm residual (m).
        residual: f64,
        /// Steps taken.
        iterations: usize,
    },
    /// The base block of `J_c` is singular: the base is not determined by the contacts.
    #[error("the base is not determined by the contacts here (singular J_c base block)")]
    Singular,
    /// A non-finite input.
    #[error("non-finite {0} given to the closed chain")]
    NonFinite(&'static str),
}

/// Solver of the closed chain; owns a [`Data`] workspace so it never allocates.
#[derive(Debug, Clone)]
pub struct ClosedChain {
    data: Data,
    rolling_ref: f64,
    /// `c(q)` at the last configuration [`Self::residual`] was evaluated at.
    last_residual: Vector3<f64>,
    /// Max-norm tolerance of the position residual (m). Default 1e-12.
    pub tolerance: f64,
    /// Newton iteration limit. Default 20.
    pub max_iterations: usize,
}

impl ClosedChain {
    /// A solver for `model`; the rolling reference is taken from `q_ref` (the configuration
    /// where the wheel's contact point is, by definition, at rest).
    pub fn new(model: &Model, contacts: &ContactModel, q_ref: &[f64]) -> Self {
        let mut chain = ClosedChain {
            data: Data::new(model),
            rolling_ref: 0.0,
            last_residual: Vector3::zeros(),
            tolerance: 1e-12,
            max_iterations: 20,
        };
        chain.set_rolling_reference(model, contacts, q_ref);
        chain
    }

    /// Re-anchors the rolling constraint at configuration `q`.
    pub fn set_rolling_reference(&mut self, model: &Model, contacts: &ContactModel, q: &[f64]) {
        forward_kinematics(model, &mut self.data, q);
        let c = contact_points(contacts, &self.data);
        self.rolling_ref = c.wheel_centre.x - contacts.wheel_radius * c.wheel_angle;
    }

    /// The rolling reference `x_axle − r θ_wheel` (m).
    pub fn rolling_reference(&self) -> f64 {
        self.rolling_ref
    }

    /// The constraint residual `c(q)` (m) with the placements left in the workspace.
    pub fn residual(&mut self, model: &Model, contacts: &ContactModel, q: &[f64]) -> Vector3<f64> {
        forward_kinematics(model, &mut self.data, q);
        let c = contact_points(contacts, &self.data);
        self.last_residual = Vector3::new(
            c.wheel_gap,
            c.wheel_centre.x - contacts.wheel_radius * c.wheel_angle - self.rolling_ref,
            c.castor_gap,
        );
        self.last_residual
    }

    /// The residual `c(q)` (m) of the last configuration evaluated: after a successful
    /// [`Self::solve_position`] or [`Self::complete`], that of the solved `q` (the same value
    /// as [`Self::residual`] of it, without evaluating the kinematics again).
    pub fn last_residual(&self) -> Vector3<f64> {
        self.last_residual
    }

    /// The workspace after the last call. After a successful [`Self::complete`] it holds the
    /// kinematics of the completed `(q, v)`: placements, world motion subspaces and inertias,
    /// body velocities and velocity-product accelerations, `J_c` and `J̇_c q̇` (not the body
    /// accelerations of `a`), so a caller can continue with
    /// [`crate::acceleration_pass`] instead of evaluating them again. The next call of any
    /// method overwrites it.
    pub fn kinematics(&self) -> &Data {
        &self.data
    }

    /// [`Self::kinematics`], mutable, for passes that continue from it (e.g.
    /// [`crate::acceleration_pass`], [`crate::rnea_from_kinematics`]). The chain re-evaluates
    /// everything it needs on its next call, so what is written here does not change its
    /// results.
    pub fn kinematics_mut(&mut self) -> &mut Data {
        &mut self.data
    }

    fn base_block(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.data.jc[(r, c)])
    }

    /// Overwrites `q[0..3]` (base x, z, pitch) so that `c(q) = 0` for the joint angles in
    /// `q[3..]`; Newton from the base values given.
    pub fn solve_position(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        q: &mut [f64],
    ) -> Result<(), ClosureError> {
        if q.iter().any(|x| !x.is_finite()) {
            return Err(ClosureError::NonFinite("q"));
        }
        let mut res = self.residual(model, contacts, q);
        for it in 0..self.max_iterations {
            if res.amax() <= self.tolerance {
                return Ok(());
            }
            contact_jacobian(model, contacts, &mut self.data);
            let step = self
                .base_block()
                .lu()
                .solve(&res)
                .ok_or(ClosureError::Singular)?;
            for k in 0..NB {
                q[k] -= step[k];
            }
            res = self.residual(model, contacts, q);
            if !res.iter().all(|x| x.is_finite()) {
                return Err(ClosureError::NoConvergence {
                    residual: f64::INFINITY,
                    iterations: it + 1,
                });
            }
        }
        if res.amax() <= self.tolerance.max(1e-10) {
            Ok(())
        } else {
            Err(ClosureError::NoConvergence {
                residual: res.amax(),
                iterations: self.max_iterations,
            })
        }
    }

    /// Overwrites `v[0..3]` so that `J_c(q) v = 0` for the joint velocities in `v[3..]`.
    /// `q` must already be closed.
    pub fn solve_velocity(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        q: &[f64],
        v: &mut [f64],
    ) -> Result<(), ClosureError> {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(ClosureError::NonFinite("v"));
        }
        forward_kinematics(model, &mut self.data, q);
        self.velocity_from_placements(model, contacts, v)
    }

    /// [`Self::solve_velocity`] for the placements already in the workspace (those of the
    /// closed `q`).
    fn velocity_from_placements(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        v: &mut [f64],
    ) -> Result<(), ClosureError> {
        contact_jacobian(model, contacts, &mut self.data);
        let mut rhs = Vector3::zeros();
        for r in 0..3 {
            for (i, vi) in v.iter().enumerate().take(model.nv()).skip(NB) {
                rhs[r] -= self.data.jc[(r, i)] * *vi;
            }
        }
        let vb = self
            .base_block()
            .lu()
            .solve(&rhs)
            .ok_or(ClosureError::Singular)?;
        v[..NB].copy_from_slice(vb.as_slice());
        Ok(())
    }

    /// Overwrites `a[0..3]` so that `J_c a + J̇_c v = 0` for the joint accelerations in `a[3..]`.
    /// `q` and `v` must already be consistent.
    pub fn solve_acceleration(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        q: &[f64],
        v: &[f64],
        a: &mut [f64],
    ) -> Result<(), ClosureError> {
        if a.iter().any(|x| !x.is_finite()) {
            return Err(ClosureError::NonFinite("a"));
        }
        forward_kinematics_with_velocity(model, &mut self.data, q, v);
        self.acceleration_from_velocities(model, contacts, a)
    }

    /// [`Self::solve_acceleration`] for the placements and velocities already in the
    /// workspace (those of the consistent `q`, `v`).
    fn acceleration_from_velocities(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        a: &mut [f64],
    ) -> Result<(), ClosureError> {
        contact_jacobian(model, contacts, &mut self.data);
        let mut rhs = -self.data.jc_dot_v;
        for r in 0..3 {
            for (i, ai) in a.iter().enumerate().take(model.nv()).skip(NB) {
                rhs[r] -= self.data.jc[(r, i)] * *ai;
            }
        }
        let ab = self
            .base_block()
            .lu()
            .solve(&rhs)
            .ok_or(ClosureError::Singular)?;
        a[..NB].copy_from_slice(ab.as_slice());
        Ok(())
    }

    /// [`Self::solve_position`], [`Self::solve_velocity`] and [`Self::solve_acceleration`],
    /// with the same results, but the placements of the solved `q` (left by the position's
    /// last residual) and the velocities are evaluated once, not once per step. Leaves the
    /// kinematics of `(q, v)` in [`Self::kinematics`].
    pub fn complete(
        &mut self,
        model: &Model,
        contacts: &ContactModel,
        q: &mut [f64],
        v: &mut [f64],
        a: &mut [f64],
    ) -> Result<(), ClosureError> {
        self.solve_position(model, contacts, q)?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(ClosureError::NonFinite("v"));
        }
        // solve_position returns Ok only right after the residual of the returned q, whose
        // placements are in the workspace.
        self.velocity_from_placements(model, contacts, v)?;
        if a.iter().any(|x| !x.is_finite()) {
            return Err(ClosureError::NonFinite("a"));
        }
        velocity_pass(model, &mut self.data, v);
        self.acceleration_from_velocities(model, contacts, a)
    }
}
