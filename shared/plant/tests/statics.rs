//! The plant does what it says on the simulator: the ideal plant steps bit-identically, a
//! heavier torso loads the wheel and the castor as the statics predict, joint friction and
//! rolling resistance take energy out.
#![allow(clippy::unwrap_used)] // tests may unwrap

use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, LoadOptions, Model, model_from_str, static_equilibrium};
use aerobot_plant::Plant;
use aerobot_sim::{NQ, NU, SimConfig, Simulator};
use nalgebra::Vector2;

const URDF: &str = include_str!("../../../launch/aerobot.urdf");
const ACTUATED: [usize; NU] = [3, 4, 5, 6, 7, 8];

fn aerobot() -> (Model, ContactModel) {
    let model = model_from_str(URDF, "aerobot.urdf", &LoadOptions::default()).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    (model, contacts)
}

fn statics(model: &Model, contacts: &ContactModel, q: &[f64]) -> ([f64; NU], [f64; 3]) {
    let mut data = Data::new(model);
    let s = static_equilibrium(model, contacts, &mut data, q).unwrap();
    let mut tau = [0.0; NU];
    tau.copy_from_slice(s.tau.as_slice());
    (tau, [s.lambda[0], s.lambda[1], s.lambda[2]])
}

fn simulator(plant: &Plant, q: &[f64]) -> Simulator {
    let (model, contacts) = aerobot();
    let p = plant.apply(&model, &contacts).unwrap();
    let config = SimConfig {
        dissipation: p.dissipation,
        ..SimConfig::default()
    };
    Simulator::new(p.model, p.contacts, config, q).unwrap()
}

fn sitting() -> [f64; NQ] {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    sitting_pose(&model, &contacts, &mut data).unwrap()
}

/// Static torques plus a PD around a moving reference: the robot rocks on both contacts.
fn rocking_torque(
    tau_ff: &[f64; NU],
    q_ref: &[f64; NQ],
    t: f64,
    q: &[f64; NQ],
    v: &[f64; NQ],
) -> [f64; NU] {
    let mut tau = [0.0; NU];
    for (k, &j) in ACTUATED.iter().enumerate() {
        let target = q_ref[j] + 0.05 * (3.0 * t + k as f64).sin();
        tau[k] = tau_ff[k] + 200.0 * (target - q[j]) - 20.0 * v[j];
    }
    tau
}

#[test]
fn the_ideal_plant_steps_bit_identically() {
    let q0 = sitting();
    let (model, contacts) = aerobot();
    let (tau_ff, _) = statics(&model, &contacts, &q0);
    let mut plain = Simulator::new(model, contacts, SimConfig::default(), &q0).unwrap();
    let ideal = Plant::parse("name = \"ideal\"\n[links.torso]\nmass_scale = 1.0\n", "t").unwrap();
    let mut planted = simulator(&ideal, &q0);
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let tau = rocking_torque(&tau_ff, &q0, t, plain.q(), plain.v());
        let a = plain.step(&tau, &[]).unwrap();
        let b = planted.step(&tau, &[]).unwrap();
        assert_eq!(a, b, "step {k}");
        // The physics reads the truth (COM, centre of pressure) after every step: that must
        // not change the next step's numbers either.
        let (com, cop) = planted.com_and_cop();
        assert!(com[1] > 0.0 && cop.is_finite());
    }
}

#[test]
fn a_heavier_torso_loads_wheel_and_castor_as_the_statics_predict() {
    let q = sitting();
    let (model, contacts) = aerobot();
    let (_, nominal) = statics(&model, &contacts, &q);
    let plant = Plant::parse("[links.torso]\nmass_scale = 1.2\n", "t").unwrap();
    let p = plant.apply(&model, &contacts).unwrap();
    let dm = p.model.total_mass() - model.total_mass();
    let torso = model.frame_id("torso").unwrap();
    assert!((dm - 0.2 * model.frames[torso].inertia.mass).abs() < 1e-12);

    // Lever rule about the wheel's ground contact (no horizontal force at rest): the castor
    // takes dm g (x_torso_com − x_wheel) / (x_castor − x_wheel), the wheel the rest.
    let mut data = Data::new(&model);
    aerobot_model::forward_kinematics(&model, &mut data, &q);
    let x_torso = data.o_m_f[torso].act(model.frames[torso].inertia.com).x;
    let x_wheel = data.o_m_f[contacts.wheel_frame].act(Vector2::zeros()).x;
    let x_castor = data.o_m_f[contacts.castor_frame].act(Vector2::zeros()).x;
    let g = model.gravity;
    let d_castor = dm * g * (x_torso - x_wheel) / (x_castor - x_wheel);
    let d_wheel = dm * g - d_castor;

    // The physics of the plant, held by the plant's static torques, shows those loads.
    let (tau, _) = statics(&p.model, &p.contacts, &q);
    let mut sim = simulator(&plant, &q);
    let mut out = sim.step(&tau, &[]).unwrap();
    for _ in 0..99 {
        out = sim.step(&tau, &[]).unwrap();
    }
    let measured_wheel = out.contact_force[0] - nominal[0];
    let measured_castor = out.contact_force[2] - nominal[2];
    assert!(
        measured_wheel > 0.0 && measured_castor > 0.0,
        "{measured_wheel} {measured_castor}"
    );
    assert!(
        (measured_wheel - d_wheel).abs() < 1e-6,
        "wheel +{measured_wheel} N, predicted +{d_wheel} N"
    );
    assert!(
        (measured_castor - d_castor).abs() < 1e-6,
        "castor +{measured_castor} N, predicted +{d_castor} N"
    );
    assert!(out.a.iter().all(|a| a.abs() < 1e-6), "{:?}", out.a);
}

