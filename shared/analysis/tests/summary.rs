//! `summarize` on synthetic runs whose metrics are known by construction.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_analysis::*;
use aerobot_model::aerobot::{BASE_PITCH, TORSO};
use aerobot_msgs::{ControlMode, MotionTarget, contact_flags, estimate_flags};
use common::{MS, Run, aerobot};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn summary(run: &Run) -> Summary {
    summarize(&aerobot(), &run.view(), &AnalysisSettings::default()).unwrap()
}

#[test]
fn a_still_run_has_the_constructed_metrics() {
    let model = aerobot();
    let run = Run::still(&model, 3000);
    let s = summary(&run);
    assert!(s.success && !s.tipped && s.first_contact_loss.is_none());
    assert_eq!(s.sensor_ticks, 3000);
    assert!(close(s.duration_s, 2.999, 1e-12));
    assert_eq!(s.contact_lost_ticks, 0);
    // ZMP on the COM, support [-0.40, 0.02] around -0.10: margin 0.12 to the wheel end.
    assert!(close(s.max_abs_zmp_com_x_m.value, 0.0, 1e-15));
    assert!(close(s.min_support_margin_m.value, 0.12, 1e-12));
    assert_eq!(s.zmp_outside_ticks, 0);
    // Ticks before the 5 ms settle time are not judged.
    assert_eq!(s.estimate_ticks, 2995);
    assert_eq!(s.min_wheel_normal_force_n.value, 300.0);
    assert_eq!(s.min_castor_normal_force_n.value, 160.0);
    assert!(
        s.max_torso_tilt_rad.value < 1e-12,
        "{}",
        s.max_torso_tilt_rad.value
    );
    assert!(close(s.max_abs_base_pitch_rad.value, 0.52, 1e-12));
    // Thigh 100 N m of 250: 0.4 beats stabiliser 20/150, torso 10/150, ...
    assert!(close(s.peak_torque_ratio.value, 0.4, 1e-12));
    assert_eq!(s.peak_torque_joint, "thigh_joint");
    // Solve times cycle 1..=100 µs: nearest-rank p50 = 50, p99 = 99, max 100.
    assert_eq!(s.solve_time_p50_us, Some(50.0));
    assert_eq!(s.solve_time_p99_us, Some(99.0));
    assert_eq!(s.solve_time_max_us, Some(100.0));
    assert_eq!(s.controller_ticks, 3000);
    assert_eq!(s.fallback_ticks, 0);
    // No motion: no height change, no squat start, no tracking error.
    assert!(s.motions.is_empty() && s.squat_start_s.is_none());
    assert!(s.height_change_m.is_none() && s.time_to_height_s.is_none());
    assert!(s.rms_com_error_m.is_none() && s.rms_joint_error_rad.is_none());
    assert!(s.pushes.is_empty());
    assert!(close(s.hip_height_start_m, s.hip_height_final_m, 1e-15));
    assert!(s.hip_height_start_m > 0.3 && s.hip_height_start_m < 1.0);
}

#[test]
fn a_castor_lost_at_tick_k_fails_the_run_at_k() {
    let model = aerobot();
    let mut run = Run::still(&model, 2000);
    run.sensor[1234].contact_flags = contact_flags::WHEEL_IN_CONTACT;
    run.sensor[1235].contact_flags = contact_flags::WHEEL_IN_CONTACT;
    // Before the settle time: not judged.
    run.sensor[2].contact_flags = 0;
    let s = summary(&run);
    assert!(!s.success);
    assert_eq!(s.contact_lost_ticks, 2);
    let loss = s.first_contact_loss.unwrap();
    assert_eq!(loss.contact, Contact::Castor);
    assert_eq!(loss.reason, ContactLossReason::FlagCleared);
    assert!(close(loss.t_s, 1.234, 1e-12));
    assert!(!s.tipped, "a lost contact is not a tip");
}

