//! Kernel evidence for a run's deadline misses (`aerobot-bench loop --kernel-trace`).
//!
//! A tracefs instance of its own ([`KernelTrace`]) records every CPU's scheduling, timer and
//! interrupt events while the run goes, stamped with `CLOCK_MONOTONIC` (the samples' clock).
//! [`dark_intervals`] then finds the stretches in which a CPU owed work to a loop process and
//! the trace shows nothing at all on that CPU ([`Owed`]): the process was running there (ours
//! make an event within microseconds), or was runnable with the CPU idle, or a timer was due
//! and its interrupt did not come. A running guest does not do that; the hypervisor taking
//! the virtual CPU away does (so would the guest kernel with interrupts off for as long, not
//! the stack either way). A loop process runnable behind a task that merely went on running
//! is not dark: the guest did not preempt that task ([`Owed::Behind`], reported apart).
//! [`attribute`] then calls a miss a host stall when the dark time accounts for it.
//!
//! Found on 2026-12-18 with a full trace (every event, every system call) of a 600 s soak
//! here: the misses looked at came with the loop CPU dark for 0.6–1.8 ms (once in the middle
//! of the estimator's own `clock_nanosleep` entry), often with the other CPU dark at the same
//! time, or with the loop waiting behind DAMON's `kdamond` or an unbound kworker for up to
//! 1.6 ms (`launch/rt-host.sh` moves those off the loop CPU). The guest's steal time
//! (`/proc/stat`) was 0.56 % of the loop CPU's time since boot.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Where tracefs is mounted.
pub const TRACEFS: &str = "/sys/kernel/tracing";

/// A gap shorter than this is never dark: a loop process computing, or another task running
/// between two events (the controller's longest solves are ~0.2 ms).
pub const MIN_DARK_NS: u64 = 200_000;

/// A timer still pending this long after its expiry is one whose expiry the trace did not
/// see (lost, or cut out of an excerpt), not a stall: the longest dark stretch seen was 11 ms.
const STALE_TIMER_NS: u64 = 100_000_000;

/// The events recorded: enough to know, at every moment, what each CPU runs, who waits for it
/// and which timers are due; cheap enough (~15 per cycle on the loop CPU) not to change the
/// run much.
const EVENTS: [&str; 10] = [
    "sched/sched_switch",
    "sched/sched_wakeup",
    "timer/hrtimer_start",
    "timer/hrtimer_cancel",
    "timer/hrtimer_expire_entry",
    "irq_vectors/local_timer_entry",
    "irq_vectors/call_function_single_entry",
    "irq_vectors/reschedule_entry",
    "irq/irq_handler_entry",
    "irq/softirq_entry",
];

/// Why a kernel trace could not be taken or read.
#[derive(Debug, Error)]
pub enum TraceError {
    /// No tracefs (not mounted, or not root).
    #[error("no tracefs at {0}: mount it (mount -t tracefs nodev {0}) and run as root")]
    NoTracefs(PathBuf),
    /// A tracefs file or the trace's copy could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TraceError + '_ {
    move |source| TraceError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A tracefs instance recording [`EVENTS`] on every CPU, removed when finished or dropped.
#[derive(Debug)]
pub struct KernelTrace {
    dir: PathBuf,
}

impl KernelTrace {
    /// Creates the instance `aerobot-bench-<pid>` with a ring buffer of `buffer_kb` per CPU
    /// (new events are dropped, and counted, once it is full) and starts recording.
    pub fn start(buffer_kb: u64) -> Result<KernelTrace, TraceError> {
        let root = Path::new(TRACEFS);
        if !root.join("instances").is_dir() {
            return Err(TraceError::NoTracefs(root.to_path_buf()));
        }
        let dir = root
            .join("instances")
            .join(format!("aerobot-bench-{}", std::process::id()));
        if !dir.is_dir() {
            std::fs::create_dir(&dir).map_err(io(&dir))?;
        }
        let trace = KernelTrace { dir };
        trace.write("trace_clock", "mono")?;
        trace.write("options/overwrite", "0")?;
        trace.write("buffer_size_kb", &buffer_kb.to_string())?;
        for e in EVENTS {
            trace.write(&format!("events/{e}/enable"), "1")?;
        }
        trace.write("tracing_on", "1")?;
        Ok(trace)
    }

    fn write(&self, file: &str, value: &str) -> Result<(), TraceError> {
        let p = self.dir.join(file);
        std::fs::write(&p, value).map_err(io(&p))
    }

    /// Stops recording, writes the trace as text to `out` and returns the events the buffer
    /// had no room for (overwritten or dropped; 0: the trace is complete).
    pub fn finish(self, out: &Path) -> Result<u64, TraceError> {
        self.write("tracing_on", "0")?;
        let src = self.dir.join("trace");
        let mut from = std::fs::File::open(&src).map_err(io(&src))?;
        let mut to = std::io::BufWriter::new(std::fs::File::create(out).map_err(io(out))?);
        std::io::copy(&mut from, &mut to).map_err(io(out))?;
        to.flush().map_err(io(out))?;
        let mut lost = 0;
        if let Ok(cpus) = std::fs::read_dir(self.dir.join("per_cpu")) {
            for c in cpus.flatten() {
                let stats = std::fs::read_to_string(c.path().join("stats")).unwrap_or_default();
                lost += stats
                    .lines()
                    .filter_map(|l| {
                        l.strip_prefix("overrun: ")
                            .or_else(|| l.strip_prefix("dropped events: "))
                    })
                    .filter_map(|v| v.trim().parse::<u64>().ok())
                    .sum::<u64>();
            }
        }
        Ok(lost)
    }
}

impl Drop for KernelTrace {
    fn drop(&mut self) {
        let _ = std::fs::write(self.dir.join("tracing_on"), "0");
        for e in EVENTS {
            let _ = std::fs::write(self.dir.join(format!("events/{e}/enable")), "0");
        }
        let _ = std::fs::remove_dir(&self.dir);
    }
}

/// What a dark CPU owed, and to which process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Owed {
    /// The process was running there (our processes make an event within microseconds:
    /// a system call, a switch; the controller's solve is the longest stretch without one).
    Running(u32),
    /// The process was runnable there (woken, or preempted) and the CPU idle.
    Runnable(u32),
    /// A timer was due (the interval starts at its expiry) and did not fire, while the CPU
    /// owed a loop process work (pid: the process).
    TimerDue(u32),
    /// Not dark: the process was runnable behind another task (pid: that task) that ran on
    /// without an event, no timer due — the guest kernel not preempting it (a kernel thread
    /// in non-preemptible code: `launch/rt-host.sh` moves them off the loop CPU). Never
    /// counted by [`dark_within`].
    Behind(u32),
}

