//! Injected stalls: the loop CPU taken away for a set time, as the host takes it when it
//! stops the virtual CPU, to measure what one stall costs the loop and how fast it is back.
//!
//! A thread of the benchmark, pinned to the loop CPU at `SCHED_FIFO` 99 (above every loop
//! process), spins there for the stall's length at intervals drawn around a mean (so that
//! the stalls fall at every phase of the tick) and records when each began and ended. The
//! run's misses are then read against these known stalls with the same counterfactual rule
//! as the kernel trace's dark time ([`crate::kernel_trace::attribute`]): a miss is
//! explained by a stall when, without it, its answer would have been in time. Every miss
//! near a stall that this does not explain is the loop's own doing — its recovery — and the
//! latency in the window after each stall shows how long the chain takes to settle on the
//! physics' schedule again. Root only (`SCHED_FIFO`); the host's own stalls go on beside the
//! injected ones and are counted apart (misses far from any injected stall).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::kernel_trace::{Dark, Owed, Reading, TracedMiss};
use crate::stats::{LatencySummary, latency_histogram, record};

/// Priority of the stalling thread: above every loop process.
pub const STALL_PRIORITY: i32 = 99;
/// The first stall comes this long after the injector starts (past the launch, the first
/// plan and the physics' start-up handshake).
pub const FIRST_STALL_AFTER: Duration = Duration::from_secs(3);
/// The window after a stall's end in which the loop is judged recovering, ns: misses in it
/// (or in the stall) count as near the stall, and its latencies are reported apart.
pub const RECOVERY_WINDOW_NS: u64 = 50_000_000;
/// The stalls of a run, one `from_ns to_ns` line each (`CLOCK_MONOTONIC`), in its folder.
pub const STALLS_FILE: &str = "injected-stalls.txt";
/// Longest stall the injector accepts (RT throttling allows 950 ms per second; a longer
/// stall is no host's).
pub const MAX_STALL: Duration = Duration::from_millis(50);

/// What to inject.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StallPlan {
    /// Length of each stall.
    pub stall: Duration,
    /// Mean time from one stall's end to the next one's start (each drawn uniformly in
    /// 0.5–1.5 × this).
    pub every: Duration,
}

/// One injected stall (`CLOCK_MONOTONIC`, ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stall {
    /// When the spinning began.
    pub from_ns: u64,
    /// When it ended.
    pub to_ns: u64,
}

/// Why stalls could not be injected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StallError {
    /// The plan is out of range.
    #[error(
        "stall of {stall_us} µs every {every_ms} ms: expected a stall in (0, 50] ms and an interval of at least 10 × the stall"
    )]
    Plan {
        /// The stall asked for, µs.
        stall_us: u64,
        /// The interval asked for, ms.
        every_ms: u64,
    },
    /// The thread could not be placed (pinning or `SCHED_FIFO` refused: not root).
    #[error(
        "cannot place the stalling thread on CPU {cpu} at SCHED_FIFO {STALL_PRIORITY}: {reason}"
    )]
    Placement {
        /// The loop CPU.
        cpu: usize,
        /// What the kernel said.
        reason: String,
    },
    /// The thread panicked.
    #[error("the stalling thread panicked")]
    Panicked,
}

impl StallPlan {
    /// Checks the plan's bounds.
    pub fn validate(&self) -> Result<(), StallError> {
        if self.stall.is_zero() || self.stall > MAX_STALL || self.every < self.stall * 10 {
            return Err(StallError::Plan {
                stall_us: self.stall.as_micros() as u64,
                every_ms: self.every.as_millis() as u64,
            });
        }
        Ok(())
    }
}

/// The injector's thread, until [`StallInjector::finish`].
#[derive(Debug)]
pub struct StallInjector {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<Vec<Stall>, StallError>>>,
}

/// A small deterministic generator (xorshift64*) for the intervals: the same plan draws the
/// same intervals in every run.
fn next_unit(state: &mut u64) -> f64 {
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
}

/// Sleeps until `ns` (`CLOCK_MONOTONIC`) in slices that see `stop`; `false`: stopped.
fn sleep_until(ns: u64, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = aerobot_transport::monotonic_ns();
        if now >= ns {
            return true;
        }
        std::thread::sleep(Duration::from_nanos((ns - now).min(50_000_000)));
    }
}

