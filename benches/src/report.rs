//! The benchmark report: `bench.json` (every number), `report.md` (tables and the verdict on
//! the goals, generated from the numbers) and `latency.svg` (latency distributions, drawn by
//! [`crate::figure`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::codec::SampleKind;
use crate::full_loop::LoopResult;
use crate::stats::us;
use crate::transport::{CaseResult, Mechanism, Pacing, Placement, TransportReport};

/// Goal: end-to-end sensor → command p99, ns.
pub const GOAL_E2E_P99_NS: u64 = 100_000;
/// Goal: CPU of the loop processes per cycle, % of one core.
pub const GOAL_LOOP_CPU_PERCENT: f64 = 10.0;
/// Goal: e2e p99 and each loop process's CPU per cycle within this factor of the floor's.
pub const GOAL_FLOOR_RATIO: f64 = 1.5;
/// Goal: soak length over which no deadline may be missed, s.
pub const GOAL_SOAK_S: f64 = 600.0;

/// Where and when the numbers were taken.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MachineInfo {
    /// Unix time of the report, s.
    pub unix_time_s: u64,
    /// CPUs available.
    pub cpus: usize,
    /// CPU model (`/proc/cpuinfo`).
    pub cpu_model: String,
    /// Kernel release (`/proc/sys/kernel/osrelease`).
    pub kernel: String,
    /// `/proc/loadavg` at the start.
    pub loadavg_start: String,
    /// `/proc/loadavg` at the end.
    pub loadavg_end: String,
    /// `kernel.sched_rt_runtime_us` (RT throttling; 950000 = 95 %).
    pub sched_rt_runtime_us: String,
    /// The unbound workqueues' cpumask (`launch/rt-host.sh apply` keeps the loop CPU out).
    #[serde(default)]
    pub workqueue_cpumask: String,
    /// IRQs whose affinity includes the last CPU (the loop's), of all IRQs.
    #[serde(default)]
    pub irqs_on_loop_cpu: (usize, usize),
}

/// How many IRQs may be delivered to `cpu` (their `smp_affinity` has it), of all.
fn irqs_on_cpu(cpu: usize) -> (usize, usize) {
    let Ok(dir) = std::fs::read_dir("/proc/irq") else {
        return (0, 0);
    };
    let (mut on, mut all) = (0, 0);
    for e in dir.flatten() {
        let Ok(mask) = std::fs::read_to_string(e.path().join("smp_affinity")) else {
            continue;
        };
        all += 1;
        // Comma-separated 32-bit hex words, the highest first.
        let words: Vec<&str> = mask.trim().split(',').collect();
        let (word, bit) = (cpu / 32, cpu % 32);
        if let Some(w) = words.len().checked_sub(word + 1).and_then(|i| words.get(i))
            && u32::from_str_radix(w, 16).is_ok_and(|v| v >> bit & 1 == 1)
        {
            on += 1;
        }
    }
    (on, all)
}

impl MachineInfo {
    /// Reads what `/proc` says now (the end load stays empty until [`Self::finish`]).
    pub fn now() -> Self {
        let read = |p: &str| {
            std::fs::read_to_string(p)
                .unwrap_or_default()
                .trim()
                .to_string()
        };
        let cpu_model = read("/proc/cpuinfo")
            .lines()
            .find_map(|l| {
                l.strip_prefix("model name")
                    .map(|r| r.trim_start_matches([' ', '\t', ':']).to_string())
            })
            .unwrap_or_default();
        Self {
            unix_time_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            cpus: crate::cpu::online_cpus(),
            cpu_model,
            kernel: read("/proc/sys/kernel/osrelease"),
            loadavg_start: read("/proc/loadavg"),
            loadavg_end: String::new(),
            sched_rt_runtime_us: read("/proc/sys/kernel/sched_rt_runtime_us"),
            workqueue_cpumask: read("/sys/devices/virtual/workqueue/cpumask"),
            irqs_on_loop_cpu: irqs_on_cpu(crate::cpu::online_cpus().saturating_sub(1)),
        }
    }

    /// Records the end load.
    pub fn finish(&mut self) {
        self.loadavg_end = crate::full_loop::loadavg();
    }
}

