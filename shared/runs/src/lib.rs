//! The registry of running Aerobot stacks, so that a run is addressed by its scenario name
//! (`aerobot-disturb --run hold push …`, `aerobot-ctl --run hold stand`, `aerobot-launch
//! list`) instead of by its iceoryx2 prefix.
//!
//! * The launcher [`register`]s a [`RunEntry`] when a run starts: one small TOML file,
//!   `<dir>/<launcher pid>-<name>.toml` in the [`runs_dir`] (owner-only, like the run's
//!   shared memory). The returned [`Registration`] removes it when dropped, on every exit path
//!   of the run.
//! * A launcher that was SIGKILLed cannot remove its file: [`running`] notices that the pid is
//!   gone (or now belongs to another process, by its start time in `/proc`) and removes the
//!   stale file.
//! * [`find`] resolves a `--run` argument (`NAME`, or `NAME@PID` when two runs share a name)
//!   to one entry; its errors list what is running.
//!
//! No iceoryx2 here: the entry carries the prefix and root that the tools hand to
//! `aerobot-transport`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Environment variable overriding the registry folder ([`runs_dir`]); tests set their own.
pub const ENV_RUNS_DIR: &str = "AEROBOT_RUNS_DIR";

/// The registry folder: [`ENV_RUNS_DIR`], else `$XDG_RUNTIME_DIR/aerobot-runs` (a per-user
/// tmpfs that the system empties at logout), else `/tmp/aerobot-runs-<uid>`.
pub fn runs_dir() -> PathBuf {
    if let Some(d) = std::env::var_os(ENV_RUNS_DIR).filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("aerobot-runs");
    }
    // SAFETY: getuid(2) cannot fail and has no preconditions.
    let uid = unsafe { libc::getuid() };
    std::env::temp_dir().join(format!("aerobot-runs-{uid}"))
}

/// How the run's physics is clocked (the scenario's `clock`, or `--realtime`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunClock {
    /// The physics steps when the controller has answered: deterministic, as fast as it goes.
    Lockstep,
    /// Wall-clock 1 kHz.
    Realtime,
}

impl RunClock {
    /// `lockstep` or `realtime`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunClock::Lockstep => "lockstep",
            RunClock::Realtime => "realtime",
        }
    }
}

/// One running stack, as its launcher registered it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunEntry {
    /// The scenario's `name`.
    pub name: String,
    /// The run's iceoryx2 prefix (`AEROBOT_IOX_PREFIX` of its processes).
    pub prefix: String,
    /// The run's iceoryx2 root (`AEROBOT_IOX_ROOT` of its processes).
    pub root: PathBuf,
    /// Its clock.
    pub clock: RunClock,
    /// The launcher's pid.
    pub pid: u32,
    /// The launcher's start time in clock ticks since boot (`/proc/<pid>/stat` field 22; 0 if
    /// unknown): tells a live launcher from another process that got its pid.
    pub pid_start: u64,
    /// When the run started, s since the Unix epoch.
    pub started_unix_s: f64,
    /// The run's output folder.
    pub dir: PathBuf,
}

impl RunEntry {
    /// `NAME@PID`, the unambiguous `--run` argument of this run.
    pub fn address(&self) -> String {
        format!("{}@{}", self.name, self.pid)
    }

    /// Whether the launcher that registered this entry still runs.
    pub fn is_alive(&self) -> bool {
        process_alive(self.pid, self.pid_start)
    }
}

/// Why the registry could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RunsError {
    /// A file or folder of the registry.
    #[error("run registry {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An entry could not be written as TOML.
    #[error("run registry {path}: cannot write the entry: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// Why.
        source: toml::ser::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunsError + '_ {
    move |source| RunsError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A registered run: its file is removed when this is dropped.
#[derive(Debug)]
pub struct Registration {
    path: PathBuf,
}

impl Registration {
    /// The entry's file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Registration {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Writes `entry` into the registry folder `dir` (created owner-only if missing), atomically
/// (a temporary file renamed into place), and returns the guard that removes it.
pub fn register(dir: &Path, entry: &RunEntry) -> Result<Registration, RunsError> {
    use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
        .map_err(io(dir))?;
    let path = dir.join(format!("{}-{}.toml", entry.pid, entry.name));
    let text = toml::to_string(entry).map_err(|source| RunsError::Encode {
        path: path.clone(),
        source,
    })?;
    let tmp = dir.join(format!(".{}-{}.tmp", entry.pid, entry.name));
    {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&tmp)
            .map_err(io(&tmp))?;
        f.write_all(text.as_bytes()).map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, &path).map_err(io(&path))?;
    Ok(Registration { path })
}

