//! Shared helpers of the simulator tests: the Aerobot model, the sitting pose, its statics and a
//! joint PD computed from the state every step (the way a controller would).
#![allow(clippy::unwrap_used)] // tests may unwrap
#![allow(dead_code)]

use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, Model, model_from_str, static_equilibrium};
use aerobot_sim::{NQ, NU, SimConfig, Simulator};

pub const AEROBOT_URDF: &str = include_str!("../../../../launch/aerobot.urdf");

/// Actuated coordinates, in actuated order.
pub const ACTUATED: [usize; NU] = [3, 4, 5, 6, 7, 8];

pub fn aerobot() -> (Model, ContactModel) {
    let model =
        model_from_str(AEROBOT_URDF, "launch/aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    (model, contacts)
}

/// The sitting pose, its static torques (actuated order) and contact forces.
pub fn sitting() -> ([f64; NQ], [f64; NU], [f64; 3]) {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let s = static_equilibrium(&model, &contacts, &mut data, &q).unwrap();
    let mut tau = [0.0; NU];
    tau.copy_from_slice(s.tau.as_slice());
    (q, tau, [s.lambda[0], s.lambda[1], s.lambda[2]])
}

pub fn simulator(config: SimConfig, q0: &[f64]) -> Simulator {
    let (model, contacts) = aerobot();
    Simulator::new(model, contacts, config, q0).unwrap()
}

/// Joint PD gains per actuator (wheel, stabiliser, thigh, torso, shoulders): stiff enough to
/// hold the pose, soft enough for a 1 kHz zero-order hold.
pub const KP: [f64; NU] = [400.0, 1000.0, 3000.0, 2000.0, 300.0, 300.0];
pub const KD: [f64; NU] = [20.0, 150.0, 80.0, 60.0, 8.0, 8.0];

/// `tau_ff + Kp (q_ref - q) - Kd v` on the actuated joints.
pub fn pd(tau_ff: &[f64; NU], q_ref: &[f64; NQ], q: &[f64; NQ], v: &[f64; NQ]) -> [f64; NU] {
    let mut tau = *tau_ff;
    for (k, &j) in ACTUATED.iter().enumerate() {
        tau[k] += KP[k] * (q_ref[j] - q[j]) - KD[k] * v[j];
    }
    tau
}

/// Contact forces `[wheel f_z, wheel f_x, castor f_z]` that hold the configuration `q` at rest
/// with the joints locked, when the world force `force` acts at the origin of frame `frame`:
/// solves `g(q) − J_pᵀ f = Sᵀ τ + J_cᵀ λ` (bilateral contacts).
pub fn statics_under_force(q: &[f64; NQ], frame: &str, force: [f64; 2]) -> [f64; 3] {
    use aerobot_model::{contact_jacobian, frame_jacobian, generalized_gravity};
    use nalgebra::{DMatrix, DVector, Vector2};
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let mut rhs: DVector<f64> = generalized_gravity(&model, &mut data, q).clone();
    contact_jacobian(&model, &contacts, &mut data);
    let mut jp = DMatrix::zeros(3, NQ);
    frame_jacobian(
        &model,
        &data,
        model.frame_id(frame).unwrap(),
        Vector2::zeros(),
        &mut jp,
    );
    for i in 0..NQ {
        rhs[i] -= jp[(1, i)] * force[0] + jp[(2, i)] * force[1];
    }
    let mut a = DMatrix::zeros(NQ, NQ);
    for (k, &j) in ACTUATED.iter().enumerate() {
        a[(j, k)] = 1.0;
    }
    for r in 0..3 {
        for i in 0..NQ {
            a[(i, NU + r)] = data.jc[(r, i)];
        }
    }
    let x = a.lu().solve(&rhs).unwrap();
    [x[NU], x[NU + 1], x[NU + 2]]
}