/// Everything one `aerobot-bench` run measured.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct BenchReport {
    /// Machine and load.
    pub machine: MachineInfo,
    /// Transport micro-benchmark.
    pub transport: Option<TransportReport>,
    /// Full-loop configurations.
    pub loops: Vec<LoopResult>,
    /// The long run of one configuration (zero-miss goal), if made.
    pub soak: Option<LoopResult>,
    /// Profiled runs (`--profile`): where each loop process's CPU goes.
    #[serde(default)]
    pub profiles: Vec<LoopResult>,
    /// Lockstep throughput runs.
    #[serde(default)]
    pub lockstep: Vec<crate::lockstep::LockstepRun>,
    /// Full-loop configurations that failed, with the error.
    pub failures: Vec<(String, String)>,
}

/// Why the report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// File I/O.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// JSON.
    #[error("bench.json: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// Path.
        path: PathBuf,
        /// What plotters said.
        message: String,
    },
}

/// The files written by [`write_report`].
#[derive(Debug, Clone)]
pub struct ReportFiles {
    /// `bench.json`.
    pub json: PathBuf,
    /// `report.md`.
    pub markdown: PathBuf,
    /// `latency.svg`.
    pub figure: PathBuf,
}

fn opt_ratio(r: Option<f64>) -> String {
    r.map_or("–".into(), |r| format!("{r:.2}"))
}

/// The configuration with the fewest deadline misses, then the lowest end-to-end p99.9, then
/// the lowest loop CPU.
pub fn best_loop(loops: &[LoopResult]) -> Option<&LoopResult> {
    loops
        .iter()
        .filter(|l| l.stats.ticks > 0 && !l.config.floor)
        .min_by(|a, b| {
            (a.stats.physics_missed, a.stats.sensor_to_command.p999_ns)
                .cmp(&(b.stats.physics_missed, b.stats.sensor_to_command.p999_ns))
                .then(a.loop_cpu_percent.total_cmp(&b.loop_cpu_percent))
        })
}

fn transport_table(md: &mut String, t: &TransportReport) {
    let _ = writeln!(
        md,
        "| sample | pacing | placement | mechanism | RTT p50 | p90 | p99 | p99.9 | max | one-way p50 | one-way p99 | lost | p50 / socket | p99 / socket |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|"
    );
    for c in &t.cases {
        if let Some(why) = &c.skipped {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | skipped: {why} | | | | | | | | | |",
                c.sample.name(),
                c.pacing.name(),
                c.placement.name(),
                c.mechanism.name()
            );
            continue;
        }
        let r = &c.round_trip;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.sample.name(),
            c.pacing.name(),
            c.placement.name(),
            c.mechanism.name(),
            us(r.p50_ns),
            us(r.p90_ns),
            us(r.p99_ns),
            us(r.p999_ns),
            us(r.max_ns),
            us(c.one_way.p50_ns),
            us(c.one_way.p99_ns),
            c.lost,
            opt_ratio(c.ratio_p50_vs_socket),
            opt_ratio(c.ratio_p99_vs_socket)
        );
    }
}

fn case(
    t: &TransportReport,
    m: Mechanism,
    s: SampleKind,
    p: Pacing,
    pl: Placement,
) -> Option<&CaseResult> {
    t.cases.iter().find(|c| {
        c.mechanism == m
            && c.sample == s
            && c.pacing == p
            && c.placement == pl
            && c.skipped.is_none()
    })
}

