//! The physics process in-process: `run` in a thread, a fake controller (and disturbance
//! injector) in another, over iceoryx2 with a unique prefix.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_msgs::{
    ActuatorCommand, Disturbance, DisturbanceProfile, Header, SensorSample, StartMode,
    contact_flags, sensor_status, topics,
};
use aerobot_physics::{RunEnd, RunError, run};
use aerobot_transport::{Transport, TransportConfig, WaitStrategy};
use common::*;
use std::time::{Duration, Instant};

/// A controller answering every sensor sample with the static torques + a joint PD, until it
/// sees sample `last_seq`. With `push` it sends that disturbance (and one on an unknown link)
/// when it sees sample 1, before answering. Returns every sample received.
fn fake_controller(prefix: &str, last_seq: u64, push: Option<Disturbance>) -> Vec<SensorSample> {
    let (q_ref, tau_ff) = sitting();
    let t = Transport::open(&TransportConfig::new("fake_controller").with_prefix(prefix)).unwrap();
    let qos = aerobot_physics::run::qos();
    let mut sensor = t.subscriber::<SensorSample>(topics::SENSOR, &qos).unwrap();
    let mut command = t
        .publisher::<ActuatorCommand>(topics::COMMAND, &qos)
        .unwrap();
    let mut disturb = t
        .publisher::<Disturbance>(topics::DISTURBANCE, &qos)
        .unwrap();
    let mut samples = Vec::new();
    let mut seq = 0;
    loop {
        let Some(s) = sensor
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap()
        else {
            panic!("no sensor sample for 5 s after {} samples", samples.len());
        };
        samples.push(s);
        if s.header.seq == last_seq {
            return samples;
        }
        if s.header.seq == 1
            && let Some(d) = push
        {
            disturb.publish(&d).unwrap();
            let mut unknown = d;
            unknown.id = d.id + 1;
            unknown.set_link_name("tail").unwrap();
            disturb.publish(&unknown).unwrap();
        }
        let mut tau = tau_ff;
        let kp = [400.0, 1000.0, 3000.0, 2000.0, 300.0, 300.0];
        let kd = [20.0, 150.0, 80.0, 60.0, 8.0, 8.0];
        for k in 0..6 {
            tau[k] += kp[k] * (q_ref[k + 3] - s.q[k + 3]) - kd[k] * s.v[k + 3];
        }
        seq += 1;
        command
            .publish(&ActuatorCommand {
                header: Header {
                    seq,
                    sim_time_ns: s.header.sim_time_ns,
                    source_seq: s.header.seq,
                    wall_ns: 0,
                },
                tau,
                ..ActuatorCommand::default()
            })
            .unwrap();
    }
}

/// Samples with duplicates (republished while the controller was connecting) removed;
/// asserts the seqs never go back.
fn dedup(samples: &[SensorSample]) -> Vec<SensorSample> {
    let mut out: Vec<SensorSample> = Vec::new();
    for s in samples {
        match out.last() {
            Some(last) if last.header.seq == s.header.seq => {
                assert_eq!(last.q, s.q, "a republished sample is the same")
            }
            Some(last) => assert!(
                s.header.seq > last.header.seq,
                "seq went back: {} after {}",
                s.header.seq,
                last.header.seq
            ),
            None => {}
        }
        if out.last().is_none_or(|l| l.header.seq != s.header.seq) {
            out.push(*s);
        }
    }
    out
}