impl StallInjector {
    /// Starts stalling `cpu` by `plan` after [`FIRST_STALL_AFTER`].
    pub fn start(cpu: usize, plan: StallPlan) -> Result<StallInjector, StallError> {
        plan.validate()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let (placed_tx, placed_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let outcome = crate::cpu::place_thread(cpu, Some(STALL_PRIORITY));
            let refused = outcome.warnings.join("; ");
            let _ = placed_tx.send(refused.clone());
            if !refused.is_empty() {
                return Err(StallError::Placement {
                    cpu,
                    reason: refused,
                });
            }
            let mut stalls = Vec::new();
            let mut rng = 0x9E37_79B9_7F4A_7C15_u64;
            let stall_ns = plan.stall.as_nanos() as u64;
            let every_ns = plan.every.as_nanos() as f64;
            let mut at = aerobot_transport::monotonic_ns() + FIRST_STALL_AFTER.as_nanos() as u64;
            while sleep_until(at, &flag) {
                let from_ns = aerobot_transport::monotonic_ns();
                let mut now = from_ns;
                while now - from_ns < stall_ns {
                    core::hint::spin_loop();
                    now = aerobot_transport::monotonic_ns();
                }
                stalls.push(Stall {
                    from_ns,
                    to_ns: now,
                });
                at = now + (every_ns * (0.5 + next_unit(&mut rng))) as u64;
            }
            Ok(stalls)
        });
        let injector = StallInjector {
            stop,
            thread: Some(thread),
        };
        match placed_rx.recv() {
            Ok(refused) if refused.is_empty() => Ok(injector),
            // Refused: the thread has returned its error; no message: it panicked.
            _ => Err(injector.finish().err().unwrap_or(StallError::Panicked)),
        }
    }

    /// Stops the injector; the stalls it made.
    pub fn finish(mut self) -> Result<Vec<Stall>, StallError> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| StallError::Panicked)?,
            None => Ok(Vec::new()),
        }
    }
}