/// A stretch of at least [`MIN_DARK_NS`] in which `cpu` owed work to a loop process and the
/// trace shows nothing on it (ns, `CLOCK_MONOTONIC`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dark {
    /// The CPU.
    pub cpu: u32,
    /// Its last event before the gap, or the timer's expiry.
    pub from_ns: u64,
    /// Its first event after the gap.
    pub to_ns: u64,
    /// What it owed.
    pub owed: Owed,
}

/// One parsed trace line.
#[derive(Debug, PartialEq)]
struct Line<'a> {
    cpu: u32,
    pid: u32,
    t_ns: u64,
    event: &'a str,
    fields: &'a str,
}

/// Parses `<comm>-<pid> [<cpu>] <flags> <s>.<us>: <event>: <fields>`; `None` for comments and
/// other lines.
fn parse(line: &str) -> Option<Line<'_>> {
    let open = line.find(" [")?;
    let close = open + line[open..].find(']')?;
    let pid = line[..open].trim_end().rsplit('-').next()?.parse().ok()?;
    let cpu = line[open + 2..close].trim().parse().ok()?;
    let mut rest = line[close + 1..].split_whitespace();
    let _flags = rest.next()?;
    let stamp = rest.next()?.strip_suffix(':')?;
    let (s, frac) = stamp.split_once('.')?;
    let frac_ns: u64 = match frac.len() {
        6 => frac.parse::<u64>().ok()? * 1_000,
        9 => frac.parse().ok()?,
        _ => return None,
    };
    let t_ns = s.parse::<u64>().ok()? * 1_000_000_000 + frac_ns;
    let after_stamp = line.find(stamp)? + stamp.len() + 1;
    let tail = line[after_stamp..].trim_start();
    let (event, fields) = tail.split_once(':')?;
    Some(Line {
        cpu,
        pid,
        t_ns,
        event,
        fields: fields.trim_start(),
    })
}

/// The value of `key=` in a trace line's fields.
fn field<'a>(fields: &'a str, key: &str) -> Option<&'a str> {
    fields.split_whitespace().find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == key).then_some(v)
    })
}

fn num(fields: &str, key: &str) -> Option<u64> {
    field(fields, key)?.parse().ok()
}

#[derive(Debug, Default, Clone)]
struct CpuState {
    last_ns: Option<u64>,
    current: u32,
    runnable: Vec<u32>,
}

/// What a trace covers and where it is dark.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Reading {
    /// The dark stretches, in the order they ended.
    pub dark: Vec<Dark>,
    /// The span every CPU's events cover: from the latest first event to the earliest last
    /// one (a full buffer stops one CPU's trace early; its silence after that is not dark).
    pub covered: Option<(u64, u64)>,
    /// Every involuntary context switch of a loop process, in the order they began.
    pub preemptions: Vec<Preemption>,
    /// The names (`comm`) of the tasks that took a loop process's CPU, by pid.
    pub preemptors: std::collections::BTreeMap<u32, String>,
}

/// An involuntary context switch of a loop process (a `sched_switch` away from it with
/// `prev_state` R: it could have run on, and the guest gave its CPU to another task) and how
/// long it waited for the CPU again (ns, `CLOCK_MONOTONIC`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Preemption {
    /// The loop process.
    pub pid: u32,
    /// The task the CPU went to.
    pub by: u32,
    /// That task is a loop process too (the chain's own priorities: a producer preempts its
    /// consumer).
    pub by_loop: bool,
    /// The switch away from it.
    pub from_ns: u64,
    /// The switch back to it (`None`: not in the trace, or cut by an excerpt break).
    pub to_ns: Option<u64>,
}

impl Preemption {
    /// It overlaps `[from_ns, to_ns]` (one whose end is unknown counts from its start only).
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        self.from_ns <= to_ns && self.to_ns.unwrap_or(self.from_ns) >= from_ns
    }
}

