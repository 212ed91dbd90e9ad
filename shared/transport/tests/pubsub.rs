//! In-process publish/subscribe behaviour.
#![allow(clippy::unwrap_used)]

mod common;

use std::time::{Duration, Instant};

use aerobot_msgs::*;
use aerobot_transport::*;
use common::TestEnv;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};

const QOS: PubSubQos = PubSubQos {
    max_publishers: 8,
    max_subscribers: 8,
    subscriber_max_buffer_size: 4,
    history_size: 0,
    enable_safe_overflow: true,
    max_nodes: 16,
};

/// Publishes `value` with `publish` and a variant of it with `publish_with`, receives both and
/// compares them field by field (after taking over the transport's `wall_ns` stamp).
fn round_trip<T: WireMessage + PartialEq>(
    t: &Transport,
    topic: &'static str,
    value: T,
    with: fn(&mut T),
) {
    let mut publisher = t.publisher::<T>(topic, &QOS).unwrap();
    let mut subscriber = t.subscriber::<T>(topic, &QOS).unwrap();
    assert_eq!(publisher.subscriber_count(), 1);
    assert_eq!(subscriber.publisher_count(), 1);

    let before = monotonic_ns();
    publisher.publish(&value).unwrap();
    let mut got = subscriber.try_receive().unwrap().unwrap();
    assert!(
        got.header().wall_ns >= before,
        "{topic}: wall_ns not stamped"
    );
    assert!(got.header().wall_ns <= monotonic_ns());
    let mut expected = value;
    expected.header_mut().wall_ns = got.header().wall_ns;
    assert_eq!(got, expected, "{topic}: publish round trip");

    publisher.publish_with(with).unwrap();
    got = subscriber.try_receive().unwrap().unwrap();
    let mut expected = T::default();
    with(&mut expected);
    expected.header_mut().wall_ns = got.header().wall_ns;
    assert_eq!(got, expected, "{topic}: publish_with round trip");

    assert_eq!(subscriber.try_receive().unwrap(), None);
    assert_eq!(publisher.published(), 2);
    assert_eq!(subscriber.received(), 2);
}

fn header(seq: u64) -> Header {
    Header {
        seq,
        sim_time_ns: seq * 1_000_000,
        source_seq: seq.saturating_sub(1),
        wall_ns: 0,
    }
}

#[test]
fn round_trip_of_every_sample_type() {
    let env = TestEnv::new("rt");
    {
        let t = Transport::open(&env.config("roundtrip")).unwrap();

        let mut sensor = SensorSample {
            header: header(11),
            contact_flags: contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT,
            disturbance: AppliedDisturbance {
                force: [10.0, -2.0],
                point: [0.1, 0.9],
                active: 1,
                id: 4,
            },
            status_flags: sensor_status::COMMAND_MISSING,
            missed_commands: 3,
            rejected_commands: 1,
            ..Default::default()
        };
        for i in 0..NQ {
            sensor.q[i] = i as f64 * 0.1;
            sensor.v[i] = -(i as f64);
        }
        sensor.tau_applied = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        sensor.contact_force = [200.0, 5.0, 90.0];
        round_trip(&t, topics::SENSOR, sensor, |s| {
            s.header.seq = 12;
            s.q[idx::THIGH] = 0.7;
        });

        let estimate = StateEstimate {
            header: header(21),
            q: [0.5; NQ],
            v: [0.25; NV],
            a: [-1.0; NV],
            com: [0.02, 0.8],
            com_vel: [0.1, 0.0],
            com_acc: [0.0, -0.1],
            zmp_x: 0.03,
            support: [-0.3, 0.0],
            contact_force: [250.0, 1.0, 40.0],
            contact_flags: 3,
            flags: 1,
            external_force: [3.0; NV],
            push_estimate: [300.0, -1.0],
        };
        round_trip(&t, topics::ESTIMATE, estimate, |e| {
            e.header.seq = 22;
            e.zmp_x = -0.1;
        });

        let command = ActuatorCommand {
            header: header(31),
            tau: [0.5, -0.5, 1.5, -1.5, 2.5, -2.5],
            mode: ControlMode::TrackCom.into(),
            flags: 0,
        };
        round_trip(&t, topics::COMMAND, command, |c| {
            c.header.source_seq = 30;
            c.mode = ControlMode::Fallback.into();
        });

        let mut disturbance = Disturbance {
            header: header(41),
            id: 7,
            profile: DisturbanceProfile::Sine.into(),
            point: [0.0, 0.2],
            force: [30.0, 0.0],
            start: StartMode::AfterReceipt.into(),
            start_ns: 1_000_000,
            duration_ns: 500_000_000,
            frequency_hz: 2.0,
            ..Default::default()
        };
        disturbance.set_link_name("torso").unwrap();
        round_trip(&t, topics::DISTURBANCE, disturbance, |d| {
            d.id = 8;
            d.set_link_name("left_arm").unwrap();
        });

        let status = ControllerStatus {
            header: header(51),
            mode: ControlMode::Hold.into(),
            qp_status: 0,
            solve_time_ns: 120_000,
            iterations: 9,
            active_set_size: 4,
            com_desired: [0.1, 0.2],
            com_velocity_desired: [0.3, 0.4],
            com_error: [0.5, 0.6],
            torso_error: 0.7,
            posture_error: 0.8,
            wheel_error: 0.9,
            progress: 1.0,
            q_desired: [1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9],
            joint_error: [2.0, 2.1, 2.2],
            active_constraints: 0b1011,
            flags: controller_flags::OVERRUN,
            _pad: 0,
            disturbance: 2,
            pushes: 1,
            shift_x: 0.5,
        };
        round_trip(&t, topics::CONTROLLER_STATUS, status, |s| {
            s.iterations = 3;
        });

        let heartbeat = Heartbeat {
            header: header(61),
            process: ProcessId::Recorder.into(),
            state: ProcessState::Running.into(),
        };
        round_trip(&t, topics::HEARTBEAT, heartbeat, |h| {
            h.process = ProcessId::Disturb.into();
        });
    }
    env.finish();
}