#[test]
fn lockstep_200_ticks_with_a_controller_holds_the_pose() {
    let prefix = unique_prefix("ls");
    let config = run_config(&prefix, &["--clock", "lockstep", "--duration", "0.2"]);
    let physics = std::thread::spawn(move || run(&config));
    let samples = fake_controller(&prefix, 201, None);
    let summary = physics.join().unwrap().unwrap();
    assert_eq!(summary.end, RunEnd::Duration);
    assert_eq!(summary.steps, 200);
    assert_eq!(summary.sim_time_ns, 200_000_000);
    assert_eq!(summary.missed_commands, 0);
    assert_eq!(summary.rejected_commands, 0);

    let samples = dedup(&samples);
    let seqs: Vec<u64> = samples.iter().map(|s| s.header.seq).collect();
    assert_eq!(
        seqs,
        (1..=201).collect::<Vec<u64>>(),
        "every tick published once, in order"
    );
    let (q0, tau_static) = sitting();
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(s.header.sim_time_ns, k as u64 * 1_000_000);
        assert!(s.header.wall_ns > 0);
        assert_eq!(s.missed_commands, 0);
        assert_eq!(s.status_flags & sensor_status::COMMAND_MISSING, 0);
        if k > 0 {
            // The command that answered the previous sample (the controller's seq k).
            assert_eq!(s.header.source_seq, k as u64);
            let both = contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT;
            assert_eq!(s.contact_flags, both, "sample {}", s.header.seq);
            let weight = s.contact_force[0] + s.contact_force[2];
            assert!(
                (weight - 46.8 * 9.81).abs() < 1e-6,
                "normal forces carry the weight: {weight}"
            );
        }
    }
    let last = samples.last().unwrap();
    for (i, (q, q0)) in last.q.iter().zip(q0).enumerate() {
        assert!((q - q0).abs() < 1e-9, "q[{i}] moved: {q} vs {q0}");
    }
    for (tau, tau_static) in last.tau_applied.iter().zip(tau_static) {
        assert!((tau - tau_static).abs() < 1e-6, "{tau} vs {tau_static}");
    }
    finish(&prefix);
}

#[test]
fn disturbances_act_in_their_window_and_unknown_links_are_rejected() {
    let prefix = unique_prefix("ds");
    let config = run_config(&prefix, &["--clock", "lockstep", "--duration", "0.2"]);
    let mut push = Disturbance {
        id: 7,
        profile: DisturbanceProfile::Step.into(),
        point: [0.0, 0.0],
        force: [25.0, 0.0],
        start: StartMode::AtSimTime.into(),
        start_ns: 50_000_000,
        duration_ns: 100_000_000,
        ..Disturbance::default()
    };
    push.set_link_name("torso").unwrap();
    let physics = std::thread::spawn(move || run(&config));
    let samples = dedup(&fake_controller(&prefix, 201, Some(push)));
    let summary = physics.join().unwrap().unwrap();
    assert_eq!(
        summary.rejected_disturbances, 1,
        "the 'tail' link is unknown"
    );
    // Where the torso origin (the hip) is in the sitting pose.
    let (model, _) = aerobot();
    let mut data = aerobot_model::Data::new(&model);
    aerobot_model::forward_kinematics(&model, &mut data, &sitting().0);
    let hip = data.o_m_f[model.frame_id("torso").unwrap()].translation;
    // Sample k reports the step that started at (k - 2) ms.
    for s in &samples {
        let started_ms = s.header.seq as i64 - 2;
        let acting = (50..150).contains(&started_ms);
        let d = s.disturbance;
        assert_eq!(d.active == 1, acting, "sample {}: {d:?}", s.header.seq);
        if acting {
            assert_eq!(d.id, 7);
            assert_eq!(d.force, [25.0, 0.0]);
            // At the hip (which the 25 N push moves by well under a centimetre).
            assert!(
                (d.point[0] - hip.x).abs() < 0.01 && (d.point[1] - hip.y).abs() < 0.01,
                "{d:?} vs {hip}"
            );
        } else {
            assert_eq!(d, Default::default());
        }
    }
    // The push moved the robot forward a little, then the PD brought it back toward rest.
    let moved = samples
        .iter()
        .map(|s| (s.q[0] - samples[0].q[0]).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-5, "the push did nothing: {moved}");
    finish(&prefix);
}