fn transport_findings(md: &mut String, t: &TransportReport) {
    // The loop's situation: 1 kHz, per placement, the sensor sample.
    for pl in [Placement::SameCore, Placement::SplitCores] {
        let mut best: Option<&CaseResult> = None;
        for m in [
            Mechanism::IoxBlock,
            Mechanism::IoxSpin,
            Mechanism::IoxBusy,
            Mechanism::IoxPreWake,
        ] {
            if let Some(c) = case(t, m, SampleKind::Sensor, Pacing::Hz1000, pl)
                && best.is_none_or(|b| c.round_trip.p99_ns < b.round_trip.p99_ns)
            {
                best = Some(c);
            }
        }
        let socket = case(
            t,
            Mechanism::UnixSocket,
            SampleKind::Sensor,
            Pacing::Hz1000,
            pl,
        );
        let block = case(
            t,
            Mechanism::IoxBlock,
            SampleKind::Sensor,
            Pacing::Hz1000,
            pl,
        );
        if let (Some(b), Some(s), Some(bl)) = (best, socket, block) {
            let _ = writeln!(
                md,
                "- SensorSample at 1 kHz, {}: iceoryx2 blocking RTT p50 {} µs / p99 {} µs vs. socket {} / {} µs (ratio {} / {}); the lowest p99 among the iceoryx2 strategies is {} ({} µs).",
                pl.name(),
                us(bl.round_trip.p50_ns),
                us(bl.round_trip.p99_ns),
                us(s.round_trip.p50_ns),
                us(s.round_trip.p99_ns),
                opt_ratio(bl.ratio_p50_vs_socket),
                opt_ratio(bl.ratio_p99_vs_socket),
                b.mechanism.name(),
                us(b.round_trip.p99_ns)
            );
        }
    }
    if let (Some(same), Some(split)) = (
        case(
            t,
            Mechanism::IoxBlock,
            SampleKind::Sensor,
            Pacing::Hz1000,
            Placement::SameCore,
        ),
        case(
            t,
            Mechanism::IoxBlock,
            SampleKind::Sensor,
            Pacing::Hz1000,
            Placement::SplitCores,
        ),
    ) {
        let _ = writeln!(
            md,
            "- A blocking wake-up across cores costs one-way p50 {} µs against {} µs on one core.",
            us(split.one_way.p50_ns),
            us(same.one_way.p50_ns)
        );
    }
    if let Some(busy) = case(
        t,
        Mechanism::IoxBusy,
        SampleKind::Sensor,
        Pacing::Hz1000,
        Placement::SameCore,
    ) {
        let _ = writeln!(
            md,
            "- Busy-polling with both ends on one core: RTT p50 {} µs, p99 {} µs (each spinner waits for the other's time slice).",
            us(busy.round_trip.p50_ns),
            us(busy.round_trip.p99_ns)
        );
    }
}

fn cpu_cell(l: &LoopResult, p: &str) -> String {
    l.cpu
        .get(p)
        .map_or("–".into(), |c| format!("{:.1}", c.us_per_cycle))
}

fn loop_table(md: &mut String, loops: &[(&LoopResult, bool)]) {
    let _ = writeln!(
        md,
        "| config | ticks | e2e p50 | p90 | p99 | p99.9 | max | sensor→estimate p99 | estimate→command p99 | solve p99 | lateness p99 | lateness max | misses (physics) | late vs next tick | applied in time | loop CPU % core | physics / estimator / controller / record / planner µs per cycle |"
    );
    let _ = writeln!(
        md,
        "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|"
    );
    for &(l, soak) in loops {
        let s = &l.stats;
        let e = &s.sensor_to_command;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.4} | {:.1} | {} / {} / {} / {} / {} |",
            if soak {
                format!("{} (soak)", l.config.name)
            } else {
                l.config.name.clone()
            },
            s.ticks,
            us(e.p50_ns),
            us(e.p90_ns),
            us(e.p99_ns),
            us(e.p999_ns),
            us(e.max_ns),
            us(s.sensor_to_estimate.p99_ns),
            us(s.estimate_to_command.p99_ns),
            us(s.solve_time.p99_ns),
            us(s.tick_lateness.p99_ns),
            us(s.tick_lateness.max_ns),
            s.physics_missed,
            s.late_vs_next_tick,
            s.applied_in_time_fraction,
            l.loop_cpu_percent,
            cpu_cell(l, "physics"),
            cpu_cell(l, "estimator"),
            cpu_cell(l, "controller"),
            cpu_cell(l, "record"),
            cpu_cell(l, "planner"),
        );
    }
}

/// The floor configuration of a run (`floor`), if it was measured.
pub fn floor_of(loops: &[LoopResult]) -> Option<&LoopResult> {
    loops
        .iter()
        .find(|l| l.config.name == "floor" && l.stats.ticks > 0)
}

fn ratio(a: f64, b: f64) -> Option<f64> {
    (b > 0.0 && a.is_finite() && b.is_finite()).then(|| a / b)
}

fn cpu_of(l: &LoopResult, p: &str) -> f64 {
    l.cpu.get(p).map_or(f64::NAN, |c| c.us_per_cycle)
}