#[test]
fn receive_latest_returns_newest_and_counts_dropped() {
    let env = TestEnv::new("lt");
    {
        let t = Transport::open(&env.config("latest")).unwrap();
        let mut p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        assert_eq!(s.receive_latest().unwrap(), None);
        for seq in 1..=3 {
            p.publish_with(|h| h.header.seq = seq).unwrap();
        }
        assert_eq!(s.receive_latest().unwrap().unwrap().header.seq, 3);
        assert_eq!(s.dropped(), 2);
        assert_eq!(s.try_receive().unwrap(), None);
    }
    env.finish();
}

#[test]
fn safe_overflow_keeps_the_newest_buffer_size_samples() {
    let env = TestEnv::new("ov");
    {
        let t = Transport::open(&env.config("overflow")).unwrap();
        let mut p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        for seq in 1..=10 {
            p.publish_with(|h| h.header.seq = seq).unwrap();
        }
        let mut seqs = Vec::new();
        while let Some(h) = s.try_receive().unwrap() {
            seqs.push(h.header.seq);
        }
        assert_eq!(seqs, vec![7, 8, 9, 10]);
    }
    env.finish();
}

#[test]
fn wait_for_times_out_with_every_strategy() {
    let env = TestEnv::new("to");
    {
        let t = Transport::open(&env.config("timeout")).unwrap();
        let _p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        for strategy in [
            WaitStrategy::Block,
            WaitStrategy::SpinThenBlock {
                spin: Duration::from_millis(5),
            },
            WaitStrategy::BusyPoll,
        ] {
            let timeout = Duration::from_millis(30);
            let start = Instant::now();
            assert_eq!(s.wait_for(timeout, strategy).unwrap(), None);
            let elapsed = start.elapsed();
            assert!(
                elapsed >= timeout,
                "{strategy:?} returned early: {elapsed:?}"
            );
            assert!(
                elapsed < Duration::from_millis(500),
                "{strategy:?}: {elapsed:?}"
            );
        }
        // Longer than STOP_POLL_PERIOD: the sliced blocking wait still honours the timeout.
        let start = Instant::now();
        assert_eq!(
            s.wait_for(Duration::from_millis(120), WaitStrategy::Block)
                .unwrap(),
            None
        );
        assert!(start.elapsed() >= Duration::from_millis(120));
    }
    env.finish();
}