/// The dark stretches of a text trace (`trace` of tracefs, `trace_clock` = `mono`) in which a
/// CPU owed work to one of `pids`: each CPU's gaps between consecutive events of at least
/// `min_ns`. A `[LOST n EVENTS]` mark on a CPU ends its gap without counting it.
pub fn dark_intervals<R: BufRead>(trace: R, pids: &[u32], min_ns: u64) -> Reading {
    // Each CPU's first and last event (an excerpt break or a lost-events mark resets the
    // gap, not these).
    let mut first: Vec<Option<u64>> = Vec::new();
    let mut last_seen: Vec<u64> = Vec::new();
    let mut cpus: Vec<CpuState> = Vec::new();
    // Pending timers: (hrtimer, cpu, hard expiry, pid of the loop process that armed it or 0).
    let mut timers: Vec<(u64, u32, u64, u32)> = Vec::new();
    let mut out = Vec::new();
    let mut preemptions: Vec<Preemption> = Vec::new();
    let mut preemptors = std::collections::BTreeMap::new();
    // The preemptions not yet ended: indices into `preemptions`.
    let mut open: Vec<usize> = Vec::new();
    for line in trace.lines() {
        let Ok(line) = line else { break };
        if line.starts_with(EXCERPT_BREAK) {
            for s in &mut cpus {
                *s = CpuState::default();
            }
            timers.clear();
            open.clear();
            continue;
        }
        if let Some(rest) = line.strip_prefix("CPU:")
            && line.contains("LOST")
        {
            if let Some(c) = rest
                .split_whitespace()
                .next()
                .and_then(|c| c.parse::<usize>().ok())
                && let Some(s) = cpus.get_mut(c)
            {
                s.last_ns = None;
            }
            continue;
        }
        let Some(l) = parse(&line) else { continue };
        let c = l.cpu as usize;
        if cpus.len() <= c {
            cpus.resize(c + 1, CpuState::default());
        }
        if first.len() <= c {
            first.resize(c + 1, None);
            last_seen.resize(c + 1, 0);
        }
        first[c].get_or_insert(l.t_ns);
        last_seen[c] = l.t_ns;
        let s = &mut cpus[c];
        if let Some(last) = s.last_ns {
            // The earliest timer of this CPU that should have fired by now, and the loop
            // process it is owed to (0: not a loop process's timer).
            let is_due = |t: &&(u64, u32, u64, u32)| {
                t.1 == l.cpu && t.2 < l.t_ns && l.t_ns - t.2 < STALE_TIMER_NS
            };
            let due = timers
                .iter()
                .filter(is_due)
                .min_by_key(|t| t.2)
                .map(|t| (t.2.max(last), t.3));
            let loop_timer_due = timers.iter().filter(is_due).any(|t| t.3 != 0);
            let waiting = s.runnable.first().copied();
            let owed = if pids.contains(&s.current) {
                Some((last, Owed::Running(s.current)))
            } else if let (Some(p), 0) = (waiting, s.current) {
                Some((last, Owed::Runnable(p)))
            } else if let Some((from, pid)) = due
                && (waiting.is_some() || loop_timer_due)
            {
                Some((from, Owed::TimerDue(waiting.unwrap_or(pid))))
            } else {
                waiting.map(|_| (last, Owed::Behind(s.current)))
            };
            if let Some((from, owed)) = owed
                && l.t_ns.saturating_sub(from) >= min_ns
            {
                out.push(Dark {
                    cpu: l.cpu,
                    from_ns: from,
                    to_ns: l.t_ns,
                    owed,
                });
            }
        }
        s.last_ns = Some(l.t_ns);
        // The task column is the task the CPU was running at the event (the interrupted
        // one, in an interrupt); a switch changes it below.
        s.current = l.pid;
        match l.event {
            "sched_switch" => {
                let prev = num(l.fields, "prev_pid").unwrap_or(0);
                let next = num(l.fields, "next_pid").unwrap_or(0) as u32;
                let preempted = field(l.fields, "prev_state").is_some_and(|v| v.starts_with('R'));
                if preempted && pids.contains(&(prev as u32)) {
                    s.runnable.push(prev as u32);
                    open.push(preemptions.len());
                    preemptors
                        .entry(next)
                        .or_insert_with(|| field(l.fields, "next_comm").unwrap_or("").to_string());
                    preemptions.push(Preemption {
                        pid: prev as u32,
                        by: next,
                        by_loop: pids.contains(&next),
                        from_ns: l.t_ns,
                        to_ns: None,
                    });
                }
                open.retain(|&i| {
                    let ends = preemptions[i].pid == next;
                    if ends {
                        preemptions[i].to_ns = Some(l.t_ns);
                    }
                    !ends
                });
                s.runnable.retain(|&p| p != next);
                s.current = next;
            }
            "sched_wakeup" => {
                if let (Some(p), Some(target)) = (num(l.fields, "pid"), num(l.fields, "target_cpu"))
                {
                    let p = p as u32;
                    if pids.contains(&p) {
                        let t = target as usize;
                        if cpus.len() <= t {
                            cpus.resize(t + 1, CpuState::default());
                        }
                        if cpus[t].current != p && !cpus[t].runnable.contains(&p) {
                            cpus[t].runnable.push(p);
                        }
                    }
                }
            }
            "hrtimer_start" => {
                // Every timer: one that does not fire when due shows the CPU could not take
                // its interrupt. Its hard expiry (the soft one plus the timer slack).
                if let (Some(h), Some(hard)) = (
                    field(l.fields, "hrtimer").and_then(|h| u64::from_str_radix(h, 16).ok()),
                    num(l.fields, "expires"),
                ) {
                    timers.retain(|t| t.0 != h);
                    let pid = if pids.contains(&l.pid) { l.pid } else { 0 };
                    timers.push((h, l.cpu, hard, pid));
                }
            }
            "hrtimer_cancel" | "hrtimer_expire_entry" => {
                if let Some(h) =
                    field(l.fields, "hrtimer").and_then(|h| u64::from_str_radix(h, 16).ok())
                {
                    timers.retain(|t| t.0 != h);
                }
            }
            _ => {}
        }
    }
    let starts = first.iter().flatten().max().copied();
    let ends = last_seen.iter().copied().filter(|&t| t > 0).min();
    Reading {
        dark: out,
        covered: starts.zip(ends),
        preemptions,
        preemptors,
    }
}

/// The stack's loop processes in a trace, by their names (`aerobot-physics`,
/// `aerobot-estimat[or]`, `aerobot-control[ler]`: the kernel keeps 15 characters).
pub fn stack_pids_of(path: &Path) -> Result<Vec<u32>, TraceError> {
    const NAMES: [&str; 3] = ["aerobot-physics", "aerobot-estimat", "aerobot-control"];
    let f = std::fs::File::open(path).map_err(io(path))?;
    let mut pids: Vec<u32> = Vec::new();
    for line in BufReader::with_capacity(1 << 20, f).lines() {
        let Ok(line) = line else { break };
        let task = line.trim_start();
        if NAMES.iter().any(|n| task.starts_with(n))
            && let Some(l) = parse(&line)
            && !pids.contains(&l.pid)
        {
            pids.push(l.pid);
        }
    }
    Ok(pids)
}

/// Reads [`dark_intervals`] from a trace file.
pub fn dark_intervals_of(path: &Path, pids: &[u32]) -> Result<Reading, TraceError> {
    let f = std::fs::File::open(path).map_err(io(path))?;
    Ok(dark_intervals(
        BufReader::with_capacity(1 << 20, f),
        pids,
        MIN_DARK_NS,
    ))
}

/// The dark time inside `[from_ns, to_ns]`: on the CPU with the most of it (the chain stalls
/// where it runs; two CPUs dark at once are one stall for it).
pub fn dark_within(dark: &[Dark], from_ns: u64, to_ns: u64) -> u64 {
    let mut by_cpu: Vec<u64> = Vec::new();
    for d in dark.iter().filter(|d| !matches!(d.owed, Owed::Behind(_))) {
        let (a, b) = (d.from_ns.max(from_ns), d.to_ns.min(to_ns));
        if b > a {
            let c = d.cpu as usize;
            if by_cpu.len() <= c {
                by_cpu.resize(c + 1, 0);
            }
            by_cpu[c] += b - a;
        }
    }
    by_cpu.into_iter().max().unwrap_or(0)
}

