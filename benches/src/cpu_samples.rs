//! The CPU time of a benchmark run's processes, sampled from `/proc` every
//! [`SAMPLE_PERIOD`](crate::full_loop::SAMPLE_PERIOD) while the run goes ([`CpuSamples`]):
//! CPU per cycle per process over the stepping window ([`ProcessCpu`]), and each deadline miss
//! attributed to a preemption or to the hypervisor's steal time seen in its window
//! ([`MissAttribution`]).

use std::collections::BTreeMap;

use aerobot_process::monotonic_ns;
use serde::{Deserialize, Serialize};

use crate::cpu::{context_switches, process_cpu_ns};
use crate::full_loop::{LOOP_PROCESSES, PERIOD_NS};

/// CPU use of one process over the measured window.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ProcessCpu {
    /// Process id.
    pub pid: u32,
    /// CPU time per 1 ms cycle, µs.
    pub us_per_cycle: f64,
    /// CPU time / wall time, % of one core.
    pub percent_of_core: f64,
    /// Involuntary context switches of the main thread per second (preemptions).
    pub preemptions_per_s: f64,
}

#[derive(Debug, Clone, Copy)]
struct CpuSample {
    t_ns: u64,
    cpu_ns: u64,
    nonvoluntary: u64,
}

/// The CPU time of a run's processes, read every
/// [`SAMPLE_PERIOD`](crate::full_loop::SAMPLE_PERIOD), and the machine's steal time (the
/// hypervisor running something else on a virtual CPU).
#[derive(Debug, Default)]
pub(crate) struct CpuSamples {
    by_name: BTreeMap<String, (u32, Vec<CpuSample>)>,
    /// `(t_ns, steal ticks summed over CPUs)`.
    steal: Vec<(u64, u64)>,
}

/// Steal time of every CPU so far, in `USER_HZ` ticks (`/proc/stat`, field 8 of the `cpu`
/// line).
fn steal_ticks() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    line.split_whitespace().nth(8)?.parse().ok()
}

/// Why the physics missed its deadline at some ticks, by the definition of a host
/// stall: a miss during which no loop process was preempted (no involuntary context switch in
/// its [`SAMPLE_PERIOD`](crate::full_loop::SAMPLE_PERIOD) window) — the guest scheduler gave
/// the loop its CPU, so the time was lost beneath it (the hypervisor, or interrupts) — and whose
/// controller compute was not itself the long part. Until 2026-12-17 the report counted a
/// preempted miss as attributed and one with neither preemption nor steal as unattributed; the
/// issue's wording ("a host stall (no involuntary context switch of the process)") is the
/// other way round for preemption, and a slow compute is ours, so both are now counted against
/// the goal. README, "Latency", shows both readings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MissAttribution {
    /// Misses in a window where a loop process was preempted (involuntary context switch):
    /// the guest gave its CPU to another task. Not a host stall.
    pub preempted: u64,
    /// Misses whose controller compute took more than [`SLOW_COMPUTE_FACTOR`] × the run's p99:
    /// ours, not the host's.
    pub slow_compute: u64,
    /// Misses whose tick's stages were not recorded (the recorder lost the samples, or more
    /// late ticks than [`crate::analysis::LATE_TICKS_KEPT`]): not attributed.
    #[serde(default)]
    pub unrecorded: u64,
    /// Host stalls: neither of the above.
    pub host_stall: u64,
    /// Of the host stalls, those whose window shows CPU time stolen by the hypervisor
    /// (`/proc/stat`, 10 ms resolution, so a sub-millisecond stall rarely shows).
    pub host_stall_with_steal: u64,
    /// Misses outside the sampled windows (the first and last tenth of a second).
    pub outside: u64,
    /// Misses before the chain's first answer in time (the start-up,
    /// [`crate::analysis::LoopStats::loop_closed_seq`]): not the running loop's, listed apart
    /// and not counted by [`Self::not_host_stalls`] (counted until 2026-12-17).
    #[serde(default)]
    pub startup: u64,
}

/// A late tick's controller compute above this multiple of the run's p99 counts as a slow
/// compute ([`MissAttribution::slow_compute`]).
pub const SLOW_COMPUTE_FACTOR: u64 = 4;

impl MissAttribution {
    /// Misses not attributed to a host stall (what the zero-miss goal counts).
    pub fn not_host_stalls(&self) -> u64 {
        self.preempted + self.slow_compute + self.unrecorded + self.outside
    }
}