/// Regression: iceoryx2 0.10's listener truncates a timeout to whole µs and a zero `timeval`
/// means "forever", so a sub-µs remainder of a timeout blocked the waiter indefinitely.
#[test]
fn sub_microsecond_timeouts_do_not_block_forever() {
    let env = TestEnv::new("us");
    {
        let t = Transport::open(&env.config("tiny")).unwrap();
        let _p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let start = Instant::now();
        for ns in [1, 300, 999, 1_000, 1_500, 200_000] {
            assert_eq!(
                s.wait_for(Duration::from_nanos(ns), WaitStrategy::Block)
                    .unwrap(),
                None
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(1),
            "{:?}",
            start.elapsed()
        );
    }
    env.finish();
}

/// Regression: iceoryx2 0.10's `Listener::timed_wait` relies on `SO_RCVTIMEO`, which this
/// kernel rounds up to scheduler ticks: a 1 ms timeout took ~8-10 ms, far too long for a 1 kHz
/// loop. Blocking waits now `ppoll` the listener socket.
#[test]
fn blocking_timeouts_are_honoured_to_the_millisecond() {
    let env = TestEnv::new("ms");
    {
        let t = Transport::open(&env.config("precise")).unwrap();
        let _p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let timeout = Duration::from_millis(1);
        let mut took: Vec<Duration> = (0..21)
            .map(|_| {
                let start = Instant::now();
                assert_eq!(s.wait_for(timeout, WaitStrategy::Block).unwrap(), None);
                start.elapsed()
            })
            .collect();
        took.sort();
        assert!(took[0] >= timeout, "returned early: {:?}", took[0]);
        assert!(took[10] < Duration::from_millis(4), "median {:?}", took[10]);
    }
    env.finish();
}

#[test]
fn wait_for_returns_a_queued_sample_at_once_and_in_order() {
    let env = TestEnv::new("q");
    {
        let t = Transport::open(&env.config("queued")).unwrap();
        let mut p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        for seq in 1..=2 {
            p.publish_with(|h| h.header.seq = seq).unwrap();
        }
        let start = Instant::now();
        let a = s
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap();
        let b = s
            .wait_for(Duration::from_secs(5), WaitStrategy::BusyPoll)
            .unwrap();
        assert!(start.elapsed() < Duration::from_secs(1));
        assert_eq!(a.map(|h| h.header.seq), Some(1));
        assert_eq!(b.map(|h| h.header.seq), Some(2));
        p.publish_with(|h| h.header.seq = 3).unwrap();
        p.publish_with(|h| h.header.seq = 4).unwrap();
        let latest = s
            .wait_latest(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap();
        assert_eq!(latest.map(|h| h.header.seq), Some(4));
        assert_eq!(s.dropped(), 1);
    }
    env.finish();
}

#[test]
fn blocking_wait_wakes_on_a_publish_from_another_node() {
    let env = TestEnv::new("wk");
    {
        let t = Transport::open(&env.config("waiter")).unwrap();
        let mut s = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let cfg = env.config("waker");
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let waker = std::thread::spawn(move || {
            let t = Transport::open(&cfg).unwrap();
            let mut p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
            ready_tx.send(()).unwrap();
            std::thread::sleep(Duration::from_millis(80));
            p.publish_with(|h| h.header.seq = 99).unwrap();
            // Keep the publisher alive until the sample was taken.
            std::thread::sleep(Duration::from_millis(200));
        });
        ready_rx.recv().unwrap();
        let start = Instant::now();
        let got = s
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap();
        let elapsed = start.elapsed();
        assert_eq!(got.map(|h| h.header.seq), Some(99));
        assert!(elapsed >= Duration::from_millis(50), "{elapsed:?}");
        assert!(elapsed < Duration::from_secs(2), "{elapsed:?}");
        waker.join().unwrap();
    }
    env.finish();
}

#[test]
fn invalid_qos_is_rejected_naming_topic_and_field() {
    let env = TestEnv::new("qs");
    {
        let t = Transport::open(&env.config("qos")).unwrap();
        let bad = PubSubQos {
            subscriber_max_buffer_size: 0,
            ..QOS
        };
        let err = t
            .publisher::<Heartbeat>(topics::HEARTBEAT, &bad)
            .unwrap_err();
        assert!(matches!(
            err,
            PublisherError::InvalidQos {
                field: "subscriber_max_buffer_size",
                ..
            }
        ));
        assert!(err.to_string().contains(topics::HEARTBEAT), "{err}");
        let bad = PubSubQos {
            history_size: 5,
            ..QOS
        };
        let err = t
            .subscriber::<Heartbeat>(topics::HEARTBEAT, &bad)
            .unwrap_err();
        assert!(matches!(
            err,
            SubscriberError::InvalidQos {
                field: "history_size",
                value: 5,
                ..
            }
        ));
        let err = t.publisher::<Heartbeat>("", &QOS).unwrap_err();
        assert!(matches!(err, PublisherError::InvalidTopic { .. }), "{err}");
    }
    env.finish();
}

#[test]
fn a_topic_opened_with_another_type_or_overflow_policy_is_refused() {
    let env = TestEnv::new("ty");
    {
        let t = Transport::open(&env.config("types")).unwrap();
        let _p = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let err = t
            .subscriber::<SensorSample>(topics::HEARTBEAT, &QOS)
            .unwrap_err();
        assert_eq!(
            err,
            SubscriberError::Service {
                topic: topics::HEARTBEAT,
                source: PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::IncompatibleTypes
                ),
            }
        );
        let lossless = PubSubQos {
            enable_safe_overflow: false,
            ..QOS
        };
        let err = t
            .subscriber::<Heartbeat>(topics::HEARTBEAT, &lossless)
            .unwrap_err();
        assert!(
            matches!(
                err,
                SubscriberError::Service {
                    source: PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                        PublishSubscribeOpenError::IncompatibleOverflowBehavior
                    ),
                    ..
                }
            ),
            "{err}"
        );
    }
    env.finish();
}

