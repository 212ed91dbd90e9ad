//! Issue 19 with the real process set (lockstep, through `aerobot-launch --plant
//! launch/plants/realistic.toml`): the push response on noisy, quantised, delayed sensors with
//! the shank IMU, on a plant whose masses are not the model's.
//!
//! * The unpushed stand-up and sit-down (the improved TSID, fast profile): no push detected
//!   (the detector's threshold sits above the observer's noise floor), both motions done.
//! * A standing push of 300 N × 0.1 s toward the castor: detected, both contacts kept, no tip,
//!   the push survived and both motions completed (within 2 cm of their target heights).
//! * The same push toward the wheel: detected within 5 ms of its start, and, with the push
//!   response's margins (60 N on each contact in the model while the push acts; without them
//!   the castor lifted 9-10 ms into the push), survived by the three controllers standing:
//!   both contacts kept (the castor ≥ 5 N), no tip, both motions done.
//! * The 1 s push toward the castor (`to-push-sustained`): both contacts kept with the braking
//!   wheel's friction cone at 0.7 of the model's μ (at the model's μ the wheel slipped on the
//!   plant's 0.6 and lifted 0.4 s into the push).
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
    motions_done_within(name, s, 0.02);
}

/// Both motions done, the stand within 2 cm of its target, the sit within `sit_m`.
fn motions_done_within(name: &str, s: &Summary, sit_m: f64) {
    assert_eq!(s.motions.len(), 2, "{name}: stand and sit");
    for (k, m) in s.motions.iter().enumerate() {
        let err = m.target_error_m.unwrap_or(f64::INFINITY);
        let tol = if k == 0 { 0.02 } else { sit_m };
        assert!(
            err.abs() <= tol,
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

/// `name` (a standing push) keeps both contacts with at least `castor_n` on the castor, does
/// not tip, survives the push and completes both motions (the sit within `sit_m` of its
/// target).
fn survived(name: &str, castor_n: f64, sit_m: f64) {
    let (s, detections, _) = run(name);
    assert!(
        s.success,
        "{name}: contacts lost or tipped: {:?} {:?}",
        s.first_contact_loss, s.first_tip
    );
    assert!(detections >= 1, "{name}: the push was not detected");
    let p = s
        .pushes
        .first()
        .unwrap_or_else(|| panic!("{name}: no push"));
    assert!(p.survived, "{name}: push not survived: {p:?}");
    let castor = s.min_castor_normal_force_n.value;
    assert!(
        castor >= castor_n,
        "{name}: castor down to {castor} N at {} s (wanted >= {castor_n} N)",
        s.min_castor_normal_force_n.t_s
    );
    motions_done_within(name, &s, sit_m);
}

#[test]
fn the_to_follower_survives_a_standing_push_toward_the_wheel_on_the_realistic_plant() {
    survived("to-push-fwd", 5.0, 0.02);
}

#[test]
fn the_papers_tsid_survives_a_standing_push_toward_the_wheel_on_the_realistic_plant() {
    // The paper's TSID sits 6.4 cm above the sitting pose on this plant unpushed too (its own
    // posture, README): the sit is checked against 8 cm.
    survived("tsid-slow-push-fwd", 5.0, 0.08);
}

#[test]
fn the_improved_tsid_survives_a_standing_push_toward_the_wheel_on_the_realistic_plant() {
    survived("improved-fast-push-fwd", 5.0, 0.02);
}

#[test]
fn a_sustained_push_toward_the_castor_keeps_both_contacts_on_the_realistic_plant() {
    let name = "to-push-sustained";
    let (s, _, _) = run(name);
    assert!(
        s.success,
        "{name}: contacts lost or tipped: {:?} {:?}",
        s.first_contact_loss, s.first_tip
    );
    let wheel = s.min_wheel_normal_force_n.value;
    assert!(wheel >= 20.0, "{name}: the wheel down to {wheel} N");
}