/// A miss is explained by a host stall when the dark time between its sample and the next
/// covers the loop's slack: the command deadline less the run's end-to-end p99. Without the
/// dark time the chain would have answered in time.
pub fn explained(dark_ns: u64, deadline_ns: u64, e2e_p99_ns: u64) -> bool {
    dark_ns > 0 && dark_ns >= deadline_ns.saturating_sub(e2e_p99_ns)
}

/// One miss of the running loop, by the kernel trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracedMiss {
    /// The seq of the tick whose answer missed.
    pub seq: u64,
    /// Where its window starts: the tick's scheduled time (`CLOCK_MONOTONIC`, ns).
    pub sensor_wall_ns: u64,
    /// Its answer's latency from the tick's scheduled time, µs; `None`: not recorded.
    #[serde(default)]
    pub answer_us: Option<f64>,
    /// Dark time in its window, µs ([`dark_within`]).
    pub dark_us: f64,
    /// The trace covers the window (every CPU traced before and after it).
    #[serde(default)]
    pub traced: bool,
    /// Explained by a host stall ([`attribute`]).
    pub host_stall: bool,
    /// A loop process preempted between its tick and its deadline ([`preempted_before`]):
    /// one by a task outside the loop if there was one, else the first.
    #[serde(default)]
    pub preempted: Option<Preemption>,
}

impl TracedMiss {
    /// How the report marks it: `""` (a host stall), `" (not explained)"` or
    /// `" (outside the trace)"`.
    pub fn mark(&self) -> &'static str {
        match (self.traced, self.host_stall) {
            (false, _) => " (outside the trace)",
            (true, false) => " (not explained)",
            (true, true) => "",
        }
    }

    /// How the report marks a preemption before its deadline: `""` (none), `", preempted
    /// in the loop"` (by another loop process) or `", preempted by pid N"`.
    pub fn preempted_mark(&self) -> String {
        match self.preempted {
            None => String::new(),
            Some(p) if p.by_loop => ", preempted in the loop".to_string(),
            Some(p) => format!(", preempted by pid {}", p.by),
        }
    }
}

/// A run's misses read against its kernel trace.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TracedMisses {
    /// Events the trace buffer had no room for (0: the trace is complete).
    pub lost_events: u64,
    /// Misses of the running loop (after the chain's first answer in time).
    pub misses: u64,
    /// Of them, explained by a host stall.
    pub host_stall: u64,
    /// Of them, outside what the trace covers (a full buffer ends a CPU's trace early).
    #[serde(default)]
    pub untraced: u64,
    /// Of the traced ones, those with a loop process preempted between the tick and its
    /// deadline ([`preempted_before`]): not host stalls by the issue's definition ("no
    /// involuntary context switch of the process"), read in the miss's own window.
    #[serde(default)]
    pub preempted: u64,
    /// Of those, the ones with a loop process preempted by a task outside the loop.
    #[serde(default)]
    pub preempted_by_other: u64,
    /// Involuntary context switches of a loop process in the running loop (from the sample
    /// after the chain's first answer in time to the last; the start-up has its own, while
    /// the controller sets up): all, and by a task outside the loop.
    #[serde(default)]
    pub preemptions: (u64, u64),
    /// The tasks outside the loop behind [`Self::preemptions`]' second count: `(comm, pid,
    /// preemptions)`, the most first.
    #[serde(default)]
    pub preemptors: Vec<(String, u32, u64)>,
    /// Dark stretches owed to a loop process over the whole run.
    pub dark_count: u64,
    /// Total dark time, ms.
    pub dark_total_ms: f64,
    /// Longest dark stretch, µs.
    pub dark_max_us: f64,
    /// Stretches of at least [`MIN_DARK_NS`] in which a loop process waited behind another
    /// task that the guest kernel did not preempt ([`Owed::Behind`]; not dark).
    #[serde(default)]
    pub behind_count: u64,
    /// The longest of them, µs.
    #[serde(default)]
    pub behind_max_us: f64,
    /// The misses, in seq order (at most [`crate::analysis::LATE_TICKS_KEPT`]).
    pub by_miss: Vec<TracedMiss>,
    /// The trace's lines within 3 ms of each miss.
    pub excerpt: PathBuf,
}

impl TracedMisses {
    /// `": kworker/1:2H (pid 99) 3, ..."` ([`Self::preemptors`]), or `""` for none.
    pub fn preemptors_list(&self) -> String {
        if self.preemptors.is_empty() {
            return String::new();
        }
        let by: Vec<String> = self
            .preemptors
            .iter()
            .map(|(name, pid, n)| format!("{name} (pid {pid}) {n}"))
            .collect();
        format!(": {}", by.join(", "))
    }
}

/// The window of one miss of the running loop: the tick whose answer missed, from its
/// scheduled time to the next sample (`CLOCK_MONOTONIC`, ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissWindow {
    /// The seq of the tick whose answer missed.
    pub seq: u64,
    /// The tick's scheduled time: 1.1 periods before the next sample (the next tick's step
    /// and wake-up are under 0.1 period), or its own sample if earlier — a stall that made
    /// the physics publish the sample late counts, as it ate the same deadline.
    pub tick_ns: u64,
    /// The next sample's publication.
    pub next_ns: u64,
    /// Misses counted there (the growth of `missed_commands`).
    pub count: u64,
}

