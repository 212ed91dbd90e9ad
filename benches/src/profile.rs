//! Where each loop process's CPU goes, per cycle: `perf record` samples each process for a
//! few seconds of the run (its on-CPU time, user and kernel, at [`FREQUENCY_HZ`]), and every
//! sample's symbol is put into a [`Stage`] by its name. Multiplied by the process's measured
//! CPU per cycle, the shares give µs per cycle per stage. Nothing is instrumented, so the
//! profiled run is the real one (perf's own sampling costs a few per cent).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use serde::{Deserialize, Serialize};

/// Sampling frequency of `perf record`, Hz.
pub const FREQUENCY_HZ: u32 = 4999;

/// What a CPU sample was doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// The process's own algorithm: model, simulator, filters, observer, controller, solver,
    /// planner, nalgebra, libm.
    Compute,
    /// iceoryx2 in user space and the stack's transport wrapper (loan, send, receive, notify).
    Transport,
    /// The kernel: system calls of the wait and the notification (ppoll, recvfrom, sendto,
    /// clock_nanosleep), scheduling and wake-ups, timer and interrupt work.
    Kernel,
    /// The service shell: heartbeat, peer watchdog, node registry, signal checks.
    Shell,
    /// `tracing` and its subscriber.
    Logging,
    /// The memory allocator.
    Alloc,
    /// Clock reads, memcpy and the rest of libc and the vDSO.
    Libc,
    /// Anything else.
    Other,
}

impl Stage {
    /// Every stage, in report order.
    pub const ALL: [Stage; 8] = [
        Stage::Compute,
        Stage::Transport,
        Stage::Kernel,
        Stage::Shell,
        Stage::Logging,
        Stage::Alloc,
        Stage::Libc,
        Stage::Other,
    ];

    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Compute => "compute",
            Stage::Transport => "transport",
            Stage::Kernel => "kernel",
            Stage::Shell => "shell",
            Stage::Logging => "logging",
            Stage::Alloc => "alloc",
            Stage::Libc => "libc",
            Stage::Other => "other",
        }
    }
}

/// The stage of a sample in shared object `dso` at symbol `sym` (as `perf report` prints
/// them).
pub fn classify(dso: &str, sym: &str) -> Stage {
    if dso.contains("kernel") || sym.starts_with("[k]") {
        return Stage::Kernel;
    }
    let sym = sym.trim_start_matches("[.]").trim();
    let has = |p: &str| sym.contains(p);
    if has("malloc") || has("free") || has("__rdl_") || has("__rust_alloc") || has("realloc") {
        Stage::Alloc
    } else if has("tracing") {
        Stage::Logging
    } else if has("aerobot_service::")
        || has("watch::")
        || has("Heartbeat")
        || has("PeerWatch")
        || has("signal::")
        || has("SignalHandler")
        || has("list_nodes")
        || has("Node<")
    {
        Stage::Shell
    } else if has("iceoryx2") || has("aerobot_transport::") {
        Stage::Transport
    } else if has("aerobot_")
        || has("nalgebra::")
        || has("clarabel")
        || dso.contains("libm")
        || has("sincos")
        || has("atan")
        || has("exp")
    {
        Stage::Compute
    } else if dso.contains("libc") || dso.contains("vdso") || has("mem") || has("clock_gettime") {
        Stage::Libc
    } else {
        Stage::Other
    }
}

/// Shares of each stage in a `perf report --sort dso,sym` listing (percent lines).
pub fn shares(report: &str) -> BTreeMap<Stage, f64> {
    let mut out = BTreeMap::new();
    let mut total = 0.0;
    for line in report.lines() {
        let line = line.trim();
        let Some((pct, rest)) = line.split_once('%') else {
            continue;
        };
        let Ok(p) = pct.trim().parse::<f64>() else {
            continue;
        };
        let rest = rest.trim();
        let (dso, sym) = rest.split_once(char::is_whitespace).unwrap_or((rest, ""));
        *out.entry(classify(dso, sym.trim())).or_insert(0.0) += p;
        total += p;
    }
    if total > 0.0 {
        for v in out.values_mut() {
            *v /= total;
        }
    }
    out
}

/// System calls and context switches of one process, per 1 ms cycle (`perf stat`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SyscallCounts {
    /// Every system call (`raw_syscalls:sys_enter`).
    pub syscalls: f64,
    /// `futex` calls (a contended lock or a condition variable).
    pub futex: f64,
    /// Context switches.
    pub context_switches: f64,
}

/// The counts of a `perf stat -x,` output (its stderr) over `cycles` cycles.
pub fn parse_stat(text: &str, cycles: f64) -> Option<SyscallCounts> {
    let mut c = SyscallCounts::default();
    let mut seen = 0;
    for line in text.lines() {
        let mut f = line.split(',');
        let (Some(count), Some(_unit), Some(event)) = (f.next(), f.next(), f.next()) else {
            continue;
        };
        let Ok(n) = count.trim().parse::<f64>() else {
            continue;
        };
        let slot = match event.trim() {
            "raw_syscalls:sys_enter" => &mut c.syscalls,
            "syscalls:sys_enter_futex" => &mut c.futex,
            "context-switches" | "cs" => &mut c.context_switches,
            _ => continue,
        };
        *slot = n / cycles;
        seen += 1;
    }
    (seen > 0 && cycles > 0.0).then_some(c)
}

/// `perf record` and `perf stat` of several processes at once.
#[derive(Debug)]
pub struct Profiler {
    runs: Vec<(String, Child, PathBuf)>,
    stats: Vec<(String, Child)>,
    seconds: f64,
}

