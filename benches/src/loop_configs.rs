//! The configurations the full-loop benchmark ([`crate::full_loop`]) measures: per process its
//! CPU, SCHED_FIFO priority, memory lock and wait strategy ([`RtSpec`]), the placements of the
//! three loop processes on the two CPUs, with or without a CPU hog or the bridge
//! ([`standard_configs`]), each compared with the floor in the same placement.

use std::collections::BTreeMap;
use std::time::Duration;

use aerobot_process::RtConfig;
use serde::{Deserialize, Serialize};

use crate::full_loop::{LOOP_PROCESSES, PERIOD_NS};

/// One configuration of the full loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopConfig {
    /// Short name (folder and table row).
    pub name: String,
    /// What it shows.
    pub description: String,
    /// Real-time settings per process (absent: none).
    pub rt: BTreeMap<String, RtSpec>,
    /// CPU of a spinning SCHED_OTHER hog during the run.
    pub hog_cpu: Option<usize>,
    /// `aerobot-launch run --no-rt`: without `[rt.*]` tables, no default placement either.
    #[serde(default)]
    pub no_rt: bool,
    /// Not the stack: the floor chain ([`crate::floor`]) with these settings.
    #[serde(default)]
    pub floor: bool,
    /// Also run `aerobot-bridge` (a `[bridge]` table), forwarding every sample of every
    /// forwardable topic ([`BENCH_BRIDGE`]): the loop with and without the bridge.
    #[serde(default)]
    pub bridge: bool,
}

/// The `[bridge]` table of the `bridge` configurations: every forwardable topic, every
/// sample (1 kHz), listening on an ephemeral loopback port. Nobody subscribes, so Zenoh
/// drops the puts after the bridge has drained, encoded and handed them over: the bridge's
/// own cost on the host is all there, the network's is not.
pub const BENCH_BRIDGE: &str = "topics = [\"estimate\", \"controller_status\", \"heartbeat\", \"sensor\"]\nrate_hz = 1000.0\naccept = []\nlisten = [\"tcp/127.0.0.1:0\"]\n";

/// Real-time settings of one process, as in the scenario table.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtSpec {
    /// CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority.
    pub fifo: Option<i32>,
    /// mlockall.
    pub mlock: bool,
    /// How it waits for its samples (loop processes; absent: the process's default, block).
    #[serde(default)]
    pub wait: Option<Wait>,
}

/// `[rt.<process>] wait`: the `--wait` of a loop process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wait {
    /// Sleep until the notification.
    Block,
    /// Block until shortly before the next sample is due, then poll.
    Prewake,
    /// No notification: sleep on the clock until shortly before the next sample is due, then
    /// poll; the physics takes its commands once per tick.
    Timed,
}

impl Wait {
    /// The `--wait` value.
    pub fn name(self) -> &'static str {
        match self {
            Wait::Block => "block",
            Wait::Prewake => "prewake",
            Wait::Timed => "timed",
        }
    }

    /// The transport's strategy (the services' defaults for a pre-wake).
    pub fn strategy(self) -> aerobot_transport::WaitStrategy {
        match self {
            Wait::Block => aerobot_transport::WaitStrategy::Block,
            Wait::Prewake => aerobot_transport::WaitStrategy::PreWake {
                period: Duration::from_nanos(PERIOD_NS),
                lead: Duration::from_micros(PREWAKE_LEAD_US),
                poll: Duration::from_micros(PREWAKE_POLL_US),
            },
            Wait::Timed => aerobot_transport::WaitStrategy::Timed {
                period: Duration::from_nanos(PERIOD_NS),
                lead: Duration::from_micros(PREWAKE_LEAD_US),
                poll: Duration::from_micros(PREWAKE_POLL_US),
            },
        }
    }
}

/// The services' default `--prewake-lead-us` (`aerobot_service::PREWAKE_LEAD_US`).
pub const PREWAKE_LEAD_US: u64 = 20;
/// The services' default `--prewake-poll-us`.
pub const PREWAKE_POLL_US: u64 = 100;

impl RtSpec {
    /// The `AEROBOT_RT` string.
    pub fn env_value(&self) -> String {
        aerobot_process::format_rt(&self.as_rt_config())
    }

    /// As [`RtConfig`].
    pub fn as_rt_config(&self) -> RtConfig {
        RtConfig {
            cpu: self.cpu,
            fifo_priority: self.fifo,
            lock_memory: self.mlock,
        }
    }
}