/// What [`running`] found.
#[derive(Debug, Default)]
pub struct Listing {
    /// Live runs, oldest first.
    pub runs: Vec<RunEntry>,
    /// Files of launchers that are gone, removed now.
    pub stale_removed: Vec<PathBuf>,
    /// Files that could not be read or parsed, and why (left in place).
    pub unreadable: Vec<(PathBuf, String)>,
}

/// The live runs registered in `dir` (a missing folder: none). Removes the files of
/// launchers that are gone.
pub fn running(dir: &Path) -> Result<Listing, RunsError> {
    let mut out = Listing::default();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(io(dir)(e)),
    };
    for e in entries.flatten() {
        let path = e.path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            // Removed by its launcher since the folder was listed.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => {
                out.unreadable.push((path, e.to_string()));
                continue;
            }
        };
        match toml::from_str::<RunEntry>(&text) {
            Ok(entry) if entry.is_alive() => out.runs.push(entry),
            Ok(_) => {
                if std::fs::remove_file(&path).is_ok() {
                    out.stale_removed.push(path);
                }
            }
            Err(e) => out.unreadable.push((path, e.to_string())),
        }
    }
    out.runs
        .sort_by(|a, b| a.started_unix_s.total_cmp(&b.started_unix_s));
    Ok(out)
}

/// Why a `--run` argument names no single run.
#[derive(Debug, thiserror::Error)]
pub enum FindError {
    /// The registry could not be read.
    #[error(transparent)]
    Registry(#[from] RunsError),
    /// `NAME@PID` with a PID that is not a number.
    #[error("--run {0:?}: expected NAME or NAME@PID (PID a number)")]
    Syntax(String),
    /// No live run has that name.
    #[error("no running stack named {name:?}{}: {}", pid.map(|p| format!(" with launcher pid {p}")).unwrap_or_default(), running_text(running))]
    NotRunning {
        /// The name asked for.
        name: String,
        /// The pid asked for, if any.
        pid: Option<u32>,
        /// `NAME@PID (clock)` of every live run.
        running: Vec<String>,
    },
    /// Several live runs have that name.
    #[error("{} running stacks are named {name:?}: {}; add the launcher's pid (--run NAME@PID)", runs.len(), runs.join(", "))]
    Ambiguous {
        /// The name asked for.
        name: String,
        /// `NAME@PID` of each.
        runs: Vec<String>,
    },
}

fn running_text(running: &[String]) -> String {
    if running.is_empty() {
        format!(
            "no stack is running (registry {}; start one with aerobot-launch run)",
            runs_dir().display()
        )
    } else {
        format!("running: {}", running.join(", "))
    }
}

/// Resolves `arg` (`NAME` or `NAME@PID`) against the live runs of `dir`.
pub fn find_in(dir: &Path, arg: &str) -> Result<RunEntry, FindError> {
    let (name, pid) = match arg.split_once('@') {
        None => (arg, None),
        Some((n, p)) => (
            n,
            Some(
                p.parse::<u32>()
                    .map_err(|_| FindError::Syntax(arg.to_string()))?,
            ),
        ),
    };
    let listing = running(dir)?;
    let mut matching: Vec<RunEntry> = listing
        .runs
        .iter()
        .filter(|r| r.name == name && pid.is_none_or(|p| p == r.pid))
        .cloned()
        .collect();
    match matching.len() {
        0 => Err(FindError::NotRunning {
            name: name.to_string(),
            pid,
            running: listing
                .runs
                .iter()
                .map(|r| format!("{} ({})", r.address(), r.clock.as_str()))
                .collect(),
        }),
        1 => Ok(matching.remove(0)),
        _ => Err(FindError::Ambiguous {
            name: name.to_string(),
            runs: matching.iter().map(RunEntry::address).collect(),
        }),
    }
}

/// [`find_in`] the [`runs_dir`].
pub fn find(arg: &str) -> Result<RunEntry, FindError> {
    find_in(&runs_dir(), arg)
}

/// Start time of process `pid` in clock ticks since boot (`/proc/<pid>/stat` field 22), or 0
/// when it cannot be read.
pub fn process_start_ticks(pid: u32) -> u64 {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return 0;
    };
    // The command name (field 2) is in parentheses and may contain spaces: count fields from
    // after its closing parenthesis (field 3 onwards).
    stat.rsplit_once(')')
        .and_then(|(_, rest)| rest.split_whitespace().nth(22 - 3))
        .and_then(|f| f.parse().ok())
        .unwrap_or(0)
}

