//! The safe stop's balance law for the drive wheel: the wheel torque that keeps the zero-moment
//! point (ZMP) inside the support, from what the robot measures.
//!
//! While both contacts hold, the robot is a rigid vehicle on its wheel and castor, and the only
//! horizontal force from the ground is the wheel's, `F` (N, along +x). With the centre of mass
//! at height `z_c` above the ground and the contacts `L = x_wheel − x_castor` apart, the moment
//! balance about the COM gives the castor's normal force
//!
//! `N_castor = [m g (x_wheel − x_c) − h_p F_push + z_c m ẍ] / L`, `m ẍ = F + F_push`,
//!
//! so every newton of wheel force moves `z_c / L` newtons of normal force from the wheel to the
//! castor, whatever the push (`F_push` at the height `h_p`, unknown to the drivers):
//!
//! `∂N_castor/∂F = z_c / L`, `∂N_wheel/∂F = −z_c / L`.
//!
//! Braking a forward roll (`F < 0`) unloads the castor: standing, the castor carries 80 N of the
//! 459 N and `z_c / L ≈ 2.4`, so a braking force above ~25 N (0.5 m/s²) lifts it. The drivers
//! measure the last tick's normal forces `N_wheel`, `N_castor` and wheel force `F_meas`
//! (the sensor sample's `contact_force`) and the joint positions (its `q`); the drivers' model
//! (the URDF's, not the plant's) gives `m`, `z_c` and `L` at the measured pose. Keeping each
//! normal force at or above `N_min` bounds the wheel force to
//!
//! `F_meas − (N_castor − N_min) L / z_c ≤ F ≤ F_meas + (N_wheel − N_min) L / z_c`
//!
//! (for `L > 0`; the bounds swap for a castor in front of the wheel), and the wheel torque to
//! `r` times that. Likewise each contact is kept at or below `max_ratio` times its static load
//! at the measured pose (`m g` shared by the lever arms), where that band and the minimum can
//! both hold: a braked backward roll does not pile the robot onto its castor, and a stop
//! that sinks the robot into its wheel shifts load onto the castor. The measured forces carry the push: a push toward the wheel that unloads
//! the castor raises the lower bound above zero, and the wheel then *drives* with the push,
//! under the COM, instead of braking against it. With the wheel otherwise damped toward its
//! braking reference ([`super::brake`]), the law is a deceleration bounded by the ZMP margin.
//!
//! Allocation-free: [`SupportModel`] owns its model workspace, sized once.

use aerobot_model::{
    ContactModel, Data, Model, center_of_mass_from_kinematics, center_of_mass_position,
    contact_jacobian, contact_points, crba_from_kinematics, forward_kinematics_with_velocity,
    generalized_gravity,
};
use aerobot_sim::{NQ, NU};

/// Index in `q` of each actuated joint, actuated order; the other three are the floating base.
const ACTUATED_Q: [usize; NU] = aerobot_model::aerobot::ACTUATED;
/// The floating base's coordinates in `q` (x, z, pitch).
const BASE_Q: [usize; 3] = [
    aerobot_model::aerobot::BASE_X,
    aerobot_model::aerobot::BASE_Z,
    aerobot_model::aerobot::BASE_PITCH,
];

/// Bounds of the drive wheel's torque (N m) that keep both normal forces at or above the
/// minimum, from the last tick's measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelBounds {
    /// Lowest torque (N m).
    pub lower: f64,
    /// Highest torque (N m).
    pub upper: f64,
}

/// What the drivers measured in the last tick (the sensor sample's fields).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured<'a> {
    /// Measured generalised positions (the sample's `q`).
    pub q: &'a [f64; NQ],
    /// Contact forces `[wheel f_z, wheel f_x, castor f_z]` of the last step (N).
    pub contact_force: [f64; 3],
    /// Both contacts were closed in the last step.
    pub both_closed: bool,
}

