//! CPU placement of benchmark threads and a CPU hog.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use aerobot_process::{RtConfig, RtOutcome, apply_rt};

/// Number of CPUs this process may run on (`sched_getaffinity`), at least 1.
pub fn online_cpus() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Pins the calling thread to `cpu` and, with `fifo`, switches it to `SCHED_FIFO` at that
/// priority. Failures are warnings in the outcome (see [`aerobot_process::apply_rt`]).
pub fn place_thread(cpu: usize, fifo: Option<i32>) -> RtOutcome {
    apply_rt(&RtConfig {
        cpu: Some(cpu),
        fifo_priority: fifo,
        lock_memory: false,
    })
}

/// A thread spinning on one CPU at normal priority (`SCHED_OTHER`, nice 0) until dropped:
/// the "other work on the machine" of a benchmark configuration.
#[derive(Debug)]
pub struct CpuHog {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<u64>>,
    cpu: usize,
}

impl CpuHog {
    /// Starts a hog pinned to `cpu`.
    pub fn start(cpu: usize) -> CpuHog {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let _ = place_thread(cpu, None);
            let mut spins = 0u64;
            while !flag.load(Ordering::Relaxed) {
                for _ in 0..1000 {
                    spins = spins.wrapping_add(1);
                    core::hint::spin_loop();
                }
            }
            spins
        });
        CpuHog {
            stop,
            thread: Some(thread),
            cpu,
        }
    }

    /// The CPU it spins on.
    pub fn cpu(&self) -> usize {
        self.cpu
    }
}

impl Drop for CpuHog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// CPU time (user + system) of process `pid` so far, ns, from `/proc/<pid>/stat` (all its
/// threads, including exited ones). `None` if the process is gone.
pub fn process_cpu_ns(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    parse_stat_cpu_ns(&stat, clock_ticks_per_s())
}

/// `utime + stime` of a `/proc/<pid>/stat` line, ns (`ticks_per_s` = `sysconf(_SC_CLK_TCK)`).
pub fn parse_stat_cpu_ns(stat: &str, ticks_per_s: u64) -> Option<u64> {
    // The command name (field 2) is in parentheses and may contain spaces: split after it.
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace();
    // rest starts at field 3 (state); utime is field 14, stime field 15.
    let utime: u64 = fields.nth(11)?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some((utime + stime) * (1_000_000_000 / ticks_per_s.max(1)))
}

/// Parent pid of `pid` from `/proc/<pid>/stat`.
pub fn parent_pid(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(1)?.parse().ok()
}

/// Voluntary and involuntary context switches of `pid`'s main thread (`/proc/<pid>/status`).
pub fn context_switches(pid: u32) -> Option<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| -> Option<u64> {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().parse().ok())
    };
    Some((
        field("voluntary_ctxt_switches:")?,
        field("nonvoluntary_ctxt_switches:")?,
    ))
}

/// `sysconf(_SC_CLK_TCK)` (100 on Linux).
pub fn clock_ticks_per_s() -> u64 {
    // SAFETY: sysconf has no preconditions.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as u64 } else { 100 }
}

/// Children of `parent` as `(pid, executable file name)`, from `/proc`.
pub fn children_of(parent: u32) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in entries.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        if parent_pid(pid) != Some(parent) {
            continue;
        }
        let exe = std::fs::read_link(format!("/proc/{pid}/exe"))
            .ok()
            .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_default();
        out.push((pid, exe));
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn stat_line_with_spaces_in_the_name() {
        let line =
            "1234 (aerobot phys) S 1 1234 1234 0 -1 4194560 100 0 0 0 250 50 0 0 20 0 3 0 100 0 0";
        assert_eq!(parse_stat_cpu_ns(line, 100), Some(3_000_000_000));
        assert_eq!(parse_stat_cpu_ns("garbage", 100), None);
    }

    #[test]
    fn own_process_is_readable() {
        let me = std::process::id();
        assert!(process_cpu_ns(me).is_some());
        assert!(context_switches(me).is_some());
        assert!(parent_pid(me).is_some());
    }

    #[test]
    fn hog_burns_cpu_and_stops() {
        let me = std::process::id();
        let before = process_cpu_ns(me).unwrap();
        let hog = CpuHog::start(0);
        std::thread::sleep(std::time::Duration::from_millis(150));
        drop(hog);
        let after = process_cpu_ns(me).unwrap();
        assert!(after > before, "the hog used no CPU");
    }
}