/// The misses of `sensor` after the chain's first answer in time (`loop_closed_seq`): a
/// sample whose `missed_commands` grew counts a miss of the tick before it.
pub fn miss_windows(
    sensor: &[aerobot_msgs::SensorSample],
    loop_closed_seq: u64,
) -> Vec<MissWindow> {
    let mut sorted: Vec<&aerobot_msgs::SensorSample> = sensor.iter().collect();
    sorted.sort_by_key(|s| s.header.seq);
    let mut out = Vec::new();
    for w in sorted.windows(2) {
        let count = w[1].missed_commands.saturating_sub(w[0].missed_commands);
        if count == 0 || w[1].header.seq <= loop_closed_seq {
            continue;
        }
        let seq = w[1].header.seq - 1;
        let next_ns = w[1].header.wall_ns;
        let scheduled = next_ns.saturating_sub(crate::full_loop::PERIOD_NS * 11 / 10);
        let tick_ns = if w[0].header.seq == seq {
            w[0].header.wall_ns.min(scheduled)
        } else {
            scheduled
        };
        out.push(MissWindow {
            seq,
            tick_ns,
            next_ns,
            count,
        });
    }
    out
}

/// The first answer (command publication, ns) to each sample seq of `command`.
pub fn first_answers(
    command: &[aerobot_msgs::ActuatorCommand],
) -> std::collections::HashMap<u64, u64> {
    let mut answers = std::collections::HashMap::new();
    for c in command {
        let a = answers
            .entry(c.header.source_seq)
            .or_insert(c.header.wall_ns);
        *a = (*a).min(c.header.wall_ns);
    }
    answers
}

/// The verdict on one miss against the `dark` stretches: (end of its window, dark time in
/// it, explained). Explained when, without the dark time in its window, it would have been
/// in time:
/// - its answer recorded (`answer_ns`, the first command answering it): the answer's latency
///   from the tick, less the dark time between the two, is within `deadline_ns`;
/// - no answer recorded (the chain answered a later sample): the dark time between the tick
///   and the next sample covers the loop's slack ([`explained`]).
pub fn verdict(
    m: &MissWindow,
    answer_ns: Option<u64>,
    dark: &[Dark],
    deadline_ns: u64,
    e2e_p99_ns: u64,
) -> (u64, u64, bool) {
    match answer_ns.map(|a| a.saturating_sub(m.tick_ns)) {
        Some(latency) => {
            let d = dark_within(dark, m.tick_ns, m.tick_ns + latency);
            let to = (m.tick_ns + latency).max(m.next_ns);
            (to, d, d > 0 && latency.saturating_sub(d) <= deadline_ns)
        }
        None => {
            let d = dark_within(dark, m.tick_ns, m.next_ns);
            (m.next_ns, d, explained(d, deadline_ns, e2e_p99_ns))
        }
    }
}

/// The preemptions of a loop process that overlap a miss's window up to its deadline: from
/// the tick ([`MissWindow::tick_ns`]) to `deadline_ns` after the tick before the next sample
/// (the next sample's publication less a period: its tick plus the physics' step). A
/// preemption that begins after the deadline — the physics taking its next tick from a chain
/// that a stall left behind — cannot have made the miss. The window's ends lean late: a stall
/// in the physics' next step moves the end on, and more preemptions count.
pub fn preempted_before<'a>(
    m: &MissWindow,
    preemptions: &'a [Preemption],
    deadline_ns: u64,
) -> impl Iterator<Item = &'a Preemption> {
    let end = (m.next_ns + deadline_ns).saturating_sub(crate::full_loop::PERIOD_NS);
    let from = m.tick_ns;
    preemptions.iter().filter(move |p| p.overlaps(from, end))
}

/// Reads each miss of `sensor` ([`miss_windows`]) against the trace ([`verdict`],
/// [`preempted_before`]).
pub fn attribute(
    sensor: &[aerobot_msgs::SensorSample],
    command: &[aerobot_msgs::ActuatorCommand],
    reading: &Reading,
    loop_closed_seq: u64,
    deadline_ns: u64,
    e2e_p99_ns: u64,
) -> TracedMisses {
    let dark = &reading.dark;
    let answers = first_answers(command);
    let behind = |d: &&Dark| matches!(d.owed, Owed::Behind(_));
    let len = |d: &Dark| d.to_ns - d.from_ns;
    let running = sensor
        .iter()
        .filter(|s| s.header.seq > loop_closed_seq)
        .map(|s| s.header.wall_ns);
    let span = running.clone().min().zip(running.max());
    let in_loop: Vec<&Preemption> = reading
        .preemptions
        .iter()
        .filter(|p| span.is_some_and(|(a, b)| (a..=b).contains(&p.from_ns)))
        .collect();
    let mut out = TracedMisses {
        dark_count: dark.iter().filter(|d| !behind(d)).count() as u64,
        dark_total_ms: dark.iter().filter(|d| !behind(d)).map(len).sum::<u64>() as f64 * 1e-6,
        dark_max_us: dark
            .iter()
            .filter(|d| !behind(d))
            .map(len)
            .max()
            .unwrap_or(0) as f64
            * 1e-3,
        behind_count: dark.iter().filter(behind).count() as u64,
        behind_max_us: dark.iter().filter(behind).map(len).max().unwrap_or(0) as f64 * 1e-3,
        preemptions: (
            in_loop.len() as u64,
            in_loop.iter().filter(|p| !p.by_loop).count() as u64,
        ),
        preemptors: {
            let mut by: std::collections::BTreeMap<u32, u64> = Default::default();
            for p in in_loop.iter().filter(|p| !p.by_loop) {
                *by.entry(p.by).or_default() += 1;
            }
            let mut v: Vec<(String, u32, u64)> = by
                .into_iter()
                .map(|(pid, n)| {
                    let name = reading.preemptors.get(&pid).cloned().unwrap_or_default();
                    (name, pid, n)
                })
                .collect();
            v.sort_by(|a, b| b.2.cmp(&a.2).then(a.1.cmp(&b.1)));
            v
        },
        ..TracedMisses::default()
    };
    for m in miss_windows(sensor, loop_closed_seq) {
        let answer = answers.get(&m.seq).copied();
        let (to, d, host) = verdict(&m, answer, dark, deadline_ns, e2e_p99_ns);
        let traced = reading
            .covered
            .is_some_and(|(a, b)| a <= m.tick_ns && to <= b);
        let mut before = preempted_before(&m, &reading.preemptions, deadline_ns);
        let earliest = before.next().copied();
        let preempted = earliest.map(|e| before.find(|p| !p.by_loop).copied().unwrap_or(e));
        out.misses += m.count;
        if !traced {
            out.untraced += m.count;
        } else {
            if host {
                out.host_stall += m.count;
            }
            if let Some(p) = preempted {
                out.preempted += m.count;
                if !p.by_loop {
                    out.preempted_by_other += m.count;
                }
            }
        }
        if out.by_miss.len() < crate::analysis::LATE_TICKS_KEPT {
            out.by_miss.push(TracedMiss {
                seq: m.seq,
                sensor_wall_ns: m.tick_ns,
                answer_us: answer.map(|a| a.saturating_sub(m.tick_ns) as f64 * 1e-3),
                dark_us: d as f64 * 1e-3,
                traced,
                host_stall: traced && host,
                preempted: preempted.filter(|_| traced),
            });
        }
    }
    out
}

