//! Invalid inputs are refused with errors that name the argument, and leave the state alone.
#![allow(clippy::unwrap_used)] // tests may unwrap
mod common;
use aerobot_sim::{ExternalForce, SimConfig, SimConfigError, Simulator, StateError, StepError};
use common::*;

#[test]
fn construction_rejects_bad_config_and_state() {
    let (q, _, _) = sitting();
    let (model, contacts) = aerobot();
    let bad = SimConfig {
        substeps: 0,
        ..SimConfig::default()
    };
    let err = Simulator::new(model.clone(), contacts.clone(), bad, &q).unwrap_err();
    assert_eq!(err, SimConfigError::Substeps(0));
    assert!(err.to_string().contains("config.substeps"), "{err}");
    let err = Simulator::new(
        model.clone(),
        contacts.clone(),
        SimConfig::default(),
        &q[..8],
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("q has 8 entries: expected 9"),
        "{err}"
    );
    let mut q_nan = q;
    q_nan[4] = f64::NAN;
    let err = Simulator::new(
        model.clone(),
        contacts.clone(),
        SimConfig::default(),
        &q_nan,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            SimConfigError::InitialState(StateError::NonFinite { index: 4, .. })
        ),
        "{err}"
    );
    let mut wrong = model.clone();
    wrong.joints.swap(4, 5);
    let err = Simulator::new(wrong, contacts, SimConfig::default(), &q).unwrap_err();
    assert!(matches!(err, SimConfigError::Layout(_)), "{err}");
}

#[test]
fn step_rejects_bad_inputs_without_moving() {
    let (q, tau, _) = sitting();
    let mut sim = simulator(SimConfig::default(), &q);
    sim.step(&tau, &[]).unwrap();
    let (q1, v1, n1) = (*sim.q(), *sim.v(), sim.step_count());
    let mut bad_tau = tau;
    bad_tau[2] = f64::INFINITY;
    assert_eq!(
        sim.step(&bad_tau, &[]),
        Err(StepError::NonFiniteTorque {
            index: 2,
            value: f64::INFINITY
        })
    );
    let frames = sim.model().frames.len();
    let unknown = [ExternalForce {
        frame: frames,
        ..ExternalForce::default()
    }];
    let err = sim.step(&tau, &unknown).unwrap_err();
    assert!(err.to_string().contains("external[0].frame"), "{err}");
    let nan = [
        ExternalForce::default(),
        ExternalForce {
            frame: 1,
            point: [0.0, 0.0],
            force: [f64::NAN, 0.0],
        },
    ];
    assert!(matches!(
        sim.step(&tau, &nan),
        Err(StepError::NonFiniteExternal {
            index: 1,
            field: "force[0]",
            ..
        })
    ));
    assert_eq!((*sim.q(), *sim.v(), sim.step_count()), (q1, v1, n1));
    assert!(sim.set_state(&q, &[0.0; 3]).is_err());
    assert_eq!(*sim.q(), q1);
}

#[test]
fn frame_point_and_time() {
    let (q, tau, _) = sitting();
    let mut sim = simulator(SimConfig::default(), &q);
    let wheel = sim.frame_id("drive_wheel").unwrap();
    let p = sim.frame_point(wheel, [0.0, 0.0]).unwrap();
    assert!((p[0] - q[0]).abs() < 1e-15 && (p[1] - q[1]).abs() < 1e-15);
    assert!(sim.frame_point(999, [0.0, 0.0]).is_none());
    for _ in 0..5 {
        sim.step(&tau, &[]).unwrap();
    }
    assert_eq!(sim.step_count(), 5);
    assert!((sim.time() - 0.005).abs() < 1e-15);
    assert_eq!(sim.last_output().step, 5);
}
