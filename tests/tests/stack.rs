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

/// Every topic with one long-lived publisher (per process for heartbeats) has contiguous seqs.
fn assert_contiguous(name: &str, seqs: impl Iterator<Item = u64>) {
    let seqs: Vec<u64> = seqs.collect();
    for w in seqs.windows(2) {
        assert_eq!(w[1], w[0] + 1, "{name}: seq {} follows {}", w[1], w[0]);
    }
}

#[test]
fn a_lockstep_recording_has_every_seq_and_the_robot_in_3d_matching_forward_kinematics() {
    use aerobot_recording::{
        ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC, TF_STATIC_TOPIC, TF_TOPIC, TRUTH_FRAME, WORLD_FRAME,
        compose_to_root, decode_frame_transforms, decode_scene_update, read_channel,
        read_run_record,
    };
    let out = std::env::temp_dir().join(format!("aerobot-tf-test-{}", std::process::id()));
    let status = launch_run("launch/scenarios/to.toml", &out)
        .status()
        .expect("launcher runs");
    assert!(status.success(), "launcher failed: {status}");
    let path = out.join("to/recording.mcap");
    let rec = read_recording(&path).expect("recording");

    // Zero dropped samples: every topic's seq is contiguous.
    assert!(rec.sensor.len() > 6000);
    assert_contiguous("sensor", rec.sensor.iter().map(|s| s.header.seq));
    assert_contiguous("estimate", rec.estimate.iter().map(|s| s.header.seq));
    assert_contiguous("command", rec.command.iter().map(|s| s.header.seq));
    assert_contiguous(
        "controller_status",
        rec.controller_status.iter().map(|s| s.header.seq),
    );
    assert_contiguous(
        "plan_request",
        rec.plan_request.iter().map(|s| s.header.seq),
    );
    assert_contiguous("plan", rec.plan.iter().map(|s| s.header.seq));
    for p in 0..6 {
        assert_contiguous(
            &format!("heartbeat of process {p}"),
            rec.heartbeat
                .iter()
                .filter(|h| h.process == p)
                .map(|h| h.header.seq),
        );
    }
    assert!(!rec.plan.is_empty(), "the TO run has plans");

    // /tf: one message per estimate, both trees; composed from `world` they are the model's
    // forward kinematics of the recorded q (estimate) and of the sensor's q (truth).
    let urdf = std::fs::read_to_string(aerobot_tests::repo_root().join("launch/aerobot.urdf"))
        .expect("urdf");
    let model = aerobot_model::model_from_str(&urdf, "urdf", &Default::default()).expect("model");
    let mut data = aerobot_model::Data::new(&model);
    let tf = read_channel(&path, TF_TOPIC).expect("/tf");
    assert_eq!(tf.len(), rec.estimate.len(), "one /tf per estimate");
    // The fixed transforms (world → truth, the fixed joints) once on /tf_static, as a viewer
    // merges them with every /tf.
    let tf_static = read_channel(&path, TF_STATIC_TOPIC).expect("/tf_static");
    assert_eq!(tf_static.len(), 1, "one /tf_static");
    let statics = decode_frame_transforms(&tf_static[0].1).expect("FrameTransforms");
    let sensor_by_time: std::collections::HashMap<u64, &aerobot_msgs::SensorSample> = rec
        .sensor
        .iter()
        .map(|s| (s.header.sim_time_ns, s))
        .collect();
    let mut worst = 0.0f64;
    let mut truth_checked = 0;
    for (i, (log_time, body)) in tf.iter().enumerate().step_by(7) {
        let e = &rec.estimate[i];
        assert_eq!(*log_time, e.header.sim_time_ns);
        let msg = decode_frame_transforms(body).expect("FrameTransforms");
        let mut all = msg.transforms.clone();
        all.extend(statics.transforms.iter().cloned());
        let poses = compose_to_root(&all, WORLD_FRAME);
        let mut check = |q: &[f64], prefix: &str| {
            aerobot_model::forward_kinematics(&model, &mut data, q);
            for (k, f) in model.frames.iter().enumerate() {
                let p = poses
                    .get(&format!("{prefix}{}", f.name))
                    .unwrap_or_else(|| panic!("frame {prefix}{} not in /tf", f.name));
                let m = &data.o_m_f[k];
                let d = (p[0] - m.translation.x)
                    .abs()
                    .max((p[2] - m.translation.y).abs())
                    .max((p[3] - m.angle).abs());
                worst = worst.max(d);
            }
        };
        check(&e.q, "");
        // The truth tree is the latest sensor sample the recorder had, stamped with its time.
        let truth = msg
            .transforms
            .iter()
            .find(|t| t.parent_frame_id == TRUTH_FRAME)
            .expect("truth root");
        let stamp = truth.timestamp.expect("stamp");
        let t = u64::from(stamp.sec()) * 1_000_000_000 + u64::from(stamp.nsec());
        if let Some(s) = sensor_by_time.get(&t) {
            check(&s.q, &format!("{TRUTH_FRAME}/"));
            truth_checked += 1;
        }
    }
    assert!(
        worst < 1e-9,
        "/tf differs from the forward kinematics by {worst}"
    );
    assert!(
        truth_checked > 800,
        "truth tree checked {truth_checked} times"
    );

    // /scene at 100 Hz with the COM and ZMP where the estimate has them.
    let scene = read_channel(&path, SCENE_TOPIC).expect("/scene");
    assert!((640..=660).contains(&scene.len()), "{} scenes", scene.len());
    let (t, body) = &scene[300];
    let s = decode_scene_update(body).expect("SceneUpdate");
    let e = rec
        .estimate
        .iter()
        .find(|e| e.header.sim_time_ns == *t)
        .expect("estimate of the scene");
    let com = s.entities.iter().find(|x| x.id == "com").expect("com");
    let pos = com.spheres[0]
        .pose
        .and_then(|p| p.position)
        .expect("com position");
    assert_eq!((pos.x, pos.z), (e.com[0], e.com[1]));
    let ids: Vec<&str> = s.entities.iter().map(|x| x.id.as_str()).collect();
    assert_eq!(ids, ["com", "zmp", "support", "contact_forces", "push"]);

    // /log: the recorder's own lines and the other processes' (from their log files).
    let logs: Vec<_> = read_channel(&path, aerobot_recording::LOG_TOPIC)
        .expect("/log")
        .iter()
        .map(|(_, b)| aerobot_recording::decode_log(b).expect("Log"))
        .collect();
    for process in ["recorder", "controller", "physics"] {
        assert!(
            logs.iter().any(|l| l.name == process),
            "no /log line of {process}: {:?}",
            logs.iter().map(|l| &l.name).collect::<Vec<_>>()
        );
    }

    // Self-describing: the URDF (topic and attachment), the scenario, settings, versions, git.
    let desc = read_channel(&path, ROBOT_DESCRIPTION_TOPIC).expect("/robot_description");
    let first: serde_json::Value = serde_json::from_slice(&desc[0].1).expect("json");
    assert_eq!(first["data"].as_str(), Some(urdf.as_str()));
    let run = read_run_record(&path).expect("metadata");
    assert_eq!(
        run.attachments
            .get("robot_description.urdf")
            .map(Vec::as_slice),
        Some(urdf.as_bytes())
    );
    let scenario =
        std::fs::read_to_string(aerobot_tests::repo_root().join("launch/scenarios/to.toml"))
            .expect("scenario");
    assert_eq!(run.metadata["scenario"]["text"], scenario);
    assert_eq!(
        run.metadata["aerobot.recording"]["layout"],
        aerobot_recording::LAYOUT
    );
    assert!(run.metadata["processes"]["controller"].starts_with("aerobot-controller "));
    // Every process's effective settings: gains, filter cut-offs, solver and plant settings.
    let settings = &run.metadata["settings"];
    for (process, needle) in [
        ("controller", "supervisor: SupervisorSettings"),
        ("controller", "kp"),
        ("estimator", "q_corner_hz"),
        ("physics", "simulator: SimConfig"),
        ("physics", "plant: Plant"),
        ("planner", "planner: PlannerSettings"),
    ] {
        assert!(
            settings[process].contains(needle),
            "{process}'s settings lack {needle:?}: {}",
            settings[process]
        );
    }
    assert!(run.metadata["git"].contains_key("commit"));
    assert!(run.metadata["versions"].contains_key("layout_hash"));
    assert!(
        run.metadata["versions"]["aerobot-controller"].starts_with("aerobot-controller "),
        "{:?}",
        run.metadata["versions"]
    );
    assert!(out.join("to/run.json").exists() && out.join("to/scenario.toml").exists());
    std::fs::remove_dir_all(&out).ok();
}
