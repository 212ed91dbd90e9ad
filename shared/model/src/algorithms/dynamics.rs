//! Inverse dynamics (RNEA), the joint-space inertia matrix (CRBA) and forward dynamics (ABA).

use super::kinematics::{
    forward_kinematics, forward_kinematics_with_acceleration, forward_kinematics_with_velocity,
};
use crate::data::Data;
use crate::model::Model;
use crate::scalar::Real;
use crate::spatial::{Force, Inertia, Motion};
use nalgebra::{DMatrix, DVector, Vector3};

/// Which acceleration the backward pass uses.
#[derive(Clone, Copy)]
enum Accel {
    Full,
    Drift,
    Zero,
}

/// Backward pass of the RNEA: `τ_i = S_i · f_i`, forces accumulated toward the root.
fn rnea_backward<T: Real>(
    model: &Model,
    data: &mut Data<T>,
    accel: Accel,
    with_velocity: bool,
    out: Out,
) {
    let gravity = Motion::new(T::zero(), T::zero(), T::from_f64(model.gravity));
    for i in 0..model.joints.len() {
        let a = match accel {
            Accel::Full => data.a[i],
            Accel::Drift => data.a_drift[i],
            Accel::Zero => Motion::zero(),
        } + gravity;
        let inertia = &data.o_inertia[i];
        let mut f = inertia.mul_motion(&a);
        if with_velocity {
            let v = data.v[i];
            f += v.cross_force(&inertia.mul_motion(&v));
        }
        data.f[i] = f;
    }
    for i in (0..model.joints.len()).rev() {
        let tau = data.s[i].dot(&data.f[i]);
        match out {
            Out::Tau => data.tau[i] = tau,
            Out::Nle => data.nle[i] = tau,
            Out::G => data.g[i] = tau,
        }
        if let Some(p) = model.joints[i].parent {
            let fi = data.f[i];
            data.f[p] += fi;
        }
    }
}

#[derive(Clone, Copy)]
enum Out {
    Tau,
    Nle,
    G,
}

/// Recursive Newton–Euler inverse dynamics: `τ = M(q) a + h(q, v)` (nv), into `data.tau`.
pub fn rnea<'d, T: Real>(
    model: &Model,
    data: &'d mut Data<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) -> &'d DVector<T> {
    forward_kinematics_with_acceleration(model, data, q, v, a);
    rnea_backward(model, data, Accel::Full, true, Out::Tau);
    &data.tau
}

/// [`rnea`] for the kinematics already in `data` (from
/// [`forward_kinematics_with_acceleration`] at the same `q`, `v`, `a`), into `data.tau`.
pub fn rnea_from_kinematics<'d, T: Real>(model: &Model, data: &'d mut Data<T>) -> &'d DVector<T> {
    rnea_backward(model, data, Accel::Full, true, Out::Tau);
    &data.tau
}

/// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` (nv), into `data.nle`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> &'d DVector<f64> {
    forward_kinematics_with_velocity(model, data, q, v);
    rnea_backward(model, data, Accel::Drift, true, Out::Nle);
    &data.nle
}

/// Generalized gravity `g(q)` (nv), into `data.g`.
pub fn generalized_gravity<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> &'d DVector<f64> {
    forward_kinematics(model, data, q);
    rnea_backward(model, data, Accel::Zero, false, Out::G);
    &data.g
}

/// The `h` of the last [`forward_kinematics_with_velocity`] without recomputing kinematics:
/// for callers (controllers) that already ran it for the same `q`, `v`.
pub fn nonlinear_effects_from_kinematics<'d>(
    model: &Model,
    data: &'d mut Data,
) -> &'d DVector<f64> {
    rnea_backward(model, data, Accel::Drift, true, Out::Nle);
    &data.nle
}

/// Composite rigid-body algorithm: the joint-space inertia matrix `M(q)` (nv × nv, full
/// symmetric), into `data.m`.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    crba_from_kinematics(model, data)
}

