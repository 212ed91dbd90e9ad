//! The run's event log: `events.jsonl` plus a line on stderr per event.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use crate::{LaunchError, io};

/// One JSON line per event (`wall_s` since the launcher started the run, `sim_s` where known,
/// `event`, `process`, `detail`) and the same on stderr.
#[derive(Debug)]
pub(crate) struct Events {
    file: std::fs::File,
    start: Instant,
}

impl Events {
    /// Creates (truncates) `path`; wall times count from `start`.
    pub fn create(path: &Path, start: Instant) -> Result<Self, LaunchError> {
        Ok(Events {
            file: std::fs::File::create(path).map_err(io(path))?,
            start,
        })
    }

    /// When the run started.
    pub fn start(&self) -> Instant {
        self.start
    }

    /// Logs one event.
    pub fn log(&mut self, sim_s: Option<f64>, event: &str, process: &str, detail: &str) {
        let wall_s = self.start.elapsed().as_secs_f64();
        let line = serde_json::json!({
            "wall_s": wall_s,
            "sim_s": sim_s,
            "event": event,
            "process": process,
            "detail": detail,
        });
        let _ = writeln!(self.file, "{line}");
        match sim_s {
            Some(t) => eprintln!(
                "aerobot-launch: [{wall_s:8.3} s, sim {t:.3} s] {process}: {event} {detail}"
            ),
            None => eprintln!("aerobot-launch: [{wall_s:8.3} s] {process}: {event} {detail}"),
        }
    }
}