/// The drivers' model of the robot: the URDF's model and contacts, with a workspace.
#[derive(Debug, Clone)]
pub struct SupportModel {
    model: Model,
    contacts: ContactModel,
    data: Data,
    weight: f64,
    mass: f64,
}

impl SupportModel {
    /// The drivers' model: `model` and `contacts` (the URDF's).
    pub fn new(model: Model, contacts: ContactModel) -> SupportModel {
        let data = Data::new(&model);
        let mass = model.total_mass();
        let weight = mass * model.gravity;
        SupportModel {
            mass,
            model,
            contacts,
            data,
            weight,
        }
    }

    /// The mass of the model (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The weight `m g` of the model (N).
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The COM velocity `[ẋ, ż]` (m/s) at the measured `q`, `v`.
    pub fn com_velocity(&mut self, q: &[f64; NQ], v: &[f64; NQ]) -> [f64; 2] {
        forward_kinematics_with_velocity(&self.model, &mut self.data, q, v);
        center_of_mass_from_kinematics(&self.model, &mut self.data, true);
        let c = self.data.com[1];
        [c.x, c.y]
    }

    /// The joint torques (actuated order, N m) that hold the robot at `q` on both contacts
    /// while it moves as one rigid body at the horizontal acceleration `a_x` (m/s²; 0: at
    /// rest), from the drivers' model: `Sᵀ τ + J_cᵀ λ = g(q) + M e_x a_x`, the model's static
    /// equilibrium with the inertia of a uniform acceleration (`M e_x`, the base-x column of
    /// the mass matrix). The base's three rows give the contact forces `λ` (the robot on its
    /// wheel and castor is statically determinate), the actuated rows then the torques. `None`
    /// when the base rows are singular or a value is not finite. Allocation-free (the
    /// workspace's `g`, `M` and `J_c`, a 3 × 3 solve).
    pub fn static_torques(&mut self, q: &[f64; NQ], a_x: f64) -> Option<[f64; NU]> {
        if q.iter().any(|x| !x.is_finite()) || !a_x.is_finite() {
            return None;
        }
        generalized_gravity(&self.model, &mut self.data, q);
        contact_jacobian(&self.model, &self.contacts, &mut self.data);
        crba_from_kinematics(&self.model, &mut self.data);
        let (g, jc, m) = (&self.data.g, &self.data.jc, &self.data.m);
        let x = aerobot_model::aerobot::BASE_X;
        let rhs = |i: usize| g[i] + m[(i, x)] * a_x;
        // A[i][r] = J_c[r][base i], b[i] = rhs[base i]: A λ = b, by Cramer's rule.
        let a: [[f64; 3]; 3] = BASE_Q.map(|i| [jc[(0, i)], jc[(1, i)], jc[(2, i)]]);
        let b: [f64; 3] = BASE_Q.map(rhs);
        let det3 = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let det = det3(&a);
        if !(det.is_finite() && det.abs() > 1e-9) {
            return None;
        }
        let mut lambda = [0.0; 3];
        for (c, l) in lambda.iter_mut().enumerate() {
            let mut m = a;
            for (row, bi) in m.iter_mut().zip(&b) {
                row[c] = *bi;
            }
            *l = det3(&m) / det;
        }
        let tau = ACTUATED_Q.map(|j| rhs(j) - (0..3).map(|r| jc[(r, j)] * lambda[r]).sum::<f64>());
        tau.iter().all(|x| x.is_finite()).then_some(tau)
    }

    /// `(z_c, L, r, x_c)` at the measured pose: the COM height above the ground, the signed
    /// distance `x_wheel − x_castor` between the contact points, the wheel radius and the COM's
    /// horizontal distance ahead of the castor (m).
    pub fn geometry(&mut self, q: &[f64; NQ]) -> (f64, f64, f64, f64) {
        let com = center_of_mass_position(&self.model, &mut self.data, q);
        let cp = contact_points(&self.contacts, &self.data);
        let ground = cp.wheel_centre.y - self.contacts.wheel_radius;
        (
            com.y - ground,
            cp.wheel_centre.x - cp.castor_centre.x,
            self.contacts.wheel_radius,
            com.x - cp.castor_centre.x,
        )
    }

