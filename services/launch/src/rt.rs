//! The real-time settings a run applies to its processes: the scenario's `[rt.*]` tables when
//! it has any; otherwise, for a realtime run, the stack's default placement ([`DEFAULT`], the
//! best configuration measured by `aerobot-bench loop`, see the README's latency section),
//! reduced to what this machine permits (CPUs in the launcher's affinity mask, SCHED_FIFO,
//! mlock). A lockstep run gets no default: its results do not depend on timing, and SCHED_FIFO
//! processes stepping flat out would only take the CPUs from the rest of the machine.

use std::collections::BTreeMap;

use crate::process::Process;
use crate::scenario::{Rt, RtWait, Scenario};

/// One process's share of the default placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DefaultRt {
    /// The process.
    pub process: Process,
    /// `true`: the loop's CPU (the last one the launcher may use); `false`: the other CPU (the
    /// first one).
    pub loop_cpu: bool,
    /// SCHED_FIFO priority (if permitted).
    pub fifo: Option<u32>,
    /// mlockall (if permitted).
    pub mlock: bool,
    /// How it waits for its samples.
    pub wait: Option<RtWait>,
}

/// The default placement of a realtime run on a machine with two or more CPUs: the three loop
/// processes on one CPU (the last the launcher may use) under SCHED_FIFO with mlock, the
/// priorities falling along the chain (physics 82, estimator 81, controller 80) and `--wait
/// timed`; the recorder and the planner (SCHED_OTHER) on the other. On one CPU no wake-up of
/// the chain crosses CPUs, and neither the recorder's writing nor a plan's computation can
/// take the loop's CPU. With the priorities falling along the chain a producer always preempts
/// its consumer, so a consumer whose timer fires early simply runs once its sample is out:
/// nobody notifies anybody, and the physics wakes once per tick. Measured against the other
/// configurations by `aerobot-bench loop` (README, "Latency"): the lowest loop CPU and the
/// lowest p99 on this 2-vCPU machine.
pub const DEFAULT: [DefaultRt; 5] = [
    DefaultRt {
        process: Process::Physics,
        loop_cpu: true,
        fifo: Some(82),
        mlock: true,
        wait: Some(RtWait::Timed),
    },
    DefaultRt {
        process: Process::Estimator,
        loop_cpu: true,
        fifo: Some(81),
        mlock: true,
        wait: Some(RtWait::Timed),
    },
    DefaultRt {
        process: Process::Controller,
        loop_cpu: true,
        fifo: Some(80),
        mlock: true,
        wait: Some(RtWait::Timed),
    },
    DefaultRt {
        process: Process::Record,
        loop_cpu: false,
        fifo: None,
        mlock: false,
        wait: None,
    },
    DefaultRt {
        process: Process::Planner,
        loop_cpu: false,
        fifo: None,
        mlock: false,
        wait: None,
    },
];

/// What this machine lets the launcher's children do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Capabilities {
    /// CPUs in the launcher's affinity mask, ascending.
    pub cpus: Vec<u32>,
    /// SCHED_FIFO is permitted (checked by switching a short-lived thread to it).
    pub fifo: bool,
    /// mlockall of the whole process is permitted (root, or an unlimited RLIMIT_MEMLOCK).
    pub mlock: bool,
}

impl Capabilities {
    /// Reads them off this process.
    pub fn probe() -> Capabilities {
        Capabilities {
            cpus: allowed_cpus(),
            fifo: fifo_permitted(),
            mlock: mlock_permitted(),
        }
    }
}

/// The settings a run applies and the one line that says so.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// Per process, as the scenario's `[rt.<process>]` tables would give them.
    pub rt: BTreeMap<String, Rt>,
    /// What was applied, for the launcher's log (one line).
    pub summary: String,
    /// What the machine did not permit (a warning each).
    pub warnings: Vec<String>,
}

