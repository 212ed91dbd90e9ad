//! The real process set (physics, estimator, controller, planner, recorder; the launcher,
//! aerobot-disturb) in lockstep: 5 s of `hold` with a 100 N push at the hip at 2 s, checked
//! from the MCAP recording.
//!
//! Needs the release binaries next to this test's executable (`cargo test --workspace
//! --release` builds every package's binaries first).
use aerobot_recording::read_recording;
use aerobot_tests::launch_run;

#[test]
fn hold_with_a_push_records_every_tick_and_returns_to_the_pose() {
    let out = std::env::temp_dir().join(format!("aerobot-stack-test-{}", std::process::id()));
    let status = launch_run("launch/scenarios/hold.toml", &out)
        .status()
        .expect("launcher runs");
    assert!(
        status.success(),
        "launcher failed: {status} (logs in {})",
        out.join("hold/logs").display()
    );

    let rec = read_recording(&out.join("hold/recording.mcap")).expect("recording");
    // Every tick on every 1 kHz topic, no gaps: 5 s at 1 kHz plus the start sample.
    let n = rec.sensor.len();
    assert!(n >= 5000, "only {n} sensor samples");
    for w in rec.sensor.windows(2) {
        assert_eq!(w[1].header.seq, w[0].header.seq + 1, "sensor gap");
    }
    for w in rec.command.windows(2) {
        assert_eq!(w[1].header.seq, w[0].header.seq + 1, "command gap");
    }
    for w in rec.estimate.windows(2) {
        assert_eq!(w[1].header.seq, w[0].header.seq + 1, "estimate gap");
    }
    assert!(
        rec.command.len() + 2 >= n && rec.estimate.len() + 2 >= n,
        "commands {} / estimates {} for {n} ticks",
        rec.command.len(),
        rec.estimate.len()
    );
    // The push appears in the samples: active around 2.0–2.2 s with fx = 100 N.
    let pushed: Vec<_> = rec
        .sensor
        .iter()
        .filter(|s| s.disturbance.active != 0)
        .collect();
    assert!(
        (150..=250).contains(&pushed.len()),
        "{} pushed ticks",
        pushed.len()
    );
    assert!(
        pushed
            .iter()
            .all(|s| (s.disturbance.force[0] - 100.0).abs() < 1e-9)
    );
    let t0 = pushed[0].header.sim_time_ns as f64 * 1e-9;
    assert!((t0 - 2.0).abs() < 0.01, "push starts at {t0}");
    // Still upright and back within 1 cm of its pose, both contacts kept.
    let first = &rec.sensor[1];
    let last = rec.sensor.last().expect("samples");
    let dx = (last.q[0] - first.q[0]).abs();
    let dz = (last.q[1] - first.q[1]).abs();
    assert!(dx < 0.01 && dz < 0.01, "base moved by ({dx}, {dz}) m");
    assert!((last.q[2] - first.q[2]).abs() < 0.05, "pitch changed");
    assert!(
        rec.sensor
            .iter()
            .skip(1)
            .all(|s| s.contact_force[0] >= 0.0 && s.contact_force[2] >= 0.0)
    );
    assert!(
        rec.sensor
            .iter()
            .skip(2)
            .all(|s| s.contact_flags & 0b11 == 0b11),
        "a contact opened"
    );
    std::fs::remove_dir_all(&out).ok();
}
