//! Issue 19 with the real process set (lockstep, through `aerobot-launch --plant
//! launch/plants/realistic.toml`): the push response on noisy, quantised, delayed sensors with
//! the shank IMU, on a plant whose masses are not the model's.
//!
//! * The unpushed stand-up and sit-down (the improved TSID, fast profile): no push detected
//!   (the detector's threshold sits above the observer's noise floor), both motions done.
//! * A standing push of 300 N × 0.1 s toward the castor: detected, both contacts kept, no tip,
//!   the push survived and both motions completed (within 2 cm of their target heights).
//! * The same push toward the wheel: detected within 5 ms of its start, and, with the push
//!   response's margins (`--push-limits margin`: 60 N on each contact in the model over the
//!   push's first 50 ms; with the default model limits the castor lifts 9-10 ms into the push),
//!   survived by the three controllers standing: both contacts kept (the castor ≥ 5 N), no
//!   tip, both motions done.
//! * The physics' safe stop after an estimator kill while standing keeps both contacts, and
//!   so does the restarted estimator and controller after it (ignored until 2026-12-17: the
//!   stop oscillated on this plant, and the castor lifted 8 ms after the hand-back).
//! * The 1 s push toward the castor (`to-push-sustained`, `--push-limits margin`): both
//!   contacts kept with the braking wheel's friction cone at 0.7 of the model's μ (at the model's μ the wheel slipped on the
//!   plant's 0.6 and lifted 0.4 s into the push).
//!
//! * The TO follower's sit-down plan from rest (`--plan-start rest`, the default) on a plant of
//!   the Monte-Carlo where the plan from the measured state is infeasible; and its sit-down
//!   pushed toward the wheel, survived with the margins.
//!
//! Needs the release binaries next to this test's executable.
use aerobot_analysis::Summary;
mod common;
use common::run_experiment;

/// Runs `launch/scenarios/<name>.toml` on the realistic plant with the controller's default
/// push limits (the model's); its summary, the controller's push detections and the time of
/// the first (s).
fn run(name: &str) -> (Summary, u32, Option<f64>) {
    run_with(name, "model")
}

/// [`run`] with the push response's margins for a plant that is not the model
/// (`--push-limits margin`).
fn run_with_margins(name: &str) -> (Summary, u32, Option<f64>) {
    run_with(name, "margin")
}

fn run_with(name: &str, push_limits: &str) -> (Summary, u32, Option<f64>) {
    let out = std::env::temp_dir().join(format!(
        "aerobot-realistic-{name}-{push_limits}-{}",
        std::process::id()
    ));
    let (rec, summary) = run_experiment(
        name,
        &[
            "--plant",
            "launch/plants/realistic.toml",
            "--push-limits",
            push_limits,
        ],
        &out,
    );
    let detections = rec.controller_status.last().map_or(0, |s| s.pushes);
    let first = rec
        .controller_status
        .iter()
        .find(|s| s.disturbance == aerobot_msgs::disturbance_phase::PUSHED)
        .map(|s| s.header.sim_time_ns as f64 * 1e-9);
    (summary, detections, first)
}

/// Both contacts kept and no tip over the whole run of `name`.
fn kept_and_upright(name: &str, s: &Summary) {
    assert!(
        s.success,
        "{name}: contacts lost or tipped: {:?} {:?}",
        s.first_contact_loss, s.first_tip
    );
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
    kept_and_upright("improved-fast", &s);
    assert_eq!(detections, 0, "noise taken for a push");
    motions_done("improved-fast", &s);
}