/// The placement of a run: the scenario's tables, else for a realtime run [`DEFAULT`] within
/// `caps`, else nothing. `enabled = false` (`aerobot-launch run --no-rt`) turns the default off.
pub fn placement(
    scenario: &Scenario,
    realtime: bool,
    enabled: bool,
    caps: &Capabilities,
) -> Placement {
    if !scenario.rt.is_empty() {
        return Placement {
            rt: scenario.rt.clone(),
            summary: format!(
                "real-time settings from the scenario's [rt.*] tables: {}",
                describe(&scenario.rt)
            ),
            warnings: Vec::new(),
        };
    }
    if !realtime || !enabled {
        let why = if realtime { "--no-rt" } else { "lockstep run" };
        return Placement {
            rt: BTreeMap::new(),
            summary: format!(
                "no real-time settings ({why}): unpinned, SCHED_OTHER, blocking waits"
            ),
            warnings: Vec::new(),
        };
    }
    let mut warnings = Vec::new();
    let cpus = match (caps.cpus.first(), caps.cpus.last()) {
        (Some(&first), Some(&last)) if first != last => Some((first, last)),
        _ => {
            warnings.push(format!(
                "the default placement needs two CPUs, the launcher may use {:?}: processes stay unpinned",
                caps.cpus
            ));
            None
        }
    };
    if !caps.fifo {
        warnings.push(
            "SCHED_FIFO is not permitted (run as root or raise RLIMIT_RTPRIO): the loop runs under SCHED_OTHER with blocking waits"
                .to_string(),
        );
    }
    if !caps.mlock {
        warnings.push(
            "mlockall is not permitted (run as root or raise RLIMIT_MEMLOCK): memory is not locked"
                .to_string(),
        );
    }
    let mut rt = BTreeMap::new();
    for d in DEFAULT {
        let r = Rt {
            cpu: cpus.map(|(other, lp)| if d.loop_cpu { lp } else { other }),
            fifo: d.fifo.filter(|_| caps.fifo),
            mlock: Some(d.mlock && caps.mlock).filter(|&m| m),
            // Timed waits need the chain pinned to one CPU under SCHED_FIFO (a producer must
            // preempt its consumer); elsewhere the loop blocks.
            wait: d.wait.filter(|_| caps.fifo && cpus.is_some()),
            prewake_lead_us: None,
        };
        if r != Rt::default() {
            rt.insert(d.process.name().to_string(), r);
        }
    }
    Placement {
        summary: format!(
            "default real-time placement (no [rt.*] tables): {}",
            describe(&rt)
        ),
        rt,
        warnings,
    }
}

/// `physics cpu=1,fifo=80,mlock; record cpu=0; ...` (`,wait=...` where set), or `none`.
fn describe(rt: &BTreeMap<String, Rt>) -> String {
    if rt.is_empty() {
        return "none".to_string();
    }
    rt.iter()
        .map(|(p, r)| {
            let mut v = r.env_value();
            if let Some(w) = r.wait {
                if !v.is_empty() {
                    v.push(',');
                }
                v.push_str(&format!("wait={}", w.name()));
            }
            format!("{p} {}", if v.is_empty() { "-".to_string() } else { v })
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn allowed_cpus() -> Vec<u32> {
    // SAFETY: `set` is a valid, zeroed cpu_set_t of the size passed; pid 0 is this thread.
    let set = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        set
    };
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: `i` is below CPU_SETSIZE and `set` is initialised.
        .filter(|&i| unsafe { libc::CPU_ISSET(i, &set) })
        .filter_map(|i| u32::try_from(i).ok())
        .collect()
}

fn fifo_permitted() -> bool {
    // A thread of its own tries SCHED_FIFO 1 and ends; the launcher's threads are untouched.
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 1 };
        // SAFETY: `param` is valid for the call; pid 0 is the calling (short-lived) thread.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 }
    })
    .join()
    .unwrap_or(false)
}