impl Drop for StallInjector {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What the injected stalls cost a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StallRecovery {
    /// What was injected.
    pub plan: Option<StallPlan>,
    /// Stalls made.
    pub stalls: u64,
    /// Their mean length, µs (as measured by the spinning thread).
    pub stall_mean_us: f64,
    /// Misses of the running loop whose tick falls in a stall or its recovery window (from a
    /// period before the stall to [`RECOVERY_WINDOW_NS`] after it).
    pub misses_near: u64,
    /// Of them, explained by the stall ([`crate::kernel_trace::verdict`] with the stall as the
    /// loop CPU's dark time).
    pub explained: u64,
    /// Misses elsewhere: the host's own stalls, beside the injected ones.
    pub misses_elsewhere: u64,
    /// The host's own misses expected near a stall by chance: the misses elsewhere times the
    /// time near a stall over the time elsewhere (a miss near a stall that it does not explain
    /// may be one of these).
    #[serde(default)]
    pub chance_near: f64,
    /// The misses near a stall that it does not explain (at most
    /// [`crate::analysis::LATE_TICKS_KEPT`]): the loop's recovery, ours to mend.
    pub not_explained: Vec<TracedMiss>,
    /// End-to-end latency of the ticks published in a recovery window.
    pub e2e_after: LatencySummary,
    /// End-to-end latency of the other ticks.
    pub e2e_elsewhere: LatencySummary,
    /// Sensor → estimate latency of the ticks published in a recovery window.
    pub sensor_to_estimate_after: LatencySummary,
    /// Sensor → estimate latency of the other ticks.
    pub sensor_to_estimate_elsewhere: LatencySummary,
}

/// Reads a run's misses and latencies against the stalls injected on its loop CPU `cpu`.
#[allow(clippy::too_many_arguments)]
pub fn recovery(
    plan: StallPlan,
    stalls: &[Stall],
    cpu: u32,
    (sensor, estimate, command): (
        &[aerobot_msgs::SensorSample],
        &[aerobot_msgs::StateEstimate],
        &[aerobot_msgs::ActuatorCommand],
    ),
    loop_closed_seq: u64,
    deadline_ns: u64,
    e2e_p99_ns: u64,
) -> StallRecovery {
    let period = crate::full_loop::PERIOD_NS;
    let reading = Reading {
        dark: stalls
            .iter()
            .map(|s| Dark {
                cpu,
                from_ns: s.from_ns,
                to_ns: s.to_ns,
                owed: Owed::Running(0),
            })
            .collect(),
        covered: Some((0, u64::MAX)),
        preemptions: Vec::new(),
        preemptors: Default::default(),
    };
    // Stalls are in time order: the first whose recovery window has not ended by `t`.
    let next_stall = |t: u64| {
        let i = stalls.partition_point(|s| s.to_ns + RECOVERY_WINDOW_NS < t);
        stalls.get(i)
    };
    let near = |t: u64| next_stall(t).is_some_and(|s| t + period >= s.from_ns);
    let after = |t: u64| next_stall(t).is_some_and(|s| t >= s.to_ns);
    let mut out = StallRecovery {
        plan: Some(plan),
        stalls: stalls.len() as u64,
        stall_mean_us: if stalls.is_empty() {
            0.0
        } else {
            stalls.iter().map(|s| s.to_ns - s.from_ns).sum::<u64>() as f64 / stalls.len() as f64
                * 1e-3
        },
        ..StallRecovery::default()
    };
    let answers = crate::kernel_trace::first_answers(command);
    for m in crate::kernel_trace::miss_windows(sensor, loop_closed_seq) {
        if !near(m.tick_ns) {
            out.misses_elsewhere += m.count;
            continue;
        }
        out.misses_near += m.count;
        let answer = answers.get(&m.seq).copied();
        let (_, d, host) =
            crate::kernel_trace::verdict(&m, answer, &reading.dark, deadline_ns, e2e_p99_ns);
        if host {
            out.explained += m.count;
        } else if out.not_explained.len() < crate::analysis::LATE_TICKS_KEPT {
            out.not_explained.push(TracedMiss {
                seq: m.seq,
                sensor_wall_ns: m.tick_ns,
                answer_us: answer.map(|a| a.saturating_sub(m.tick_ns) as f64 * 1e-3),
                dark_us: d as f64 * 1e-3,
                traced: true,
                host_stall: false,
                preempted: None,
            });
        }
    }
    // The host's rate of misses elsewhere, over the time near the stalls.
    let walls = sensor
        .iter()
        .filter(|s| s.header.seq > loop_closed_seq)
        .map(|s| s.header.wall_ns);
    if let (Some(first), Some(last)) = (walls.clone().min(), walls.max()) {
        let near_ns: u64 = stalls
            .iter()
            .map(|s| {
                let from = s.from_ns.saturating_sub(period).max(first);
                let to = (s.to_ns + RECOVERY_WINDOW_NS).min(last);
                to.saturating_sub(from)
            })
            .sum();
        let elsewhere_ns = (last - first).saturating_sub(near_ns);
        if elsewhere_ns > 0 {
            out.chance_near = out.misses_elsewhere as f64 * near_ns as f64 / elsewhere_ns as f64;
        }
    }
    // Latencies by window, from the first answer to each sample after the loop closed.
    let mut by_seq: std::collections::HashMap<u64, u64> = std::collections::HashMap::new();
    for s in sensor.iter().filter(|s| s.header.seq > loop_closed_seq) {
        by_seq.entry(s.header.seq).or_insert(s.header.wall_ns);
    }
    let mut h = [(); 4].map(|_| latency_histogram());
    for (&seq, &answer) in &answers {
        if let Some(&w) = by_seq.get(&seq) {
            record(&mut h[usize::from(!after(w))], answer.saturating_sub(w));
        }
    }
    let mut seen = std::collections::HashSet::new();
    for e in estimate {
        let seq = e.header.source_seq;
        if let Some(&w) = by_seq.get(&seq)
            && seen.insert(seq)
        {
            record(
                &mut h[2 + usize::from(!after(w))],
                e.header.wall_ns.saturating_sub(w),
            );
        }
    }
    out.e2e_after = LatencySummary::of(&h[0]);
    out.e2e_elsewhere = LatencySummary::of(&h[1]);
    out.sensor_to_estimate_after = LatencySummary::of(&h[2]);
    out.sensor_to_estimate_elsewhere = LatencySummary::of(&h[3]);
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_msgs::{ActuatorCommand, Header, SensorSample, StateEstimate};

    const P: u64 = 1_000_000;
    const T0: u64 = 1_000_000_000;

    fn sensor(seq: u64, wall_ns: u64, missed: u64) -> SensorSample {
        SensorSample {
            header: Header {
                seq,
                wall_ns,
                ..Header::default()
            },
            missed_commands: missed,
            ..SensorSample::default()
        }
    }

    fn answer(source_seq: u64, wall_ns: u64) -> (StateEstimate, ActuatorCommand) {
        let h = |w| Header {
            seq: source_seq,
            source_seq,
            wall_ns: w,
            ..Header::default()
        };
        (
            StateEstimate {
                header: h(wall_ns - 20_000),
                ..StateEstimate::default()
            },
            ActuatorCommand {
                header: h(wall_ns),
                ..ActuatorCommand::default()
            },
        )
    }

    /// A 3 ms stall right after tick 100's sample: tick 100's answer comes after it (a miss the
    /// stall explains); tick 101's slot falls in the stall, its sample is published at the
    /// stall's end, already past its deadline (explained: its window holds the stall), and the
    /// physics restarts its schedule. One miss 12 ms after the stall, answered 0.9 ms after
    /// its tick with no stall in its window: the loop's own. One far later: the host's own.
    #[test]
    fn misses_are_read_against_the_injected_stalls() {
        let stall = Stall {
            from_ns: T0 + 100 * P + 20_000,
            to_ns: T0 + 103 * P + 20_000,
        };
        let mut sensors = Vec::new();
        let mut est = Vec::new();
        let mut cmd = Vec::new();
        let mut missed = 0;
        for seq in 1..400u64 {
            // After the stall: tick 101 at its end, then the physics restarts its schedule.
            let wall = match seq {
                ..=100 => T0 + seq * P + 10_000,
                101 => stall.to_ns + 10_000,
                _ => stall.to_ns + 30_000 + (seq - 102) * P,
            };
            match seq {
                101 => missed += 1, // tick 100's answer missed
                102 => missed += 1, // tick 101's
                114 => missed += 1, // tick 113's (no stall): the loop's own
                301 => missed += 1, // tick 300's: far from the stall
                _ => {}
            }
            sensors.push(sensor(seq, wall, missed));
            let latency = match seq {
                100 => stall.to_ns + 50_000 - wall,
                101 => 60_000,
                113 => 900_000,
                300 => 950_000,
                _ => 50_000,
            };
            let (e, c) = answer(seq, wall + latency);
            est.push(e);
            cmd.push(c);
        }
        let plan = StallPlan {
            stall: Duration::from_millis(3),
            every: Duration::from_secs(1),
        };
        let r = recovery(
            plan,
            &[stall],
            1,
            (&sensors, &est, &cmd),
            1,
            800_000,
            100_000,
        );
        assert_eq!(r.stalls, 1);
        assert!((r.stall_mean_us - 3000.0).abs() < 1e-9);
        assert_eq!(
            (r.misses_near, r.explained, r.misses_elsewhere),
            (3, 2, 1),
            "{r:?}"
        );
        assert_eq!(r.not_explained.len(), 1);
        assert_eq!(r.not_explained[0].seq, 113);
        // Near the stall: a period before it to 50 ms after, 54 ms of the span from tick 2 to
        // tick 399; the one miss elsewhere is spread over the rest.
        let span = (stall.to_ns + 30_000 + 297 * P) - (T0 + 2 * P + 10_000);
        let chance = 54e6 / (span as f64 - 54e6);
        assert!(
            (r.chance_near - chance).abs() < 1e-9,
            "{} vs {chance}",
            r.chance_near
        );
        // The 50 ms after the stall hold ticks 101..=152 (tick 113's 0.9 ms among them).
        assert_eq!(r.e2e_after.count, 51);
        assert_eq!(r.e2e_after.max_ns / 1000, 900);
        assert!(r.e2e_elsewhere.p50_ns.abs_diff(50_000) < 100);
        assert!(r.sensor_to_estimate_elsewhere.p50_ns.abs_diff(30_000) < 100);
    }

    #[test]
    fn a_plan_out_of_range_is_refused() {
        let bad = |stall_ms, every_ms| StallPlan {
            stall: Duration::from_millis(stall_ms),
            every: Duration::from_millis(every_ms),
        };
        assert!(bad(3, 1000).validate().is_ok());
        for (s, e) in [(0, 1000), (51, 10_000), (5, 49)] {
            let err = bad(s, e).validate().unwrap_err().to_string();
            assert!(err.contains("(0, 50] ms"), "{err}");
        }
    }

    #[test]
    fn intervals_are_uniform_in_half_to_one_and_a_half() {
        let mut rng = 0x9E37_79B9_7F4A_7C15_u64;
        let draws: Vec<f64> = (0..10_000).map(|_| next_unit(&mut rng)).collect();
        assert!(draws.iter().all(|u| (0.0..1.0).contains(u)));
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
    }
}