#[test]
fn a_wheel_force_at_zero_counts_as_lost_and_is_the_minimum() {
    let model = aerobot();
    let mut run = Run::still(&model, 2000);
    run.sensor[800].contact_force[0] = 0.0;
    run.sensor[900].contact_force[0] = 12.5;
    let s = summary(&run);
    let loss = s.first_contact_loss.unwrap();
    assert_eq!(
        (loss.contact, loss.reason),
        (Contact::Wheel, ContactLossReason::NonPositiveForce)
    );
    assert!(close(loss.t_s, 0.8, 1e-12));
    assert_eq!(s.contact_lost_ticks, 1);
    assert_eq!(s.min_wheel_normal_force_n.value, 0.0);
    assert!(close(s.min_wheel_normal_force_n.t_s, 0.8, 1e-12));
    assert!(!s.success);
}

#[test]
fn a_zmp_leaving_the_segment_gives_a_negative_margin() {
    let model = aerobot();
    let mut run = Run::still(&model, 2000);
    // 1 cm in front of the wheel end for three ticks, 5 mm behind the castor end once.
    for k in 1500..1503 {
        run.estimate[k].zmp_x = 0.03;
    }
    run.estimate[1700].zmp_x = -0.405;
    let s = summary(&run);
    assert!(close(s.min_support_margin_m.value, -0.01, 1e-12));
    assert!(close(s.min_support_margin_m.t_s, 1.5, 1e-12));
    assert_eq!(s.zmp_outside_ticks, 4);
    // |ZMP − COM x| largest at the castor excursion: 0.305.
    assert!(close(s.max_abs_zmp_com_x_m.value, 0.305, 1e-12));
    assert!(close(s.max_abs_zmp_com_x_m.t_s, 1.7, 1e-12));
    assert!(
        s.success,
        "the ZMP leaving the segment alone is no contact loss"
    );
}

#[test]
fn an_undefined_zmp_counts_as_outside_and_is_not_a_number_error() {
    let model = aerobot();
    let mut run = Run::still(&model, 1000);
    // The estimator's "no vertical ground reaction" (free fall).
    run.estimate[400].zmp_x = f64::NAN;
    run.estimate[401].zmp_x = f64::NAN;
    let s = summary(&run);
    assert_eq!((s.zmp_undefined_ticks, s.zmp_outside_ticks), (2, 2));
    assert!(close(s.min_support_margin_m.value, 0.12, 1e-12));
    assert!(close(s.max_abs_zmp_com_x_m.value, 0.0, 1e-15));
    // An infinite ZMP is still an error.
    run.estimate[402].zmp_x = f64::NEG_INFINITY;
    let err = summarize(&model, &run.view(), &AnalysisSettings::default()).unwrap_err();
    assert!(
        err.to_string().starts_with("estimate[402].zmp_x = -inf"),
        "{err}"
    );
}

#[test]
fn invalid_estimates_are_ignored() {
    let model = aerobot();
    let mut run = Run::still(&model, 1000);
    run.estimate[500].flags = 0;
    run.estimate[500].zmp_x = f64::NAN;
    let s = summary(&run);
    assert_eq!(s.estimate_ticks, 994);
    for e in &mut run.estimate {
        e.flags &= !estimate_flags::VALID;
    }
    let err = summarize(&model, &run.view(), &AnalysisSettings::default()).unwrap_err();
    assert!(err.to_string().contains("valid state estimates"), "{err}");
}

