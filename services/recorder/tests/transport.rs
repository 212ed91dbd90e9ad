//! The recorder on the real iceoryx2 transport, in-process (unique prefix per test).
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use aerobot_msgs::*;
use aerobot_recorder::*;
use aerobot_recording::*;
use aerobot_transport::{PubSubQos, Transport, TransportConfig};
use common::{prefix, temp_dir};

fn wait_for_file(path: &Path, timeout: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < timeout,
            "{} did not appear",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

struct Running {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Result<RecordSummary, RecordError>>,
}

/// Starts the recorder in a thread with its own node; returns once its ready file exists.
fn start_recorder(prefix: &str, out: PathBuf, ready: PathBuf) -> Running {
    let stop = Arc::new(AtomicBool::new(false));
    let mut opts = RecordOptions::new(out);
    opts.ready_file = Some(ready.clone());
    opts.stop = Some(stop.clone());
    let cfg = TransportConfig::new("recorder").with_prefix(prefix);
    let handle = std::thread::spawn(move || {
        let transport = Transport::open(&cfg).unwrap();
        run(&transport, &opts)
    });
    wait_for_file(&ready, Duration::from_secs(20));
    Running { stop, handle }
}

impl Running {
    fn finish(self) -> RecordSummary {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap().unwrap()
    }
}

fn cleanup(prefix: &str) {
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
}

#[test]
fn two_thousand_sensor_samples_at_full_speed_arrive_without_gaps_or_drops() {
    let prefix = prefix("fs");
    let dir = temp_dir("fs");
    let out = dir.join("run.mcap");
    let recorder = start_recorder(&prefix, out.clone(), dir.join("ready"));
    const N: u64 = 2000;
    {
        // A physics stand-in with the QoS every Aerobot process uses.
        let t = Transport::open(&TransportConfig::new("physics").with_prefix(&prefix)).unwrap();
        let qos = PubSubQos::default();
        let mut sensor = t.publisher::<SensorSample>(topics::SENSOR, &qos).unwrap();
        let mut hb = t.publisher::<Heartbeat>(topics::HEARTBEAT, &qos).unwrap();
        assert_eq!(
            sensor.subscriber_count(),
            1,
            "the recorder subscribed before it was ready"
        );
        for seq in 1..=N {
            sensor
                .publish_with(|s| {
                    s.header.seq = seq;
                    s.header.sim_time_ns = seq * 1_000_000;
                    s.q[idx::THIGH] = seq as f64 * 1e-3;
                    s.contact_force = [300.0, 1.0, 160.0];
                })
                .unwrap();
        }
        // Heartbeats of two processes share the topic, each numbered from 1.
        for seq in 1..=5 {
            for process in [ProcessId::Physics, ProcessId::Estimator] {
                hb.publish_with(|h| {
                    h.header.seq = seq;
                    h.process = process.into();
                })
                .unwrap();
            }
        }
        // Let the recorder take the tail before the publishers go away.
        std::thread::sleep(Duration::from_millis(300));
    }
    let summary = recorder.finish();

    let sensor = summary.topics[Topic::Sensor.index()];
    assert_eq!(
        sensor,
        TopicStats {
            received: N,
            ..TopicStats::default()
        }
    );
    assert_eq!(summary.written.messages[Topic::Sensor.index()], N);
    let hb = summary.topics[Topic::Heartbeat.index()];
    assert_eq!((hb.gaps, hb.dropped), (0, 0));
    assert!(hb.received >= 10, "{hb:?}");
    assert!(summary.shallow_topics().is_empty(), "{:?}", summary.queues);
    assert_eq!(
        summary.queues[Topic::Sensor.index()],
        recorder_buffer(Topic::Sensor)
    );

    // The file agrees.
    let rec = read_recording(&out).unwrap();
    assert_eq!(rec.sensor.len() as u64, N);
    for (i, s) in rec.sensor.iter().enumerate() {
        let seq = i as u64 + 1;
        assert_eq!(s.header.seq, seq);
        assert_eq!(s.header.sim_time_ns, seq * 1_000_000);
        assert_eq!(s.q[idx::THIGH], seq as f64 * 1e-3);
        assert!(s.header.wall_ns > 0, "stamped by the publisher");
    }
    let own: Vec<&Heartbeat> = rec
        .heartbeat
        .iter()
        .filter(|h| h.process == u32::from(ProcessId::Recorder))
        .collect();
    assert!(!own.is_empty(), "the recorder's own heartbeat is recorded");
    assert_eq!(
        own.last().unwrap().state,
        u32::from(ProcessState::Stopping),
        "the last beat says the recorder is stopping (taken by the final drain)"
    );
    assert_eq!(rec.heartbeat.iter().filter(|h| h.process == 1).count(), 5);

    // The summary file is the printed summary.
    let text = std::fs::read_to_string(summary_path(&out)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json, summary.to_json());
    assert_eq!(json["topics"]["aerobot/sensor"]["received"], N);
    assert_eq!(json["topics"]["aerobot/sensor"]["gaps"], 0);
    assert_eq!(json["topics"]["aerobot/sensor"]["dropped"], 0);
    assert_eq!(json["topics"].as_object().unwrap().len(), TOPIC_COUNT);

    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn lost_samples_show_up_as_gaps_and_a_late_recorder_takes_the_deepest_queue_left() {
    let prefix = prefix("gp");
    let dir = temp_dir("gp");
    let out = dir.join("gaps.mcap");
    {
        // The estimate topic exists before the recorder, with the default 4-sample queue...
        let t = Transport::open(&TransportConfig::new("estimator").with_prefix(&prefix)).unwrap();
        let qos = PubSubQos::default();
        let mut est = t
            .publisher::<StateEstimate>(topics::ESTIMATE, &qos)
            .unwrap();
        // ... and the command topic as the physics process creates it (64-sample queues).
        let physics_qos = PubSubQos {
            subscriber_max_buffer_size: 64,
            ..qos
        };
        let _cmd = t
            .subscriber::<ActuatorCommand>(topics::COMMAND, &physics_qos)
            .unwrap();
        let recorder = start_recorder(&prefix, out.clone(), dir.join("ready"));
        // A publisher that skips seqs 4..=6 and restarts at 1.
        for seq in [1u64, 2, 3, 7, 8, 1, 2] {
            est.publish_with(|e| e.header.seq = seq).unwrap();
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(100));
        let summary = recorder.finish();
        assert_eq!(
            summary.shallow_topics(),
            vec![topics::ESTIMATE, topics::COMMAND],
            "{:?}",
            summary.queues
        );
        assert_eq!(summary.queues[Topic::Estimate.index()], 4);
        assert_eq!(summary.queues[Topic::Command.index()], 64);
        assert_eq!(summary.queues[Topic::Sensor.index()], 2048);
        assert_eq!(
            summary.topics[Topic::Estimate.index()],
            TopicStats {
                received: 7,
                gaps: 1,
                missing: 3,
                restarts: 1,
                dropped: 0,
            }
        );
        let json = summary.to_json();
        assert_eq!(json["topics"]["aerobot/estimate"]["missing"], 3);
        assert_eq!(json["shallow_topics"][0], topics::ESTIMATE);
        assert_eq!(json["topics"]["aerobot/command"]["queue"], 64);
    }
    let rec = read_recording(&out).unwrap();
    let seqs: Vec<u64> = rec.estimate.iter().map(|e| e.header.seq).collect();
    assert_eq!(seqs, [1, 2, 3, 7, 8, 1, 2]);
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_full_writer_queue_counts_drops() {
    let prefix = prefix("dr");
    let dir = temp_dir("dr");
    let out = dir.join("drops.mcap");
    let stop = Arc::new(AtomicBool::new(false));
    let mut opts = RecordOptions::new(out.clone());
    let ready = dir.join("ready");
    opts.ready_file = Some(ready.clone());
    opts.stop = Some(stop.clone());
    // A queue of one sample: a burst faster than the writer thread must drop some.
    opts.channel_capacity = 1;
    let cfg = TransportConfig::new("recorder").with_prefix(&prefix);
    let handle = std::thread::spawn(move || {
        let transport = Transport::open(&cfg).unwrap();
        run(&transport, &opts)
    });
    wait_for_file(&ready, Duration::from_secs(20));
    {
        let t = Transport::open(&TransportConfig::new("physics").with_prefix(&prefix)).unwrap();
        let mut sensor = t
            .publisher::<SensorSample>(topics::SENSOR, &PubSubQos::default())
            .unwrap();
        for seq in 1..=1500u64 {
            sensor.publish_with(|s| s.header.seq = seq).unwrap();
        }
        std::thread::sleep(Duration::from_millis(300));
    }
    stop.store(true, Ordering::Relaxed);
    let summary = handle.join().unwrap().unwrap();
    let s = summary.topics[Topic::Sensor.index()];
    assert_eq!(s.received, 1500);
    assert_eq!(s.gaps, 0, "nothing was lost in the transport");
    assert!(s.dropped > 0, "{s:?}");
    let written = summary.written.messages[Topic::Sensor.index()];
    assert_eq!(written + s.dropped, 1500);
    assert_eq!(read_recording(&out).unwrap().sensor.len() as u64, written);
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}

/// A drain request (`SIGUSR1`, what the launcher sends before it removes a dead process's
/// resources) is answered only after a pass that left no queue with samples in it: with 2000
/// sensor samples queued (more than the [`MAX_BATCH`] one pass takes from a topic), the
/// answering heartbeat carries the sim time of the last of them, not of the 1024th.
#[test]
fn a_drain_request_is_answered_after_every_queued_sample_is_taken() {
    let prefix = prefix("dr");
    let dir = temp_dir("dr");
    let out = dir.join("run.mcap");
    let recorder = start_recorder(&prefix, out.clone(), dir.join("ready"));
    const N: u64 = 2000;
    assert!(N as usize > MAX_BATCH && N as usize <= recorder_buffer(Topic::Sensor));
    let t = Transport::open(&TransportConfig::new("physics").with_prefix(&prefix)).unwrap();
    let mut sensor = t
        .publisher::<SensorSample>(topics::SENSOR, &PubSubQos::default())
        .unwrap();
    let mut beats = t
        .subscriber::<Heartbeat>(topics::HEARTBEAT, &PubSubQos::default())
        .unwrap();
    // Publish while the recorder sleeps (it just took nothing), then ask at once.
    std::thread::sleep(Duration::from_millis(150));
    for seq in 1..=N {
        sensor
            .publish_with(|s| {
                s.header.seq = seq;
                s.header.sim_time_ns = seq * 1_000_000;
            })
            .unwrap();
    }
    // SAFETY: the recorder installed its SIGUSR1 handler before its ready file appeared.
    assert_eq!(unsafe { libc::kill(libc::getpid(), libc::SIGUSR1) }, 0);
    let start = Instant::now();
    let answer = loop {
        assert!(start.elapsed() < Duration::from_secs(5), "no answer");
        match beats.try_receive().unwrap() {
            Some(h) if h.process == u32::from(ProcessId::Recorder) && h.header.source_seq >= 1 => {
                break h;
            }
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    };
    assert_eq!(
        answer.header.sim_time_ns,
        N * 1_000_000,
        "the answer came before the recorder had taken every queued sample"
    );
    drop((sensor, beats, t));
    let summary = recorder.finish();
    assert_eq!(summary.topics[Topic::Sensor.index()].received, N);
    cleanup(&prefix);
    std::fs::remove_dir_all(dir).unwrap();
}