#[test]
fn lockstep_without_a_controller_fails_naming_the_peer() {
    let prefix = unique_prefix("to");
    let config = run_config(
        &prefix,
        &["--clock", "lockstep", "--lockstep-timeout-ms", "300"],
    );
    let start = Instant::now();
    let err = run(&config).unwrap_err();
    assert!(start.elapsed() >= Duration::from_millis(300));
    assert!(matches!(err, RunError::PeerTimeout { seq: 1, .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("aerobot/command") && text.contains("controller"),
        "{text}"
    );
    finish(&prefix);
}

#[test]
fn realtime_without_a_controller_counts_every_tick_as_missed() {
    let prefix = unique_prefix("rt");
    // The start-up handshake gives up after 20 ms; then the clock runs without answers.
    let config = run_config(
        &prefix,
        &[
            "--clock",
            "realtime",
            "--duration",
            "0.05",
            "--first-answer-wait-ms",
            "20",
        ],
    );
    let start = Instant::now();
    let summary = run(&config).unwrap();
    let elapsed = start.elapsed();
    assert_eq!(summary.end, RunEnd::Duration);
    assert_eq!(summary.steps, 50);
    assert_eq!(summary.missed_commands, 50);
    assert!(
        elapsed >= Duration::from_millis(70),
        "the handshake's 20 ms, then paced by the wall clock: {elapsed:?}"
    );
    assert!(elapsed < Duration::from_secs(2), "{elapsed:?}");
    finish(&prefix);
}

#[test]
fn a_urdf_that_does_not_match_the_layout_is_refused() {
    let prefix = unique_prefix("ul");
    let text = std::fs::read_to_string(urdf()).unwrap();
    // Renaming a joint breaks the sample layout.
    let broken = text.replace("\"thigh_joint\"", "\"knee_joint\"");
    let path = std::env::temp_dir().join(format!("{prefix}robot.urdf"));
    std::fs::write(&path, broken).unwrap();
    let mut config = run_config(&prefix, &[]);
    config.urdf = path.clone();
    let err = run(&config).unwrap_err();
    let _ = std::fs::remove_file(&path);
    assert!(matches!(err, RunError::Model(_)), "{err}");
    assert!(err.to_string().contains("thigh_joint"), "{err}");
    finish(&prefix);
}

#[test]
fn writes_the_ready_file_and_waits_for_the_start_file() {
    let prefix = unique_prefix("rf");
    let dir = std::env::temp_dir();
    let ready = dir.join(format!("{prefix}ready"));
    let go = dir.join(format!("{prefix}go"));
    let mut config = run_config(&prefix, &["--clock", "realtime", "--duration", "0.01"]);
    config.ready_file = Some(ready.clone());
    config.start_file = Some(go.clone());
    let physics = std::thread::spawn(move || run(&config));
    let start = Instant::now();
    while !ready.exists() {
        assert!(start.elapsed() < Duration::from_secs(10), "no ready file");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    assert!(
        !physics.is_finished(),
        "physics must wait for the start file"
    );
    std::fs::write(&go, b"go\n").unwrap();
    let summary = physics.join().unwrap().unwrap();
    assert_eq!(summary.steps, 10);
    let _ = std::fs::remove_file(&ready);
    let _ = std::fs::remove_file(&go);
    finish(&prefix);
}

/// `--clock realtime --wait timed`: the physics looks at its commands once per tick. An answer
/// published by its sample's deadline (the tick plus the 0.8 ms command timeout) is that
/// tick's command; one published after it is missed, exactly as in the blocking loop.
#[test]
fn realtime_timed_takes_answers_by_their_deadline_and_misses_late_ones() {
    let prefix = unique_prefix("rtt");
    let config = run_config(
        &prefix,
        &[
            "--clock",
            "realtime",
            "--wait",
            "timed",
            "--duration",
            "0.4",
        ],
    );
    let t = Transport::open(&TransportConfig::new("fake_controller").with_prefix(&prefix)).unwrap();
    let qos = aerobot_physics::run::qos();
    let mut sensor = t.subscriber::<SensorSample>(topics::SENSOR, &qos).unwrap();
    let mut command = t
        .publisher::<ActuatorCommand>(topics::COMMAND, &qos)
        .unwrap();
    let physics = std::thread::spawn(move || run(&config));
    let (_, tau) = sitting();
    // Every 10th sample is answered 0.95 ms after its publication (after its deadline).
    let late = |seq: u64| seq % 10 == 5;
    let mut samples = Vec::new();
    while let Some(s) = sensor
        .wait_for(Duration::from_secs(5), WaitStrategy::Block)
        .unwrap()
    {
        samples.push(s);
        if s.header.seq == 400 {
            break;
        }
        if late(s.header.seq) {
            let until = s.header.wall_ns + 950_000;
            while aerobot_transport::monotonic_ns() < until {
                std::hint::spin_loop();
            }
        }
        command
            .publish(&common::command(s.header.seq, s.header.seq, tau))
            .unwrap();
    }
    let summary = physics.join().unwrap().unwrap();
    assert_eq!(summary.end, RunEnd::Duration);
    let (mut late_missed, mut late_total, mut in_time_kept, mut in_time_total) = (0, 0, 0, 0);
    for pair in samples.windows(2) {
        let (answered, next) = (pair[0], pair[1]);
        if next.header.seq != answered.header.seq + 1 || answered.header.seq < 20 {
            continue;
        }
        let missed = next.status_flags & sensor_status::COMMAND_MISSING != 0;
        if late(answered.header.seq) {
            late_total += 1;
            late_missed += usize::from(missed);
        } else {
            in_time_total += 1;
            in_time_kept += usize::from(!missed && next.header.source_seq == answered.header.seq);
        }
    }
    assert!(late_total >= 30, "{late_total} late answers seen");
    assert_eq!(late_missed, late_total, "every late answer is a miss");
    // Wall-clock bound: on a loaded machine an in-time answer can come late too.
    assert!(
        in_time_kept * 10 >= in_time_total * 9,
        "{in_time_kept} of {in_time_total} in-time answers applied"
    );
    drop((sensor, command, t));
    finish(&prefix);
}

/// `--clock realtime`, both waits: the clock starts when the first sample is answered (the
/// start-up handshake, `--first-answer-wait-ms`; its grid is `run::grid_slot`'s test), and that
/// answer is tick 1's command: no miss for it. With the handshake off (0) the same slow first
/// answer is a miss, as before 2026-12-18.
#[test]
fn realtime_starts_its_clock_when_the_first_sample_is_answered() {
    const FIRST_ANSWER_AFTER: Duration = Duration::from_millis(25);
    for (wait, handshake) in [("block", true), ("timed", true), ("timed", false)] {
        let prefix = unique_prefix("hs");
        let mut argv = vec!["--clock", "realtime", "--wait", wait, "--duration", "0.1"];
        if !handshake {
            argv.extend(["--first-answer-wait-ms", "0"]);
        }
        let config = run_config(&prefix, &argv);
        let t =
            Transport::open(&TransportConfig::new("fake_controller").with_prefix(&prefix)).unwrap();
        let qos = aerobot_physics::run::qos();
        let mut sensor = t.subscriber::<SensorSample>(topics::SENSOR, &qos).unwrap();
        let mut command = t
            .publisher::<ActuatorCommand>(topics::COMMAND, &qos)
            .unwrap();
        let physics = std::thread::spawn(move || run(&config));
        let (_, tau) = sitting();
        let mut samples: Vec<SensorSample> = Vec::new();
        while let Some(s) = sensor
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap()
        {
            if samples.last().is_some_and(|l| l.header.seq == s.header.seq) {
                continue; // a republished first sample
            }
            samples.push(s);
            if s.header.seq == 100 {
                break;
            }
            if s.header.seq == 1 {
                std::thread::sleep(FIRST_ANSWER_AFTER);
            }
            command
                .publish(&common::command(s.header.seq, s.header.seq, tau))
                .unwrap();
        }
        let summary = physics.join().unwrap().unwrap();
        assert_eq!(summary.end, RunEnd::Duration, "{wait}");
        let (first, second) = (samples[0], samples[1]);
        assert_eq!((first.header.seq, second.header.seq), (1, 2), "{wait}");
        let gap_ns = second.header.wall_ns - first.header.wall_ns;
        let tick_1_missed = second.status_flags & sensor_status::COMMAND_MISSING != 0;
        if handshake {
            assert!(
                gap_ns >= FIRST_ANSWER_AFTER.as_nanos() as u64,
                "{wait}: tick 2 came {gap_ns} ns after tick 1, before tick 1's answer"
            );
            assert!(
                !tick_1_missed,
                "{wait}: the handshake's answer is tick 1's command"
            );
            assert_eq!(second.header.source_seq, 1, "{wait}");
        } else {
            assert!(gap_ns < 5_000_000, "no handshake: tick 2 after {gap_ns} ns");
            assert!(
                tick_1_missed,
                "no handshake: the slow first answer is a miss"
            );
        }
        drop((sensor, command, t));
        finish(&prefix);
    }
}
