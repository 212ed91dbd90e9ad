//! Latencies of the full 1 kHz loop from a recording's time stamps (pure: slices in, numbers
//! out).
//!
//! Every sample's `header.wall_ns` is `CLOCK_MONOTONIC` at its publication (stamped by the
//! transport), and `header.source_seq` links it to what it answers: an estimate to its sensor
//! sample, a command to the sensor sample it ultimately answers (the estimator forwards the
//! sensor seq), a sensor sample to the command physics applied during the tick before it.
//!
//! Hops: sensor → estimate (estimator wake-up + filter), estimate → command (controller
//! wake-up + solve), sensor → command (end to end, what the deadline is about), command →
//! physics (whether physics applied it in the tick it answers, and how much time was left
//! before physics' deadline). The command's receive time inside physics is not stamped; its
//! transport cost is the one-way latency of the transport benchmark.

use aerobot_msgs::{ActuatorCommand, ControllerStatus, SensorSample, StateEstimate, sensor_status};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use crate::stats::{LatencySummary, latency_histogram, record};

/// Histograms of one run (ns).
#[derive(Debug, Clone)]
pub struct LoopHistograms {
    /// Sensor publish → estimate publish.
    pub sensor_to_estimate: Histogram<u64>,
    /// Estimate publish → command publish.
    pub estimate_to_command: Histogram<u64>,
    /// Sensor publish → command publish (end to end).
    pub sensor_to_command: Histogram<u64>,
    /// Time left between the command's publication and physics' deadline (sensor publish +
    /// command timeout), for commands in time.
    pub command_slack: Histogram<u64>,
    /// Controller compute time (`ControllerStatus::solve_time_ns`).
    pub solve_time: Histogram<u64>,
    /// Sensor publish time − its tick's scheduled time (see [`analyze_loop`]).
    pub tick_lateness: Histogram<u64>,
    /// |interval between consecutive sensor samples − period|.
    pub period_jitter: Histogram<u64>,
}

/// Numbers of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LoopStats {
    /// Sensor samples in the recording (≈ ticks).
    pub ticks: u64,
    /// Sensor seq range covered `[first, last]`.
    pub seq_range: (u64, u64),
    /// Recorded sensor samples / seq range length (recorder drops make it < 1).
    pub recorded_fraction: f64,
    /// Wall time covered by the recording (first to last sensor sample), s.
    pub wall_s: f64,
    /// Sensor → estimate, ns.
    pub sensor_to_estimate: LatencySummary,
    /// Estimate → command, ns.
    pub estimate_to_command: LatencySummary,
    /// Sensor → command (end to end), ns.
    pub sensor_to_command: LatencySummary,
    /// Slack of in-time commands before physics' deadline, ns.
    pub command_slack: LatencySummary,
    /// Controller compute time, ns.
    pub solve_time: LatencySummary,
    /// Tick lateness, ns.
    pub tick_lateness: LatencySummary,
    /// Period jitter, ns.
    pub period_jitter: LatencySummary,
    /// Ticks physics counted without a fresh command (`missed_commands` of the last sample
    /// minus that of the first): the authoritative deadline-miss count.
    pub physics_missed: u64,
    /// Recorded sensor samples flagged `COMMAND_MISSING`.
    pub flagged_missing: u64,
    /// The first sample (seq > 1) not flagged `COMMAND_MISSING`: the chain's first answer in
    /// time. The misses before it are the start-up's (the first samples connect the ports and
    /// warm the nodes), not the running loop's.
    #[serde(default)]
    pub loop_closed_seq: u64,
    /// Of [`Self::physics_missed`], those before [`Self::loop_closed_seq`].
    #[serde(default)]
    pub startup_missed: u64,
    /// Tick 1 is physics' start-up handshake (`--first-answer-wait-ms`): its clock starts
    /// when the chain has answered it. That answer's latency (sensor 1 → its command, ns) is
    /// this, and is in none of the histograms; the tick schedule is replayed from tick 2.
    /// `None`: tick 1 not recorded, or not answered.
    #[serde(default)]
    pub first_answer_ns: Option<u64>,
    /// Recorded ticks whose command was published after the next tick's sensor sample (or
    /// not at all): "not in by the next tick" measured from the stamps.
    pub late_vs_next_tick: u64,
    /// Commands published after physics' deadline (the tick's scheduled time, replayed from
    /// the stamps, + command timeout).
    pub after_deadline: u64,
    /// Commands that physics applied in the tick they answer (next sensor sample's
    /// `source_seq` = the command's seq) / commands with a recorded next sample.
    pub applied_in_time_fraction: f64,
    /// Physics' `COMMAND_REJECTED` flags.
    pub rejected: u64,
    /// The first [`LATE_TICKS_KEPT`] ticks whose command came after physics' deadline or not
    /// at all, each taken apart by stage: where the time went.
    #[serde(default)]
    pub late_ticks: Vec<LateTick>,
}

