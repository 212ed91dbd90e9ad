//! The shell over iceoryx2 in one process (a unique prefix per test): samples pass through
//! `next` without allocating (heartbeat beats included), idle waits beat `Degraded`, a physics that removes its node is
//! not a loss, a second shell of a name is refused and the ready
//! file's error names the flag and the file.
#![allow(clippy::unwrap_used)] // tests may unwrap

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, SensorSample, topics};
use aerobot_service::{
    Next, OnPhysicsLoss, Peer, ServiceArgs, Shell, ShellConfig, ShellOpenError, qos,
};
use aerobot_test_support::alloc::{Counting, allocations};
use aerobot_transport::{PeerStatus, Transport, TransportConfig};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn prefix(tag: &str) -> String {
    format!("sh{tag}{}_", std::process::id())
}

fn config(prefix: &str, name: &'static str) -> ShellConfig {
    let mut c =
        ShellConfig::new(name, &ServiceArgs::default()).with_heartbeat(ProcessId::Estimator);
    c.transport = c.transport.with_prefix(prefix);
    c
}

fn finish(prefix: &str) {
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
}

fn sample(seq: u64) -> SensorSample {
    let mut s = SensorSample::default();
    s.header.seq = seq;
    s.header.sim_time_ns = (seq - 1) * 1_000_000;
    s
}

#[test]
fn samples_pass_without_allocating_and_a_physics_that_leaves_is_not_a_loss() {
    let prefix = prefix("a");
    let observer = Transport::open(&TransportConfig::new("observer").with_prefix(&prefix)).unwrap();
    let mut beats = observer
        .subscriber::<Heartbeat>(topics::HEARTBEAT, &qos())
        .unwrap();
    let physics = Transport::open(&TransportConfig::new("physics").with_prefix(&prefix)).unwrap();
    let mut sensor_out = physics
        .publisher::<SensorSample>(topics::SENSOR, &qos())
        .unwrap();
    let mut shell = Shell::open(
        config(&prefix, "estimator"),
        [Peer::physics(OnPhysicsLoss::Exit)],
    )
    .unwrap();
    let mut sensor = shell.subscriber::<SensorSample>(topics::SENSOR).unwrap();

    // The first sample: the shell sees the physics alive (a node listing, which allocates).
    sensor_out.publish(&sample(1)).unwrap();
    assert_eq!(shell.next(&mut sensor).unwrap().unwrap().header.seq, 1);
    assert_eq!(shell.peer_status(0), PeerStatus::Alive);
    // Only the shell is counted. iceoryx2's publish allocates one Rc per loan (see the
    // transport's alloc_free test), so a heartbeat falling due (every 100 ms) may add one.
    let mut allocated = 0;
    let start = std::time::Instant::now();
    for k in 2..=300 {
        sensor_out.publish(&sample(k)).unwrap();
        let before = allocations();
        let s = shell.next(&mut sensor).unwrap();
        allocated += allocations() - before;
        assert_eq!(s.unwrap().header.seq, k);
    }
    let beats_due = start.elapsed().as_millis() as u64 / 100 + 1;
    assert!(
        allocated <= beats_due,
        "{allocated} allocations in 299 ticks ({beats_due} heartbeats due)"
    );

    // Idle for more than a heartbeat period: `Degraded` beats.
    for _ in 0..12 {
        assert_eq!(shell.next_or_idle(&mut sensor).unwrap(), Next::Idle);
    }
    // The physics ends its run and removes its node: logged, forgotten, no error.
    drop(sensor_out);
    drop(physics);
    for _ in 0..3 {
        assert_eq!(shell.next_or_idle(&mut sensor).unwrap(), Next::Idle);
    }
    assert_eq!(shell.peer_status(0), PeerStatus::NotSeen);

    // (Read while the shell lives: a sample is unreadable once its publisher is gone.)
    let mut states = Vec::new();
    while let Some(hb) = beats.try_receive().unwrap() {
        assert_eq!(hb.process, u32::from(ProcessId::Estimator));
        states.push(hb.state);
    }
    assert_eq!(
        states.first(),
        Some(&u32::from(ProcessState::Running)),
        "{states:?}"
    );
    assert!(
        states.contains(&u32::from(ProcessState::Degraded)),
        "{states:?}"
    );
    drop(sensor);
    drop(shell);
    drop(beats);
    drop(observer);
    finish(&prefix);
}

#[test]
fn a_second_shell_of_a_name_is_refused_and_the_ready_file_error_names_the_file() {
    let prefix = prefix("b");
    let dir = std::env::temp_dir().join(format!("{prefix}ready"));
    std::fs::create_dir_all(&dir).unwrap();
    let mut first = config(&prefix, "controller");
    first.ready_file = Some(dir.join("controller"));
    let shell = Shell::open(first, []).unwrap();
    shell.ready().unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("controller")).unwrap(),
        "ready\n"
    );
    let err = Shell::open(config(&prefix, "controller"), []).unwrap_err();
    assert!(matches!(err, ShellOpenError::Instance(_)), "{err}");
    assert!(err.to_string().contains("already running"), "{err}");

    let mut bad = config(&prefix, "estimator");
    bad.ready_file = Some(dir.join("no/such/dir/ready"));
    let other = Shell::open(bad, []).unwrap();
    let err = other.ready().unwrap_err().to_string();
    assert!(
        err.starts_with("--ready-file ") && err.contains("no/such/dir/ready"),
        "{err}"
    );
    drop(other);
    drop(shell);
    std::fs::remove_dir_all(&dir).unwrap();
    finish(&prefix);
}