impl CpuSamples {
    /// Attributes each miss (the sensor samples at which `missed_commands` grew) to what the
    /// samples saw in its window and to its stages (`late_ticks`, by the seq of the tick that
    /// missed; `solve_p99_ns` the run's controller compute p99).
    pub(crate) fn attribute_misses(
        &self,
        sensor: &[aerobot_msgs::SensorSample],
        late_ticks: &[crate::analysis::LateTick],
        solve_p99_ns: u64,
        loop_closed_seq: u64,
    ) -> MissAttribution {
        let mut sorted: Vec<&aerobot_msgs::SensorSample> = sensor.iter().collect();
        sorted.sort_by_key(|s| s.header.seq);
        let mut out = MissAttribution::default();
        for w in sorted.windows(2) {
            let n = w[1].missed_commands.saturating_sub(w[0].missed_commands);
            if n == 0 {
                continue;
            }
            let t = w[1].header.wall_ns;
            let preempted = self.by_name.iter().any(|(name, (_, v))| {
                LOOP_PROCESSES.contains(&name.as_str())
                    && v.windows(2).any(|p| {
                        p[0].t_ns <= t && t <= p[1].t_ns && p[1].nonvoluntary > p[0].nonvoluntary
                    })
            });
            let window = self.steal.windows(2).find(|p| p[0].0 <= t && t <= p[1].0);
            // The tick whose answer was missed is the one before the sample that counts it.
            let stages = late_ticks.iter().find(|l| l.seq + 1 == w[1].header.seq);
            let slow = stages.is_some_and(|l| {
                l.solve_ns
                    .is_none_or(|s| s > SLOW_COMPUTE_FACTOR * solve_p99_ns.max(1))
            });
            match window {
                _ if w[1].header.seq <= loop_closed_seq => out.startup += n,
                None => out.outside += n,
                Some(_) if preempted => out.preempted += n,
                Some(_) if stages.is_none() => out.unrecorded += n,
                Some(_) if slow => out.slow_compute += n,
                Some(p) => {
                    out.host_stall += n;
                    if p[1].1 > p[0].1 {
                        out.host_stall_with_steal += n;
                    }
                }
            }
        }
        out
    }

    /// The pids of the processes named `names` (their newest incarnations).
    pub(crate) fn pids_of(&self, names: &[&str]) -> Vec<u32> {
        names
            .iter()
            .filter_map(|n| self.by_name.get(*n).map(|(pid, _)| *pid))
            .collect()
    }

    /// Reads the CPU time and preemptions of each `(name, pid)` now.
    pub(crate) fn sample(&mut self, processes: &[(String, u32)]) {
        let now = monotonic_ns();
        if let Some(st) = steal_ticks() {
            self.steal.push((now, st));
        }
        for (name, pid) in processes {
            let (Some(cpu_ns), Some((_, nonvoluntary))) =
                (process_cpu_ns(*pid), context_switches(*pid))
            else {
                continue;
            };
            let entry = self
                .by_name
                .entry(name.clone())
                .or_insert_with(|| (*pid, Vec::new()));
            if entry.0 != *pid {
                // Restarted: keep the newest incarnation only.
                *entry = (*pid, Vec::new());
            }
            entry.1.push(CpuSample {
                t_ns: now,
                cpu_ns,
                nonvoluntary,
            });
        }
    }

    /// CPU per process over the stepping window (first to last sensor sample, 0.2 s inside
    /// each end), the loop processes' sum (% of a core) and the window's length (s).
    pub(crate) fn summary(
        &self,
        sensor: &[aerobot_msgs::SensorSample],
    ) -> (BTreeMap<String, ProcessCpu>, f64, f64) {
        let first = sensor.iter().map(|s| s.header.wall_ns).min().unwrap_or(0);
        let last = sensor.iter().map(|s| s.header.wall_ns).max().unwrap_or(0);
        let (from, to) = (first + 200_000_000, last.saturating_sub(200_000_000));
        let mut cpu = BTreeMap::new();
        let mut loop_cpu_percent = 0.0;
        let mut cpu_window_s: f64 = 0.0;
        for (name, (pid, s)) in &self.by_name {
            let Some((a, b)) = window_cpu(s, from, to) else {
                continue;
            };
            let dt = (b.t_ns - a.t_ns) as f64;
            let used = b.cpu_ns.saturating_sub(a.cpu_ns) as f64;
            let cycles = dt / PERIOD_NS as f64;
            let pc = ProcessCpu {
                pid: *pid,
                us_per_cycle: used / cycles / 1e3,
                percent_of_core: 100.0 * used / dt,
                preemptions_per_s: b.nonvoluntary.saturating_sub(a.nonvoluntary) as f64
                    / (dt * 1e-9),
            };
            if LOOP_PROCESSES.contains(&name.as_str()) {
                loop_cpu_percent += pc.percent_of_core;
            }
            cpu_window_s = cpu_window_s.max(dt * 1e-9);
            cpu.insert(name.clone(), pc);
        }
        (cpu, loop_cpu_percent, cpu_window_s)
    }
}