/// Whether process `pid` exists and, if `start_ticks` is not 0, started at that time.
pub fn process_alive(pid: u32, start_ticks: u64) -> bool {
    let Ok(p) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill(2) with signal 0 only checks that the process exists.
    let exists = unsafe { libc::kill(p, 0) } == 0
        || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM);
    exists && (start_ticks == 0 || process_start_ticks(pid) == start_ticks)
}

/// The entry of a run that this process launches now.
pub fn entry_for_this_process(
    name: &str,
    prefix: &str,
    root: &Path,
    clock: RunClock,
    dir: &Path,
) -> RunEntry {
    let pid = std::process::id();
    RunEntry {
        name: name.to_string(),
        prefix: prefix.to_string(),
        root: root.to_path_buf(),
        clock,
        pid,
        pid_start: process_start_ticks(pid),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64()),
        dir: dir.to_path_buf(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("aerobot-runs-test-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn entry(name: &str) -> RunEntry {
        entry_for_this_process(
            name,
            "aerobot_x_1_",
            Path::new("/tmp/aerobot-iceoryx2"),
            RunClock::Realtime,
            Path::new("/tmp/out/x"),
        )
    }

    #[test]
    fn a_registered_run_is_found_by_name_until_its_guard_drops() {
        let dir = tmp("find");
        let e = entry("hold");
        let reg = register(&dir, &e).unwrap();
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(reg.path()).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(find_in(&dir, "hold").unwrap(), e);
        assert_eq!(find_in(&dir, &e.address()).unwrap(), e);
        let err = find_in(&dir, "other").unwrap_err().to_string();
        assert!(
            err.contains("no running stack named \"other\"")
                && err.contains(&format!("running: hold@{} (realtime)", e.pid)),
            "{err}"
        );
        let err = find_in(&dir, "hold@12x").unwrap_err().to_string();
        assert!(err.contains("NAME@PID"), "{err}");
        drop(reg);
        let err = find_in(&dir, "hold").unwrap_err().to_string();
        assert!(err.contains("no stack is running"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn two_runs_of_one_name_need_the_pid_and_stale_entries_are_removed() {
        let dir = tmp("stale");
        let a = entry("hold");
        let _ra = register(&dir, &a).unwrap();
        // A second launcher of the same name: pid 1 (init) is alive, its start time differs
        // from ours, so give it init's own.
        let mut b = a.clone();
        b.pid = 1;
        b.pid_start = process_start_ticks(1);
        let _rb = register(&dir, &b).unwrap();
        let err = find_in(&dir, "hold").unwrap_err().to_string();
        assert!(err.contains("2 running stacks are named \"hold\""), "{err}");
        assert_eq!(find_in(&dir, "hold@1").unwrap(), b);
        // A launcher that was killed: its pid now belongs to nobody (or someone else).
        let mut dead = entry("gone");
        dead.pid = u32::MAX / 2;
        let rd = register(&dir, &dead).unwrap();
        let stale = rd.path().to_path_buf();
        std::mem::forget(rd);
        let mut reused = entry("reused");
        reused.pid_start += 1;
        let rr = register(&dir, &reused).unwrap();
        let reused_path = rr.path().to_path_buf();
        std::mem::forget(rr);
        std::fs::write(dir.join("broken.toml"), "name = 3").unwrap();
        let l = running(&dir).unwrap();
        assert_eq!(l.runs.len(), 2);
        let mut removed = l.stale_removed.clone();
        removed.sort();
        let mut expected = vec![stale.clone(), reused_path.clone()];
        expected.sort();
        assert_eq!(removed, expected);
        assert!(!stale.exists() && !reused_path.exists());
        assert_eq!(l.unreadable.len(), 1);
        assert!(l.unreadable[0].0.ends_with("broken.toml"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn start_ticks_of_this_process_are_known() {
        assert!(process_start_ticks(std::process::id()) > 0);
        assert!(process_alive(
            std::process::id(),
            process_start_ticks(std::process::id())
        ));
        assert!(!process_alive(u32::MAX / 2, 0));
    }
}