#[test]
fn a_service_with_another_layout_hash_is_refused() {
    use iceoryx2::prelude::*;
    let env = TestEnv::new("lh");
    {
        let t = Transport::open(&env.config("layout")).unwrap();
        // A process built against another wire layout, simulated with raw iceoryx2.
        let node = NodeBuilder::new()
            .config(t.iceoryx_config())
            .create::<ipc::Service>()
            .unwrap();
        let _foreign = node
            .service_builder(&topics::HEARTBEAT.try_into().unwrap())
            .publish_subscribe::<Heartbeat>()
            .max_publishers(8)
            .max_subscribers(8)
            .subscriber_max_buffer_size(4)
            .max_nodes(16)
            .create_with_attributes(
                &AttributeSpecifier::new()
                    .define(
                        &LAYOUT_ATTRIBUTE_KEY.try_into().unwrap(),
                        &"00000000deadbeef".try_into().unwrap(),
                    )
                    .unwrap(),
            )
            .unwrap();
        let err = t
            .subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS)
            .unwrap_err();
        assert_eq!(
            err,
            SubscriberError::Service {
                topic: topics::HEARTBEAT,
                source: PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::IncompatibleAttributes
                ),
            }
        );
    }
    env.finish();
}

#[test]
fn processes_with_different_prefixes_are_isolated() {
    let a = TestEnv::new("ia");
    let b = TestEnv::new("ib");
    {
        let ta = Transport::open(&a.config("a")).unwrap();
        let tb = Transport::open(&b.config("b")).unwrap();
        let mut p = ta.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut s = tb.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        assert_eq!(p.subscriber_count(), 0);
        assert_eq!(s.publisher_count(), 0);
        p.publish_with(|h| h.header.seq = 1).unwrap();
        assert_eq!(s.try_receive().unwrap(), None);
        assert_eq!(ta.nodes().unwrap().len(), 1);
        assert!(ta.nodes().unwrap()[0].is_self);
        assert!(ta.is_node_alive("a").unwrap());
        assert!(!ta.is_node_alive("b").unwrap());
    }
    a.finish();
    b.finish();
}

#[test]
fn transport_wait_sleeps_the_cycle() {
    let env = TestEnv::new("tw");
    {
        let t = Transport::open(&env.config("cycle")).unwrap();
        let start = Instant::now();
        for _ in 0..5 {
            t.wait(Duration::from_millis(4)).unwrap();
        }
        assert!(start.elapsed() >= Duration::from_millis(20));
        let deadline = Instant::now() + Duration::from_millis(10);
        t.wait_until(deadline).unwrap();
        assert!(Instant::now() >= deadline);
        // A deadline in the past returns at once.
        let start = Instant::now();
        t.wait_until(start - Duration::from_millis(1)).unwrap();
        assert!(start.elapsed() < Duration::from_millis(50));
        assert!(!t.stop_requested());
    }
    env.finish();
}