    /// The wheel torque bounds that keep each normal force within `[min_normal, max_ratio ×`
    /// its static load at the measured pose`]` (N; see the module docs), the ceiling raised
    /// where needed so that a roll can be braked at `min_brake_decel` (m/s²); `None` when they are
    /// not defined: a contact is open, the pose is degenerate (the contacts on top of each
    /// other, the COM at the ground), or a value is not finite. When both ceilings cannot hold
    /// at once, both bounds are the torque that shares the load as the static loads are shared
    /// (within the minima); when the normal forces sum to less than `2 min_normal`, both
    /// bounds are the torque that shares the deficit equally.
    pub fn wheel_bounds(
        &mut self,
        m: &Measured<'_>,
        min_normal: f64,
        max_ratio: f64,
        min_brake_decel: f64,
    ) -> Option<WheelBounds> {
        if !m.both_closed {
            return None;
        }
        let (z_c, l, r, ahead) = self.geometry(m.q);
        let [n_wheel, f_meas, n_castor] = m.contact_force;
        // N_castor gains `gain` N per N of wheel force, N_wheel loses as much.
        let gain = z_c / l;
        if !(gain.is_finite() && gain.abs() > 1e-6 && z_c > 0.0 && r > 0.0) {
            return None;
        }
        // Static loads at this pose: the weight shared by the lever arms.
        let static_castor = self.weight * (l - ahead) / l;
        let static_wheel = self.weight * ahead / l;
        // Wheel-force changes ΔF that keep N_castor + gain ΔF in [c_lo, c_hi] and
        // N_wheel − gain ΔF in [w_lo, w_hi].
        let band = |c_lo: f64, c_hi: f64, w_lo: f64, w_hi: f64| {
            let (a, b) = ((c_lo - n_castor) / gain, (c_hi - n_castor) / gain);
            let (c, d) = ((n_wheel - w_hi) / gain, (n_wheel - w_lo) / gain);
            let (a, b) = if gain > 0.0 { (a, b) } else { (b, a) };
            let (c, d) = if gain > 0.0 { (c, d) } else { (d, c) };
            (a.max(c), b.min(d))
        };
        let inf = f64::INFINITY;
        // A ceiling never forbids braking a roll at `min_brake_decel`: it is at least the
        // static load plus what that braking moves onto the contact.
        let brake_load = gain.abs() * self.mass * min_brake_decel;
        let ceiling = |load: f64| (max_ratio * load).max(load + brake_load).max(min_normal);
        let (mut lo, mut hi) = band(
            min_normal,
            ceiling(static_castor),
            min_normal,
            ceiling(static_wheel),
        );
        if lo > hi || lo.is_nan() || hi.is_nan() {
            // The ceilings cannot both hold (the normal forces sum to more than `max_ratio`
            // times the weight, e.g. while a sinking robot is stopped): share them as the
            // static loads are shared, the ZMP under the COM, within the minima.
            let (lo_min, hi_min) = band(min_normal, inf, min_normal, inf);
            let total_static = static_castor + static_wheel;
            let even = (n_wheel * static_castor - n_castor * static_wheel) / (gain * total_static);
            let even = if lo_min <= hi_min {
                even.max(lo_min).min(hi_min)
            } else {
                even
            };
            (lo, hi) = if even.is_finite() {
                (even, even)
            } else {
                (lo_min, hi_min)
            };
        }
        if lo > hi {
            let mid = 0.5 * (lo + hi);
            (lo, hi) = (mid, mid);
        }
        let bounds = WheelBounds {
            lower: r * (f_meas + lo),
            upper: r * (f_meas + hi),
        };
        (bounds.lower.is_finite() && bounds.upper.is_finite()).then_some(bounds)
    }
}