#[test]
fn a_stand_up_gives_height_change_target_and_time_to_height() {
    let model = aerobot();
    let mut run = Run::still(&model, 3000);
    // Rises 0.10 m over ticks 1001..=2000, tracked by `to` with a 0.02 rad joint error.
    run.stand_up(1000, 1000, 0.10, 0.02);
    let s = summary(&run);
    assert!(s.success);
    let m = &s.motions[0];
    assert_eq!(s.motions.len(), 1);
    assert_eq!((m.target.as_str(), m.method.as_str()), ("stand", "to"));
    assert_eq!(m.id, 7);
    assert!(close(m.commanded_at_s, 1.0, 1e-12));
    assert_eq!(m.requested_at_s, Some(1.0));
    assert!(close(m.started_at_s.unwrap(), 1.001, 1e-12));
    assert!(close(s.squat_start_s.unwrap(), 1.001, 1e-12));
    assert_eq!(m.plan_duration_s, Some(1.0));
    assert!(m.window_end_s.is_none());
    // The hip moves with the base: +0.10 m to exactly the plan's final pose, measured from
    // the first tracking tick (one 0.1 mm step into the rise).
    assert!(close(
        s.height_change_m.unwrap(),
        0.10 - 0.10 / 1000.0,
        1e-12
    ));
    assert!(close(m.target_error_m.unwrap(), 0.0, 1e-12));
    assert!(close(
        s.hip_height_target_m.unwrap() - s.hip_height_start_m,
        0.10,
        1e-12
    ));
    // Within 1 cm of the final height once 90 % of the rise is done: tick 1900 (±1 tick for
    // rounding at the boundary), measured from the start at 1.001 s.
    let t = s.time_to_height_s.unwrap();
    assert!(close(t, 1.900 - 1.001, 1.5e-3), "time to height {t}");
    // RMS joint error over the track-to ticks: the constant 0.02 rad.
    assert!(close(s.rms_joint_error_rad.unwrap(), 0.02, 1e-12));
    assert!(s.rms_com_error_m.is_none());
}

#[test]
fn two_motions_split_the_run_into_windows() {
    let model = aerobot();
    let mut run = Run::still(&model, 4000);
    run.stand_up(500, 500, 0.10, 0.0);
    // A sit-down commanded at 2.5 s without a plan: its window starts there, and the stand's
    // window ends there.
    let mut sit = run.motion[0];
    sit.id = 8;
    sit.target = MotionTarget::Sit.into();
    sit.at_sim_ns = 2500 * MS;
    run.motion.push(sit);
    for k in 2500..run.sensor.len() {
        run.sensor[k].q = run.sensor[0].q;
    }
    let s = summary(&run);
    assert_eq!(s.motions.len(), 2);
    let (stand, sit) = (&s.motions[0], &s.motions[1]);
    assert_eq!(stand.window_end_s, Some(2.5));
    // Measured from the first tracking tick (0.501 s), one 0.2 mm step into the rise.
    assert!(close(
        stand.height_change_m.unwrap(),
        0.10 - 0.10 / 500.0,
        1e-12
    ));
    assert!(
        close(sit.height_change_m.unwrap(), 0.0, 1e-12),
        "sit window starts after the drop"
    );
    assert!(sit.hip_height_target_m.is_none() && sit.requested_at_s.is_none());
    // The summary's headline is the first motion.
    assert_eq!(s.height_change_m, stand.height_change_m);
    assert!(close(s.hip_height_final_m, s.hip_height_start_m, 1e-12));
}

#[test]
fn a_push_ends_the_motion_window() {
    let model = aerobot();
    let mut run = Run::still(&model, 4000);
    run.stand_up(500, 500, 0.10, 0.0);
    // Pushed at 2.0 s, the base sinks 5 cm and stays: the stand-up's numbers end at the push.
    run.push(2000, 2100, 300.0, 1);
    for s in &mut run.sensor[2000..] {
        s.q[aerobot_model::aerobot::BASE_Z] -= 0.05;
    }
    let s = summary(&run);
    let m = &s.motions[0];
    assert_eq!(m.window_end_s, Some(2.0));
    assert!(close(
        m.height_change_m.unwrap(),
        0.10 - 0.10 / 500.0,
        1e-12
    ));
    let t = m.time_to_height_s.unwrap();
    assert!(close(t, 0.950 - 0.501, 1.5e-3), "{t}");
    assert!(close(
        s.hip_height_final_m - s.hip_height_start_m,
        0.05,
        1e-12
    ));
    assert_eq!(s.pushes.len(), 1);
}

