//! Two-process behaviour: ping-pong through events, SIGINT/SIGTERM stops, SIGKILL cleanup.
//!
//! The test binary re-executes itself as the child: `child_entry` (ignored in normal runs)
//! dispatches on `AEROBOT_TEST_CHILD_ROLE`.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use aerobot_msgs::*;
use aerobot_transport::*;
use common::TestEnv;
use iceoryx2_bb_posix::process::{Process, ProcessId};
use iceoryx2_bb_posix::signal::Signal;

const ROLE: &str = "AEROBOT_TEST_CHILD_ROLE";
const CHILD_PREFIX: &str = "AEROBOT_TEST_CHILD_PREFIX";
const CHILD_STRATEGY: &str = "AEROBOT_TEST_CHILD_STRATEGY";

const PING: &str = "test/ping";
const PONG: &str = "test/pong";
const IDLE: &str = "test/idle";
const VICTIM: &str = "test/victim";
const N_PING: u64 = 1000;

const QOS: PubSubQos = PubSubQos {
    max_publishers: 8,
    max_subscribers: 8,
    subscriber_max_buffer_size: 4,
    history_size: 0,
    enable_safe_overflow: true,
    max_nodes: 16,
};

fn strategy_name(s: WaitStrategy) -> &'static str {
    s.name()
}

fn strategy_from_name(s: &str) -> WaitStrategy {
    match s {
        "block" => WaitStrategy::Block,
        "spin" => WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(200),
        },
        "busy" => WaitStrategy::BusyPoll,
        // Pings come back to back, far earlier than the 1 ms period predicts: every answer
        // ends the first (blocking) phase.
        "prewake" => WaitStrategy::PreWake {
            period: Duration::from_millis(1),
            lead: Duration::from_micros(20),
            poll: Duration::from_micros(100),
        },
        // A sample is due every 1 ms; none ever comes on the idle topic, so the wait
        // retries every 100 µs, then every 1 ms.
        "timed" => WaitStrategy::Timed {
            period: Duration::from_millis(1),
            lead: Duration::from_micros(20),
            poll: Duration::from_micros(100),
        },
        other => panic!("unknown strategy {other}"),
    }
}

/// A child process running one role, with its stdout lines forwarded to a channel.
struct ChildProc {
    child: Child,
    lines: Receiver<String>,
}

impl ChildProc {
    fn spawn(role: &str, env: &TestEnv, strategy: WaitStrategy) -> Self {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "child_entry",
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(ROLE, role)
            .env(CHILD_PREFIX, &env.prefix)
            .env(CHILD_STRATEGY, strategy_name(strategy))
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self { child, lines }
    }

    fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Waits for the line `want` printed by the child.
    fn expect_line(&self, want: &str, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                // libtest prints "test child_entry ... " without a newline before the output.
                Ok(line) if line.trim_end().ends_with(want) => return,
                Ok(_) => continue,
                Err(e) => panic!("child never printed {want:?}: {e}"),
            }
        }
    }

    fn signal(&self, signal: Signal) {
        Process::from_pid(ProcessId::new(self.pid()))
            .send_signal(signal)
            .unwrap();
    }

    /// Waits for the child to exit; kills it and panics after `timeout`.
    fn wait_exit(&mut self, timeout: Duration) -> (ExitStatus, Duration) {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return (status, start.elapsed());
            }
            if start.elapsed() > timeout {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("child {} did not exit within {timeout:?}", self.pid());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for ChildProc {
    /// A failing test must not leave its child running.
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

// ------------------------------------------------------------------------------------------
// Child side.

#[test]
#[ignore = "entry point of the child processes spawned by the other tests of this file"]
fn child_entry() {
    let role = std::env::var(ROLE).unwrap();
    let env = TestEnv::with_prefix(&std::env::var(CHILD_PREFIX).unwrap());
    let strategy = strategy_from_name(&std::env::var(CHILD_STRATEGY).unwrap());
    match role.as_str() {
        "pong" => child_pong(&env, strategy),
        "block_wait" => child_block_wait(&env, strategy),
        "cycle_wait" => child_cycle_wait(&env),
        "victim" => child_victim(&env),
        other => panic!("unknown child role {other}"),
    }
}

/// Answers every ping with a pong carrying `source_seq = ping.seq`.
fn child_pong(env: &TestEnv, strategy: WaitStrategy) {
    let t = Transport::open(&env.config("pong")).unwrap();
    let mut ping = t.subscriber::<SensorSample>(PING, &QOS).unwrap();
    let mut pong = t.publisher::<ActuatorCommand>(PONG, &QOS).unwrap();
    println!("READY");
    let mut expected = 1;
    while expected <= N_PING {
        let s = ping
            .wait_for(Duration::from_secs(10), strategy)
            .unwrap()
            .unwrap_or_else(|| panic!("no ping {expected} within 10 s"));
        assert_eq!(s.header.seq, expected, "ping lost or reordered");
        pong.publish_with(|c| {
            c.header.seq = s.header.seq;
            c.header.source_seq = s.header.seq;
            c.header.sim_time_ns = s.header.sim_time_ns;
            c.tau[0] = s.q[0];
        })
        .unwrap();
        expected += 1;
    }
    // Stay until the parent is done (it drops its ping publisher), so the last pong is read
    // while its publisher still exists.
    let deadline = Instant::now() + Duration::from_secs(10);
    while ping.has_publishers() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Blocks in `wait_for` on a topic nobody publishes; must end through SIGINT/SIGTERM.
fn child_block_wait(env: &TestEnv, strategy: WaitStrategy) {
    let t = Transport::open(&env.config("blocked")).unwrap();
    // A timed wait's subscriber has no listener: only the clock and the signal end it.
    let mut idle = if strategy.is_timed() {
        t.polled_subscriber::<Heartbeat>(IDLE, &QOS).unwrap()
    } else {
        t.subscriber::<Heartbeat>(IDLE, &QOS).unwrap()
    };
    println!("READY");
    match idle.wait_for(Duration::from_secs(60), strategy) {
        Err(WaitError::Interrupted) => println!("STOPPED"),
        other => panic!("expected Interrupted, got {other:?}"),
    }
    // Latched: later waits stop at once, too.
    assert_eq!(
        idle.wait_for(Duration::from_secs(60), strategy),
        Err(WaitError::Interrupted)
    );
    assert_eq!(t.wait(Duration::from_secs(60)), Err(Stop));
}

/// The canonical main loop: `while transport.wait(CYCLE).is_ok()`.
fn child_cycle_wait(env: &TestEnv) {
    let t = Transport::open(&env.config("cycler")).unwrap();
    let mut hb = t.publisher::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
    println!("READY");
    let mut cycles = 0u64;
    while t.wait(Duration::from_millis(10)).is_ok() {
        cycles += 1;
        hb.publish_with(|h| h.header.seq = cycles).unwrap();
    }
    assert!(cycles > 0);
    println!("STOPPED");
}

/// Holds a publisher and a subscriber until it is killed with SIGKILL.
fn child_victim(env: &TestEnv) {
    let t = Transport::open(&env.config("victim")).unwrap();
    let mut p = t.publisher::<Heartbeat>(VICTIM, &QOS).unwrap();
    let _s = t.subscriber::<Heartbeat>(IDLE, &QOS).unwrap();
    p.publish_with(|h| h.header.seq = 1).unwrap();
    println!("READY");
    while t.wait(Duration::from_millis(10)).is_ok() {}
    panic!("the victim is meant to be killed, not stopped");
}

// ------------------------------------------------------------------------------------------
// Parent side.

fn percentile(sorted: &[u64], p: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[test]
fn ping_pong_1000_samples_between_processes_with_every_strategy() {
    for strategy in [
        WaitStrategy::Block,
        strategy_from_name("spin"),
        WaitStrategy::BusyPoll,
        strategy_from_name("prewake"),
    ] {
        let env = TestEnv::new("pp");
        {
            let t = Transport::open(&env.config("ping")).unwrap();
            let mut ping = t.publisher::<SensorSample>(PING, &QOS).unwrap();
            let mut pong = t.subscriber::<ActuatorCommand>(PONG, &QOS).unwrap();
            let mut child = ChildProc::spawn("pong", &env, strategy);
            child.expect_line("READY", Duration::from_secs(20));
            assert_eq!(ping.subscriber_count(), 1);
            assert_eq!(pong.publisher_count(), 1);

            let mut rtt_ns = Vec::with_capacity(N_PING as usize);
            for seq in 1..=N_PING {
                let start = Instant::now();
                ping.publish_with(|s| {
                    s.header.seq = seq;
                    s.header.sim_time_ns = seq * 1_000_000;
                    s.q[0] = seq as f64;
                })
                .unwrap();
                let answer = pong
                    .wait_for(Duration::from_secs(5), strategy)
                    .unwrap()
                    .unwrap_or_else(|| panic!("{strategy:?}: no pong for ping {seq}"));
                rtt_ns.push(start.elapsed().as_nanos() as u64);
                assert_eq!(answer.header.source_seq, seq, "{strategy:?}");
                assert_eq!(answer.header.seq, seq);
                assert_eq!(answer.header.sim_time_ns, seq * 1_000_000);
                assert_eq!(answer.tau[0], seq as f64);
                assert!(answer.header.wall_ns > 0);
            }
            assert_eq!(pong.try_receive().unwrap(), None, "extra pong");
            assert_eq!(pong.received(), N_PING);
            assert_eq!(ping.published(), N_PING);
            drop(ping);
            let (status, _) = child.wait_exit(Duration::from_secs(20));
            assert!(status.success(), "{strategy:?}: child failed: {status}");

            rtt_ns.sort_unstable();
            println!(
                "ping-pong {:>5}: rtt p50 {:>6.1} us  p99 {:>6.1} us  max {:>7.1} us ({} samples)",
                strategy_name(strategy),
                percentile(&rtt_ns, 0.5) as f64 / 1e3,
                percentile(&rtt_ns, 0.99) as f64 / 1e3,
                percentile(&rtt_ns, 1.0) as f64 / 1e3,
                rtt_ns.len()
            );
        }
        env.finish();
    }
}

#[test]
fn sigterm_and_sigint_end_a_blocked_wait_for_with_exit_code_0() {
    let cases = [
        (Signal::Terminate, WaitStrategy::Block),
        (Signal::Interrupt, WaitStrategy::Block),
        (Signal::Interrupt, strategy_from_name("spin")),
        (Signal::Terminate, WaitStrategy::BusyPoll),
        // The timed waits: a stop must end their sleeps and polls without a notification.
        (Signal::Terminate, strategy_from_name("timed")),
        (Signal::Interrupt, strategy_from_name("prewake")),
    ];
    for (signal, strategy) in cases {
        let env = TestEnv::new("sg");
        let mut child = ChildProc::spawn("block_wait", &env, strategy);
        child.expect_line("READY", Duration::from_secs(20));
        // Let the child enter the wait.
        std::thread::sleep(Duration::from_millis(100));
        child.signal(signal);
        let (status, took) = child.wait_exit(Duration::from_secs(5));
        assert!(status.success(), "{signal:?}/{strategy:?}: {status}");
        child.expect_line("STOPPED", Duration::from_secs(1));
        assert!(
            took < Duration::from_secs(1),
            "{signal:?}/{strategy:?}: took {took:?} to stop"
        );
        println!(
            "{signal:?} / {:>5}: child exited 0 after {took:?}",
            strategy_name(strategy)
        );
        env.finish();
    }
}

#[test]
fn sigterm_ends_a_transport_wait_main_loop_with_exit_code_0() {
    let env = TestEnv::new("cy");
    {
        let t = Transport::open(&env.config("watch")).unwrap();
        let mut hb = t.subscriber::<Heartbeat>(topics::HEARTBEAT, &QOS).unwrap();
        let mut child = ChildProc::spawn("cycle_wait", &env, WaitStrategy::Block);
        child.expect_line("READY", Duration::from_secs(20));
        // The loop runs: heartbeats arrive.
        let h = hb
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap();
        assert!(h.is_some());
        child.signal(Signal::Terminate);
        let (status, took) = child.wait_exit(Duration::from_secs(5));
        assert!(status.success(), "{status}");
        child.expect_line("STOPPED", Duration::from_secs(1));
        assert!(took < Duration::from_secs(1), "took {took:?}");
        // The child left cleanly: its publisher is gone at once.
        assert!(!hb.has_publishers());
    }
    env.finish();
}

#[test]
fn stale_resources_of_a_killed_process_are_removed() {
    let env = TestEnv::new("k9");
    {
        let t = Transport::open(&env.config("survivor")).unwrap();
        let mut victim_sub = t.subscriber::<Heartbeat>(VICTIM, &QOS).unwrap();

        // 1. Launcher path: detect the dead node, then cleanup_stale().
        let mut child = ChildProc::spawn("victim", &env, WaitStrategy::Block);
        child.expect_line("READY", Duration::from_secs(20));
        assert_eq!(victim_sub.publisher_count(), 1);
        assert!(t.is_node_alive("victim").unwrap());
        assert!(t.dead_nodes().unwrap().is_empty());
        let pid = child.pid();
        child.child.kill().unwrap(); // SIGKILL: no chance to clean up
        child.child.wait().unwrap();

        let dead = t.dead_nodes().unwrap();
        assert_eq!(dead.len(), 1, "{dead:?}");
        assert_eq!(dead[0].name, "victim");
        assert_eq!(dead[0].pid, pid);
        assert!(!t.is_node_alive("victim").unwrap());
        // Its publisher is still registered until the cleanup.
        assert_eq!(victim_sub.publisher_count(), 1);
        let report = t.cleanup_stale();
        assert_eq!(
            report,
            CleanupReport {
                cleaned: 1,
                failed: 0
            }
        );
        assert!(t.dead_nodes().unwrap().is_empty());
        assert_eq!(victim_sub.publisher_count(), 0);
        assert_eq!(t.cleanup_stale(), CleanupReport::default());

        // 2. Restart path: the next Transport::open removes the remains by itself.
        let mut child = ChildProc::spawn("victim", &env, WaitStrategy::Block);
        child.expect_line("READY", Duration::from_secs(20));
        child.child.kill().unwrap();
        child.child.wait().unwrap();
        assert_eq!(t.dead_nodes().unwrap().len(), 1);
        let restarted = Transport::open(&env.config("victim")).unwrap();
        assert_eq!(restarted.startup_cleanup().cleaned, 1);
        assert!(t.dead_nodes().unwrap().is_empty());
        // The restarted process can serve the same topic again.
        let mut p = restarted.publisher::<Heartbeat>(VICTIM, &QOS).unwrap();
        assert_eq!(victim_sub.publisher_count(), 1);
        while victim_sub.try_receive().unwrap().is_some() {}
        p.publish_with(|h| h.header.seq = 77).unwrap();
        let got = victim_sub
            .wait_for(Duration::from_secs(5), WaitStrategy::Block)
            .unwrap();
        assert_eq!(got.map(|h| h.header.seq), Some(77));
    }
    // All of the killed children's shared memory and sockets are gone too.
    env.finish();
}