#[test]
fn a_standing_push_toward_the_castor_is_detected_and_survived_on_the_realistic_plant() {
    let name = "improved-fast-push";
    let (s, detections, _) = run(name);
    kept_and_upright(name, &s);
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

/// `name` run with the margins: both contacts kept, no tip, the push detected and survived.
fn pushed_with_margins_and_survived(name: &str) -> Summary {
    let (s, detections, _) = run_with_margins(name);
    kept_and_upright(name, &s);
    assert!(detections >= 1, "{name}: the push was not detected");
    let p = s
        .pushes
        .first()
        .unwrap_or_else(|| panic!("{name}: no push"));
    assert!(p.survived, "{name}: push not survived: {p:?}");
    s
}

/// `name` (a standing push) keeps both contacts with at least `castor_n` on the castor, does
/// not tip, survives the push and completes both motions (the sit within `sit_m` of its
/// target).
fn survived(name: &str, castor_n: f64, sit_m: f64) {
    let s = pushed_with_margins_and_survived(name);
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
    let (s, _, _) = run_with_margins(name);
    kept_and_upright(name, &s);
    let wheel = s.min_wheel_normal_force_n.value;
    assert!(wheel >= 20.0, "{name}: the wheel down to {wheel} N");
}

/// Issue 19: the TO follower's sit-down plan on a plant of the Monte-Carlo (`launch/mc.sh`'s
/// plant 4, `tests/plants/mc-4.toml`). Planned from the measured standing state
/// (`--plan-start measured`, the only behaviour before 2026-12-17) it is infeasible: the
/// estimate's q̈ of the standing robot is sensor noise of up to ~3 rad/s² (-2.9 to +1.7 rad/s²
/// in `to` on `launch/plants/realistic.toml`), and the plan must start with that acceleration;
/// 6 of 10 plants lost a plan so (`launch/mc.sh --plants 10 --plan-start measured`). Planned from rest (the default,
/// `rest`: a motion from `hold` starts with q̇ = q̈ = 0, the paper's static start pose), the
/// robot stands up and sits down.
#[test]
fn the_to_follower_plans_its_sit_down_from_rest_on_a_monte_carlo_plant() {
    let run = |plan_start: &str| {
        let out = std::env::temp_dir().join(format!(
            "aerobot-realistic-mc4-{plan_start}-{}",
            std::process::id()
        ));
        let args = [
            "--plant",
            "tests/plants/mc-4.toml",
            "--plan-start",
            plan_start,
        ];
        run_experiment("to", &args, &out).1
    };
    let s = run("rest");
    kept_and_upright("to (rest)", &s);
    motions_done("to (rest)", &s);
    let s = run("measured");
    let sit = s.motions.get(1).expect("to: the sit-down motion");
    assert!(
        sit.started_at_s.is_none(),
        "the sit-down planned from the measured state started (at {:?} s): the test no longer \
         shows why plans start from rest",
        sit.started_at_s
    );
}

/// The TO follower pushed toward the wheel 0.3 s into its sit-down, with the push margins:
/// detected, both contacts kept, no tip, the push survived. Measured as not survived earlier
/// on 2026-12-17 (the castor at 0 N for one tick at 4.305 s); re-measured after the session's
/// merges it survives with both plan starts (castor >= 11.0 N from the measured state, >= 3.3 N
/// from rest, that minimum at the sit-down's start, before the push; not bisected).
#[test]
fn the_to_follower_survives_a_push_toward_the_wheel_mid_sit_down_on_the_realistic_plant() {
    pushed_with_margins_and_survived("to-sitdown-push-fwd");
}

/// Issue 19 × issue 17: the estimator killed while standing (TO stand-up at 0.2 s, kill at
/// 2.0 s, restarted on failure) on the realistic plant with its IMU. Asserted: the physics'
/// safe stop keeps both contacts (every sample, both normal forces > 0) from the kill until
/// it hands the robot back to the restarted estimator and the controller, and after it to the
/// end of the run. Ignored until 2026-12-17: the ramp stop's damping (150 N m s/rad on stabiliser
/// and thigh) oscillated with this plant's delays in its loop (the castor 31-111 N 0.27 s
/// after the entry, a period of ~11 ms; one stop of 0.41 s lifted the wheel). With the
/// two-band damper (`SafeModeConfig::DAMPING`, `SLOW_DAMPING`) the castor stays at 61-68 N in
/// the 0.152 s stop (47-78 N under the controller before the kill). The hand-back, asserted
/// since 2026-12-17: the controller's resynchronisation on the restarted estimator started its
/// push detector afresh, which measured the noise floor again for 0.3 s and fed the raw,
/// noisy observer estimate forward meanwhile (the stabiliser's torque swung between -93 and
/// +57 N m from tick to tick); the castor lifted at 2.165 s, 8 ms after the hand-back. The
/// resynchronised supervisor now keeps the measured floor (`Supervisor::inherit_noise_floor`):
/// no contact opens to the end of the run.
#[test]
fn the_safe_stop_keeps_both_contacts_after_an_estimator_kill_on_the_realistic_plant() {
    use aerobot_msgs::{contact_flags, sensor_status};
    let name = "realistic-kill-estimator";
    let out = std::env::temp_dir().join(format!("aerobot-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).expect("out dir");
    let file = out.join(format!("{name}.toml"));
    let kill_at = 2.0;
    std::fs::write(
        &file,
        format!(
            "name = \"{name}\"\nduration = 3.0\nclock = \"lockstep\"\n\n[outputs]\ncsv = false\n\n\
             [restart]\nestimator = \"on-failure\"\ncontroller = \"on-failure\"\nmax_restarts = 2\n\n\
             [[motion]]\nat = 0.2\ntarget = \"stand\"\nmethod = \"to\"\n\n\
             [[kill]]\nat = {kill_at}\nprocess = \"estimator\"\n"
        ),
    )
    .expect("scenario written");
    let status = aerobot_tests::launch_run(&file, &out)
        .args([
            "--plant",
            "launch/plants/realistic.toml",
            "--timeout",
            "120",
        ])
        .status()
        .expect("aerobot-launch runs (build the workspace binaries first)");
    assert!(status.success(), "{name}: launcher failed: {status}");
    let rec = aerobot_recording::read_recording(&out.join(name).join("recording.mcap"))
        .expect("recording");
    let _ = std::fs::remove_dir_all(&out);
    let t = |s: &aerobot_msgs::SensorSample| s.header.sim_time_ns as f64 * 1e-9;
    let after: Vec<_> = rec.sensor.iter().filter(|s| t(s) >= kill_at).collect();
    let entry = after
        .iter()
        .position(|s| s.status_flags & sensor_status::SAFE_MODE != 0)
        .unwrap_or_else(|| panic!("{name}: no safe mode after the kill"));
    let exit = after[entry..]
        .iter()
        .position(|s| s.status_flags & sensor_status::SAFE_MODE == 0)
        .map_or(after.len(), |k| entry + k);
    let both = contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT;
    let stop = &after[..exit];
    let open = stop
        .iter()
        .filter(|s| s.contact_flags & both != both)
        .count();
    let min = |k: usize| {
        stop.iter()
            .map(|s| s.contact_force[k])
            .fold(f64::INFINITY, f64::min)
    };
    let (wheel, castor) = (min(0), min(2));
    let opened_after = after[exit..]
        .iter()
        .find(|s| s.contact_flags & both != both)
        .map(|s| t(s));
    println!(
        "{name}: safe stop {:.3}-{:.3} s: min wheel {wheel:.1} N, castor {castor:.1} N, {open} samples open; after the hand-back a contact opened at {opened_after:?} s",
        t(after[entry]),
        t(after[exit.saturating_sub(1)])
    );
    assert!(
        exit > entry + 100,
        "{name}: the stop lasted {} ticks",
        exit - entry
    );
    assert_eq!(open, 0, "{name}: a contact opened during the safe stop");
    assert_eq!(
        opened_after, None,
        "{name}: a contact opened after the stop handed the robot back"
    );
    assert!(
        wheel > 0.0 && castor > 0.0,
        "{name}: a normal force reached zero during the safe stop: wheel {wheel}, castor {castor}"
    );
}
