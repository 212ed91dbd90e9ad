//! The simulator: state, workspaces and the time stepping.

use crate::config::{SimConfig, SimConfigError};
use crate::contact::{
    CASTOR_NORMAL, ContactMode, ContactProblem, WHEEL_NORMAL, WHEEL_TANGENT, WheelMode,
};
use crate::linalg;
use crate::output::{ContactFlags, Energy, ExternalForce, StateError, StepError, StepOutput};
use crate::{NC, NQ, NU};
use aerobot_model::aerobot::{self, check_layout};
use aerobot_model::spatial::Force;
use aerobot_model::{
    ContactModel, Data, Model, aba, center_of_mass_position, contact_jacobian, contact_points,
    crba, crba_from_kinematics, forward_kinematics, forward_kinematics_with_velocity,
    nonlinear_effects_from_kinematics,
};
use nalgebra::{Matrix3, Vector2, Vector3};

/// Contact-point speed above which a frictionless wheel counts as sliding (m/s).
const SLIDING_SPEED: f64 = 1e-9;

/// Aerobot's actuated coordinates, in actuated order.
const ACTUATED: [usize; NU] = aerobot::ACTUATED;

/// Planar physics of Aerobot on flat ground; see the crate docs for the scheme.
///
/// Owns the model, its [`Data`] workspace and the state `(q, v)`. Every buffer is sized at
/// construction: [`Simulator::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct Simulator {
    model: Model,
    contacts: ContactModel,
    config: SimConfig,
    data: Data,
    q: [f64; NQ],
    v: [f64; NQ],
    steps: u64,
    effort: [f64; NU],
    lower: [f64; NU],
    upper: [f64; NU],
    /// Contact mode of the last contact substep (tried first in the next one).
    mode: ContactMode,
    /// Value of the rolling coordinate `x_axle − r θ_wheel` the sticking wheel is held to.
    rolling_ref: f64,
    /// `rolling_ref` must be re-read from the next kinematics (the wheel did not stick).
    rolling_ref_stale: bool,
    /// `data` holds the kinematics, `J_c` of the current `(q, v)`.
    kinematics_current: bool,
    output: StepOutput,
    /// Contact impulses of the last substep (N s).
    last_impulse: Vector3<f64>,
    // Workspaces.
    tau_full: [f64; NQ],
    f_ext: [Force; NQ],
}

/// Accumulators of one step.
#[derive(Default)]
struct StepSums {
    impulse: Vector3<f64>,
    tau_limit: [f64; NU],
    max_penetration: f64,
    fallbacks: u32,
    free_substeps: u32,
}

impl Simulator {
    /// A simulator of `model` (Aerobot's layout: nq = 9, the six actuators in order) on flat
    /// ground with `contacts`, starting at rest at configuration `q0` (nq = 9; m, rad).
    pub fn new(
        model: Model,
        contacts: ContactModel,
        config: SimConfig,
        q0: &[f64],
    ) -> Result<Simulator, SimConfigError> {
        config.validate()?;
        check_layout(&model)?;
        if model.actuated != ACTUATED {
            return Err(SimConfigError::Actuators {
                expected: ACTUATED,
                found: model.actuated.clone(),
            });
        }
        let mut effort = [0.0; NU];
        let mut lower = [0.0; NU];
        let mut upper = [0.0; NU];
        for (k, &j) in ACTUATED.iter().enumerate() {
            let joint = &model.joints[j];
            let l = joint.limits;
            if !(l.effort.is_finite() && l.effort > 0.0) {
                return Err(SimConfigError::Effort {
                    joint: joint.name.clone(),
                    effort: l.effort,
                });
            }
            if l.lower.is_nan() || l.upper.is_nan() || l.lower >= l.upper {
                return Err(SimConfigError::PositionLimits {
                    joint: joint.name.clone(),
                    lower: l.lower,
                    upper: l.upper,
                });
            }
            effort[k] = l.effort;
            lower[k] = l.lower;
            upper[k] = l.upper;
        }
        if !(contacts.mu.is_finite() && contacts.mu >= 0.0) {
            return Err(SimConfigError::Friction(contacts.mu));
        }
        for (field, body) in [
            ("wheel_body", contacts.wheel_body),
            ("castor_body", contacts.castor_body),
        ] {
            if body >= model.bodies.len() {
                return Err(SimConfigError::ContactBody {
                    field,
                    body,
                    bodies: model.bodies.len(),
                });
            }
        }
        let q = check_vector("q", q0)?;
        let mut model = model;
        if !config.gravity {
            model.gravity = 0.0;
        }
        let data = Data::new(&model);
        let mut sim = Simulator {
            model,
            contacts,
            config,
            data,
            q,
            v: [0.0; NQ],
            steps: 0,
            effort,
            lower,
            upper,
            mode: ContactMode::default(),
            rolling_ref: 0.0,
            rolling_ref_stale: true,
            kinematics_current: false,
            output: StepOutput::default(),
            last_impulse: Vector3::zeros(),
            tau_full: [0.0; NQ],
            f_ext: [Force::ZERO; NQ],
        };
        sim.reset_output();
        Ok(sim)
    }

