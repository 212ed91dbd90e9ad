//! Issue 19 with the real process set (lockstep, through `aerobot-launch --plant
//! launch/plants/realistic.toml`): the push response on noisy, quantised, delayed sensors with
//! the shank IMU, on a plant whose masses are not the model's.
//!
//! * The unpushed stand-up and sit-down (the improved TSID, fast profile): no push detected
//!   (the detector's threshold sits above the observer's noise floor), both motions done.
//! * A standing push of 300 N × 0.1 s toward the castor: detected, both contacts kept, no tip,
//!   the push survived and both motions completed (within 2 cm of their target heights).
//! * The same push toward the wheel: detected within 5 ms of its start. It is not survived on
//!   this plant (the castor lifts 9-10 ms into the push; README, "Results on the realistic
//!   plant"), so the test asserts the detection only.
//!
//! Needs the release binaries next to this test's executable.
use aerobot_analysis::Summary;
mod common;
use common::run_experiment;

/// Runs `launch/scenarios/<name>.toml` on the realistic plant; its summary, the controller's
/// push detections and the time of the first (s).
fn run(name: &str) -> (Summary, u32, Option<f64>) {
    let out = std::env::temp_dir().join(format!("aerobot-realistic-{name}-{}", std::process::id()));
    let (rec, summary) = run_experiment(name, &["--plant", "launch/plants/realistic.toml"], &out);
    let detections = rec.controller_status.last().map_or(0, |s| s.pushes);
    let first = rec
        .controller_status
        .iter()
        .find(|s| s.disturbance == aerobot_msgs::disturbance_phase::PUSHED)
        .map(|s| s.header.sim_time_ns as f64 * 1e-9);
    (summary, detections, first)
}

fn motions_done(name: &str, s: &Summary) {
    assert_eq!(s.motions.len(), 2, "{name}: stand and sit");
    for m in &s.motions {
        let err = m.target_error_m.unwrap_or(f64::INFINITY);
        assert!(
            err.abs() <= 0.02,
            "{name}: motion {} ({}) ended {err} m from its target",
            m.id,
            m.target
        );
    }
}

#[test]
fn no_push_is_detected_on_sensor_noise_and_the_motions_are_done() {
    let (s, detections, _) = run("improved-fast");
    assert!(
        s.success,
        "contacts lost or tipped: {:?} {:?}",
        s.first_contact_loss, s.first_tip
    );
    assert_eq!(detections, 0, "noise taken for a push");
    motions_done("improved-fast", &s);
}

#[test]
fn a_standing_push_toward_the_castor_is_detected_and_survived_on_the_realistic_plant() {
    let name = "improved-fast-push";
    let (s, detections, _) = run(name);
    assert!(
        s.success,
        "{name}: contacts lost or tipped: {:?} {:?}",
        s.first_contact_loss, s.first_tip
    );
    let p = s
        .pushes
        .first()
        .unwrap_or_else(|| panic!("{name}: no push"));
    assert!(p.survived, "{name}: push not survived: {p:?}");
    assert!(detections >= 1, "{name}: the push was not detected");
    motions_done(name, &s);
}

#[test]
fn a_standing_push_toward_the_wheel_is_detected_on_the_realistic_plant() {
    let name = "improved-fast-push-fwd";
    let (s, detections, first) = run(name);
    let p = s
        .pushes
        .first()
        .unwrap_or_else(|| panic!("{name}: no push"));
    assert!(detections >= 1, "{name}: the push was not detected");
    let at = first.unwrap_or(f64::NAN);
    assert!(
        at >= p.start_s && at <= p.start_s + 0.005,
        "{name}: detected at {at} s, the push from {} s",
        p.start_s
    );
}
