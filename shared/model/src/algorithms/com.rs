//! Centre of mass: position, velocity, acceleration, per-link COMs, the COM Jacobian and the
//! multibody zero-moment point.

use super::kinematics::{
    forward_kinematics, forward_kinematics_with_acceleration, point_classical_acceleration,
};
use crate::data::Data;
use crate::model::Model;
use crate::scalar::Real;
use crate::spatial::{scale2, y_cross};
use nalgebra::{DMatrix, Vector2};

/// COM position, velocity and acceleration of the whole robot (`data.com`) and of every link
/// (`data.link_com`), for `q`, `v`, `a` (accelerations are classical, gravity not included).
/// Returns the COM position.
pub fn center_of_mass<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) -> Vector2<T> {
    forward_kinematics_with_acceleration(model, data, q, v, a);
    center_of_mass_from_kinematics(model, data, false)
}

/// [`center_of_mass`] from the kinematics already in `data`; with `drift_only` the
/// accelerations are the `J̇ q̇` terms (needs only
/// [`crate::forward_kinematics_with_velocity`]).
pub fn center_of_mass_from_kinematics<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    drift_only: bool,
) -> Vector2<T> {
    let zero = Vector2::new(T::zero(), T::zero());
    let mut sum = [zero; 3];
    let mut mass = 0.0;
    for (k, frame) in model.frames.iter().enumerate() {
        let p = data.o_m_f[k].act_f64(frame.inertia.com);
        let (vel, acc) = match frame.body {
            Some(b) => (
                data.v[b].linear_at(p),
                point_classical_acceleration(data, Some(b), p, drift_only).1,
            ),
            None => (zero, zero),
        };
        data.link_com[k] = [p, vel, acc];
        let m = frame.inertia.mass;
        mass += m;
        sum[0] += scale2(p, m);
        sum[1] += scale2(vel, m);
        sum[2] += scale2(acc, m);
    }
    for (c, s) in data.com.iter_mut().zip(sum) {
        let m = T::from_f64(mass);
        *c = Vector2::new(s.x / m, s.y / m);
    }
    data.com[0]
}

/// COM position only (cheaper; no velocity pass). Fills `data.com[0]` and each link's position.
pub fn center_of_mass_position(model: &Model, data: &mut Data, q: &[f64]) -> Vector2<f64> {
    forward_kinematics(model, data, q);
    let mut sum = Vector2::zeros();
    let mut mass = 0.0;
    for (k, frame) in model.frames.iter().enumerate() {
        let p = data.o_m_f[k].act(frame.inertia.com);
        data.link_com[k][0] = p;
        sum += frame.inertia.mass * p;
        mass += frame.inertia.mass;
    }
    data.com[0] = sum / mass;
    data.com[0]
}

/// Jacobian of the COM (2 × nv, rows x and z), into `data.j_com`. Runs
/// [`forward_kinematics`].
pub fn jacobian_center_of_mass<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    jacobian_center_of_mass_from_kinematics(model, data)
}

/// [`jacobian_center_of_mass`] for the placements already in `data`.
pub fn jacobian_center_of_mass_from_kinematics<'d>(
    model: &Model,
    data: &'d mut Data,
) -> &'d DMatrix<f64> {
    let total = model.total_mass();
    data.j_com.fill(0.0);
    for (b, body) in model.bodies.iter().enumerate() {
        let m = body.inertia.mass;
        if m == 0.0 {
            continue;
        }
        let c = data.o_m_i[b].act(body.inertia.com);
        let w = m / total;
        let mut j = Some(b);
        while let Some(i) = j {
            let s = data.s[i];
            let lin = s.v + s.w * y_cross(c);
            data.j_com[(0, i)] += w * lin.x;
            data.j_com[(1, i)] += w * lin.y;
            j = model.joints[i].parent;
        }
    }
    &data.j_com
}

/// The multibody zero-moment point on flat ground, neglecting the links' angular momentum:
/// `x_zmp = Σ mᵢ (xᵢ (z̈ᵢ + g) − zᵢ ẍᵢ) / Σ mᵢ (z̈ᵢ + g)` over the links' COMs.
/// Uses the per-link COM kinematics of the last [`center_of_mass`] call. `None` when the robot
/// is in free fall (the denominator is not positive).
pub fn zmp<T: Real>(model: &Model, data: &Data<T>) -> Option<T> {
    let g = T::from_f64(model.gravity);
    let (mut num, mut den) = (T::zero(), T::zero());
    for (k, frame) in model.frames.iter().enumerate() {
        let m = frame.inertia.mass;
        let [p, _, acc] = data.link_com[k];
        num += (p.x * (acc.y + g) - p.y * acc.x).scale(m);
        den += (acc.y + g).scale(m);
    }
    (den.re() > 1e-9 * model.total_mass() * model.gravity).then(|| num / den)
}
