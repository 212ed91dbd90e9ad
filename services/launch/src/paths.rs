//! The files of one run below `<out>/<scenario name>/`.

use std::path::{Path, PathBuf};

use crate::process::Process;

/// Where a run writes: the run folder, its logs, the ready/go/pause files, the recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunPaths {
    /// `<out>/<name>/`.
    pub dir: PathBuf,
    /// `<dir>/logs/`: one `<process>.log` each, and the physics summary.
    pub logs: PathBuf,
    /// `<dir>/.ready/`: ready files, `go`, `paused-<k>` / `resume-<k>` (recreated empty).
    pub ready: PathBuf,
    /// `<dir>/events.jsonl`.
    pub events: PathBuf,
    /// `<dir>/recording.mcap`.
    pub recording: PathBuf,
    /// `<logs>/physics.summary.json`.
    pub physics_summary: PathBuf,
}

impl RunPaths {
    /// The files of scenario `name`'s run below `out`.
    pub fn new(out: &Path, name: &str) -> Self {
        let dir = out.join(name);
        let logs = dir.join("logs");
        RunPaths {
            ready: dir.join(".ready"),
            events: dir.join("events.jsonl"),
            recording: dir.join("recording.mcap"),
            physics_summary: logs.join("physics.summary.json"),
            logs,
            dir,
        }
    }

    /// The file `process` creates once it is ready.
    pub fn ready_file(&self, process: Process) -> PathBuf {
        self.ready.join(process.name())
    }

    /// The file that lets the physics start stepping.
    pub fn go_file(&self) -> PathBuf {
        self.ready.join("go")
    }

    /// Written by the lockstep physics when it has paused at action `k` (0-based).
    pub fn paused_file(&self, k: usize) -> PathBuf {
        self.ready.join(format!("paused-{k}"))
    }

    /// Written by the launcher to resume the physics after action `k`.
    pub fn resume_file(&self, k: usize) -> PathBuf {
        self.ready.join(format!("resume-{k}"))
    }

    /// The log of `process`.
    pub fn log(&self, process: Process) -> PathBuf {
        self.logs.join(format!("{}.log", process.name()))
    }

    /// The recording of the recorder's `restart`-th restart: `recording.r<restart>.mcap`.
    pub fn restart_recording(&self, restart: u32) -> PathBuf {
        self.dir.join(format!("recording.r{restart}.mcap"))
    }

    /// The recorder's summary next to the recording (`recording.summary.json`).
    pub fn recorder_summary(&self) -> PathBuf {
        self.recording.with_extension("summary.json")
    }

    /// The CSV export folder.
    pub fn csv(&self) -> PathBuf {
        self.dir.join("csv")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_writes_below_out_slash_name() {
        let p = RunPaths::new(Path::new("results"), "to");
        assert_eq!(p.dir, Path::new("results/to"));
        assert_eq!(
            p.log(Process::Physics),
            Path::new("results/to/logs/physics.log")
        );
        assert_eq!(
            p.ready_file(Process::Record),
            Path::new("results/to/.ready/record")
        );
        assert_eq!(p.paused_file(1), Path::new("results/to/.ready/paused-1"));
        assert_eq!(p.resume_file(1), Path::new("results/to/.ready/resume-1"));
        assert_eq!(
            p.recorder_summary(),
            Path::new("results/to/recording.summary.json")
        );
        assert_eq!(
            p.restart_recording(3),
            Path::new("results/to/recording.r3.mcap")
        );
        assert_eq!(p.csv(), Path::new("results/to/csv"));
    }
}