#[test]
fn rolling_resistance_is_a_ground_force_against_the_rolling() {
    // Rolling forward at 0.2 m/s under the static torques (no controller), over 30 ms: the
    // ground's horizontal force on the wheel is about −c_rr N (N the wheel load) with the
    // resistance and about 0 without; the resisted robot slows down.
    let q = sitting();
    let (model, contacts) = aerobot();
    let (tau, lambda) = statics(&model, &contacts, &q);
    let roll = |plant: &Plant| {
        let mut sim = simulator(plant, &q);
        let mut v0 = [0.0; NQ];
        v0[0] = 0.2;
        v0[3] = 0.2 / contacts.wheel_radius; // rolling: x' = r (pitch' + wheel')
        sim.set_state(&q, &v0).unwrap();
        let mut force = 0.0;
        for _ in 0..30 {
            force += sim.step(&tau, &[]).unwrap().contact_force[1] / 30.0;
        }
        (force, sim.v()[0])
    };
    let c_rr = 0.05;
    let (ideal_force, ideal_speed) = roll(&Plant::default());
    let plant = Plant::parse(&format!("wheel_rolling_resistance = {c_rr}"), "t").unwrap();
    let (force, speed) = roll(&plant);
    let predicted = -c_rr * lambda[0];
    assert!(
        ideal_force.abs() < 1e-6,
        "ideal: mean ground force {ideal_force} N"
    );
    assert!((ideal_speed - 0.2).abs() < 1e-9, "ideal: {ideal_speed} m/s");
    // Within 25 %: part of the moment decelerates the wheel's own inertia instead of the
    // robot, and the braking shifts load between wheel and castor (measured: −12.6 N against
    // −15.0 N).
    assert!(
        force < 0.0 && (force - predicted).abs() < 0.25 * predicted.abs(),
        "mean ground force {force} N, predicted {predicted} N"
    );
    assert!(speed < 0.2 - 0.005, "{speed} m/s");
}

#[test]
fn joint_friction_takes_energy_out_of_a_floating_robot() {
    // No gravity, no ground: the free robot with a spinning arm keeps its kinetic energy; with
    // friction in the shoulder the arm's relative motion dies out.
    let q = sitting();
    let config = SimConfig {
        gravity: false,
        contacts: false,
        ..SimConfig::default()
    };
    let energy_after = |plant: &Plant| {
        let (model, contacts) = aerobot();
        let p = plant.apply(&model, &contacts).unwrap();
        let config = SimConfig {
            dissipation: p.dissipation,
            ..config
        };
        let mut sim = Simulator::new(p.model, p.contacts, config, &q).unwrap();
        let mut v0 = [0.0; NQ];
        v0[7] = 2.0; // left shoulder
        sim.set_state(&q, &v0).unwrap();
        let e0 = sim.energy().kinetic;
        for _ in 0..500 {
            sim.step(&[0.0; NU], &[]).unwrap();
        }
        (e0, sim.energy().kinetic)
    };
    let (e0, ideal) = energy_after(&Plant::default());
    assert!((ideal - e0).abs() < 1e-6 * e0, "ideal: {e0} J -> {ideal} J");
    let text = "[joints.left_shoulder_joint]\nviscous = 1.0\ncoulomb = 1.0\n";
    let (_, damped) = energy_after(&Plant::parse(text, "t").unwrap());
    assert!(damped < 0.1 * e0, "with friction: {e0} J -> {damped} J");
}