/// [`crba`] for the placements already in `data` (after any forward-kinematics call).
pub fn crba_from_kinematics<'d>(model: &Model, data: &'d mut Data) -> &'d DMatrix<f64> {
    data.m.fill(0.0);
    data.ycrb.copy_from_slice(&data.o_inertia);
    for i in (0..model.joints.len()).rev() {
        let f = data.ycrb[i].mul_motion(&data.s[i]);
        let mut j = Some(i);
        while let Some(k) = j {
            let mij = data.s[k].dot(&f);
            data.m[(k, i)] = mij;
            data.m[(i, k)] = mij;
            j = model.joints[k].parent;
        }
        if let Some(p) = model.joints[i].parent {
            let y = data.ycrb[i];
            data.ycrb[p] += y;
        }
    }
    &data.m
}

fn outer(u: &Force, s: f64) -> Inertia {
    let u = Vector3::new(u.n, u.f.x, u.f.y);
    Inertia(u * u.transpose() * s)
}

/// Articulated-body algorithm: forward dynamics `q̈ = M⁻¹ (τ + Σ J_kᵀ f_k − h)` (nv), into
/// `data.ddq`. `tau` has one entry per joint (zero for unactuated coordinates); `f_ext`, when
/// given, holds one spatial force per body (world frame, at the world origin; see
/// [`Force::at_point`]).
///
/// # Panics
/// If `tau` or `f_ext` have the wrong length.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    f_ext: Option<&[Force]>,
) -> &'d DVector<f64> {
    let n = model.joints.len();
    assert_eq!(tau.len(), n, "tau must have length nv");
    if let Some(f) = f_ext {
        assert_eq!(f.len(), n, "f_ext must have one force per body");
    }
    forward_kinematics_with_velocity(model, data, q, v);
    for i in 0..n {
        let inertia = data.o_inertia[i];
        let vi = data.v[i];
        data.aba_ia[i] = inertia;
        let mut pa = vi.cross_force(&inertia.mul_motion(&vi));
        if let Some(f) = f_ext {
            pa -= f[i];
        }
        data.aba_pa[i] = pa;
    }
    for i in (0..n).rev() {
        let s = data.s[i];
        let u = data.aba_ia[i].mul_motion(&s);
        let d = s.dot(&u);
        let uu = tau[i] - s.dot(&data.aba_pa[i]);
        data.aba_u[i] = u;
        data.aba_d[i] = d;
        data.aba_uu[i] = uu;
        if let Some(p) = model.joints[i].parent {
            let ia = Inertia(data.aba_ia[i].0 - outer(&u, 1.0 / d).0);
            let c = own_bias(data, i, v);
            let mut pa = data.aba_pa[i] + ia.mul_motion(&c);
            pa += Force::new(u.n * uu / d, u.f.x * uu / d, u.f.y * uu / d);
            data.aba_ia[p] += ia;
            data.aba_pa[p] += pa;
        }
    }
    let gravity = Motion::new(0.0, 0.0, model.gravity);
    for i in 0..n {
        let ap = model.joints[i].parent.map_or(gravity, |p| data.a[p]);
        let a_prime = ap + own_bias(data, i, v);
        let u = data.aba_u[i];
        let ddq = (data.aba_uu[i] - a_prime.dot(&u)) / data.aba_d[i];
        data.ddq[i] = ddq;
        data.a[i] = a_prime + data.s[i].scale(ddq);
    }
    // data.a now holds accelerations offset by gravity; remove it so `a` keeps its documented
    // meaning (spatial acceleration without gravity).
    for a in data.a.iter_mut() {
        a.v.y -= model.gravity;
    }
    &data.ddq
}

/// The velocity-product acceleration of joint `i` alone, `(v_i × S_i) q̇_i`.
#[inline]
fn own_bias(data: &Data, i: usize, v: &[f64]) -> Motion {
    data.v[i].cross_motion(&data.s[i]).scale(v[i])
}
