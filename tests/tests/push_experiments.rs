//! Issue 13 with the real process set (lockstep, through `aerobot-launch`): the push scenarios
//! of `launch/scenarios/`, judged by the analysis from the recording.
//!
//! * Standing pushes of 300 N for 0.1 s toward the wheel and toward the castor, for the TO
//!   follower, the paper's TSID and the improved TSID, and pushes mid stand-up and mid
//!   sit-down in both directions: both contacts kept and no tip (`success`), the push
//!   survived, the base at rest again within 1.5 s (`drift_settled`), the posture back within
//!   0.1 rad of the controller's reference within 1.5 s (`posture_recovered`; for the paper's
//!   TSID mid-motion, whose posture reference is not tracked, the interrupted motion's end
//!   height instead), the scheduled motion completed (the hip within 1 cm of the same
//!   controller's unpushed run standing, before the sit-down, and at the end).
//! * The observer: within 10 % of the true peak force, half of it within 5 ms.
//! * The paper's TSID without the push response tips on both standing pushes.
//!
//! Needs the release binaries next to this test's executable.
use aerobot_analysis::Summary;
mod common;
use common::run_experiment;

/// Runs `launch/scenarios/<name>.toml`; returns its summary and the hip heights at 3.95 s
/// (standing, before the sit-down) and at the end.
fn run(name: &str) -> (Summary, f64, f64) {
    // One folder per call: the tests run in parallel and may run the same scenario.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out =
        std::env::temp_dir().join(format!("aerobot-push-{name}-{}-{call}", std::process::id()));
    let (rec, summary) = run_experiment(name, &[], &out);
    let (model, _, _) = aerobot_tests::aerobot();
    let mut data = aerobot_model::Data::new(&model);
    let hip_frame = model.frame_id("torso").expect("hip frame");
    let mut hip_at = |t: f64| {
        let s = rec
            .sensor
            .iter()
            .find(|s| s.header.sim_time_ns as f64 * 1e-9 >= t - 1e-9)
            .unwrap_or_else(|| rec.sensor.last().expect("samples"));
        aerobot_model::forward_kinematics(&model, &mut data, &s.q);
        data.o_m_f[hip_frame].translation.y
    };
    (summary, hip_at(3.95), hip_at(6.49))
}

/// The same controller's unpushed experiment: where the motions end without a push (the
/// paper's TSID sits down in its own posture, a little higher than the sitting pose).
fn unpushed(name: &str) -> &'static str {
    if name.starts_with("to") {
        "to"
    } else if name.starts_with("tsid") {
        "tsid-slow"
    } else {
        "improved-fast"
    }
}

fn check_survived(name: &str, posture_tracked: bool) {
    let (_, standing_ref, sitting_ref) = run(unpushed(name));
    let (s, standing, sitting) = run(name);
    let p = s
        .pushes
        .first()
        .unwrap_or_else(|| panic!("{name}: no push"));
    let o = p
        .observer
        .unwrap_or_else(|| panic!("{name}: no observer estimate"));
    eprintln!(
        "{name}: success {}, posture {:?} rad, at rest {:?} s after, rolled {:+.3} m, observer \
         peak {:.1} N ({:.2} %), delay {:?} s, standing {standing:.3} m, end {sitting:.3} m",
        s.success,
        p.posture_error_after_rad,
        p.drift_settle_s,
        p.rolled_m,
        o.peak_estimate_n,
        100.0 * o.peak_error,
        o.delay_s
    );
    assert!(s.success, "{name}: a contact was lost or the robot tipped");
    assert!(p.survived, "{name}: the push was not survived");
    assert!(p.drift_settled, "{name}: not at rest within 1.5 s");
    if posture_tracked {
        assert!(
            p.posture_recovered == Some(true),
            "{name}: posture not back within 0.1 rad"
        );
    } else {
        assert_eq!(
            p.posture_recovered, None,
            "{name}: the paper's TSID has no posture reference"
        );
    }
    assert!(
        (standing - standing_ref).abs() < 0.01,
        "{name}: standing at {standing} m, unpushed {standing_ref} m"
    );
    assert!(
        (sitting - sitting_ref).abs() < 0.01,
        "{name}: sitting at {sitting} m, unpushed {sitting_ref} m"
    );
    assert!(
        o.peak_error <= 0.1,
        "{name}: observer peak {}",
        o.peak_estimate_n
    );
    assert!(
        o.delay_s.is_some_and(|d| d <= 0.005),
        "{name}: observer delay {:?}",
        o.delay_s
    );
    assert!(
        p.response.detected,
        "{name}: the controller did not report the push"
    );
}

#[test]
fn standing_pushes_toward_the_wheel_are_survived() {
    for name in [
        "to-push-fwd",
        "tsid-slow-push-fwd",
        "improved-fast-push-fwd",
    ] {
        check_survived(name, true);
    }
}

#[test]
fn standing_pushes_toward_the_castor_are_survived() {
    for name in ["to-push", "tsid-slow-push", "improved-fast-push"] {
        check_survived(name, true);
    }
}

#[test]
fn mid_motion_pushes_are_survived_and_the_motion_completes() {
    for (name, tracked) in [
        ("impr-standup-push-fwd", true),
        ("tsid-standup-push-back", false),
        ("to-sitdown-push-fwd", true),
        ("to-sitdown-push-back", true),
    ] {
        check_survived(name, tracked);
    }
}

#[test]
fn the_papers_tsid_without_the_push_response_tips() {
    for name in ["tsid-slow-push-paper", "tsid-slow-push-fwd-paper"] {
        let (s, _, _) = run(name);
        assert!(!s.success, "{name}: survived without the push response");
        assert!(
            !s.pushes.iter().any(|p| p.response.detected),
            "{name}: a push response ran with balance = false"
        );
    }
}