/// A pre-waking wait picks up a periodic sample by polling, and a sample that comes earlier
/// than predicted still ends the wait at once (its first phase blocks on the listener).
#[test]
fn a_prewake_wait_gets_periodic_and_early_samples() {
    let env = TestEnv::new("pw");
    {
        let t = Transport::open(&env.config("prewake")).unwrap();
        let mut s = t.subscriber::<SensorSample>(topics::SENSOR, &QOS).unwrap();
        let publisher_config = env.config("prewake_pub");
        let strategy = WaitStrategy::PreWake {
            period: Duration::from_millis(20),
            lead: Duration::from_millis(5),
            poll: Duration::from_millis(5),
        };
        // Before any sample it blocks like Block: times out.
        assert_eq!(
            s.wait_for(Duration::from_millis(2), strategy).unwrap(),
            None
        );
        std::thread::scope(|scope| {
            let publisher = scope.spawn(move || {
                // Publishers are not Send: this thread has a node of its own.
                let t = Transport::open(&publisher_config).unwrap();
                let mut p = t.publisher::<SensorSample>(topics::SENSOR, &QOS).unwrap();
                for (k, delay_ms) in [(1u64, 0u64), (2, 20), (3, 3)] {
                    std::thread::sleep(Duration::from_millis(delay_ms));
                    let mut m = SensorSample::default();
                    m.header.seq = k;
                    p.publish(&m).unwrap();
                }
            });
            let got = s
                .wait_for(Duration::from_secs(2), strategy)
                .unwrap()
                .unwrap();
            assert_eq!(got.header.seq, 1);
            // On time (20 ms later): found by the poll phase or the listener, either way it
            // arrives within a few ms of its publication.
            let got = s
                .wait_for(Duration::from_secs(2), strategy)
                .unwrap()
                .unwrap();
            assert_eq!(got.header.seq, 2);
            let late = monotonic_ns().saturating_sub(got.header.wall_ns);
            assert!(late < 5_000_000, "on-time sample picked up {late} ns late");
            // Early (3 ms after, while the wait expects it 20 ms after): wakes at once.
            let start = Instant::now();
            let got = s
                .wait_for(Duration::from_secs(2), strategy)
                .unwrap()
                .unwrap();
            assert_eq!(got.header.seq, 3);
            let late = monotonic_ns().saturating_sub(got.header.wall_ns);
            assert!(late < 5_000_000, "early sample picked up {late} ns late");
            assert!(start.elapsed() < Duration::from_millis(15));
            publisher.join().unwrap();
        });
        // Nothing more: the wait ends at its timeout.
        let start = Instant::now();
        assert_eq!(
            s.wait_for(Duration::from_millis(30), strategy).unwrap(),
            None
        );
        assert!(start.elapsed() >= Duration::from_millis(30));
    }
    env.finish();
}

/// A polled subscriber gets every sample without a listener; its waits poll.
#[test]
fn a_polled_subscriber_gets_every_sample_and_waits_by_polling() {
    let env = TestEnv::new("po");
    {
        let t = Transport::open(&env.config("polled")).unwrap();
        let mut p = t.publisher::<SensorSample>(topics::SENSOR, &QOS).unwrap();
        let mut s = t
            .polled_subscriber::<SensorSample>(topics::SENSOR, &QOS)
            .unwrap();
        let publisher_config = env.config("polled_pub");
        assert_eq!(p.subscriber_count(), 1);
        for k in 1..=3 {
            let mut m = SensorSample::default();
            m.header.seq = k;
            p.publish(&m).unwrap();
        }
        for k in 1..=3 {
            assert_eq!(s.try_receive().unwrap().unwrap().header.seq, k);
        }
        let start = Instant::now();
        assert_eq!(
            s.wait_for(Duration::from_millis(5), WaitStrategy::Block)
                .unwrap(),
            None
        );
        assert!(start.elapsed() >= Duration::from_millis(5));
        std::thread::scope(|scope| {
            scope.spawn(move || {
                let t = Transport::open(&publisher_config).unwrap();
                let mut p = t.publisher::<SensorSample>(topics::SENSOR, &QOS).unwrap();
                std::thread::sleep(Duration::from_millis(3));
                p.publish(&SensorSample::default()).unwrap();
            });
            let got = s
                .wait_for(Duration::from_secs(1), WaitStrategy::Block)
                .unwrap();
            assert!(got.is_some());
        });
    }
    env.finish();
}

