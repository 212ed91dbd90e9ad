//! An external-force observer: the generalized-momentum residual of De Luca and Mattone
//! ("Sensorless robot collision detection and hybrid force/motion control", ICRA 2005).
//!
//! With the generalized momentum `p = M(q) q̇`, the floating-base dynamics
//! `M q̈ + h(q, q̇) = Sᵀ τ + J_cᵀ λ + τ_ext` give `ṗ = Sᵀ τ + J_cᵀ λ − h + Ṁ q̇ + τ_ext`. The
//! residual
//!
//! ```text
//! r(t) = K ( p(t) − p(0) − ∫₀ᵗ (Sᵀ τ + J_cᵀ λ − h + Ṁ q̇ + r) ds )
//! ```
//!
//! obeys `ṙ = K (τ_ext − r)`: a first-order low-pass filter of the unmodelled generalized force
//! with time constant `1/K`, computed from `q`, `q̇`, the applied torques `τ` and the contact
//! forces `λ` — no acceleration is needed. (`Ṁ q̇ − h = Cᵀ q̇ − g`, the form of the paper.)
//!
//! **Contact forces.** They are taken as measured (the physics' sensor sample carries them, as
//! load cells in the wheel and castor mounts would give them) rather than projected out: the
//! controllers need the push's effect on the contact loads to keep the normal forces and the
//! ZMP inside their bounds, and a residual restricted to the null space of `J_c` cannot tell
//! a push at the hip from a change of the contact forces.
//!
//! **Discretisation.** At 1 kHz the sensor sample `k` holds the state at the end of physics tick
//! `k` and the torques and (tick-mean) contact forces applied during it, so the integral's
//! increment over the tick is `dt (Sᵀ τ_k + J_cᵀ λ_k − h̄ + r_{k−1}) + (M_k − M_{k−1}) v̄`, with
//! `h̄`, `v̄` the means of the tick's two end states (trapezoid) and `Ṁ dt` the difference of
//! the two mass matrices.
//!
//! [`MomentumObserver::point_force`] maps the residual to the world-frame force at a chosen
//! point (the hip) by least squares on that point's Jacobian, for reporting and comparison
//! with the true push; the controllers use the generalized residual itself, which needs no
//! assumption on where the push acts.
//!
//! Pure: no I/O, no clock (`dt` is a setting); no allocation per update after construction.

use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{
    ContactModel, Data, Model, contact_jacobian, crba_from_kinematics, forward_kinematics,
    forward_kinematics_with_velocity, frame_jacobian, nonlinear_effects_from_kinematics,
};
use nalgebra::{DMatrix, Matrix2, SMatrix, Vector2};

/// Settings of the observer, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverSettings {
    /// Observer gain `K` (1/s): the residual follows the external generalized force with time
    /// constant `1/K`. Default 250 /s: 63 % of a step in 4 ms, 90 % in 9.2 ms, while a noise
    /// of the velocity signal is still filtered with a 40 Hz corner.
    pub gain: f64,
    /// Sample period (s). Default 1e-3 (the 1 kHz loop).
    pub dt: f64,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        ObserverSettings {
            gain: 250.0,
            dt: 1e-3,
        }
    }
}

/// An invalid observer setting.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ObserverError {
    /// A setting is out of range (NaN fails).
    #[error("observer setting `{field}` = {value}: expected {expected}")]
    Setting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The model is not Aerobot-sized (nq = nv = 9, nu = 6).
    #[error("the observer needs a model with nv = {NQ} and nu = {NU}, got nv = {nv}, nu = {nu}")]
    ModelSize {
        /// The model's nv.
        nv: usize,
        /// The model's nu.
        nu: usize,
    },
    /// The frame named for [`MomentumObserver::point_force`] does not exist.
    #[error("no frame `{0}` in the model")]
    UnknownFrame(&'static str),
}

/// The observer's output of one update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalForceEstimate {
    /// The residual `r`, the estimated external generalized force (N, N m; `nv` = 9).
    pub generalized: [f64; NQ],
    /// `false` on the first update (the residual is zero until the integral has a start).
    pub valid: bool,
}

/// The generalized-momentum observer, sized once for Aerobot's model.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    model: Model,
    contacts: ContactModel,
    data: Data,
    settings: ObserverSettings,
    actuated: [usize; NU],
    /// `p(0) + ∫ (...)`: the model's prediction of the momentum.
    predicted: [f64; NQ],
    residual: [f64; NQ],
    m_prev: SMatrix<f64, NQ, NQ>,
    h_prev: [f64; NQ],
    v_prev: [f64; NQ],
    started: bool,
    point_jac: DMatrix<f64>,
}