impl Profiler {
    /// Starts `perf record` on each `(name, pid)` for `seconds`, writing into `dir`. `Err`:
    /// why perf cannot be used (the report says so and goes on without a breakdown).
    pub fn start(
        dir: &Path,
        processes: &[(String, u32)],
        seconds: f64,
    ) -> Result<Profiler, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut runs = Vec::new();
        for (name, pid) in processes {
            let data = dir.join(format!("perf-{name}.data"));
            let child = Command::new("perf")
                .args(["record", "-q", "-F", &FREQUENCY_HZ.to_string(), "-p"])
                .arg(pid.to_string())
                .arg("-o")
                .arg(&data)
                .args(["--", "sleep", &format!("{seconds:.1}")])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| format!("perf record: {e} (install linux-perf for the breakdown)"))?;
            runs.push((name.clone(), child, data));
        }
        let mut stats = Vec::new();
        for (name, pid) in processes {
            let child = Command::new("perf")
                .args([
                    "stat",
                    "-x,",
                    "-e",
                    "raw_syscalls:sys_enter,syscalls:sys_enter_futex,context-switches",
                    "-p",
                ])
                .arg(pid.to_string())
                .args(["--", "sleep", &format!("{seconds:.1}")])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|e| format!("perf stat: {e}"))?;
            stats.push((name.clone(), child));
        }
        Ok(Profiler {
            runs,
            stats,
            seconds,
        })
    }

    /// Waits for every `perf stat` and returns each process's counts per cycle (a process
    /// whose count failed, e.g. without tracepoint access, is left out).
    pub fn syscalls(&mut self) -> BTreeMap<String, SyscallCounts> {
        let cycles = self.seconds * 1e3;
        let mut out = BTreeMap::new();
        for (name, child) in std::mem::take(&mut self.stats) {
            let Ok(o) = child.wait_with_output() else {
                continue;
            };
            if let Some(c) = parse_stat(&String::from_utf8_lossy(&o.stderr), cycles) {
                out.insert(name, c);
            }
        }
        out
    }

    /// Waits for every `perf record` and returns each process's stage shares (a process whose
    /// profile failed is left out).
    pub fn finish(mut self) -> BTreeMap<String, BTreeMap<Stage, f64>> {
        // Reap the counters too (their results are read by `syscalls` before this).
        let _ = self.syscalls();
        let mut out = BTreeMap::new();
        for (name, mut child, data) in self.runs {
            if !child.wait().is_ok_and(|s| s.success()) {
                continue;
            }
            let Ok(o) = Command::new("perf")
                .args([
                    "report",
                    "--stdio",
                    "-q",
                    "--no-children",
                    "--sort",
                    "dso,sym",
                    "-i",
                ])
                .arg(&data)
                .stderr(Stdio::null())
                .output()
            else {
                continue;
            };
            let s = shares(&String::from_utf8_lossy(&o.stdout));
            if !s.is_empty() {
                out.insert(name, s);
            }
        }
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn symbols_go_to_their_stage() {
        assert_eq!(
            classify("[kernel.kallsyms]", "[k] do_sys_poll"),
            Stage::Kernel
        );
        assert_eq!(
            classify(
                "aerobot-physics",
                "[.] aerobot_sim::simulator::Simulator::step"
            ),
            Stage::Compute
        );
        assert_eq!(
            classify(
                "aerobot-physics",
                "[.] iceoryx2::port::notifier::Notifier<Service>::__internal_notify"
            ),
            Stage::Transport
        );
        assert_eq!(
            classify(
                "aerobot-controller",
                "[.] aerobot_transport::watch::PeerWatch<_>::check"
            ),
            Stage::Shell
        );
        assert_eq!(classify("libc.so.6", "[.] malloc"), Stage::Alloc);
        assert_eq!(classify("libm.so.6", "[.] __sincos_fma"), Stage::Compute);
        assert_eq!(
            classify("libc.so.6", "[.] __memmove_avx_unaligned_erms"),
            Stage::Libc
        );
        assert_eq!(
            classify(
                "aerobot-estimator",
                "[.] tracing_core::dispatcher::get_default"
            ),
            Stage::Logging
        );
    }

    #[test]
    fn perf_stat_counts_are_read_per_cycle() {
        let text = "3000,,raw_syscalls:sys_enter,1000000,100.00,,\n\
                    0,,syscalls:sys_enter_futex,1000000,100.00,,\n\
                    2000,,context-switches,1000000,100.00,,\n";
        let c = parse_stat(text, 1000.0).unwrap();
        assert_eq!((c.syscalls, c.futex, c.context_switches), (3.0, 0.0, 2.0));
        assert!(parse_stat("<not supported>,,raw_syscalls:sys_enter", 10.0).is_none());
    }

    #[test]
    fn shares_of_a_report_sum_to_one() {
        let report = "    15.56%  [kernel.kallsyms]  [k] _raw_spin_unlock_irqrestore\n\
                      \x20    4.86%  aerobot-physics    [.] aerobot_sim::simulator::Simulator::step\n\
                      # comment\n\
                      \x20    3.47%  libc.so.6          [.] ppoll\n";
        let s = shares(report);
        let total: f64 = s.values().sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!((s[&Stage::Kernel] - 15.56 / 23.89).abs() < 1e-9);
        assert!(s.contains_key(&Stage::Compute) && s.contains_key(&Stage::Libc));
    }
}