    /// Replaces the state by `(q, v)` (nq = nv = 9) and restarts the step count at 0.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), StateError> {
        let q = check_vector("q", q)?;
        let v = check_vector("v", v)?;
        self.q = q;
        self.v = v;
        self.steps = 0;
        self.mode = ContactMode::default();
        self.rolling_ref_stale = true;
        self.kinematics_current = false;
        self.reset_output();
        Ok(())
    }

    /// Configuration (nq = 9; m, rad).
    pub fn q(&self) -> &[f64; NQ] {
        &self.q
    }

    /// Velocity (nv = 9; m/s, rad/s).
    pub fn v(&self) -> &[f64; NQ] {
        &self.v
    }

    /// Steps taken since construction or the last [`Simulator::set_state`].
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// Simulated time, `step_count · dt` (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// The settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The model (its `gravity` is 0 when [`SimConfig::gravity`] is off).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contact model.
    pub fn contact_model(&self) -> &ContactModel {
        &self.contacts
    }

    /// The output of the last step (at construction: the initial state, zero forces).
    pub fn last_output(&self) -> &StepOutput {
        &self.output
    }

    /// Index of the frame (URDF link) called `name`, for [`ExternalForce::frame`].
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.model.frame_id(name)
    }

    /// World position `[x, z]` (m) of the point `local` (frame coordinates, m) of frame `frame`
    /// in the current configuration; `None` for an unknown frame.
    pub fn frame_point(&mut self, frame: usize, local: [f64; 2]) -> Option<[f64; 2]> {
        if frame >= self.model.frames.len() {
            return None;
        }
        self.ensure_kinematics();
        let p = self.data.o_m_f[frame].act(Vector2::new(local[0], local[1]));
        Some([p.x, p.y])
    }

    /// Kinetic and potential energy of the current state (J).
    pub fn energy(&mut self) -> Energy {
        crba(&self.model, &mut self.data, &self.q);
        let v = self.v;
        let mut kinetic = 0.0;
        for i in 0..NQ {
            for j in 0..NQ {
                kinetic += 0.5 * v[i] * self.data.m[(i, j)] * v[j];
            }
        }
        let com = center_of_mass_position(&self.model, &mut self.data, &self.q);
        self.kinematics_current = false;
        Energy {
            kinetic,
            potential: self.model.total_mass() * self.model.gravity * com.y,
        }
    }

    /// The truth a sensor sample carries beside the measurement: the centre of mass `[x, z]`
    /// of the simulated model (m) and the centre of pressure of the last step's contact forces
    /// on the ground (x, m; NaN without normal force — before the first step, or in flight).
    /// Does not change the next step's numbers.
    pub fn com_and_cop(&mut self) -> ([f64; 2], f64) {
        self.ensure_kinematics();
        let cp = contact_points(&self.contacts, &self.data);
        let f = self.output.contact_force;
        let normal = f[0] + f[2];
        let cop = if normal > 0.0 {
            (f[0] * cp.wheel_centre.x + f[2] * cp.castor_centre.x) / normal
        } else {
            f64::NAN
        };
        let com = center_of_mass_position(&self.model, &mut self.data, &self.q);
        self.kinematics_current = false;
        ([com.x, com.y], cop)
    }

    /// Advances the state by `config.dt` in `config.substeps` substeps, with actuator torques
    /// `tau` (nu = 6, actuated order, N m; clipped at the URDF efforts) held over the step and
    /// the `external` forces applied throughout. Allocation-free.
    ///
    /// On error the state is unchanged.
    pub fn step(
        &mut self,
        tau: &[f64; NU],
        external: &[ExternalForce],
    ) -> Result<StepOutput, StepError> {
        for (index, &value) in tau.iter().enumerate() {
            if !value.is_finite() {
                return Err(StepError::NonFiniteTorque { index, value });
            }
        }
        self.check_external(external)?;
        let mut tau_applied = [0.0; NU];
        let mut saturated = [false; NU];
        for k in 0..NU {
            let e = self.effort[k];
            tau_applied[k] = if self.config.torque_limits {
                tau[k].clamp(-e, e)
            } else {
                tau[k]
            };
            saturated[k] = tau_applied[k] != tau[k];
        }
        let (q0, v0, mode0, ref0, stale0, impulse0) = (
            self.q,
            self.v,
            self.mode,
            self.rolling_ref,
            self.rolling_ref_stale,
            self.last_impulse,
        );
        let mut sums = StepSums::default();
        let h = self.config.substep();
        let mut result = Ok(());
        for _ in 0..self.config.substeps {
            result = self.substep(h, &tau_applied, external, &mut sums);
            if result.is_err() {
                break;
            }
        }
        let finite = self
            .q
            .iter()
            .chain(self.v.iter())
            .position(|x| !x.is_finite());
        if result.is_ok()
            && let Some(i) = finite
        {
            result = Err(StepError::Diverged { coordinate: i % NQ });
        }
        if let Err(e) = result {
            self.q = q0;
            self.v = v0;
            self.mode = mode0;
            self.rolling_ref = ref0;
            self.rolling_ref_stale = stale0;
            self.last_impulse = impulse0;
            self.kinematics_current = false;
            return Err(e);
        }
        self.steps += 1;
        // Kinematics of the final state: gaps, contact-point velocity (and reused by the next
        // step's first substep).
        self.ensure_kinematics();
        let cp = contact_points(&self.contacts, &self.data);
        let slip_velocity = self.jc_row_dot_v(WHEEL_TANGENT);
        sums.max_penetration = sums.max_penetration.max(-cp.wheel_gap).max(-cp.castor_gap);
        let dt = self.config.dt;
        let mut a = [0.0; NQ];
        for i in 0..NQ {
            a[i] = (self.v[i] - v0[i]) / dt;
        }
        let n = self.config.substeps as f64;
        self.output = StepOutput {
            step: self.steps,
            time: self.time(),
            q: self.q,
            v: self.v,
            a,
            tau_applied,
            saturated,
            tau_limit: sums.tau_limit.map(|t| t / n),
            contact_force: [
                sums.impulse[0] / dt,
                sums.impulse[1] / dt,
                sums.impulse[2] / dt,
            ],
            contact: ContactFlags {
                wheel: self.mode.wheel.in_contact() && self.last_impulse_positive(WHEEL_NORMAL),
                castor: self.mode.castor && self.last_impulse_positive(CASTOR_NORMAL),
                wheel_slipping: self.last_impulse_positive(WHEEL_NORMAL)
                    && (self.mode.wheel.slipping()
                        || (self.mode.wheel == WheelMode::Frictionless
                            && slip_velocity.abs() > SLIDING_SPEED)),
            },
            wheel_gap: cp.wheel_gap,
            castor_gap: cp.castor_gap,
            wheel_slip_velocity: slip_velocity,
            max_penetration: sums.max_penetration.max(0.0),
            contact_fallbacks: sums.fallbacks,
            free_substeps: sums.free_substeps,
        };
        Ok(self.output)
    }

    // ---------------------------------------------------------------------------------------

    fn reset_output(&mut self) {
        self.last_impulse = Vector3::zeros();
        self.ensure_kinematics();
        let cp = contact_points(&self.contacts, &self.data);
        self.output = StepOutput {
            step: self.steps,
            time: self.time(),
            q: self.q,
            v: self.v,
            wheel_gap: cp.wheel_gap,
            castor_gap: cp.castor_gap,
            wheel_slip_velocity: self.jc_row_dot_v(WHEEL_TANGENT),
            max_penetration: (-cp.wheel_gap).max(-cp.castor_gap).max(0.0),
            ..StepOutput::default()
        };
    }

    fn last_impulse_positive(&self, row: usize) -> bool {
        self.last_impulse[row] > 0.0
    }

    fn check_external(&self, external: &[ExternalForce]) -> Result<(), StepError> {
        let frames = self.model.frames.len();
        for (index, e) in external.iter().enumerate() {
            if e.frame >= frames {
                return Err(StepError::UnknownFrame {
                    index,
                    frame: e.frame,
                    frames,
                });
            }
            if self.model.frames[e.frame].body.is_none() {
                return Err(StepError::WorldFrame {
                    index,
                    frame: e.frame,
                });
            }
            for (field, value) in [
                ("point[0]", e.point[0]),
                ("point[1]", e.point[1]),
                ("force[0]", e.force[0]),
                ("force[1]", e.force[1]),
            ] {
                if !value.is_finite() {
                    return Err(StepError::NonFiniteExternal {
                        index,
                        field,
                        value,
                    });
                }
            }
        }
        Ok(())
    }

    /// Forward kinematics with velocity and `J_c` for the current state, unless `data` already
    /// holds them.
    fn ensure_kinematics(&mut self) {
        if !self.kinematics_current {
            forward_kinematics_with_velocity(&self.model, &mut self.data, &self.q, &self.v);
            contact_jacobian(&self.model, &self.contacts, &mut self.data);
            self.kinematics_current = true;
        }
    }

    /// `(J_c v)[row]` from the Jacobian in `data` and the current velocity.
    fn jc_row_dot_v(&self, row: usize) -> f64 {
        (0..NQ).map(|i| self.data.jc[(row, i)] * self.v[i]).sum()
    }

    /// Stop torque of actuated joint `k` at position `qj`, speed `vj` (N m): a spring-damper
    /// past the limit that only ever pushes back toward the allowed range.
    fn limit_torque(&self, k: usize, qj: f64, vj: f64) -> f64 {
        if !self.config.joint_limits {
            return 0.0;
        }
        let (ks, kd) = (self.config.limit_stiffness, self.config.limit_damping);
        if qj > self.upper[k] {
            (-ks * (qj - self.upper[k]) - kd * vj).min(0.0)
        } else if qj < self.lower[k] {
            (ks * (self.lower[k] - qj) - kd * vj).max(0.0)
        } else {
            0.0
        }
    }

    /// Full generalized actuation at `(q, v)`: `Sᵀ (τ + τ_limit)`, into `tau_full`; returns the
    /// limit torques.
    fn fill_tau_full(&mut self, tau: &[f64; NU], q: &[f64; NQ], v: &[f64; NQ]) -> [f64; NU] {
        self.tau_full = [0.0; NQ];
        let mut lim = [0.0; NU];
        for (k, &j) in ACTUATED.iter().enumerate() {
            lim[k] = self.limit_torque(k, q[j], v[j]);
            self.tau_full[j] = tau[k] + lim[k];
            // Exactly no term for a frictionless joint (the ideal plant stays bit-identical).
            let friction = self.config.dissipation.joint_torque(k, v[j]);
            if friction != 0.0 {
                self.tau_full[j] += friction;
            }
        }
        lim
    }

    /// The spatial force of `e` at the world origin, for the placements in `data`.
    fn external_spatial(&self, e: &ExternalForce) -> (usize, Force) {
        let frame = &self.model.frames[e.frame];
        // Checked in `check_external`.
        let body = frame.body.unwrap_or(0);
        let p = self.data.o_m_f[e.frame].act(Vector2::new(e.point[0], e.point[1]));
        (
            body,
            Force::at_point(Vector2::new(e.force[0], e.force[1]), p),
        )
    }

    /// One substep of length `h`.
    fn substep(
        &mut self,
        h: f64,
        tau: &[f64; NU],
        external: &[ExternalForce],
        sums: &mut StepSums,
    ) -> Result<(), StepError> {
        self.ensure_kinematics();
        let cp = contact_points(&self.contacts, &self.data);
        sums.max_penetration = sums.max_penetration.max(-cp.wheel_gap).max(-cp.castor_gap);
        let rolling = cp.wheel_centre.x - self.contacts.wheel_radius * cp.wheel_angle;
        if self.rolling_ref_stale {
            self.rolling_ref = rolling;
            self.rolling_ref_stale = false;
        }
        let near = |gap: f64, rate: f64| gap + h * rate.min(0.0) <= self.config.contact_margin;
        let (wheel_candidate, castor_candidate) = if self.config.contacts {
            (
                near(cp.wheel_gap, self.jc_row_dot_v(WHEEL_NORMAL)),
                near(cp.castor_gap, self.jc_row_dot_v(CASTOR_NORMAL)),
            )
        } else {
            (false, false)
        };
        let lim = if wheel_candidate || castor_candidate {
            self.contact_substep(
                h,
                tau,
                external,
                [cp.wheel_gap, rolling, cp.castor_gap],
                wheel_candidate,
                castor_candidate,
                sums,
            )?
        } else {
            sums.free_substeps += 1;
            self.mode = ContactMode::default();
            self.last_impulse = Vector3::zeros();
            self.rk4_substep(h, tau, external)
        };
        if self.mode.wheel != WheelMode::Stick {
            self.rolling_ref_stale = true;
        }
        for (sum, l) in sums.tau_limit.iter_mut().zip(lim) {
            *sum += l;
        }
        self.kinematics_current = false;
        Ok(())
    }
    /// A substep near the ground: semi-implicit Euler with the contact impulses of the
    /// velocity-level contact problem. `gaps` = `[wheel gap, rolling coordinate, castor gap]`.
    #[allow(clippy::too_many_arguments)]
    fn contact_substep(
        &mut self,
        h: f64,
        tau: &[f64; NU],
        external: &[ExternalForce],
        gaps: [f64; 3],
        wheel_candidate: bool,
        castor_candidate: bool,
        sums: &mut StepSums,
    ) -> Result<[f64; NU], StepError> {
        // `data` holds the kinematics and J_c of (q, v) (see `substep`).
        crba_from_kinematics(&self.model, &mut self.data);
        nonlinear_effects_from_kinematics(&self.model, &mut self.data);
        let (q, v) = (self.q, self.v);
        let lim = self.fill_tau_full(tau, &q, &v);
        let mut rhs = [0.0; NQ];
        for (i, r) in rhs.iter_mut().enumerate() {
            *r = self.tau_full[i] - self.data.nle[i];
        }
        for e in external {
            let (body, f) = self.external_spatial(e);
            let mut j = Some(body);
            while let Some(i) = j {
                rhs[i] += self.data.s[i].dot(&f);
                j = self.model.joints[i].parent;
            }
        }
        if wheel_candidate {
            self.add_rolling_resistance(h, &mut rhs);
        }
        let mut l = [[0.0; NQ]; NQ];
        for (i, row) in l.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.data.m[(i, j)];
            }
        }
        if !linalg::cholesky(&mut l) {
            return Err(StepError::SingularMassMatrix);
        }
        let mut v_free = rhs;
        linalg::forward_substitute(&l, &mut v_free);
        linalg::backward_substitute(&l, &mut v_free);
        for i in 0..NQ {
            v_free[i] = v[i] + h * v_free[i];
        }
        // With M = L Lᵀ and Y = L⁻¹ J_cᵀ: A = Yᵀ Y and W = M⁻¹ J_cᵀ = L⁻ᵀ Y (one column per row).
        let mut y = [[0.0; NQ]; NC];
        for (r, yr) in y.iter_mut().enumerate() {
            for (i, x) in yr.iter_mut().enumerate() {
                *x = self.data.jc[(r, i)];
            }
        }
        let mut b = Vector3::zeros();
        for r in 0..NC {
            b[r] = linalg::dot(&y[r], &v_free);
            linalg::forward_substitute(&l, &mut y[r]);
        }
        let mut a = Matrix3::zeros();
        for r in 0..NC {
            for c in 0..NC {
                a[(r, c)] = linalg::dot(&y[r], &y[c]);
            }
        }
        let mut w = y;
        for wr in w.iter_mut() {
            linalg::backward_substitute(&l, wr);
        }
        let beta = self.config.stabilisation;
        // A contact that is still open may close exactly in this substep; a penetrating one is
        // pushed out by the fraction `beta` per substep.
        let normal_target = |gap: f64| if gap > 0.0 { -gap / h } else { -beta * gap / h };
        let target = Vector3::new(
            normal_target(gaps[0]),
            -beta * (gaps[1] - self.rolling_ref) / h,
            normal_target(gaps[2]),
        );
        let problem = ContactProblem {
            a,
            b,
            target,
            wheel_candidate,
            castor_candidate,
            mu: self.config.friction.then_some(self.contacts.mu),
        };
        let solution = problem.solve(self.mode);
        let p = solution.impulse;
        for i in 0..NQ {
            let v_new = v_free[i] + w[0][i] * p[0] + w[1][i] * p[1] + w[2][i] * p[2];
            self.v[i] = v_new;
            self.q[i] += h * v_new;
        }
        self.mode = solution.mode;
        self.last_impulse = solution.impulse;
        sums.impulse += solution.impulse;
        if solution.fallback {
            sums.fallbacks += 1;
        }
        Ok(lim)
    }

    /// Adds the wheel's rolling-resistance moment ([`crate::Dissipation::rolling_moment`], with
    /// the normal force of the previous substep) to the generalised forces `rhs`.
    fn add_rolling_resistance(&self, h: f64, rhs: &mut [f64; NQ]) {
        let d = &self.config.dissipation;
        if d.rolling_resistance == 0.0 {
            return;
        }
        let body = self.contacts.wheel_body;
        let normal = self.last_impulse[WHEEL_NORMAL] / h;
        let moment = d.rolling_moment(normal, self.contacts.wheel_radius, self.data.v[body].w);
        let f = Force::new(moment, 0.0, 0.0);
        let mut j = Some(body);
        while let Some(i) = j {
            rhs[i] += self.data.s[i].dot(&f);
            j = self.model.joints[i].parent;
        }
    }

    /// A free-flight substep: classical fourth-order Runge–Kutta on the smooth dynamics
    /// `q̇ = v`, `v̇ = ABA(q, v, τ + τ_limit, f_ext)`. Returns the limit torques at its start.
    fn rk4_substep(&mut self, h: f64, tau: &[f64; NU], external: &[ExternalForce]) -> [f64; NU] {
        let (q0, v0) = (self.q, self.v);
        let mut lim = [0.0; NU];
        let a1 = self.acceleration(tau, external, &q0, &v0, Some(&mut lim));
        let (q1, v1) = (axpy(&q0, 0.5 * h, &v0), axpy(&v0, 0.5 * h, &a1));
        let a2 = self.acceleration(tau, external, &q1, &v1, None);
        let (q2, v2) = (axpy(&q0, 0.5 * h, &v1), axpy(&v0, 0.5 * h, &a2));
        let a3 = self.acceleration(tau, external, &q2, &v2, None);
        let (q3, v3) = (axpy(&q0, h, &v2), axpy(&v0, h, &a3));
        let a4 = self.acceleration(tau, external, &q3, &v3, None);
        for i in 0..NQ {
            self.q[i] = q0[i] + h / 6.0 * (v0[i] + 2.0 * v1[i] + 2.0 * v2[i] + v3[i]);
            self.v[i] = v0[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        lim
    }

    /// Forward dynamics `q̈(q, v)` with the actuator, limit and external forces.
    fn acceleration(
        &mut self,
        tau: &[f64; NU],
        external: &[ExternalForce],
        q: &[f64; NQ],
        v: &[f64; NQ],
        lim_out: Option<&mut [f64; NU]>,
    ) -> [f64; NQ] {
        let lim = self.fill_tau_full(tau, q, v);
        if let Some(out) = lim_out {
            *out = lim;
        }
        let f_ext = if external.is_empty() {
            None
        } else {
            forward_kinematics(&self.model, &mut self.data, q);
            self.f_ext = [Force::ZERO; NQ];
            for e in external {
                let (body, f) = self.external_spatial(e);
                self.f_ext[body] += f;
            }
            Some(&self.f_ext[..])
        };
        let ddq = aba(&self.model, &mut self.data, q, v, &self.tau_full, f_ext);
        let mut out = [0.0; NQ];
        for (o, x) in out.iter_mut().zip(ddq.iter()) {
            *o = *x;
        }
        out
    }
}

/// `x + s y`.
fn axpy(x: &[f64; NQ], s: f64, y: &[f64; NQ]) -> [f64; NQ] {
    let mut out = *x;
    for (o, y) in out.iter_mut().zip(y) {
        *o += s * y;
    }
    out
}

fn check_vector(what: &'static str, x: &[f64]) -> Result<[f64; NQ], StateError> {
    if x.len() != NQ {
        return Err(StateError::Length {
            what,
            expected: NQ,
            found: x.len(),
        });
    }
    let mut out = [0.0; NQ];
    for (index, (&value, o)) in x.iter().zip(out.iter_mut()).enumerate() {
        if !value.is_finite() {
            return Err(StateError::NonFinite { what, index, value });
        }
        *o = value;
    }
    Ok(out)
}