fn mlock_permitted() -> bool {
    // SAFETY: geteuid has no preconditions; `lim` is a valid rlimit to write into.
    unsafe {
        if libc::geteuid() == 0 {
            return true;
        }
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) == 0 && lim.rlim_cur == libc::RLIM_INFINITY
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn scenario(extra: &str) -> Scenario {
        Scenario::parse(
            &format!("name = \"x\"\nduration = 1.0\n{extra}"),
            std::path::Path::new("x.toml"),
        )
        .unwrap()
    }

    fn caps(cpus: &[u32], fifo: bool, mlock: bool) -> Capabilities {
        Capabilities {
            cpus: cpus.to_vec(),
            fifo,
            mlock,
        }
    }

    #[test]
    fn a_realtime_run_gets_the_default_placement_on_a_capable_machine() {
        let p = placement(&scenario(""), true, true, &caps(&[0, 1], true, true));
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
        for (name, fifo) in [("physics", 82), ("estimator", 81), ("controller", 80)] {
            let r = &p.rt[name];
            assert_eq!(
                (r.cpu, r.fifo, r.mlock),
                (Some(1), Some(fifo), Some(true)),
                "{name}"
            );
            assert_eq!(r.wait, Some(RtWait::Timed), "{name} waits timed");
        }
        assert_eq!((p.rt["record"].cpu, p.rt["record"].fifo), (Some(0), None));
        assert_eq!((p.rt["planner"].cpu, p.rt["planner"].fifo), (Some(0), None));
        assert!(
            p.summary.starts_with("default real-time placement"),
            "{}",
            p.summary
        );
        assert!(
            p.summary
                .contains("physics cpu=1,fifo=82,mlock,wait=timed;"),
            "{}",
            p.summary
        );
        // On CPUs 2 and 5 the loop goes to the last one.
        let p = placement(&scenario(""), true, true, &caps(&[2, 5], true, true));
        assert_eq!(
            (p.rt["record"].cpu, p.rt["controller"].cpu),
            (Some(2), Some(5))
        );
    }

    #[test]
    fn what_the_machine_refuses_is_dropped_with_a_warning() {
        let p = placement(&scenario(""), true, true, &caps(&[0, 1], false, false));
        assert_eq!(p.warnings.len(), 2, "{:?}", p.warnings);
        assert!(p.warnings[0].contains("SCHED_FIFO") && p.warnings[1].contains("mlockall"));
        for r in p.rt.values() {
            assert_eq!((r.fifo, r.mlock, r.wait), (None, None, None), "{r:?}");
        }
        assert_eq!(p.rt["physics"].cpu, Some(1));
        let p = placement(&scenario(""), true, true, &caps(&[0], true, true));
        assert!(p.warnings[0].contains("two CPUs"), "{:?}", p.warnings);
        assert!(p.rt.values().all(|r| r.cpu.is_none() && r.wait.is_none()));
        assert_eq!(p.rt["physics"].fifo, Some(82));
    }

    #[test]
    fn scenario_tables_win_and_lockstep_or_no_rt_gets_nothing() {
        let s = scenario("[rt.physics]\ncpu = 1\n");
        let p = placement(&s, true, true, &caps(&[0, 1], true, true));
        assert_eq!(p.rt, s.rt);
        assert!(
            p.summary.contains("scenario") && p.summary.contains("physics cpu=1"),
            "{}",
            p.summary
        );
        let p = placement(&scenario(""), false, true, &caps(&[0, 1], true, true));
        assert!(
            p.rt.is_empty() && p.summary.contains("lockstep"),
            "{}",
            p.summary
        );
        let p = placement(&scenario(""), true, false, &caps(&[0, 1], true, true));
        assert!(
            p.rt.is_empty() && p.summary.contains("--no-rt"),
            "{}",
            p.summary
        );
    }

    #[test]
    fn this_machine_can_be_probed() {
        let c = Capabilities::probe();
        assert!(!c.cpus.is_empty());
    }
}