#[test]
fn base_pitch_or_torso_past_their_bounds_is_a_tip() {
    let model = aerobot();
    let mut run = Run::still(&model, 2000);
    run.sensor[1500].q[BASE_PITCH] = 1.3;
    run.sensor[1600].q[TORSO] += 0.9;
    let s = summary(&run);
    assert!(s.tipped && !s.success);
    let tip = s.first_tip.unwrap();
    assert!(close(tip.t_s, 1.5, 1e-12));
    assert_eq!(tip.base_pitch_rad, 1.3);
    // Torso tilt from FK: base pitch + thigh + torso, so exactly the 0.9 rad added.
    assert!(close(s.max_torso_tilt_rad.value, 0.9, 1e-9));
    assert!(close(s.max_torso_tilt_rad.t_s, 1.6, 1e-12));
    assert!(close(s.max_abs_base_pitch_rad.value, 1.3, 1e-12));

    // Inside both bounds: no tip, but the tilt is still measured.
    let mut run = Run::still(&model, 2000);
    run.sensor[1600].q[TORSO] -= 0.3;
    let s = summary(&run);
    assert!(!s.tipped && s.success);
    assert!(close(s.max_torso_tilt_rad.value, 0.3, 1e-9));
}

#[test]
fn a_push_is_found_with_its_impulse_and_survival() {
    let model = aerobot();
    let mut run = Run::still(&model, 4000);
    run.push(2000, 2200, 300.0, 3);
    let s = summary(&run);
    assert_eq!(s.pushes.len(), 1);
    let p = &s.pushes[0];
    assert_eq!(p.id, 3);
    assert!(close(p.start_s, 2.0, 1e-12) && close(p.end_s, 2.2, 1e-12));
    assert_eq!(p.peak_force_n, [300.0, 0.0]);
    assert!(close(p.impulse_ns[0], 60.0, 1e-9), "{:?}", p.impulse_ns);
    assert!(p.survived);
    assert_eq!(p.posture_return_error_rad, 0.0);
    assert!(close(p.recovery_end_s, 3.999, 1e-12));

    // The castor lifts after the push: not survived; the posture did not come back.
    run.sensor[3000].contact_flags = contact_flags::WHEEL_IN_CONTACT;
    for k in 3500..4000 {
        run.sensor[k].q[TORSO] += 0.05;
    }
    let s = summary(&run);
    let p = &s.pushes[0];
    assert!(!p.survived && !s.success);
    assert!(close(p.posture_return_error_rad, 0.05, 1e-12));

    // While the push acts, the ZMP is not judged (the estimate ignores the external force).
    let mut run = Run::still(&model, 4000);
    run.push(2000, 2200, 300.0, 3);
    for e in &mut run.estimate[2000..2200] {
        e.zmp_x = -0.9;
    }
    // 10 ms after it: still settling, not judged; at 2.21 s judged again.
    run.estimate[2205].zmp_x = 0.5;
    run.estimate[2210].zmp_x = -0.05;
    let s = summary(&run);
    assert_eq!(s.zmp_push_ticks_excluded, 210);
    assert_eq!(s.zmp_outside_ticks, 0);
    assert!(close(s.max_abs_zmp_com_x_m.value, 0.05, 1e-12));
    assert!(close(s.max_abs_zmp_com_x_m.t_s, 2.21, 1e-12));

    // Two pushes back to back with different ids are two pushes.
    let mut run = Run::still(&model, 4000);
    run.push(1000, 1100, 100.0, 1);
    run.push(1100, 1150, -200.0, 2);
    let s = summary(&run);
    assert_eq!(s.pushes.len(), 2);
    assert!(close(s.pushes[0].end_s, 1.1, 1e-12));
    assert_eq!(s.pushes[1].peak_force_n, [-200.0, 0.0]);
    assert!(close(s.pushes[1].impulse_ns[0], -10.0, 1e-9));
    assert!(close(s.pushes[0].recovery_end_s, 1.1, 1e-12));
}

