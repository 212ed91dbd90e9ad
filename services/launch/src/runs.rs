//! A run in the registry of running stacks (`aerobot-runs`): registered when it starts, so
//! that `aerobot-disturb --run NAME` and `aerobot-ctl --run NAME` find its prefix; the
//! command to inject into it, printed when it is up; and `aerobot-launch list`.

use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use aerobot_msgs::{Heartbeat, ProcessId, ProcessState, topics};
use aerobot_runs::{Registration, RunClock, RunEntry, entry_for_this_process, runs_dir};
use aerobot_transport::{NodeLiveness, PubSubQos, Transport, TransportConfig};

use crate::scenario::{Clock, Scenario};

/// Registers the run of `scenario` (prefix, root, output folder `dir`). A registry that
/// cannot be written does not stop the run: the run is then only addressable by its prefix,
/// which the returned warning says.
pub(crate) fn register(
    scenario: &Scenario,
    prefix: &str,
    root: &Path,
    dir: &Path,
) -> Result<Registration, String> {
    let clock = match scenario.clock {
        Clock::Lockstep => RunClock::Lockstep,
        Clock::Realtime => RunClock::Realtime,
    };
    let entry = entry_for_this_process(&scenario.name, prefix, root, clock, dir);
    aerobot_runs::register(&runs_dir(), &entry).map_err(|e| {
        format!(
            "{e}: other tools cannot find this run by name (use AEROBOT_IOX_PREFIX={prefix} AEROBOT_IOX_ROOT={})",
            root.display()
        )
    })
}

/// The lines the launcher prints once the stack is up: how to push it and command a motion
/// from another terminal. `NAME@PID` when another live run has the same name.
pub(crate) fn inject_hint(name: &str, prefix: &str, clock: Clock) -> String {
    let shared = aerobot_runs::running(&runs_dir())
        .map(|l| l.runs.iter().filter(|r| r.name == name).count() > 1)
        .unwrap_or(false);
    let run = if shared {
        format!("{name}@{}", std::process::id())
    } else {
        name.to_string()
    };
    let lockstep_note = match clock {
        Clock::Lockstep => "; lockstep runs as fast as it can: give --at SIM_SECONDS to hit a time",
        Clock::Realtime => "",
    };
    format!(
        "run {name:?} is up (prefix {prefix}, {}{lockstep_note}); from another terminal:\n  \
         aerobot-disturb --run {run} push --link torso --point hip --fx 100 --duration 0.2\n  \
         aerobot-ctl --run {run} stand",
        match clock {
            Clock::Lockstep => "lockstep",
            Clock::Realtime => "realtime",
        }
    )
}

/// Why `aerobot-launch list` failed.
#[derive(Debug, thiserror::Error)]
pub enum ListError {
    /// The registry could not be read.
    #[error(transparent)]
    Registry(#[from] aerobot_runs::RunsError),
}

/// How long `list` listens for each run's heartbeats (they come at 10 Hz).
pub const LIST_LISTEN: Duration = Duration::from_millis(250);

/// What `list` saw of one run on its iceoryx2 instance.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observed {
    /// Latest simulated time of a heartbeat, s (`None`: no heartbeat within [`LIST_LISTEN`]).
    pub sim_s: Option<f64>,
    /// `name(pid)` of every live node but `list`'s own, with its last heartbeat state.
    pub processes: Vec<String>,
    /// Why the run's instance could not be looked at (it may be starting or stopping).
    pub error: Option<String>,
}