/// The CPU the loop runs on in the standard configurations.
pub const LOOP_CPU: usize = 1;
/// The other CPU (recorder, planner, hog).
pub const OTHER_CPU: usize = 0;
/// SCHED_FIFO priority of the loop processes in the standard configurations.
pub const LOOP_FIFO: i32 = 80;

fn config(
    name: &str,
    description: &str,
    placement: &[(&str, usize)],
    fifo: bool,
    hog: Option<usize>,
) -> LoopConfig {
    let mut rt = BTreeMap::new();
    for &(p, cpu) in placement {
        let is_loop = LOOP_PROCESSES.contains(&p);
        rt.insert(
            p.to_string(),
            RtSpec {
                cpu: Some(cpu),
                fifo: (fifo && is_loop).then_some(LOOP_FIFO),
                mlock: fifo && is_loop,
                wait: None,
            },
        );
    }
    LoopConfig {
        name: name.into(),
        description: description.into(),
        rt,
        hog_cpu: hog,
        no_rt: false,
        floor: false,
        bridge: false,
    }
}

/// The whole loop on one CPU, SCHED_FIFO + mlock, physics on top (82) and blocking, the
/// estimator (81) and the controller (80) pre-waking: a poller never holds the CPU that the
/// sample it waits for needs (the physics preempts both, the estimator the controller), and
/// no wake-up crosses CPUs. Recorder and planner on the other CPU.
fn split_prewake(name: &str, description: &str, floor: bool) -> LoopConfig {
    split_chain(name, description, Wait::Block, Wait::Prewake, floor)
}

/// The loop on one CPU, SCHED_FIFO + mlock with the priorities falling along the chain
/// (physics 82, estimator 81, controller 80): the physics waiting with `physics`, the
/// estimator and the controller with `consumers`. Recorder and planner on the other CPU.
fn split_chain(
    name: &str,
    description: &str,
    physics: Wait,
    consumers: Wait,
    floor: bool,
) -> LoopConfig {
    let loop_rt = |fifo, wait| RtSpec {
        cpu: Some(LOOP_CPU),
        fifo: Some(fifo),
        mlock: true,
        wait: Some(wait),
    };
    let mut rt = BTreeMap::new();
    rt.insert("physics".to_string(), loop_rt(LOOP_FIFO + 2, physics));
    rt.insert("estimator".to_string(), loop_rt(LOOP_FIFO + 1, consumers));
    rt.insert("controller".to_string(), loop_rt(LOOP_FIFO, consumers));
    placed(name, description, rt, floor)
}

/// The configuration of the loop's placement `rt`, with recorder and planner on the other
/// CPU unless it is the `floor` (which runs neither).
fn placed(
    name: &str,
    description: &str,
    mut rt: BTreeMap<String, RtSpec>,
    floor: bool,
) -> LoopConfig {
    if !floor {
        let other = RtSpec {
            cpu: Some(OTHER_CPU),
            ..RtSpec::default()
        };
        rt.insert("planner".to_string(), other);
        rt.insert("record".to_string(), other);
    }
    LoopConfig {
        name: name.into(),
        description: description.into(),
        rt,
        hog_cpu: None,
        no_rt: false,
        floor,
        bridge: false,
    }
}

/// Physics on the other CPU, estimator (above the controller) and controller on the loop CPU,
/// all three SCHED_FIFO + mlock with `wait`; recorder and planner on the other CPU.
fn cross_placement(name: &str, description: &str, wait: Wait, floor: bool) -> LoopConfig {
    let loop_rt = |cpu, fifo| RtSpec {
        cpu: Some(cpu),
        fifo: Some(fifo),
        mlock: true,
        wait: Some(wait),
    };
    let mut rt = BTreeMap::new();
    rt.insert("physics".to_string(), loop_rt(OTHER_CPU, LOOP_FIFO));
    rt.insert("estimator".to_string(), loop_rt(LOOP_CPU, LOOP_FIFO + 1));
    rt.insert("controller".to_string(), loop_rt(LOOP_CPU, LOOP_FIFO));
    placed(name, description, rt, floor)
}

