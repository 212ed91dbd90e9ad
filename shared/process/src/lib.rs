//! Start-up plumbing shared by the Aerobot processes (the service adapters, never the pure
//! algorithm crates): loading the URDF model, logging, real-time scheduling (also from the
//! `AEROBOT_RT` environment variable, see [`apply_rt_from_env`]), the wall clock, and following
//! another process's output file line by line ([`tail::FileTail`]).

use aerobot_model::aerobot::{LayoutError, check_layout};
use aerobot_model::{
    ContactModel, ContactModelError, LoadOptions, Model, UrdfError, model_from_str,
};
use std::path::{Path, PathBuf};

mod rt_env;
pub mod tail;
pub use rt_env::{
    CPU_SET_CAPACITY, ENV_RT, RtEnvError, apply_rt_from_env, format_rt, parse_rt, process_rt_var,
    rt_from_env,
};

/// Default location of the robot description, relative to the repository root.
pub const DEFAULT_URDF: &str = "launch/aerobot.urdf";

/// Why the robot model could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadModelError {
    /// The URDF file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The URDF is not a valid planar model.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The contact links are missing or malformed.
    #[error("{path}: {source}")]
    Contacts {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: ContactModelError,
    },
    /// The model does not have the layout of the samples on the wire.
    #[error("{path}: {source}")]
    Layout {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: LayoutError,
    },
}

/// Reads and checks Aerobot's URDF: a planar model with Aerobot's coordinate layout (the one the
/// wire samples assume) and its two ground contacts.
pub fn load_aerobot(path: &Path) -> Result<(Model, ContactModel), LoadModelError> {
    let xml = std::fs::read_to_string(path).map_err(|source| LoadModelError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let model = model_from_str(&xml, &path.display().to_string(), &LoadOptions::default())?;
    check_layout(&model).map_err(|source| LoadModelError::Layout {
        path: path.to_path_buf(),
        source,
    })?;
    let contacts = ContactModel::aerobot(&model).map_err(|source| LoadModelError::Contacts {
        path: path.to_path_buf(),
        source,
    })?;
    Ok((model, contacts))
}

/// Logging to stderr, filtered by `RUST_LOG` (default `info`).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

/// `clock` now, ns. Both clocks read here always exist on Linux, so the call cannot fail.
fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the callers pass CLOCK_MONOTONIC or
    // CLOCK_PROCESS_CPUTIME_ID, which are always available on Linux.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// `CLOCK_MONOTONIC` in nanoseconds: the wall-clock stamp of the samples.
pub fn monotonic_ns() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// CPU time this process has used so far (every thread, user + system), ns
/// (`CLOCK_PROCESS_CPUTIME_ID`): what a process costs, independent of how loaded the machine is.
pub fn process_cpu_ns() -> u64 {
    clock_ns(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// Sleeps until the absolute `CLOCK_MONOTONIC` time `deadline_ns` (no drift accumulates over a
/// periodic loop, unlike relative sleeps).
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            break;
        }
    }
}

/// Real-time settings of one process. Each is optional; failing to apply one is a warning with
/// advice, never a crash (ros2_control's policy).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RtConfig {
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
    /// Run under SCHED_FIFO at this priority (1..=99).
    pub fifo_priority: Option<i32>,
    /// Lock all current and future pages in memory (`mlockall`).
    pub lock_memory: bool,
}

/// What [`apply_rt`] managed to do.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtOutcome {
    /// The settings that were asked for (all `None`/`false`: nothing was done).
    pub requested: RtConfig,
    /// Settings that could not be applied, with the reason and advice.
    pub warnings: Vec<String>,
}

impl RtOutcome {
    /// `true` if every requested setting was applied.
    pub fn all_applied(&self) -> bool {
        self.warnings.is_empty()
    }
}

/// Applies `config` to the calling thread and logs what failed. Call it before spawning
/// threads: affinity and scheduling policy are per thread on Linux and inherited by threads
/// created afterwards (`mlockall` covers the whole process).
pub fn apply_rt(config: &RtConfig) -> RtOutcome {
    let mut out = RtOutcome {
        requested: *config,
        warnings: Vec::new(),
    };
    if let Some(cpu) = config.cpu.filter(|&c| c >= CPU_SET_CAPACITY) {
        out.warnings.push(format!(
            "cannot pin to CPU {cpu}: expected a CPU number below {CPU_SET_CAPACITY} (see nproc)"
        ));
    } else if let Some(cpu) = config.cpu {
        // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET write within it.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_ZERO(&mut set);
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc != 0 {
            out.warnings.push(format!(
                "cannot pin to CPU {cpu}: {} (does the CPU exist? see nproc)",
                std::io::Error::last_os_error()
            ));
        }
    }
    if let Some(priority) = config.fifo_priority {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: `param` is a valid sched_param.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc != 0 {
            out.warnings.push(format!(
                "cannot switch to SCHED_FIFO priority {priority}: {} (run as root or grant \
                 CAP_SYS_NICE / an rtprio limit in /etc/security/limits.conf); continuing under SCHED_OTHER",
                std::io::Error::last_os_error()
            ));
        }
    }
    if config.lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc != 0 {
            out.warnings.push(format!(
                "cannot lock memory: {} (raise RLIMIT_MEMLOCK or grant CAP_IPC_LOCK); page faults may add latency",
                std::io::Error::last_os_error()
            ));
        }
    }
    for w in &out.warnings {
        tracing::warn!("{w}");
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn loads_the_shipped_urdf() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        let (model, contacts) = load_aerobot(&path).unwrap();
        assert_eq!(model.nq(), 9);
        assert!((contacts.wheel_radius - 0.10).abs() < 1e-12);
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = load_aerobot(Path::new("/nonexistent/robot.urdf")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/robot.urdf"), "{err}");
    }

    #[test]
    fn monotonic_clock_advances_and_absolute_sleep_waits() {
        let t0 = monotonic_ns();
        sleep_until_ns(t0 + 2_000_000);
        assert!(monotonic_ns() >= t0 + 2_000_000);
    }
}