/// Looks at a run's iceoryx2 instance: its nodes and, for [`LIST_LISTEN`], its heartbeats.
pub fn observe(entry: &RunEntry) -> Observed {
    let config = TransportConfig::new("launch_list")
        .with_prefix(entry.prefix.clone())
        .with_root_path(entry.root.clone());
    let transport = match Transport::open(&config) {
        Ok(t) => t,
        Err(e) => {
            return Observed {
                error: Some(e.to_string()),
                ..Observed::default()
            };
        }
    };
    let mut states: Vec<(u32, u32)> = Vec::new();
    let mut sim_ns: Option<u64> = None;
    match transport.subscriber::<Heartbeat>(topics::HEARTBEAT, &PubSubQos::stack()) {
        Ok(mut sub) => {
            let end = Instant::now() + LIST_LISTEN;
            while Instant::now() < end && transport.wait(Duration::from_millis(20)).is_ok() {
                while let Ok(Some(hb)) = sub.try_receive() {
                    sim_ns = Some(
                        sim_ns.map_or(hb.header.sim_time_ns, |t| t.max(hb.header.sim_time_ns)),
                    );
                    match states.iter_mut().find(|(p, _)| *p == hb.process) {
                        Some(s) => s.1 = hb.state,
                        None => states.push((hb.process, hb.state)),
                    }
                }
            }
        }
        Err(e) => {
            return Observed {
                error: Some(e.to_string()),
                ..Observed::default()
            };
        }
    }
    let mut processes = Vec::new();
    match transport.nodes() {
        Ok(nodes) => {
            for n in nodes.iter().filter(|n| !n.is_self) {
                let state = states
                    .iter()
                    .find(|(p, _)| {
                        ProcessId::try_from(*p)
                            .is_ok_and(|p| format!("{p:?}").eq_ignore_ascii_case(&n.name))
                    })
                    .and_then(|(_, s)| ProcessState::try_from(*s).ok())
                    .map(|s| format!(" {s:?}").to_lowercase())
                    .unwrap_or_default();
                let dead = if n.liveness == NodeLiveness::Dead {
                    " dead"
                } else {
                    ""
                };
                processes.push(format!("{}({}{state}{dead})", n.name, n.pid));
            }
        }
        Err(e) => {
            return Observed {
                error: Some(e.to_string()),
                ..Observed::default()
            };
        }
    }
    processes.sort();
    Observed {
        sim_s: sim_ns.map(|t| t as f64 * 1e-9),
        processes,
        error: None,
    }
}

/// `aerobot-launch list`: one line per running stack (name, clock, simulated time, launcher
/// pid, prefix, output folder, processes), or a line saying none runs.
pub fn list() -> Result<String, ListError> {
    let dir = runs_dir();
    let listing = aerobot_runs::running(&dir)?;
    let mut out = String::new();
    for (path, why) in &listing.unreadable {
        let _ = writeln!(out, "# unreadable entry {}: {why}", path.display());
    }
    if listing.runs.is_empty() {
        let _ = writeln!(out, "no stack is running (registry {})", dir.display());
        return Ok(out);
    }
    let _ = writeln!(
        out,
        "{:<24} {:<8} {:>9} {:>8}  {:<28} processes",
        "run", "clock", "sim_s", "pid", "prefix"
    );
    for r in &listing.runs {
        let seen = observe(r);
        let sim = seen
            .sim_s
            .map_or_else(|| "-".to_string(), |s| format!("{s:.3}"));
        let procs = match &seen.error {
            Some(e) => format!("(cannot look: {e})"),
            None => seen.processes.join(" "),
        };
        let _ = writeln!(
            out,
            "{:<24} {:<8} {:>9} {:>8}  {:<28} {procs}",
            r.name,
            r.clock.as_str(),
            sim,
            r.pid,
            r.prefix
        );
        let _ = writeln!(out, "{:<24} out: {}", "", r.dir.display());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hint_names_the_run_and_says_how_lockstep_differs() {
        let h = inject_hint("hold-nobody-runs-this", "aerobot_x_1_", Clock::Lockstep);
        assert!(
            h.contains("aerobot-disturb --run hold-nobody-runs-this push"),
            "{h}"
        );
        assert!(
            h.contains("aerobot-ctl --run hold-nobody-runs-this stand"),
            "{h}"
        );
        assert!(h.contains("--at"), "{h}");
        let h = inject_hint("x", "aerobot_x_1_", Clock::Realtime);
        assert!(h.contains("realtime") && !h.contains("--at"), "{h}");
    }
}