/// The standard configurations, in run order. `default` is what the stack does without any
/// setting (unpinned, SCHED_OTHER).
pub fn standard_configs() -> Vec<LoopConfig> {
    let (l, o) = (LOOP_CPU, OTHER_CPU);
    let one = [
        ("physics", l),
        ("estimator", l),
        ("controller", l),
        ("planner", l),
        ("record", l),
    ];
    let split = [
        ("physics", l),
        ("estimator", l),
        ("controller", l),
        ("planner", o),
        ("record", o),
    ];
    let cross = [
        ("physics", o),
        ("estimator", l),
        ("controller", l),
        ("planner", o),
        ("record", o),
    ];
    vec![
        split_chain(
            "floor",
            "the floor: the same chain over the same transport, each process only its pure compute (no heartbeat, watchdog, logging, recorder, planner process), placed and waiting as `split-fifo-timed` (the default)",
            Wait::Timed,
            Wait::Timed,
            true,
        ),
        LoopConfig {
            name: "floor-block".into(),
            description: "the floor placed and waiting as `split-fifo` (blocking waits; the default until 2026-12-17)".into(),
            floor: true,
            ..config("floor-block", "", &split[..3], true, None)
        },
        cross_placement(
            "floor-cross-prewake",
            "the floor placed and waiting as `cross-fifo-prewake`",
            Wait::Prewake,
            true,
        ),
        LoopConfig {
            name: "default".into(),
            description: "no [rt.*] tables: the launcher's default placement (today: as `split-fifo-timed`)".into(),
            rt: BTreeMap::new(),
            hog_cpu: None,
            no_rt: false,
            floor: false,
            bridge: false,
        },
        LoopConfig {
            name: "default-bridge".into(),
            description: "`default` with `aerobot-bridge` forwarding estimate, controller status, heartbeat and sensor at every sample (1 kHz) to Zenoh".into(),
            rt: BTreeMap::new(),
            hog_cpu: None,
            no_rt: false,
            floor: false,
            bridge: true,
        },
        LoopConfig {
            name: "none".into(),
            description: "`--no-rt`: unpinned, SCHED_OTHER, blocking waits (the stack's default before the latency work)".into(),
            rt: BTreeMap::new(),
            hog_cpu: None,
            no_rt: true,
            floor: false,
            bridge: false,
        },
        config(
            "one-core",
            "every process on CPU 1, SCHED_OTHER",
            &one,
            false,
            None,
        ),
        config(
            "one-core-fifo",
            "every process on CPU 1; physics, estimator, controller SCHED_FIFO 80 + mlock",
            &one,
            true,
            None,
        ),
        config(
            "split",
            "loop (physics, estimator, controller) on CPU 1, recorder + planner on CPU 0",
            &split,
            false,
            None,
        ),
        config(
            "split-fifo",
            "split; the loop SCHED_FIFO 80 + mlock",
            &split,
            true,
            None,
        ),
        config(
            "split-hog",
            "split, SCHED_OTHER; a CPU hog on CPU 0",
            &split,
            false,
            Some(o),
        ),
        config(
            "split-fifo-hog",
            "split-fifo; a CPU hog on CPU 0",
            &split,
            true,
            Some(o),
        ),
        split_prewake(
            "split-fifo-prewake",
            "the loop on CPU 1, SCHED_FIFO + mlock: physics (82) blocking, estimator (81) and controller (80) `--wait prewake`; recorder + planner on CPU 0",
            false,
        ),
        split_prewake(
            "floor-split-prewake",
            "the floor placed and waiting as `split-fifo-prewake`",
            true,
        ),
        split_chain(
            "split-fifo-timed",
            "the default placement: the loop on CPU 1, SCHED_FIFO + mlock, priorities falling along the chain (physics 82, estimator 81, controller 80), all three `--wait timed`: no notification, the physics takes its commands once per tick; recorder + planner on CPU 0",
            Wait::Timed,
            Wait::Timed,
            false,
        ),

        cross_placement(
            "cross-fifo-prewake",
            "physics on CPU 0, estimator (FIFO 81) + controller (FIFO 80) on CPU 1, SCHED_FIFO + mlock, all three `--wait prewake`",
            Wait::Prewake,
            false,
        ),
        config(
            "cross-core-fifo",
            "physics on CPU 0, estimator + controller on CPU 1 (two cross-core wake-ups per tick); SCHED_FIFO 80 + mlock",
            &cross,
            true,
            None,
        ),
    ]
}
