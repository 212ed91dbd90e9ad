//! The momentum observer against the simulator: silent when nothing pushes, the push's force
//! when something does.
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ContactModel, Data, LoadOptions, model_from_str, static_equilibrium};
use aerobot_observer::{MomentumObserver, ObserverError, ObserverSettings};
use aerobot_sim::{ExternalForce, SimConfig, Simulator};

fn setup() -> (aerobot_model::Model, ContactModel, [f64; NQ], [f64; NU]) {
    let xml = include_str!("../../../launch/aerobot.urdf");
    let model = model_from_str(xml, "aerobot.urdf", &LoadOptions::default()).expect("urdf");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let mut data = Data::new(&model);
    let q = aerobot_model::aerobot::sitting_pose(&model, &contacts, &mut data).expect("pose");
    let statics = static_equilibrium(&model, &contacts, &mut data, &q).expect("statics");
    let mut tau = [0.0; NU];
    for (k, t) in tau.iter_mut().enumerate() {
        *t = statics.tau[k];
    }
    (model, contacts, q, tau)
}

/// Runs the sitting robot on its static torques for `ticks` ms, pushing the hip with `push`
/// from tick 100 for 100 ticks; returns the estimated hip force per tick.
fn run(push: [f64; 2], ticks: usize) -> Vec<[f64; 2]> {
    let (model, contacts, q, tau) = setup();
    let mut sim = Simulator::new(model.clone(), contacts.clone(), SimConfig::default(), &q)
        .expect("simulator");
    let hip = model.frame_id("torso").expect("hip frame");
    let mut obs =
        MomentumObserver::new(&model, &contacts, ObserverSettings::default()).expect("observer");
    let mut out = Vec::new();
    for k in 0..ticks {
        let f = ExternalForce {
            frame: hip,
            point: [0.0, 0.0],
            force: push,
        };
        let ext: &[ExternalForce] = if (100..200).contains(&k) { &[f] } else { &[] };
        let s = sim.step(&tau, ext).expect("step");
        let e = obs.update(&s.q, &s.v, &s.tau_applied, &s.contact_force);
        out.push(
            obs.point_force(&s.q, hip, [0.0, 0.0], &e.generalized)
                .expect("hip force"),
        );
    }
    out
}

#[test]
fn silent_without_a_push() {
    let est = run([0.0, 0.0], 300);
    let worst = est[5..]
        .iter()
        .map(|f| f[0].abs().max(f[1].abs()))
        .fold(0.0, f64::max);
    assert!(worst < 2.0, "estimate without a push up to {worst} N");
}

#[test]
fn follows_a_hip_push_within_a_few_ms() {
    for fx in [100.0, -100.0] {
        let est = run([fx, 0.0], 260);
        // Half of it within 5 ms of the onset (tick 100), within 10 % after 10 ms.
        let half = est[100..].iter().position(|f| f[0].abs() >= 0.5 * fx.abs());
        assert!(half.is_some_and(|k| k <= 5), "{fx} N: half at {half:?} ms");
        for f in &est[110..200] {
            assert!(
                (f[0] - fx).abs() <= 0.1 * fx.abs(),
                "{fx} N: estimate {f:?}"
            );
            assert!(
                f[1].abs() <= 0.1 * fx.abs(),
                "{fx} N: vertical estimate {f:?}"
            );
        }
        // And back to zero after the push.
        assert!(est[230][0].abs() < 0.1 * fx.abs(), "after: {:?}", est[230]);
    }
}

#[test]
fn settings_are_checked() {
    let (model, contacts, _, _) = setup();
    for (gain, dt, field) in [
        (f64::NAN, 1e-3, "gain"),
        (0.0, 1e-3, "gain"),
        (250.0, 0.0, "dt"),
        (2000.0, 1e-3, "gain"),
    ] {
        let e = MomentumObserver::new(&model, &contacts, ObserverSettings { gain, dt })
            .expect_err("bad setting");
        assert!(
            matches!(e, ObserverError::Setting { field: f, .. } if f == field),
            "{e}"
        );
    }
}

#[test]
fn non_finite_input_resets() {
    let (model, contacts, q, tau) = setup();
    let mut obs =
        MomentumObserver::new(&model, &contacts, ObserverSettings::default()).expect("observer");
    let mut v = [0.0; NQ];
    assert!(obs.update(&q, &v, &tau, &[0.0; 3]).valid);
    v[0] = f64::NAN;
    let e = obs.update(&q, &v, &tau, &[0.0; 3]);
    assert!(!e.valid && e.generalized.iter().all(|x| *x == 0.0));
}