/// Marks where an excerpt skips lines: [`dark_intervals`] counts no gap across it.
pub const EXCERPT_BREAK: &str = "# excerpt break";

/// Copies the lines of `trace` within `margin_ns` of any of `times_ns` to `out` (for a
/// reader to check the verdicts, or `aerobot-bench trace-misses` to read them again), with
/// an [`EXCERPT_BREAK`] line where lines were skipped.
pub fn excerpt(
    trace: &Path,
    times_ns: &[u64],
    margin_ns: u64,
    out: &Path,
) -> Result<(), TraceError> {
    let mut times = times_ns.to_vec();
    times.sort_unstable();
    // The first time not more than `margin_ns` before `t`: the only one that can be near it.
    let near = |t: u64| {
        let i = times.partition_point(|&x| x.saturating_add(margin_ns) < t);
        times
            .get(i)
            .is_some_and(|&x| x <= t.saturating_add(margin_ns))
    };
    let f = std::fs::File::open(trace).map_err(io(trace))?;
    let mut to = std::io::BufWriter::new(std::fs::File::create(out).map_err(io(out))?);
    let mut skipped = false;
    for line in BufReader::with_capacity(1 << 20, f).lines() {
        let Ok(line) = line else { break };
        let Some(l) = parse(&line) else { continue };
        if near(l.t_ns) {
            if skipped {
                writeln!(to, "{EXCERPT_BREAK}").map_err(io(out))?;
                skipped = false;
            }
            writeln!(to, "{line}").map_err(io(out))?;
        } else {
            skipped = true;
        }
    }
    to.flush().map_err(io(out))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn parses_trace_lines() {
        let l = parse(
            " aerobot-estimat-24668   [001] d..2. 53479.240196: sched_switch: prev_comm=aerobot-estimat prev_pid=24668 prev_prio=18 prev_state=S ==> next_comm=aerobot-control next_pid=24669 next_prio=19",
        )
        .unwrap();
        assert_eq!((l.cpu, l.pid, l.t_ns), (1, 24668, 53_479_240_196_000));
        assert_eq!(l.event, "sched_switch");
        assert_eq!(num(l.fields, "next_pid"), Some(24669));
        assert_eq!(field(l.fields, "prev_state"), Some("S"));
        let l = parse(
            "          <idle>-0       [000] d.h1. 53479.240008: local_timer_entry: vector=236",
        )
        .unwrap();
        assert_eq!((l.cpu, l.pid, l.event), (0, 0, "local_timer_entry"));
        assert!(parse("# tracer: nop").is_none());
        assert!(parse("").is_none());
    }

    /// The stall behind the miss of tick 46375 in the 2026-12-18 soak (events as recorded,
    /// trimmed): the controller, preempted by the physics at .239052, waits while the
    /// estimator runs until .239110; then CPU 1 shows nothing until .240196.
    #[test]
    fn a_dark_cpu_with_a_loop_process_waiting_is_a_stall() {
        let trace = "\
 aerobot-control-24669   [001] d..2. 53479.239052: sched_switch: prev_comm=aerobot-control prev_pid=24669 prev_prio=19 prev_state=R ==> next_comm=aerobot-physics next_pid=24666 next_prio=17
 aerobot-physics-24666   [001] d..2. 53479.239074: sched_switch: prev_comm=aerobot-physics prev_pid=24666 prev_prio=17 prev_state=S ==> next_comm=aerobot-estimat next_pid=24668 next_prio=18
 aerobot-estimat-24668   [001] ..... 53479.239110: hrtimer_start: hrtimer=00000000185b44ff function=hrtimer_wakeup expires=53479240020000 softexpires=53479240020000 mode=ABS
 aerobot-estimat-24668   [001] d..2. 53479.240196: sched_switch: prev_comm=aerobot-estimat prev_pid=24668 prev_prio=18 prev_state=S ==> next_comm=aerobot-control next_pid=24669 next_prio=19
          <idle>-0       [000] d.h1. 53479.240223: call_function_single_entry: vector=251
";
        let pids = [24666, 24668, 24669];
        let reading = dark_intervals(trace.as_bytes(), &pids, MIN_DARK_NS);
        let dark = reading.dark;
        // Both CPUs traced from CPU 0's first event to CPU 1's last.
        assert_eq!(
            reading.covered,
            Some((53_479_240_223_000, 53_479_240_196_000))
        );
        assert_eq!(
            dark,
            vec![Dark {
                cpu: 1,
                from_ns: 53_479_239_110_000,
                to_ns: 53_479_240_196_000,
                owed: Owed::Running(24668),
            }]
        );
        let d = dark_within(&dark, 53_479_239_067_000, 53_479_240_223_000);
        assert_eq!(d, 1_086_000);
        assert!(explained(d, 800_000, 70_000));
        // Not enough to cover the slack.
        assert!(!explained(300_000, 800_000, 70_000));
        // Other processes' gaps, and short ones, are not dark.
        assert!(
            dark_intervals(trace.as_bytes(), &[1], MIN_DARK_NS)
                .dark
                .is_empty()
        );
        assert!(
            dark_intervals(trace.as_bytes(), &pids, 2_000_000)
                .dark
                .is_empty()
        );
    }

    /// The misses of the 2026-12-18 soak's ticks 26714 and 26715 (times in ms past
    /// 54697 s, as traced): the loop CPU was dark from the physics' timer (due 741.307) until
    /// 743.071, so the physics published both samples late (743.100, 743.171), after tick
    /// 26714's deadline (741.307 + 0.8) and tick 26715's (742.307 + 0.8). The dark time
    /// before each sample counts. Tick 26717 missed with no dark time; tick 26719's answer
    /// came 0.9 ms after its tick with 0.2 ms dark, 0.7 ms without: explained; tick 26721's
    /// came 1.1 ms after it with the same 0.2 ms: not explained.
    #[test]
    fn a_miss_is_a_host_stall_when_the_dark_time_accounts_for_it() {
        let ms = |x: f64| (x * 1e6).round() as u64;
        let sensor = |seq: u64, wall: f64, missed: u64| aerobot_msgs::SensorSample {
            header: aerobot_msgs::Header {
                seq,
                wall_ns: ms(wall),
                ..Default::default()
            },
            missed_commands: missed,
            ..Default::default()
        };
        let s = [
            sensor(26713, 740.340, 0),
            sensor(26714, 743.100, 0),
            sensor(26715, 743.171, 1),
            sensor(26716, 743.371, 2),
            sensor(26717, 744.371, 2),
            sensor(26718, 745.371, 3),
            sensor(26719, 746.371, 3),
            sensor(26720, 747.371, 4),
            sensor(26721, 748.371, 4),
            sensor(26722, 749.371, 5),
        ];
        // An answer published `after` ms past tick `seq`'s scheduled time (1.1 ms before the
        // next sample).
        let answer = |seq: u64, next_wall: f64, after: f64| aerobot_msgs::ActuatorCommand {
            header: aerobot_msgs::Header {
                seq,
                source_seq: seq,
                wall_ns: ms(next_wall - 1.1 + after),
                ..Default::default()
            },
            ..Default::default()
        };
        let dark = |cpu: u32, from: f64, to: f64| Dark {
            cpu,
            from_ns: ms(from),
            to_ns: ms(to),
            owed: Owed::TimerDue(28783),
        };
        let reading = Reading {
            dark: vec![
                dark(1, 741.307, 743.071),
                dark(1, 746.471, 746.671),
                dark(1, 748.471, 748.671),
            ],
            covered: Some((ms(700.0), ms(800.0))),
            preemptions: Vec::new(),
            preemptors: Default::default(),
        };
        let ticks = [answer(26719, 747.371, 0.9), answer(26721, 749.371, 1.1)];
        let t = attribute(&s, &ticks, &reading, 2, 800_000, 89_000);
        let by: Vec<(u64, u64, bool)> = t
            .by_miss
            .iter()
            .map(|m| (m.seq, m.dark_us.round() as u64, m.host_stall))
            .collect();
        // No answer recorded for the first three: from 1.1 periods before the next sample.
        assert_eq!(
            by,
            [
                (26714, 1000, true),
                (26715, 800, true),
                (26717, 0, false),
                (26719, 200, true),
                (26721, 200, false)
            ]
        );
        assert_eq!((t.misses, t.host_stall, t.untraced), (5, 3, 0));
        // A trace that ends before the last windows leaves them untraced, not unexplained.
        let short = Reading {
            covered: Some((ms(700.0), ms(746.0))),
            ..reading
        };
        let t = attribute(&s, &ticks, &short, 2, 800_000, 89_000);
        assert_eq!((t.misses, t.host_stall, t.untraced), (5, 2, 2));
    }

    /// A miss is preempted by the definition when a loop process was switched away
    /// from involuntarily between its tick and its deadline. Ticks 1, 3 and 5 miss (times in ms
    /// past 100 s): the physics takes the controller's CPU at 2.010, after tick 1's deadline
    /// (its next tick, not a cause); a kworker (pid 99) takes it at 3.300, inside tick 3's
    /// window; the physics takes the estimator's at 5.400, inside tick 5's, with no switch back
    /// in the trace. The physics' preemption at 0.500 is the start-up's (before the chain's
    /// first answer, tick 0's): not counted in the running loop.
    #[test]
    fn a_preemption_counts_against_a_miss_only_before_its_deadline() {
        let ms = |x: f64| 100_000_000_000 + (x * 1e6).round() as u64;
        let at = |x: f64| format!("{:.6}", ms(x) as f64 * 1e-9);
        let switch = |x: f64, prev: (&str, u32), state: &str, next: (&str, u32)| {
            format!(
                " {}-{}    [001] d..2. {}: sched_switch: prev_comm={} prev_pid={} prev_prio=19 prev_state={} ==> next_comm={} next_pid={} next_prio=17\n",
                prev.0,
                prev.1,
                at(x),
                prev.0,
                prev.1,
                state,
                next.0,
                next.1
            )
        };
        let (physics, estimator, controller, kworker, idle) = (
            ("aerobot-physics", 1),
            ("aerobot-estimat", 2),
            ("aerobot-control", 3),
            ("kworker/1:2H", 99),
            ("swapper/1", 0),
        );
        let trace = [
            switch(0.0, idle, "R", controller),
            switch(0.500, controller, "R", physics),
            switch(0.600, physics, "S", controller),
            switch(2.010, controller, "R", physics),
            switch(2.060, physics, "S", controller),
            switch(2.100, controller, "S", idle),
            switch(3.200, idle, "R", controller),
            switch(3.300, controller, "R+", kworker),
            switch(3.500, kworker, "S", controller),
            switch(3.550, controller, "S", idle),
            switch(5.300, idle, "R", estimator),
            switch(5.400, estimator, "R", physics),
            switch(5.450, physics, "S", idle),
            switch(7.0, idle, "R", physics),
        ]
        .concat();
        let reading = dark_intervals(trace.as_bytes(), &[1, 2, 3], MIN_DARK_NS);
        assert_eq!(reading.preemptions.len(), 4);
        assert_eq!(
            reading.preemptions[1..],
            [
                Preemption {
                    pid: 3,
                    by: 1,
                    by_loop: true,
                    from_ns: ms(2.010),
                    to_ns: Some(ms(2.060)),
                },
                Preemption {
                    pid: 3,
                    by: 99,
                    by_loop: false,
                    from_ns: ms(3.300),
                    to_ns: Some(ms(3.500)),
                },
                Preemption {
                    pid: 2,
                    by: 1,
                    by_loop: true,
                    from_ns: ms(5.400),
                    to_ns: None,
                },
            ]
        );
        let sensor = |seq: u64, missed: u64| aerobot_msgs::SensorSample {
            header: aerobot_msgs::Header {
                seq,
                wall_ns: ms(seq as f64 + 0.050),
                ..Default::default()
            },
            missed_commands: missed,
            ..Default::default()
        };
        let s = [
            sensor(0, 0),
            sensor(1, 0),
            sensor(2, 1),
            sensor(3, 1),
            sensor(4, 2),
            sensor(5, 2),
            sensor(6, 3),
        ];
        let t = attribute(&s, &[], &reading, 0, 800_000, 89_000);
        let by: Vec<(u64, String)> = t
            .by_miss
            .iter()
            .map(|m| (m.seq, m.preempted_mark()))
            .collect();
        assert_eq!(
            by,
            [
                (1, String::new()),
                (3, ", preempted by pid 99".to_string()),
                (5, ", preempted in the loop".to_string()),
            ]
        );
        assert_eq!(
            (t.misses, t.untraced, t.preempted, t.preempted_by_other),
            (3, 0, 2, 1)
        );
        assert_eq!(t.preemptions, (3, 1));
        assert_eq!(t.preemptors, [("kworker/1:2H".to_string(), 99, 1)]);
        assert_eq!(t.preemptors_list(), ": kworker/1:2H (pid 99) 1");
        // The window ends at the deadline: 0.8 ms after the tick before the next sample.
        let m = miss_windows(&s, 0)[0];
        assert_eq!((m.tick_ns, m.next_ns), (ms(0.950), ms(2.050)));
        let just = |from: f64| Preemption {
            from_ns: ms(from),
            to_ns: Some(ms(from + 0.01)),
            ..reading.preemptions[1]
        };
        assert_eq!(preempted_before(&m, &[just(1.845)], 800_000).count(), 1);
        assert_eq!(preempted_before(&m, &[just(1.855)], 800_000).count(), 0);
        // One that began before the tick counts while it lasts into the window.
        assert_eq!(preempted_before(&m, &[just(0.945)], 800_000).count(), 1);
        assert_eq!(preempted_before(&m, &[just(0.935)], 800_000).count(), 0);
    }

    /// An excerpt keeps the lines within the margin of any time (given in any order), with a
    /// break mark where it skipped some, and drops the lines that are not events.
    #[test]
    fn an_excerpt_keeps_the_lines_near_each_time() {
        let dir = std::env::temp_dir().join(format!("aerobot-excerpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let line = |t: &str| {
            format!(" aerobot-physics-1    [001] d.h.. {t}: local_timer_entry: vector=236\n")
        };
        let trace = ["# tracer: nop\n".to_string()]
            .into_iter()
            .chain(
                [
                    "10.000000",
                    "10.002000",
                    "10.004000",
                    "10.009000",
                    "10.012000",
                    "10.013000",
                    "10.020000",
                ]
                .map(line),
            )
            .collect::<String>();
        let (from, to) = (dir.join("trace"), dir.join("excerpt"));
        std::fs::write(&from, trace).unwrap();
        let ms = |x: u64| 10_000_000_000 + x * 1_000_000;
        excerpt(&from, &[ms(12), ms(1)], 2_000_000, &to).unwrap();
        let kept = std::fs::read_to_string(&to).unwrap();
        let expected = [
            line("10.000000"),
            line("10.002000"),
            format!("{EXCERPT_BREAK}\n"),
            line("10.012000"),
            line("10.013000"),
        ]
        .concat();
        assert_eq!(kept, expected);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The 2026-12-18 soak without `launch/rt-host.sh`: DAMON's kdamond ran on the loop CPU
    /// and went on for 1.6 ms after the physics was woken, with no timer due. The trace saw
    /// the CPU busy: the guest's doing, not a host stall.
    #[test]
    fn a_loop_process_behind_a_kernel_thread_is_not_dark() {
        let trace = "\
       kdamond.0-343     [001] dNh3. 54774.385331: sched_wakeup: comm=aerobot-physics pid=28783 prio=17 target_cpu=001
       kdamond.0-343     [001] d..2. 54774.386919: sched_switch: prev_comm=kdamond.0 prev_pid=343 prev_prio=120 prev_state=R+ ==> next_comm=aerobot-physics next_pid=28783 next_prio=17
";
        let r = dark_intervals(trace.as_bytes(), &[28783], MIN_DARK_NS);
        assert_eq!(r.dark.len(), 1);
        assert_eq!(r.dark[0].owed, Owed::Behind(343));
        assert_eq!(
            dark_within(&r.dark, 54_774_385_000_000, 54_774_387_000_000),
            0
        );
    }

    /// An idle CPU is dark only from the moment a loop process's timer was due; lost events
    /// end a gap without counting it.
    #[test]
    fn an_idle_cpu_is_dark_from_a_due_timer_and_lost_events_are_not_dark() {
        let trace = "\
 aerobot-physics-10   [001] ..... 100.000000: hrtimer_start: hrtimer=00000000000000aa function=hrtimer_wakeup expires=100001000000 softexpires=100001000000 mode=ABS
 aerobot-physics-10   [001] d..2. 100.000010: sched_switch: prev_comm=aerobot-physics prev_pid=10 prev_prio=17 prev_state=S ==> next_comm=swapper/1 next_pid=0 next_prio=120
          <idle>-0       [001] d.h1. 100.001700: hrtimer_expire_entry: hrtimer=00000000000000aa function=hrtimer_wakeup now=100001700000
          <idle>-0       [001] dNh4. 100.001701: sched_wakeup: comm=aerobot-physics pid=10 prio=17 target_cpu=001
CPU:1 [LOST 12 EVENTS]
          <idle>-0       [001] d..2. 100.009000: sched_switch: prev_comm=swapper/1 prev_pid=0 prev_prio=120 prev_state=R ==> next_comm=aerobot-physics next_pid=10 next_prio=17
";
        let dark = dark_intervals(trace.as_bytes(), &[10], MIN_DARK_NS).dark;
        assert_eq!(
            dark,
            vec![Dark {
                cpu: 1,
                from_ns: 100_001_000_000,
                to_ns: 100_001_700_000,
                owed: Owed::TimerDue(10),
            }]
        );
    }
}