fn window_cpu(samples: &[CpuSample], from_ns: u64, to_ns: u64) -> Option<(CpuSample, CpuSample)> {
    let a = samples.iter().find(|s| s.t_ns >= from_ns)?;
    let b = samples.iter().rev().find(|s| s.t_ns <= to_ns)?;
    (b.t_ns > a.t_ns + 100_000_000).then_some((*a, *b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_window_needs_two_samples_inside() {
        let s: Vec<CpuSample> = (0..10)
            .map(|i| CpuSample {
                t_ns: i * 100_000_000,
                cpu_ns: i * 10_000_000,
                nonvoluntary: i,
            })
            .collect();
        let (a, b) = window_cpu(&s, 150_000_000, 750_000_000).unwrap();
        assert_eq!((a.t_ns, b.t_ns), (200_000_000, 700_000_000));
        assert!(window_cpu(&s, 850_000_000, 900_000_000).is_none());
    }

    /// Windows of 100 ms from t = 0: the estimator is preempted in the second; steal moves in
    /// the fourth. Misses (counted by the sample after the tick that missed) in each window.
    #[test]
    fn misses_are_preempted_slow_compute_or_host_stalls() {
        const W: u64 = 100_000_000;
        let cpu = |nonvoluntary: [u64; 6]| {
            (0..6)
                .map(|i| CpuSample {
                    t_ns: i as u64 * W,
                    cpu_ns: 0,
                    nonvoluntary: nonvoluntary[i],
                })
                .collect::<Vec<_>>()
        };
        let mut samples = CpuSamples::default();
        samples
            .by_name
            .insert("estimator".into(), (1, cpu([0, 0, 1, 1, 1, 1])));
        samples
            .by_name
            .insert("record".into(), (2, cpu([0, 5, 10, 15, 20, 25])));
        samples.steal = (0..6)
            .map(|i| (i * W, if i >= 4 { 1 } else { 0 }))
            .collect();
        let sensor = |seq: u64, t_ns: u64, missed: u64| aerobot_msgs::SensorSample {
            header: aerobot_msgs::Header {
                seq,
                wall_ns: t_ns,
                ..Default::default()
            },
            missed_commands: missed,
            ..Default::default()
        };
        let late = |seq: u64, solve_ns: u64| crate::analysis::LateTick {
            seq,
            solve_ns: Some(solve_ns),
            ..Default::default()
        };
        let s = [
            sensor(1, W / 2, 0),
            sensor(2, W / 2 + 1, 1), // window 0: nothing seen, normal compute: host stall
            sensor(3, 3 * W / 2, 2), // window 1: the estimator was preempted
            sensor(4, 5 * W / 2, 3), // window 2: its compute took 10 × the p99
            sensor(5, 7 * W / 2, 4), // window 3: steal moved: host stall with steal
            sensor(6, 9 * W / 2, 5), // window 4: no stages recorded: not attributed
            sensor(7, 6 * W, 6),     // after the last sample: outside
        ];
        let ticks = [
            late(1, 30_000),
            late(2, 30_000),
            late(3, 400_000),
            late(4, 30_000),
            late(6, 1),
        ];
        let m = samples.attribute_misses(&s, &ticks, 40_000, 1);
        assert_eq!(
            m,
            MissAttribution {
                preempted: 1,
                slow_compute: 1,
                unrecorded: 1,
                host_stall: 2,
                host_stall_with_steal: 1,
                outside: 1,
                startup: 0,
            }
        );
        assert_eq!(m.not_host_stalls(), 4);
        // The chain closed at sample 3: the misses counted by samples 2 and 3 are the
        // start-up's.
        let m = samples.attribute_misses(&s, &ticks, 40_000, 3);
        assert_eq!((m.startup, m.preempted, m.host_stall), (2, 0, 1));
    }
}
