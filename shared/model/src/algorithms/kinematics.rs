//! Forward kinematics, point velocities/accelerations and Jacobians.

use crate::data::Data;
use crate::model::{JointKind, Model};
use crate::scalar::Real;
use crate::spatial::{Inertia, Motion, Se2, cast2, y_cross};
use nalgebra::{DMatrix, Vector2};

fn check_len<T>(model: &Model, what: &str, x: &[T]) {
    assert_eq!(
        x.len(),
        model.nv(),
        "{what} has length {}, the model has nv = {}",
        x.len(),
        model.nv()
    );
}

/// Placements of every body and frame, world motion subspaces and world inertias for
/// configuration `q` (length nq). Fills `o_m_i`, `s`, `o_inertia`, `o_m_f`.
///
/// # Panics
/// If `q.len() != model.nq()`.
pub fn forward_kinematics<T: Real>(model: &Model, data: &mut Data<T>, q: &[T]) {
    check_len(model, "q", q);
    let (zero, one) = (T::zero(), T::one());
    for (i, joint) in model.joints.iter().enumerate() {
        let parent = joint.parent.map_or(Se2::identity(), |p| data.o_m_i[p]);
        let frame = parent.compose(&Se2::cast_from(&joint.placement));
        let (pose, s) = match joint.kind {
            JointKind::PrismaticX => {
                let dir = frame.rotate(Vector2::new(one, zero));
                (
                    frame.compose(&Se2::from_translation(Vector2::new(q[i], zero))),
                    Motion { w: zero, v: dir },
                )
            }
            JointKind::PrismaticZ => {
                let dir = frame.rotate(Vector2::new(zero, one));
                (
                    frame.compose(&Se2::from_translation(Vector2::new(zero, q[i]))),
                    Motion { w: zero, v: dir },
                )
            }
            JointKind::Revolute { axis_sign } => {
                let p = frame.translation;
                let sign = T::from_f64(axis_sign);
                (
                    frame.then_rotate(sign * q[i]),
                    Motion {
                        w: sign,
                        v: y_cross(-p) * sign,
                    },
                )
            }
        };
        data.o_m_i[i] = pose;
        data.s[i] = s;
        let b = &model.bodies[i].inertia;
        data.o_inertia[i] = Inertia::from_mass_com(b.mass, pose.act(cast2(b.com)), b.i_com);
    }
    for (k, frame) in model.frames.iter().enumerate() {
        let body = frame.body.map_or(Se2::identity(), |b| data.o_m_i[b]);
        data.o_m_f[k] = body.compose(&Se2::cast_from(&frame.placement));
    }
}

/// [`forward_kinematics`] plus body spatial velocities `v` and the velocity-product
/// accelerations `a_drift` (the spatial `J̇ q̇`), for `q`, `v` (length nv).
pub fn forward_kinematics_with_velocity<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &[T],
    v: &[T],
) {
    forward_kinematics(model, data, q);
    velocity_pass(model, data, v);
}

/// The velocity pass of [`forward_kinematics_with_velocity`] for the placements already in
/// `data` (from [`forward_kinematics`] at the same `q`): fills `v` and `a_drift`.
pub fn velocity_pass<T: Real>(model: &Model, data: &mut Data<T>, v: &[T]) {
    check_len(model, "v", v);
    for (i, joint) in model.joints.iter().enumerate() {
        let (vp, ap) = joint.parent.map_or((Motion::zero(), Motion::zero()), |p| {
            (data.v[p], data.a_drift[p])
        });
        let vi = vp + data.s[i].scale(v[i]);
        data.v[i] = vi;
        data.a_drift[i] = ap + vi.cross_motion(&data.s[i]).scale(v[i]);
    }
}

/// [`forward_kinematics_with_velocity`] plus body spatial accelerations `a` (without gravity)
/// for joint accelerations `a` (length nv).
pub fn forward_kinematics_with_acceleration<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) {
    forward_kinematics_with_velocity(model, data, q, v);
    acceleration_pass(model, data, v, a);
}

/// The acceleration pass of [`forward_kinematics_with_acceleration`] for the placements and
/// velocities already in `data` (from [`forward_kinematics_with_velocity`] at the same `q`,
/// `v`): fills `a`.
pub fn acceleration_pass<T: Real>(model: &Model, data: &mut Data<T>, v: &[T], a: &[T]) {
    check_len(model, "a", a);
    for (i, joint) in model.joints.iter().enumerate() {
        let ap = joint.parent.map_or(Motion::zero(), |p| data.a[p]);
        // a_i = a_parent + S_i q̈_i + (v_i × S_i) q̇_i
        data.a[i] = ap + data.s[i].scale(a[i]) + data.v[i].cross_motion(&data.s[i]).scale(v[i]);
    }
}

/// Linear velocity of the point of `body` (or of the world) at world position `p`.
/// Needs [`forward_kinematics_with_velocity`].
pub fn point_velocity(data: &Data, body: Option<usize>, p: Vector2<f64>) -> Vector2<f64> {
    body.map_or(Vector2::zeros(), |b| data.v[b].linear_at(p))
}

/// Classical (not spatial) acceleration of the point of `body` at world position `p`:
/// `a + α × p + ω × v_p`. With `drift_only` it is `J̇ q̇` (needs
/// [`forward_kinematics_with_velocity`]); otherwise `J q̈ + J̇ q̇` (needs
/// [`forward_kinematics_with_acceleration`]). Returns `(α, p̈)`.
pub fn point_classical_acceleration<T: Real>(
    data: &Data<T>,
    body: Option<usize>,
    p: Vector2<T>,
    drift_only: bool,
) -> (T, Vector2<T>) {
    let Some(b) = body else {
        return (T::zero(), Vector2::new(T::zero(), T::zero()));
    };
    let acc = if drift_only {
        data.a_drift[b]
    } else {
        data.a[b]
    };
    let vel = data.v[b];
    (acc.w, acc.linear_at(p) + y_cross(vel.linear_at(p)) * vel.w)
}

/// Jacobian of the point of `body` at world position `p` (3 × nv, rows: angular velocity,
/// x velocity, z velocity), written into `out`. Needs [`forward_kinematics`].
///
/// # Panics
/// If `out` is not 3 × nv.
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    body: Option<usize>,
    p: Vector2<f64>,
    out: &mut DMatrix<f64>,
) {
    assert_eq!(
        out.shape(),
        (3, model.nv()),
        "point Jacobian must be 3 x nv"
    );
    out.fill(0.0);
    let mut j = body;
    while let Some(i) = j {
        let s = data.s[i];
        let lin = s.linear_at(p);
        out[(0, i)] = s.w;
        out[(1, i)] = lin.x;
        out[(2, i)] = lin.y;
        j = model.joints[i].parent;
    }
}

/// Jacobian (3 × nv, rows ω, vₓ, v_z) of the point `local` given in frame `frame`'s
/// coordinates. Needs [`forward_kinematics`].
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    local: Vector2<f64>,
    out: &mut DMatrix<f64>,
) {
    let p = data.o_m_f[frame].act(local);
    point_jacobian(model, data, model.frames[frame].body, p, out);
}

/// Classical acceleration drift `J̇ q̇` (angular, linear) of the point `local` of frame `frame`.
/// Needs [`forward_kinematics_with_velocity`].
pub fn frame_classical_acceleration_drift(
    model: &Model,
    data: &Data,
    frame: usize,
    local: Vector2<f64>,
) -> (f64, Vector2<f64>) {
    let p = data.o_m_f[frame].act(local);
    point_classical_acceleration(data, model.frames[frame].body, p, true)
}