/// `--wait timed`: the input subscriber has no listener; a sample on time is picked up by the
/// poll, a late one by the retries, an early one at the latest when the timer ends, and a
/// wait without a sample ends at its timeout. A subscriber with a listener stays one under
/// the same transport, and the strategy falls back to a pre-wake there.
#[test]
fn a_timed_wait_needs_no_notification_and_gets_on_time_late_and_early_samples() {
    let env = TestEnv::new("tw");
    {
        let strategy = WaitStrategy::Timed {
            period: Duration::from_millis(20),
            lead: Duration::from_millis(2),
            poll: Duration::from_millis(2),
        };
        let t = Transport::open(&env.config("timed").with_wait(strategy)).unwrap();
        let mut s = t
            .input_subscriber::<SensorSample>(topics::SENSOR, &QOS)
            .unwrap();
        assert!(s.is_polled(), "no listener under --wait timed");
        let listening = t.subscriber::<SensorSample>(topics::SENSOR, &QOS).unwrap();
        assert!(!listening.is_polled());
        drop(listening);
        let plain = Transport::open(&env.config("plain")).unwrap();
        let blocking = plain
            .input_subscriber::<SensorSample>(topics::SENSOR, &QOS)
            .unwrap();
        assert!(!blocking.is_polled(), "a listener under --wait block");
        drop(blocking);
        // Before any sample: the retries run until the timeout.
        let start = Instant::now();
        assert_eq!(
            s.wait_for(Duration::from_millis(3), strategy).unwrap(),
            None
        );
        assert!(start.elapsed() >= Duration::from_millis(3));
        let publisher_config = env.config("timed_pub");
        std::thread::scope(|scope| {
            let publisher = scope.spawn(move || {
                let t = Transport::open(&publisher_config).unwrap();
                let mut p = t.publisher::<SensorSample>(topics::SENSOR, &QOS).unwrap();
                // On time (20 ms), late (60 ms), early (5 ms after the late one).
                for (k, delay_ms) in [(1u64, 0u64), (2, 20), (3, 60), (4, 5)] {
                    std::thread::sleep(Duration::from_millis(delay_ms));
                    let mut m = SensorSample::default();
                    m.header.seq = k;
                    p.publish(&m).unwrap();
                }
            });
            let mut pick_up = |seq| {
                let got = s
                    .wait_for(Duration::from_secs(2), strategy)
                    .unwrap()
                    .unwrap();
                assert_eq!(got.header.seq, seq);
                (
                    monotonic_ns().saturating_sub(got.header.wall_ns),
                    got.header.wall_ns,
                )
            };
            let (_, first) = pick_up(1);
            let (late, _) = pick_up(2);
            assert!(late < 5_000_000, "on-time sample picked up {late} ns late");
            let (late, _) = pick_up(3);
            assert!(late < 5_000_000, "late sample picked up {late} ns late");
            // Early: one late sample keeps the schedule's phase (`Schedule`), so the wait
            // sleeps until `lead` before the schedule's next tick after the late sample — 100 ms
            // after sample 1, however late the publisher's sleeps made samples 2 and 3 — and
            // then finds the early sample at once. (Until 2026-12-18 this measured from sample
            // 3's publication, as if it had re-anchored the schedule: it failed once in CI when
            // the publisher's sleep overshot by more than 1 ms.) Should that overshoot make
            // sample 2 late too (over a sixteenth of the period), the two in a row re-anchor
            // at sample 3 instead, which wakes later still: the bound below holds either way.
            let (late, _) = pick_up(4);
            let asleep_until = first + 100_000_000 - 2_000_000;
            assert!(
                late < 20_000_000,
                "early sample picked up {late} ns after publication"
            );
            // 0.1 ms for the wait's conversion between `Instant` and the stamps' clock.
            let now = monotonic_ns() + 100_000;
            assert!(
                now >= asleep_until,
                "woke {} ns before the schedule's tick less the lead",
                asleep_until - now
            );
            publisher.join().unwrap();
        });
        // Nothing more: the wait ends at its timeout.
        let start = Instant::now();
        assert_eq!(
            s.wait_for(Duration::from_millis(30), strategy).unwrap(),
            None
        );
        assert!(start.elapsed() >= Duration::from_millis(30));
    }
    env.finish();
}