#[test]
fn com_tracking_error_comes_from_the_tsid_ticks() {
    let model = aerobot();
    let mut run = Run::still(&model, 1000);
    for c in &mut run.status[200..400] {
        c.mode = ControlMode::TrackCom.into();
        c.com_error = [0.003, -0.004];
    }
    // A hold tick's numbers are not tracking errors.
    run.status[500].com_error[0] = 1.0;
    run.status[600].mode = ControlMode::Fallback.into();
    let s = summary(&run);
    assert!(close(s.rms_com_error_m.unwrap(), 0.005, 1e-12));
    assert!(s.rms_joint_error_rad.is_none());
    assert_eq!(s.fallback_ticks, 1);
}

#[test]
fn bad_input_is_rejected_with_the_sample_and_field_named() {
    let model = aerobot();
    let settings = AnalysisSettings::default();
    let empty = Run::still(&model, 0);
    let err = summarize(&model, &empty.view(), &settings).unwrap_err();
    assert_eq!(
        err,
        AnalysisError::Empty {
            what: "sensor samples"
        }
    );

    let short = Run::still(&model, 3);
    let err = summarize(&model, &short.view(), &settings).unwrap_err();
    assert!(err.to_string().contains("after the settle time"), "{err}");

    let mut run = Run::still(&model, 100);
    run.sensor[10].q[3] = f64::NAN;
    let err = summarize(&model, &run.view(), &settings).unwrap_err();
    assert_eq!(
        err.to_string(),
        "sensor[10].q[3] = NaN: expected a finite number"
    );

    let mut run = Run::still(&model, 100);
    run.estimate[50].support[1] = f64::INFINITY;
    let err = summarize(&model, &run.view(), &settings).unwrap_err();
    assert!(
        err.to_string().starts_with("estimate[50].support[1] = inf"),
        "{err}"
    );

    let mut run = Run::still(&model, 100);
    run.sensor[40].header.sim_time_ns = 0;
    let err = summarize(&model, &run.view(), &settings).unwrap_err();
    assert!(
        matches!(
            err,
            AnalysisError::TimeGoesBack {
                topic: "sensor",
                index: 40,
                ..
            }
        ),
        "{err}"
    );

    let mut run = Run::still(&model, 100);
    run.stand_up(10, 10, 0.1, 0.0);
    run.motion[0].target = 9;
    let err = summarize(&model, &run.view(), &settings).unwrap_err();
    assert!(err.to_string().starts_with("motion[0].target"), "{err}");

    let mut run = Run::still(&model, 100);
    run.status[3].mode = 42;
    let err = summarize(&model, &run.view(), &settings).unwrap_err();
    assert!(
        err.to_string().starts_with("controller_status[3].mode"),
        "{err}"
    );

    let run = Run::still(&model, 100);
    let bad = AnalysisSettings {
        max_torso_tilt_rad: 0.0,
        ..Default::default()
    };
    let err = summarize(&model, &run.view(), &bad).unwrap_err();
    assert!(err.to_string().contains("max_torso_tilt_rad"), "{err}");

    // A model without Aerobot's layout.
    let mut other = model.clone();
    other.joints[4].name = "elbow".into();
    let err = summarize(&other, &run.view(), &settings).unwrap_err();
    assert!(matches!(err, AnalysisError::Layout(_)), "{err}");
}

#[test]
fn the_summary_round_trips_through_json() {
    let model = aerobot();
    let mut run = Run::still(&model, 2000);
    run.stand_up(500, 500, 0.05, 0.01);
    run.push(1200, 1300, 300.0, 1);
    let e = Experiment {
        name: "synthetic".into(),
        summary: summary(&run),
    };
    let text = serde_json::to_string_pretty(&e).unwrap();
    let back: Experiment = serde_json::from_str(&text).unwrap();
    assert_eq!(back, e);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["name"], "synthetic");
    assert_eq!(v["success"], true);
    assert!(v["max_abs_zmp_com_x_m"]["value"].is_number());
    assert_eq!(v["motions"][0]["method"], "to");
}