impl MomentumObserver {
    /// An observer for `model` (Aerobot's layout: nv = 9, nu = 6).
    pub fn new(
        model: &Model,
        contacts: &ContactModel,
        settings: ObserverSettings,
    ) -> Result<Self, ObserverError> {
        let check = |ok: bool, field, value, expected| {
            if ok {
                Ok(())
            } else {
                Err(ObserverError::Setting {
                    field,
                    value,
                    expected,
                })
            }
        };
        check(
            settings.gain.is_finite() && settings.gain > 0.0,
            "gain",
            settings.gain,
            "a finite gain > 0 1/s",
        )?;
        check(
            settings.dt.is_finite() && settings.dt > 0.0,
            "dt",
            settings.dt,
            "a finite period > 0 s",
        )?;
        check(
            settings.gain * settings.dt < 1.0,
            "gain",
            settings.gain,
            "gain * dt < 1 (a stable discrete filter)",
        )?;
        if model.nv() != NQ || model.nu() != NU {
            return Err(ObserverError::ModelSize {
                nv: model.nv(),
                nu: model.nu(),
            });
        }
        let mut actuated = [0; NU];
        for (k, &j) in model.actuated.iter().take(NU).enumerate() {
            actuated[k] = j;
        }
        Ok(MomentumObserver {
            model: model.clone(),
            contacts: contacts.clone(),
            data: Data::new(model),
            settings,
            actuated,
            predicted: [0.0; NQ],
            residual: [0.0; NQ],
            m_prev: SMatrix::zeros(),
            h_prev: [0.0; NQ],
            v_prev: [0.0; NQ],
            started: false,
            point_jac: DMatrix::zeros(3, model.nv()),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ObserverSettings {
        &self.settings
    }

    /// Forgets the history: the next update starts the integral afresh.
    pub fn reset(&mut self) {
        self.started = false;
        self.residual = [0.0; NQ];
    }

    /// One sample: the state `(q, v)` at its end, the actuator torques `tau` (actuated order,
    /// N m) and the contact forces `lambda` (`[wheel f_z, wheel f_x, castor f_z]`, N) applied
    /// over the sample period. A non-finite input resets the observer and returns an invalid
    /// estimate.
    pub fn update(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        tau: &[f64; NU],
        lambda: &[f64; 3],
    ) -> ExternalForceEstimate {
        let finite = q
            .iter()
            .chain(v.iter())
            .chain(tau.iter())
            .chain(lambda.iter())
            .all(|x| x.is_finite());
        if !finite {
            self.reset();
            return ExternalForceEstimate::default();
        }
        let (model, data) = (&self.model, &mut self.data);
        forward_kinematics_with_velocity(model, data, q, v);
        crba_from_kinematics(model, data);
        nonlinear_effects_from_kinematics(model, data);
        contact_jacobian(model, &self.contacts, data);
        let m = SMatrix::<f64, NQ, NQ>::from_fn(|r, c| data.m[(r, c)]);
        let mut h = [0.0; NQ];
        let mut p = [0.0; NQ];
        for i in 0..NQ {
            h[i] = data.nle[i];
            p[i] = (0..NQ).map(|j| m[(i, j)] * v[j]).sum();
        }
        if !self.started {
            self.predicted = p;
            self.residual = [0.0; NQ];
            self.started = true;
        } else {
            let dt = self.settings.dt;
            let mut u = [0.0; NQ];
            for (k, &j) in self.actuated.iter().enumerate() {
                u[j] += tau[k];
            }
            for (i, ui) in u.iter_mut().enumerate() {
                for (k, l) in lambda.iter().enumerate() {
                    *ui += data.jc[(k, i)] * l;
                }
            }
            for i in 0..NQ {
                let mut mdot_v = 0.0;
                for j in 0..NQ {
                    mdot_v += (m[(i, j)] - self.m_prev[(i, j)]) * 0.5 * (v[j] + self.v_prev[j]);
                }
                self.predicted[i] +=
                    dt * (u[i] - 0.5 * (h[i] + self.h_prev[i]) + self.residual[i]) + mdot_v;
            }
            let gain = self.settings.gain;
            for ((r, pi), pred) in self.residual.iter_mut().zip(&p).zip(&self.predicted) {
                *r = gain * (pi - pred);
            }
        }
        self.m_prev = m;
        self.h_prev = h;
        self.v_prev = *v;
        ExternalForceEstimate {
            generalized: self.residual,
            valid: true,
        }
    }

    /// The world-frame force `[f_x, f_z]` (N) at the point `local` of frame `frame` that best
    /// explains the generalized force `generalized` at configuration `q` (least squares on the
    /// point's translational Jacobian: `f = (J Jᵀ)⁻¹ J r`). `None` for an unknown frame or a
    /// singular Jacobian.
    pub fn point_force(
        &mut self,
        q: &[f64; NQ],
        frame: usize,
        local: [f64; 2],
        generalized: &[f64; NQ],
    ) -> Option<[f64; 2]> {
        if frame >= self.model.frames.len() {
            return None;
        }
        forward_kinematics(&self.model, &mut self.data, q);
        frame_jacobian(
            &self.model,
            &self.data,
            frame,
            Vector2::new(local[0], local[1]),
            &mut self.point_jac,
        );
        // Rows 1, 2 of the point Jacobian are the linear velocity (x, z).
        let mut jjt = Matrix2::zeros();
        let mut jr = Vector2::zeros();
        for a in 0..2 {
            for b in 0..2 {
                jjt[(a, b)] = (0..NQ)
                    .map(|i| self.point_jac[(1 + a, i)] * self.point_jac[(1 + b, i)])
                    .sum();
            }
            jr[a] = (0..NQ)
                .map(|i| self.point_jac[(1 + a, i)] * generalized[i])
                .sum();
        }
        let f: Vector2<f64> = jjt.try_inverse()? * jr;
        f.iter().all(|x| x.is_finite()).then_some([f[0], f[1]])
    }
}