/// Each configuration against the floor of the same run.
fn floor_table(md: &mut String, loops: &[LoopResult], floor: &LoopResult) {
    let _ = writeln!(
        md,
        "| config | e2e p50 / floor | e2e p99 / floor | physics CPU / floor | estimator CPU / floor | controller CPU / floor | loop CPU / floor | misses: preempted / slow compute / unrecorded / host stall (steal seen) / outside |"
    );
    let _ = writeln!(md, "|---|--:|--:|--:|--:|--:|--:|---|");
    let f = &floor.stats.sensor_to_command;
    for l in loops {
        let e = &l.stats.sensor_to_command;
        let m = &l.misses;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} / {} / {} / {} ({}) / {} |",
            l.config.name,
            opt_ratio(ratio(e.p50_ns as f64, f.p50_ns as f64)),
            opt_ratio(ratio(e.p99_ns as f64, f.p99_ns as f64)),
            opt_ratio(ratio(cpu_of(l, "physics"), cpu_of(floor, "physics"))),
            opt_ratio(ratio(cpu_of(l, "estimator"), cpu_of(floor, "estimator"))),
            opt_ratio(ratio(cpu_of(l, "controller"), cpu_of(floor, "controller"))),
            opt_ratio(ratio(l.loop_cpu_percent, floor.loop_cpu_percent)),
            m.preempted,
            m.slow_compute,
            m.unrecorded,
            m.host_stall,
            m.host_stall_with_steal,
            m.outside,
        );
    }
}

/// Where the CPU goes: µs per cycle per stage of each profiled run's loop processes.
fn stage_table(md: &mut String, profiles: &[LoopResult]) {
    let mut head = String::from(
        "| run | process | CPU µs/cycle | syscalls / futex / context switches per cycle |",
    );
    let mut rule = String::from("|---|---|--:|--:|");
    for st in crate::profile::Stage::ALL {
        head.push_str(&format!(" {} |", st.name()));
        rule.push_str("--:|");
    }
    let _ = writeln!(
        md,
        "{head}
{rule}"
    );
    for l in profiles {
        if let Some(why) = &l.profile_note {
            let _ = writeln!(md, "| {} | – | – | no profile: {why} |", l.config.name);
            continue;
        }
        for (p, stages) in &l.stages {
            let sc = l.syscalls.get(p).map_or("–".into(), |c| {
                format!(
                    "{:.2} / {:.2} / {:.2}",
                    c.syscalls, c.futex, c.context_switches
                )
            });
            let mut row = format!("| {} | {p} | {:.1} | {sc} |", l.config.name, cpu_of(l, p));
            for st in crate::profile::Stage::ALL {
                row.push_str(&format!(
                    " {} |",
                    stages
                        .get(st.name())
                        .map_or("–".into(), |v| format!("{v:.1}"))
                ));
            }
            let _ = writeln!(md, "{row}");
        }
    }
}