/// How many [`LateTick`]s a run keeps.
pub const LATE_TICKS_KEPT: usize = 256;

/// One tick whose command missed physics' deadline, by stage (ns; `None`: no such sample
/// recorded).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LateTick {
    /// The sensor sample's seq.
    pub seq: u64,
    /// Its publication stamp (`CLOCK_MONOTONIC`, ns), to line it up with a kernel trace
    /// taken with `trace_clock` = `mono`.
    pub sensor_wall_ns: u64,
    /// Its publication − its scheduled tick (physics' own lateness).
    pub lateness_ns: u64,
    /// Sensor publish → estimate publish.
    pub sensor_to_estimate_ns: Option<u64>,
    /// Estimate publish → command publish.
    pub estimate_to_command_ns: Option<u64>,
    /// The controller's compute for it (`solve_time_ns`).
    pub solve_ns: Option<u64>,
}

/// Analyses one run. `period_ns` is the physics tick, `command_timeout_ns` physics' deadline
/// after each sensor publication (80 % of the period by default). Samples may come in any
/// order and with gaps (recorder drops); unmatched ones are skipped.
///
/// Tick lateness: physics schedules tick `k + 1` at tick `k`'s scheduled time + period and,
/// when it finds itself more than a period behind that (checked before it sleeps, right after
/// publishing sample `k`), restarts the schedule at now. The same rule is replayed on the
/// stamps: the first sample is on time (lateness 0); each later one is compared with the
/// previous scheduled time + period × (seq difference). A sample more than a period late is
/// either late on its tick (a stall in the physics' sleep: the physics is behind, so the next
/// sample comes at once, within half a period) or itself the restart (a stall between the
/// physics' publication and its sleep: the next one comes a period later); the one after a
/// sample late on its tick by more than two periods is the restart. A restart is scheduled at
/// its own publication. A sample before its expected time shows the replay behind the
/// physics (which never publishes before its tick) and moves the schedule to it.
///
/// Until 2026-12-18 a sample more than a period late was itself taken as the restart. The
/// physics keeps such a sample's tick (it was late out of its sleep: a stall) and restarts
/// the next one only past two periods, so the replay's schedule fell behind the physics' by
/// the stall for the rest of the run: the lateness and the deadline of every later tick came
/// out short by it (a tick 2.4 ms late reported 0.64 ms late, after a 1.76 ms stall).
pub fn analyze_loop(
    sensor: &[SensorSample],
    estimate: &[StateEstimate],
    command: &[ActuatorCommand],
    status: &[ControllerStatus],
    period_ns: u64,
    command_timeout_ns: u64,
) -> (LoopStats, LoopHistograms) {
    let mut h = LoopHistograms {
        sensor_to_estimate: latency_histogram(),
        estimate_to_command: latency_histogram(),
        sensor_to_command: latency_histogram(),
        command_slack: latency_histogram(),
        solve_time: latency_histogram(),
        tick_lateness: latency_histogram(),
        period_jitter: latency_histogram(),
    };
    let mut st = LoopStats::default();
    let mut sensors: Vec<&SensorSample> = sensor.iter().filter(|s| s.header.seq > 0).collect();
    sensors.sort_by_key(|s| s.header.seq);
    sensors.dedup_by_key(|s| s.header.seq);
    let (Some(first), Some(last)) = (sensors.first(), sensors.last()) else {
        return (st, h);
    };
    let (seq0, seq1) = (first.header.seq, last.header.seq);
    st.ticks = sensors.len() as u64;
    st.seq_range = (seq0, seq1);
    st.recorded_fraction = sensors.len() as f64 / (seq1 - seq0 + 1) as f64;
    st.wall_s = last.header.wall_ns.saturating_sub(first.header.wall_ns) as f64 * 1e-9;
    st.physics_missed = last.missed_commands.saturating_sub(first.missed_commands);

    // seq → sample index, dense over the range.
    let span = (seq1 - seq0 + 1) as usize;
    let mut by_seq: Vec<Option<&SensorSample>> = vec![None; span];
    for s in &sensors {
        by_seq[(s.header.seq - seq0) as usize] = Some(s);
    }
    let sensor_at = |seq: u64| -> Option<&SensorSample> {
        if seq < seq0 || seq > seq1 {
            None
        } else {
            by_seq[(seq - seq0) as usize]
        }
    };

    // Tick lateness and jitter, from the first tick after the handshake (tick 1).
    let after_handshake = usize::from(seq0 == 1 && sensors.len() > 1 && sensors[1].header.seq == 2);
    let mut sched = sensors[after_handshake].header.wall_ns;
    let mut prev = sensors[after_handshake];
    let mut prev_late = 0u64;
    let mut lateness_by_seq = vec![0u64; span];
    record(&mut h.tick_lateness, 0);
    for (i, s) in sensors.iter().enumerate().skip(after_handshake + 1) {
        let n = s.header.seq - prev.header.seq;
        let expected = sched + n * period_ns;
        let wall = s.header.wall_ns;
        let restarted = if n == 1 && prev_late > 2 * period_ns {
            true
        } else if wall > expected + period_ns {
            // A restart unless the next sample came at once (the physics behind).
            sensors.get(i + 1).is_none_or(|next| {
                next.header.seq != s.header.seq + 1 || next.header.wall_ns >= wall + period_ns / 2
            })
        } else {
            false
        };
        // Physics restarted its schedule, or the replay was behind it.
        sched = if restarted { wall } else { expected.min(wall) };
        let late = wall - sched;
        record(&mut h.tick_lateness, late);
        lateness_by_seq[(s.header.seq - seq0) as usize] = late;
        prev_late = late;
        if n == 1 {
            let dt = wall.saturating_sub(prev.header.wall_ns);
            record(&mut h.period_jitter, dt.abs_diff(period_ns));
        }
        prev = s;
    }
    if let Some(closed) = sensors
        .iter()
        .find(|s| s.header.seq > 1 && s.status_flags & sensor_status::COMMAND_MISSING == 0)
    {
        st.loop_closed_seq = closed.header.seq;
        st.startup_missed = closed.missed_commands.saturating_sub(first.missed_commands);
    }
    for s in &sensors {
        if s.status_flags & sensor_status::COMMAND_MISSING != 0 {
            st.flagged_missing += 1;
        }
        if s.status_flags & sensor_status::COMMAND_REJECTED != 0 {
            st.rejected += 1;
        }
    }

    // Estimates by the sensor seq they answer.
    let mut est_by_seq: Vec<Option<&StateEstimate>> = vec![None; span];
    for e in estimate {
        let q = e.header.source_seq;
        if let Some(s) = sensor_at(q) {
            record(
                &mut h.sensor_to_estimate,
                e.header.wall_ns.saturating_sub(s.header.wall_ns),
            );
            est_by_seq[(q - seq0) as usize] = Some(e);
        }
    }

    let mut solve_by_seq: Vec<Option<u64>> = vec![None; span];
    for s in status {
        if s.header.seq > 0 && sensor_at(s.header.source_seq).is_some() {
            solve_by_seq[(s.header.source_seq - seq0) as usize] = Some(s.solve_time_ns);
        }
    }
    let late_tick = |idx: usize, command_ns: Option<u64>| {
        let s = by_seq[idx]?;
        let e = est_by_seq[idx];
        Some(LateTick {
            seq: s.header.seq,
            sensor_wall_ns: s.header.wall_ns,
            lateness_ns: lateness_by_seq[idx],
            sensor_to_estimate_ns: e.map(|e| e.header.wall_ns.saturating_sub(s.header.wall_ns)),
            estimate_to_command_ns: e
                .zip(command_ns)
                .map(|(e, c)| c.saturating_sub(e.header.wall_ns)),
            solve_ns: solve_by_seq[idx],
        })
    };
    let mut late_ticks: Vec<LateTick> = Vec::new();
    let mut answered = vec![false; span];
    let mut applied = 0u64;
    let mut with_next = 0u64;
    for c in command {
        let q = c.header.source_seq;
        let Some(s) = sensor_at(q) else { continue };
        let idx = (q - seq0) as usize;
        if answered[idx] {
            continue; // a second answer to one tick: the first one counts
        }
        answered[idx] = true;
        let e2e = c.header.wall_ns.saturating_sub(s.header.wall_ns);
        if q == 1 {
            // The handshake's answer: physics waited for it.
            st.first_answer_ns = Some(e2e);
            continue;
        }
        record(&mut h.sensor_to_command, e2e);
        if let Some(e) = est_by_seq[idx] {
            record(
                &mut h.estimate_to_command,
                c.header.wall_ns.saturating_sub(e.header.wall_ns),
            );
        }
        // Physics' deadline runs from the tick's scheduled time, not from the sample's
        // publication: a sample published late (a stall of the physics) leaves its answer
        // less time (until 2026-12-18 this counted from the publication).
        let deadline = s.header.wall_ns - lateness_by_seq[idx] + command_timeout_ns;
        if c.header.wall_ns > deadline {
            st.after_deadline += 1;
            if late_ticks.len() < LATE_TICKS_KEPT
                && let Some(t) = late_tick(idx, Some(c.header.wall_ns))
            {
                late_ticks.push(t);
            }
        } else {
            record(&mut h.command_slack, deadline - c.header.wall_ns);
        }
        if let Some(next) = sensor_at(q + 1) {
            with_next += 1;
            if next.header.source_seq == c.header.seq {
                applied += 1;
            }
            if c.header.wall_ns > next.header.wall_ns {
                st.late_vs_next_tick += 1;
            }
        }
    }
    // Ticks with a recorded next tick but no command at all.
    for (i, a) in answered.iter().enumerate() {
        let q = seq0 + i as u64;
        if !a && sensor_at(q).is_some() && sensor_at(q + 1).is_some() {
            st.late_vs_next_tick += 1;
            if late_ticks.len() < LATE_TICKS_KEPT
                && let Some(t) = late_tick(i, None)
            {
                late_ticks.push(t);
            }
        }
    }
    late_ticks.sort_by_key(|t| t.seq);
    st.late_ticks = late_ticks;
    st.applied_in_time_fraction = if with_next > 0 {
        applied as f64 / with_next as f64
    } else {
        0.0
    };
    for s in status {
        if s.header.seq > 0 {
            record(&mut h.solve_time, s.solve_time_ns);
        }
    }
    st.sensor_to_estimate = LatencySummary::of(&h.sensor_to_estimate);
    st.estimate_to_command = LatencySummary::of(&h.estimate_to_command);
    st.sensor_to_command = LatencySummary::of(&h.sensor_to_command);
    st.command_slack = LatencySummary::of(&h.command_slack);
    st.solve_time = LatencySummary::of(&h.solve_time);
    st.tick_lateness = LatencySummary::of(&h.tick_lateness);
    st.period_jitter = LatencySummary::of(&h.period_jitter);
    (st, h)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_msgs::Header;

    const P: u64 = 1_000_000;
    const T0: u64 = 5_000_000_000;

    /// A synthetic run of `n` ticks: sensor k at T0 + (k-1) P + late(k), estimate 20 µs later,
    /// command 30 µs after that (50 µs end to end), except tick `miss` whose command comes
    /// 1.2 ms late and tick `gone` that has no command.
    fn run(
        n: u64,
        miss: u64,
        gone: u64,
    ) -> (
        Vec<SensorSample>,
        Vec<StateEstimate>,
        Vec<ActuatorCommand>,
        Vec<ControllerStatus>,
    ) {
        let mut s = Vec::new();
        let mut e = Vec::new();
        let mut c = Vec::new();
        let mut st = Vec::new();
        let mut missed = 0;
        for k in 1..=n {
            let late = if k == 10 { 300_000 } else { 0 };
            let wall = T0 + (k - 1) * P + late;
            // The command answering k-1 was applied in tick k-1 unless it was the missed one.
            let mut flags = 0;
            let mut source = k - 1;
            if k > 1 && (k - 1 == miss || k - 1 == gone) {
                missed += 1;
                flags = sensor_status::COMMAND_MISSING;
                source = k - 2;
            }
            s.push(SensorSample {
                header: Header {
                    seq: k,
                    sim_time_ns: (k - 1) * P,
                    source_seq: source,
                    wall_ns: wall,
                },
                status_flags: flags,
                missed_commands: missed,
                ..Default::default()
            });
            e.push(StateEstimate {
                header: Header {
                    seq: k,
                    source_seq: k,
                    wall_ns: wall + 20_000,
                    ..Default::default()
                },
                ..Default::default()
            });
            if k == gone {
                continue;
            }
            let cw = if k == miss {
                wall + 1_200_000
            } else {
                wall + 50_000
            };
            c.push(ActuatorCommand {
                header: Header {
                    seq: k,
                    source_seq: k,
                    wall_ns: cw,
                    ..Default::default()
                },
                ..Default::default()
            });
            st.push(ControllerStatus {
                header: Header {
                    seq: k,
                    source_seq: k,
                    wall_ns: cw,
                    ..Default::default()
                },
                solve_time_ns: 25_000,
                ..Default::default()
            });
        }
        (s, e, c, st)
    }

    #[test]
    fn hops_misses_and_lateness_of_a_known_run() {
        let (s, e, c, st) = run(1000, 500, 700);
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        assert_eq!(stats.ticks, 1000);
        assert_eq!(stats.recorded_fraction, 1.0);
        assert_eq!(stats.physics_missed, 2);
        assert_eq!(stats.flagged_missing, 2);
        // Tick 500's command came after tick 501, tick 700 had none.
        assert_eq!(stats.late_vs_next_tick, 2);
        assert_eq!(stats.after_deadline, 1);
        // Tick 1's answer is the start-up handshake's: apart, not in the histograms.
        assert_eq!(stats.first_answer_ns, Some(50_000));
        assert_eq!(stats.sensor_to_command.count, 998);
        assert!((stats.sensor_to_command.p50_ns as f64 - 50_000.0).abs() < 100.0);
        assert!((stats.sensor_to_command.max_ns as f64 - 1_200_000.0).abs() < 2_000.0);
        assert!((stats.sensor_to_estimate.p99_ns as f64 - 20_000.0).abs() < 50.0);
        assert!((stats.estimate_to_command.p50_ns as f64 - 30_000.0).abs() < 50.0);
        assert!((stats.solve_time.p50_ns as f64 - 25_000.0).abs() < 50.0);
        // 997 commands after the handshake's have a next sample; 996 were applied (tick
        // 500's was not).
        assert!((stats.applied_in_time_fraction - 996.0 / 997.0).abs() < 1e-9);
        // Tick 10 was 300 µs late, the rest on time.
        assert!((stats.tick_lateness.max_ns as f64 - 300_000.0).abs() < 500.0);
        assert!(stats.tick_lateness.p99_ns <= 1, "zero is recorded as 1 ns");
        assert!((stats.period_jitter.max_ns as f64 - 300_000.0).abs() < 500.0);
        assert!((stats.command_slack.p50_ns as f64 - 750_000.0).abs() < 1_000.0);
        // The chain answered tick 1 in time: no start-up misses.
        assert_eq!((stats.loop_closed_seq, stats.startup_missed), (2, 0));
        // Both late ticks taken apart by stage.
        assert_eq!(
            stats.late_ticks,
            vec![
                LateTick {
                    seq: 500,
                    sensor_wall_ns: T0 + 499 * P,
                    lateness_ns: 0,
                    sensor_to_estimate_ns: Some(20_000),
                    estimate_to_command_ns: Some(1_180_000),
                    solve_ns: Some(25_000),
                },
                LateTick {
                    seq: 700,
                    sensor_wall_ns: T0 + 699 * P,
                    lateness_ns: 0,
                    sensor_to_estimate_ns: Some(20_000),
                    estimate_to_command_ns: None,
                    solve_ns: None,
                },
            ]
        );
    }

    #[test]
    fn recorder_gaps_and_shuffled_input() {
        let (mut s, mut e, c, st) = run(200, 0, 0);
        s.retain(|x| x.header.seq % 10 != 3); // 20 samples lost by the recorder
        s.reverse();
        e.reverse();
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        assert_eq!(stats.ticks, 180);
        assert!((stats.recorded_fraction - 0.9).abs() < 1e-9);
        assert_eq!(
            stats.sensor_to_command.count, 179,
            "tick 1's answer is apart"
        );
        assert_eq!(stats.late_vs_next_tick, 0);
        assert!(
            (stats.tick_lateness.max_ns as f64 - 300_000.0).abs() < 500.0,
            "only tick 10 is late"
        );
    }

    /// Physics' start-up handshake: tick 1 waits 2.5 ms for its answer, and the clock then
    /// starts on tick 1's grid (tick 2 three periods after tick 1). Neither the wait nor the
    /// grid slot is lateness or a late answer.
    #[test]
    fn the_handshake_tick_is_apart() {
        let (mut s, e, mut c, st) = run(100, 0, 0);
        for x in s.iter_mut().filter(|x| x.header.seq >= 2) {
            x.header.wall_ns += 2 * P;
        }
        for x in c.iter_mut() {
            x.header.wall_ns = if x.header.source_seq == 1 {
                T0 + 2_500_000
            } else {
                x.header.wall_ns + 2 * P
            };
        }
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        assert_eq!(stats.first_answer_ns, Some(2_500_000));
        assert_eq!((stats.after_deadline, stats.late_vs_next_tick), (0, 0));
        // The 2.5 ms is not in the histogram: every other answer took 50 µs.
        assert!((stats.sensor_to_command.max_ns as f64 - 50_000.0).abs() < 100.0);
        assert!(
            (stats.tick_lateness.max_ns as f64 - 300_000.0).abs() < 500.0,
            "only tick 10 is late: {:?}",
            stats.tick_lateness
        );
        assert_eq!((stats.loop_closed_seq, stats.startup_missed), (2, 0));
    }

    /// Tick 20 published 0.7 ms late (a stall of the physics) and answered 0.15 ms after its
    /// publication: 0.85 ms after its scheduled time, after physics' deadline.
    #[test]
    fn the_deadline_runs_from_the_scheduled_tick() {
        let (mut s, e, mut c, st) = run(100, 0, 0);
        for x in s.iter_mut().filter(|x| x.header.seq == 20) {
            x.header.wall_ns += 700_000;
        }
        for x in c.iter_mut().filter(|x| x.header.source_seq == 20) {
            x.header.wall_ns += 700_000 + 100_000;
        }
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        assert_eq!(stats.after_deadline, 1);
        assert_eq!(stats.late_ticks.len(), 1);
        let t = stats.late_ticks[0];
        assert_eq!((t.seq, t.lateness_ns), (20, 700_000));
    }

    #[test]
    fn empty_recording() {
        let (stats, _) = analyze_loop(&[], &[], &[], &[], P, P);
        assert_eq!(stats.ticks, 0);
        assert_eq!(stats.sensor_to_command.count, 0);
    }

    /// The physics' schedule after a stall, as measured (`aerobot-bench loop
    /// --inject-stall-ms 3`): the sample out of the stalled sleep keeps its tick; the next one
    /// is a restart (more than two periods late) or comes at once on the old schedule (between
    /// one and two); either way the ticks after it are measured against the physics' schedule.
    #[test]
    fn the_replayed_schedule_is_the_physics_after_a_stall() {
        // Tick 20 2.4 ms late, tick 21 restarted 20 µs after it, the rest on its schedule;
        // tick 40 0.3 ms late.
        let (mut s, e, c, st) = run(100, 0, 0);
        for x in s.iter_mut() {
            match x.header.seq {
                20 => x.header.wall_ns += 2_400_000,
                21.. => x.header.wall_ns += 1_420_000,
                _ => {}
            }
            if x.header.seq == 40 {
                x.header.wall_ns += 300_000;
            }
        }
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        let late = |seq| stats_lateness(&s, &e, &c, &st, seq);
        assert_eq!(late(20), 2_400_000);
        assert_eq!(late(21), 0);
        assert_eq!(late(22), 0);
        assert_eq!(late(40), 300_000);
        assert_eq!(stats.tick_lateness.max_ns / 1000, 2_400_000 / 1000);
        // A stall between the physics' publication of tick 20 and its sleep: tick 21 is the
        // restart, 2.5 ms after tick 20, and the schedule goes on from it; tick 40 0.3 ms late.
        let (mut s, e, c, st) = run(100, 0, 0);
        for x in s.iter_mut().filter(|x| x.header.seq >= 21) {
            x.header.wall_ns += 1_500_000;
            if x.header.seq == 40 {
                x.header.wall_ns += 300_000;
            }
        }
        let late = |seq| stats_lateness(&s, &e, &c, &st, seq);
        assert_eq!(late(20), 0);
        assert_eq!(late(21), 0);
        assert_eq!(late(22), 0);
        assert_eq!(late(40), 300_000);
        // Tick 20 1.5 ms late, tick 21 at once after it (0.52 ms after its tick), tick 22 on
        // the old schedule, tick 40 0.3 ms late.
        let (mut s, e, c, st) = run(100, 0, 0);
        for x in s.iter_mut() {
            match x.header.seq {
                20 => x.header.wall_ns += 1_500_000,
                21 => x.header.wall_ns += 520_000,
                40 => x.header.wall_ns += 300_000,
                _ => {}
            }
        }
        let late = |seq| stats_lateness(&s, &e, &c, &st, seq);
        assert_eq!(late(20), 1_500_000);
        assert_eq!(late(21), 520_000);
        assert_eq!(late(22), 0);
        assert_eq!(late(40), 300_000);
    }

    /// The replayed lateness of tick `seq`, read back through a command answering it 0.9 ms
    /// after its publication (so the tick is late and listed).
    fn stats_lateness(
        s: &[SensorSample],
        e: &[StateEstimate],
        c: &[ActuatorCommand],
        st: &[ControllerStatus],
        seq: u64,
    ) -> u64 {
        let wall = s
            .iter()
            .find(|x| x.header.seq == seq)
            .unwrap()
            .header
            .wall_ns;
        let mut c = c.to_vec();
        for x in c.iter_mut().filter(|x| x.header.source_seq == seq) {
            x.header.wall_ns = wall + 900_000;
        }
        let (stats, _) = analyze_loop(s, e, &c, st, P, P * 4 / 5);
        stats
            .late_ticks
            .iter()
            .find(|t| t.seq == seq)
            .map(|t| t.lateness_ns)
            .unwrap()
    }

    #[test]
    fn a_schedule_restart_is_not_counted_forever() {
        let (mut s, e, c, st) = run(100, 0, 0);
        // From tick 50 on, physics fell 5 ms behind and re-anchored: tick 50 is its restart
        // (the next a period on), so no tick is late after it; the gap is period jitter. (Until
        // 2026-12-18 the restart was taken to be late by the gap.)
        for x in s.iter_mut().filter(|x| x.header.seq >= 50) {
            x.header.wall_ns += 5_000_000;
        }
        let (stats, _) = analyze_loop(&s, &e, &c, &st, P, P * 4 / 5);
        assert!(stats.period_jitter.max_ns >= 4_900_000);
        assert!(stats.tick_lateness.max_ns < 301_000, "tick 10, 0.3 ms late");
        assert!(stats.tick_lateness.p90_ns <= 1, "{:?}", stats.tick_lateness);
    }
}
