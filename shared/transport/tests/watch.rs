//! Watchdog helpers: peer liveness by node name and id, the single-instance check, heartbeats.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use std::time::{Duration, Instant};

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, topics};
use aerobot_transport::{
    HeartbeatPublisher, InstanceError, PeerStatus, PeerWatch, PubSubQos, Transport, WaitStrategy,
};
use common::TestEnv;

#[test]
fn peers_are_followed_by_name_and_id() {
    let env = TestEnv::new("pw");
    {
        let me = Transport::open(&env.config("watcher")).unwrap();
        let mut watch = PeerWatch::new(["peer", "other"], Duration::from_secs(60));
        let now = Instant::now;
        assert_eq!(watch.check(&me, now(), true).unwrap(), None);
        assert_eq!(watch.status(), &[PeerStatus::NotSeen; 2]);
        let peer = Transport::open(&env.config("peer")).unwrap();
        assert_eq!(watch.check(&me, now(), true).unwrap(), None);
        assert_eq!(watch.status()[0], PeerStatus::Alive);
        assert_eq!(
            me.peers_alive(&["peer", "other", "watcher"]).unwrap(),
            [true, false, true]
        );
        // Not due yet: no listing, same answer.
        drop(peer);
        assert_eq!(watch.check(&me, now(), false).unwrap(), None);
        // The peer exited (node removed): Left.
        assert_eq!(watch.check(&me, now(), true).unwrap(), Some(0));
        assert_eq!(watch.status()[0], PeerStatus::Left);
        // It comes back: Alive again.
        let again = Transport::open(&env.config("peer")).unwrap();
        assert_eq!(watch.check(&me, now(), true).unwrap(), None);
        assert_eq!(watch.status()[0], PeerStatus::Alive);
        // Replaced between two checks (another node id under the same name): noticed once.
        drop(again);
        let third = Transport::open(&env.config("peer")).unwrap();
        assert_eq!(watch.check(&me, now(), true).unwrap(), Some(0));
        assert_eq!(watch.status()[0], PeerStatus::Replaced);
        assert_eq!(watch.check(&me, now(), true).unwrap(), None);
        assert_eq!(watch.status()[0], PeerStatus::Alive);
        drop(third);
        watch.check(&me, now(), true).unwrap();
        watch.forget(0);
        assert_eq!(watch.status()[0], PeerStatus::NotSeen);
    }
    env.finish();
}

#[test]
fn a_second_node_of_the_same_name_is_refused() {
    let env = TestEnv::new("si");
    {
        let first = Transport::open(&env.config("estimator")).unwrap();
        first.ensure_single_instance().unwrap();
        let second = Transport::open(&env.config("estimator")).unwrap();
        let err = second.ensure_single_instance().unwrap_err();
        assert!(matches!(err, InstanceError::AlreadyRunning { .. }));
        assert_eq!(
            err.to_string(),
            format!(
                "another \"estimator\" process (pid {}) is already running with iceoryx2 prefix \"{}\": \
                 stop it first, or give this one its own AEROBOT_IOX_PREFIX",
                std::process::id(),
                env.prefix
            )
        );
        let other = Transport::open(&env.config("controller")).unwrap();
        other.ensure_single_instance().unwrap();
    }
    env.finish();
}

#[test]
fn heartbeats_are_published_at_their_period() {
    let env = TestEnv::new("hb");
    {
        let t = Transport::open(&env.config("beats")).unwrap();
        let qos = PubSubQos::stack();
        let mut sub = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &qos).unwrap();
        let period = Duration::from_millis(20);
        let mut hb = HeartbeatPublisher::new(&t, ProcessId::Estimator, period, &qos).unwrap();
        let start = Instant::now();
        assert!(
            hb.tick(start, 7, ProcessState::Running).unwrap(),
            "the first is due at once"
        );
        assert!(!hb.tick(start, 8, ProcessState::Running).unwrap());
        assert!(hb.tick(start + period, 9, ProcessState::Degraded).unwrap());
        hb.beat(10, ProcessState::Stopping).unwrap();
        let mut got = Vec::new();
        while let Some(b) = sub
            .wait_for(Duration::from_millis(50), WaitStrategy::Block)
            .unwrap()
        {
            got.push((b.header.seq, b.header.sim_time_ns, b.process, b.state));
            if got.len() == 3 {
                break;
            }
        }
        assert_eq!(
            got,
            vec![
                (
                    1,
                    7,
                    ProcessId::Estimator as u32,
                    ProcessState::Running as u32
                ),
                (
                    2,
                    9,
                    ProcessId::Estimator as u32,
                    ProcessState::Degraded as u32
                ),
                (
                    3,
                    10,
                    ProcessId::Estimator as u32,
                    ProcessState::Stopping as u32
                ),
            ]
        );
    }
    env.finish();
}