fn verdict(md: &mut String, label: &str, l: &LoopResult, floor: Option<&LoopResult>) {
    let s = &l.stats;
    let e2e = s.sensor_to_command.p99_ns;
    let ok = |b: bool| if b { "met" } else { "NOT met" };
    if let Some(f) = floor {
        let r = ratio(e2e as f64, f.stats.sensor_to_command.p99_ns as f64);
        let worst = crate::full_loop::LOOP_PROCESSES
            .iter()
            .filter_map(|p| ratio(cpu_of(l, p), cpu_of(f, p)).map(|r| (r, *p)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let _ = writeln!(
            md,
            "- **{label}** against the floor: e2e p99 {} × the floor's — goal ≤ {GOAL_FLOOR_RATIO} × {}; the highest CPU ratio is {} — goal each ≤ {GOAL_FLOOR_RATIO} × {}.",
            opt_ratio(r),
            r.map_or("NOT measured", |r| ok(r <= GOAL_FLOOR_RATIO)),
            worst.map_or("–".into(), |(r, p)| format!("{r:.2} ({p})")),
            worst.map_or("NOT measured", |(r, _)| ok(r <= GOAL_FLOOR_RATIO)),
        );
    }
    let _ = writeln!(
        md,
        "- **{label}** (`{}`, {:.0} s, {} ticks): end-to-end p99 {} µs — goal ≤ {} µs {}; {} deadline misses ({} at the start-up, before the chain's first answer in time), {} of the others not attributed to a host stall — zero-miss goal {}{}; loop CPU {:.1} % of a core — goal ≤ {:.0} % {}.",
        l.config.name,
        s.wall_s,
        s.ticks,
        us(e2e),
        GOAL_E2E_P99_NS / 1000,
        ok(e2e <= GOAL_E2E_P99_NS),
        s.physics_missed,
        l.misses.startup,
        l.misses.not_host_stalls(),
        ok(s.physics_missed == l.misses.startup || l.misses.not_host_stalls() == 0),
        if s.wall_s + 1.0 < GOAL_SOAK_S {
            format!(" over this run (the goal asks for {GOAL_SOAK_S:.0} s)")
        } else {
            String::new()
        },
        l.loop_cpu_percent,
        GOAL_LOOP_CPU_PERCENT,
        ok(l.loop_cpu_percent <= GOAL_LOOP_CPU_PERCENT)
    );
    late_ticks(md, l);
    kernel_trace(md, l);
}

/// The misses of a run read against its kernel trace (`--kernel-trace`).
fn kernel_trace(md: &mut String, l: &LoopResult) {
    if let Some(note) = &l.kernel_trace_note {
        let _ = writeln!(md, "  - kernel trace: none ({note}).");
    }
    let Some(t) = &l.kernel_trace else {
        return;
    };
    let list: Vec<String> = t
        .by_miss
        .iter()
        .take(LATE_TICKS_LISTED)
        .map(|m| {
            format!(
                "{}: {:.0}{}{}",
                m.seq,
                m.dark_us,
                m.mark(),
                m.preempted_mark()
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "  - kernel trace: {} misses of the running loop, {} explained by a host stall (a CPU dark — no event at all, not even its timer interrupt — while it owed the loop work, for long enough that the answer would have been in time without it), {} outside the trace — by this reading the zero-miss goal is {}. The run had {} dark stretches owed to the loop, {:.1} ms in all, the longest {:.0} µs, and {} waits of a loop process behind a task the guest did not preempt (≥ 0.2 ms, the longest {:.0} µs); {} events lost{}. Dark µs per miss (seq: µs): {}{}. Excerpt: `{}` (`aerobot-bench trace-misses --run DIR` reads it again).",
        t.misses,
        t.host_stall,
        t.untraced,
        if t.host_stall == t.misses && t.lost_events == 0 {
            "met"
        } else {
            "NOT met"
        },
        t.dark_count,
        t.dark_total_ms,
        t.dark_max_us,
        t.behind_count,
        t.behind_max_us,
        t.lost_events,
        if t.lost_events > 0 {
            " (a gap with lost events is never counted dark)"
        } else {
            ""
        },
        if list.is_empty() {
            "–".to_string()
        } else {
            list.join("; ")
        },
        if t.by_miss.len() > LATE_TICKS_LISTED {
            format!("; and {} more", t.by_miss.len() - LATE_TICKS_LISTED)
        } else {
            String::new()
        },
        t.excerpt.display()
    );
    let traced = t.misses - t.untraced;
    let _ = writeln!(
        md,
        "  - kernel trace, the issue's definition (a host stall: no involuntary context switch of a loop process) read in each miss's own window, from its tick to its deadline: {} of the {} traced misses had a loop process preempted there, {} of them by a task outside the loop — by this reading the zero-miss goal is {}. The running loop had {} preemptions of a loop process in all (from the trace), {} of them by a task outside the loop{}.",
        t.preempted,
        traced,
        t.preempted_by_other,
        if t.preempted == 0 && t.untraced == 0 && t.lost_events == 0 {
            "met"
        } else {
            "NOT met"
        },
        t.preemptions.0,
        t.preemptions.1,
        t.preemptors_list(),
    );
}

/// What the injected stalls cost each run (`--inject-stall-ms`, [`crate::stall`]).
fn stall_section(md: &mut String, runs: &[&LoopResult]) {
    let plan = runs
        .iter()
        .find_map(|l| l.stall_recovery.as_ref().and_then(|s| s.plan));
    let _ = writeln!(
        md,
        "\n### Injected stalls\n\nA thread at SCHED_FIFO {} on the loop CPU spins {}, at intervals drawn in 0.5–1.5 × {}, from {} s into each run: the CPU taken from the loop as the host takes it. A miss whose tick falls in a stall or the {} ms after it is near it; it is explained by the stall when, without the stall's time, its answer would have been in time (the kernel trace's rule). A miss near a stall that it does not explain is the loop's recovery, or one of the host's own falling there by chance (the expected number of those is the misses elsewhere times the time near a stall over the time elsewhere). After = ticks published within {} ms of a stall's end.\n",
        crate::stall::STALL_PRIORITY,
        plan.map_or("–".into(), |p| format!(
            "{:.1} ms",
            p.stall.as_secs_f64() * 1e3
        )),
        plan.map_or("–".into(), |p| format!("{:.1} s", p.every.as_secs_f64())),
        crate::stall::FIRST_STALL_AFTER.as_secs(),
        crate::stall::RECOVERY_WINDOW_NS / 1_000_000,
        crate::stall::RECOVERY_WINDOW_NS / 1_000_000,
    );
    let _ = writeln!(
        md,
        "| config | stalls | mean stall µs | misses near a stall | explained by it | not explained | misses elsewhere | of those, expected near a stall by chance | e2e p50 / p99 after | e2e p50 / p99 elsewhere | sensor→estimate p99 after / elsewhere |\n|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|"
    );
    for l in runs {
        if let Some(note) = &l.stall_note {
            let _ = writeln!(md, "| {} | none: {note} | | | | | | | | | |", l.config.name);
        }
        let Some(s) = &l.stall_recovery else { continue };
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} | {} | {} | {} | {} | {:.1} | {} / {} | {} / {} | {} / {} |",
            l.config.name,
            s.stalls,
            s.stall_mean_us,
            s.misses_near,
            s.explained,
            s.misses_near - s.explained,
            s.misses_elsewhere,
            s.chance_near,
            us(s.e2e_after.p50_ns),
            us(s.e2e_after.p99_ns),
            us(s.e2e_elsewhere.p50_ns),
            us(s.e2e_elsewhere.p99_ns),
            us(s.sensor_to_estimate_after.p99_ns),
            us(s.sensor_to_estimate_elsewhere.p99_ns),
        );
    }
    for l in runs {
        let Some(s) = &l.stall_recovery else { continue };
        if s.not_explained.is_empty() {
            continue;
        }
        let list: Vec<String> = s
            .not_explained
            .iter()
            .take(LATE_TICKS_LISTED)
            .map(|m| match m.answer_us {
                Some(a) => format!("{}: answer {a:.0} µs after its tick", m.seq),
                None => format!("{}: no answer", m.seq),
            })
            .collect();
        let _ = writeln!(
            md,
            "\n- `{}`: not explained: {}{}.",
            l.config.name,
            list.join("; "),
            if s.not_explained.len() > LATE_TICKS_LISTED {
                format!("; and {} more", s.not_explained.len() - LATE_TICKS_LISTED)
            } else {
                String::new()
            }
        );
    }
}

/// The late ticks of a run, each by stage (at most [`LATE_TICKS_LISTED`]).
fn late_ticks(md: &mut String, l: &LoopResult) {
    let m = &l.misses;
    if l.stats.late_ticks.is_empty() {
        return;
    }
    let opt = |v: Option<u64>| v.map_or("–".to_string(), us);
    let list: Vec<String> = l
        .stats
        .late_ticks
        .iter()
        .take(LATE_TICKS_LISTED)
        .map(|t| {
            format!(
                "{}: {} / {} / {} / {}",
                t.seq,
                us(t.lateness_ns),
                opt(t.sensor_to_estimate_ns),
                opt(t.estimate_to_command_ns),
                opt(t.solve_ns)
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "  - misses: {} at the start-up, {} preempted, {} slow compute, {} with their stages not recorded, {} host stalls ({} with steal seen), {} outside the sampled windows. Late ticks (seq: physics lateness / sensor→estimate / estimate→command / controller compute, µs): {}{}.",
        m.startup,
        m.preempted,
        m.slow_compute,
        m.unrecorded,
        m.host_stall,
        m.host_stall_with_steal,
        m.outside,
        list.join("; "),
        if l.stats.late_ticks.len() > LATE_TICKS_LISTED {
            format!(
                "; and {} more",
                l.stats.late_ticks.len() - LATE_TICKS_LISTED
            )
        } else {
            String::new()
        }
    );
}

/// Late ticks a verdict lists.
const LATE_TICKS_LISTED: usize = 20;

/// Goal: lockstep runs step at least this many simulated seconds per wall second.
pub const GOAL_LOCKSTEP_SPEED: f64 = 8.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn lockstep_section(md: &mut String, runs: &[crate::lockstep::LockstepRun]) {
    let _ = writeln!(
        md,
        "\n## Lockstep throughput\n\nEach scenario through `aerobot-launch run` in lockstep (the whole process set, recorder included), median of its runs. Stepping = the launcher's `go` to the physics' end; whole run = the `aerobot-launch` command as a user waits for it (process start, readiness, motion injection, stepping, teardown, the recording's analysis).\n"
    );
    let _ = writeln!(
        md,
        "| scenario | runs | simulated s | stepping: sim s / wall s | µs per tick | whole run: sim s / wall s | whole run wall s |"
    );
    let _ = writeln!(md, "|---|--:|--:|--:|--:|--:|--:|");
    let mut scenarios: Vec<&PathBuf> = runs.iter().map(|r| &r.scenario).collect();
    scenarios.dedup();
    let mut worst = f64::INFINITY;
    for sc in scenarios {
        let rs: Vec<&crate::lockstep::LockstepRun> =
            runs.iter().filter(|r| &r.scenario == sc).collect();
        let speed = median(rs.iter().map(|r| r.stepping_speed()).collect());
        worst = worst.min(speed);
        let _ = writeln!(
            md,
            "| `{}` | {} | {:.1} | {:.1} | {:.0} | {:.1} | {:.2} |",
            sc.display(),
            rs.len(),
            rs[0].sim_s,
            speed,
            median(rs.iter().map(|r| r.us_per_tick()).collect()),
            median(rs.iter().map(|r| r.total_speed()).collect()),
            median(rs.iter().map(|r| r.total_wall_s).collect()),
        );
    }
    let _ = writeln!(
        md,
        "\n- **lockstep**: the slowest scenario steps at {worst:.1} × real time — goal ≥ {GOAL_LOCKSTEP_SPEED:.0} × {}.",
        if worst >= GOAL_LOCKSTEP_SPEED {
            "met"
        } else {
            "NOT met"
        }
    );
}

/// The markdown report.
pub fn markdown(r: &BenchReport) -> String {
    let mut md = String::new();
    let m = &r.machine;
    let _ = writeln!(md, "# Aerobot latency benchmark\n");
    let _ = writeln!(
        md,
        "Measured at unix time {} on {} CPU(s) ({}), kernel {}, RT throttling {} µs/s. Load average at start `{}`, at end `{}` (other work on the machine shares these cores). Kernel work on the loop CPU (the last): unbound workqueues on cpumask `{}`, {} of {} IRQs may use it ({}).\n",
        m.unix_time_s,
        m.cpus,
        m.cpu_model,
        m.kernel,
        m.sched_rt_runtime_us,
        m.loadavg_start,
        m.loadavg_end,
        m.workqueue_cpumask,
        m.irqs_on_loop_cpu.0,
        m.irqs_on_loop_cpu.1,
        if std::path::Path::new("/run/aerobot-rt-host.state").exists() {
            "`launch/rt-host.sh apply` in effect"
        } else {
            "`launch/rt-host.sh` not applied"
        }
    );
    if let Some(t) = &r.transport {
        let _ = writeln!(md, "## Transport round trips (µs)\n");
        let _ = writeln!(
            md,
            "Each real sample type between two processes (crossbeam: two threads), pinned as the placement says (same core: CPU {}; split: ping CPU {}, echo CPU {}). `p50 / socket` compares with the Unix-datagram + bincode baseline of the same sample, pacing and placement in this run (< 1: faster). One way = send → echo's receive.\n",
            t.cases.first().map_or(0, |c| c.cpus.0),
            t.cases
                .iter()
                .find(|c| c.placement == Placement::SplitCores)
                .map_or(0, |c| c.cpus.0),
            t.cases
                .iter()
                .find(|c| c.placement == Placement::SplitCores)
                .map_or(0, |c| c.cpus.1),
        );
        transport_findings(&mut md, t);
        let _ = writeln!(md);
        transport_table(&mut md, t);
        let _ = writeln!(
            md,
            "\niceoryx2 resources left after the run (prefix `{}`): {}\n",
            t.iox_prefix,
            if t.leftover_files.is_empty() {
                "none".to_string()
            } else {
                t.leftover_files.join(", ")
            }
        );
    }
    let mut all: Vec<&LoopResult> = r.loops.iter().collect();
    if let Some(s) = &r.soak {
        all.push(s);
    }
    if !all.is_empty() {
        let _ = writeln!(md, "## Full loop (µs; CPU per 1 ms cycle)\n");
        let _ = writeln!(
            md,
            "The real process set under `aerobot-launch run --realtime`, improved-TSID stand/sit motions repeated. e2e = sensor publish → command publish. Misses = ticks physics ran without a fresh command (its 0.8 ms deadline). Lateness = sensor publish − scheduled tick.\n"
        );
        let rows: Vec<(&LoopResult, bool)> = r
            .loops
            .iter()
            .map(|l| (l, false))
            .chain(r.soak.iter().map(|s| (s, true)))
            .collect();
        loop_table(&mut md, &rows);
        let _ = writeln!(md, "\nConfigurations:\n");
        for l in &all {
            let _ = writeln!(
                md,
                "- `{}`: {} (settings via {}; {} motions; load before `{}`){}",
                l.config.name,
                l.config.description,
                l.rt_via,
                l.motions,
                l.loadavg_before,
                if l.rt_warnings.is_empty() {
                    String::new()
                } else {
                    format!("; warnings: {}", l.rt_warnings.join(" | "))
                }
            );
        }
        let floor = floor_of(&r.loops);
        if let Some(f) = floor {
            let _ = writeln!(
                md,
                "\n### Against the floor\n\nRatios to `floor` measured in this run (< 1: below the floor). Misses are attributed from the CPU samples of their {} ms window and the late tick's stages: a loop process preempted (involuntary context switch: the guest gave the CPU to another task), else the controller's compute over {} × its p99 (ours), else the tick's stages not recorded, else a host stall (the guest scheduler kept the loop on its CPU; the time was lost beneath it), with the hypervisor's steal counter moving in the window or not.\n",
                crate::full_loop::SAMPLE_PERIOD.as_millis(),
                crate::cpu_samples::SLOW_COMPUTE_FACTOR
            );
            floor_table(
                &mut md,
                &all.iter().map(|l| (*l).clone()).collect::<Vec<_>>(),
                f,
            );
        }
        if !r.profiles.is_empty() {
            let _ = writeln!(
                md,
                "\n### Where the CPU goes (µs per 1 ms cycle)\n\n`perf record -F {}` on each loop process of a separate run of the configuration (`--profile`), each sample's symbol put into a stage (`benches/src/profile.rs`), times the process's CPU per cycle in that run. kernel = system calls of the wait and the notification, scheduling, wake-ups, timers.\n",
                crate::profile::FREQUENCY_HZ,
            );
            stage_table(&mut md, &r.profiles);
        }
        let injected = all
            .iter()
            .any(|l| l.stall_recovery.is_some() || l.stall_note.is_some());
        if injected {
            stall_section(&mut md, &all);
        }
        let _ = writeln!(md, "\n## Goals\n");
        if injected {
            let _ = writeln!(
                md,
                "Stalls were injected in these runs (`--inject-stall-ms`): they measure the loop's recovery, and the goals are not judged on them."
            );
        } else {
            if let Some(d) = r.loops.iter().find(|l| l.config.name == "default") {
                verdict(&mut md, "default", d, floor);
            }
            if let Some(b) = best_loop(&r.loops) {
                verdict(&mut md, "best", b, floor);
            }
            if let Some(s) = &r.soak {
                verdict(&mut md, "soak", s, floor);
            }
        }
    }
    if !r.lockstep.is_empty() {
        lockstep_section(&mut md, &r.lockstep);
    }
    if !r.failures.is_empty() {
        let _ = writeln!(md, "\n## Failed configurations\n");
        for (name, err) in &r.failures {
            let _ = writeln!(md, "- `{name}`: {err}");
        }
    }
    md
}

/// Writes `bench.json`, `report.md` and `latency.svg` into `dir` (created).
pub fn write_report(r: &BenchReport, dir: &Path) -> Result<ReportFiles, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let files = ReportFiles {
        json: dir.join("bench.json"),
        markdown: dir.join("report.md"),
        figure: dir.join("latency.svg"),
    };
    let json = serde_json::to_string_pretty(r)?;
    std::fs::write(&files.json, json).map_err(|source| ReportError::Io {
        path: files.json.clone(),
        source,
    })?;
    std::fs::write(&files.markdown, markdown(r)).map_err(|source| ReportError::Io {
        path: files.markdown.clone(),
        source,
    })?;
    crate::figure::draw_figure(r, &files.figure)?;
    Ok(files)
}
