//! `/log`: a `tracing` layer that turns this process's events into `foxglove.Log` lines for
//! the writer thread (a bounded queue: a full queue drops lines, never blocks the caller).

use aerobot_process::tail::FileTail;
use std::fmt::Write as _;

use crossbeam_channel::{Receiver, Sender, TrySendError};
use foxglove::messages::Log;
use foxglove::messages::log::Level;
use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// Lines the queue holds before it drops.
pub const LOG_QUEUE: usize = 1024;

/// The receiving end of the layer's lines (cheap to clone).
#[derive(Debug, Clone)]
pub struct LogLines(Receiver<Log>);

impl LogLines {
    /// The next queued line, if any.
    pub fn try_next(&self) -> Option<Log> {
        self.0.try_recv().ok()
    }
}

/// The layer: formats each event (message, then `key=value` fields) into a [`Log`] named after
/// the process.
#[derive(Debug)]
pub struct LogLayer {
    tx: Sender<Log>,
    name: String,
}

/// A layer and its lines, for `name` (the process).
pub fn log_layer(name: &str) -> (LogLayer, LogLines) {
    let (tx, rx) = crossbeam_channel::bounded(LOG_QUEUE);
    (
        LogLayer {
            tx,
            name: name.to_owned(),
        },
        LogLines(rx),
    )
}

struct Fields {
    message: String,
    rest: String,
}

impl Visit for Fields {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.rest, " {}={}", field.name(), value);
        }
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.rest, " {}={:?}", field.name(), value);
        }
    }
}

fn level(l: &tracing::Level) -> Level {
    match *l {
        tracing::Level::ERROR => Level::Error,
        tracing::Level::WARN => Level::Warning,
        tracing::Level::INFO => Level::Info,
        _ => Level::Debug,
    }
}

impl<S: Subscriber> Layer<S> for LogLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let mut f = Fields {
            message: String::new(),
            rest: String::new(),
        };
        event.record(&mut f);
        f.message.push_str(&f.rest);
        let line = Log {
            timestamp: Some(foxglove::messages::Timestamp::now()),
            level: level(meta.level()) as i32,
            message: f.message,
            name: self.name.clone(),
            file: meta.file().unwrap_or_default().to_owned(),
            line: meta.line().unwrap_or(0),
        };
        match self.tx.try_send(line) {
            Ok(()) | Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

/// Installs the process's tracing: the usual stderr output (as
/// [`aerobot_process::init_tracing`], `RUST_LOG`, default `info`) plus the `/log` layer.
/// Returns the lines, or `None` if a subscriber was already installed.
pub fn init_tracing_with_log(name: &str) -> Option<LogLines> {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let (layer, lines) = log_layer(name);
    tracing_subscriber::registry()
        .with(filter)
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_target(false),
        )
        .with(layer)
        .try_init()
        .ok()
        .map(|()| lines)
}

/// `/log` lines of the other processes: follows every `*.log` file of a folder (the
/// launcher's `<run>/logs/`, one per process, the file stem naming it) and turns each new
/// line into a [`Log`] (level from the line's ` ERROR `/` WARN `/` INFO `/` DEBUG ` field, ANSI
/// colours removed). Files are read from where they were at the last poll; the recorder's own
/// file is skipped (its lines come through [`LogLayer`]).
#[derive(Debug)]
pub struct LogTail {
    dir: std::path::PathBuf,
    skip: String,
    files: std::collections::BTreeMap<std::path::PathBuf, FileTail>,
}

fn strip_ansi(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            // CSI: ESC '[' ... final byte in '@'..='~'.
            for d in chars.by_ref() {
                if ('@'..='~').contains(&d) && d != '[' {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

fn line_level(line: &str) -> Level {
    for (tag, level) in [
        (" ERROR ", Level::Error),
        (" WARN ", Level::Warning),
        (" INFO ", Level::Info),
        (" DEBUG ", Level::Debug),
        (" TRACE ", Level::Debug),
    ] {
        if line.contains(tag) {
            return level;
        }
    }
    Level::Info
}

impl LogTail {
    /// Follows `dir`'s `*.log` files except `skip.log`.
    pub fn new(dir: impl Into<std::path::PathBuf>, skip: &str) -> Self {
        LogTail {
            dir: dir.into(),
            skip: format!("{skip}.log"),
            files: std::collections::BTreeMap::new(),
        }
    }

    /// Calls `f` with every complete line written since the last poll.
    pub fn poll(&mut self, mut f: impl FnMut(Log)) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = entry.file_name().to_string_lossy().into_owned();
            if !name.ends_with(".log") || name == self.skip {
                continue;
            }
            let process = name.trim_end_matches(".log");
            let tail = self
                .files
                .entry(path.clone())
                .or_insert_with(|| FileTail::new(&path));
            tail.poll(|line| {
                let line = strip_ansi(line);
                if line.trim().is_empty() {
                    return;
                }
                f(Log {
                    timestamp: Some(foxglove::messages::Timestamp::now()),
                    level: line_level(&line) as i32,
                    message: line,
                    name: process.to_owned(),
                    file: path.display().to_string(),
                    line: 0,
                });
            });
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_turns_new_lines_of_other_processes_into_log_lines() {
        let dir = std::env::temp_dir().join(format!("aerobot-logtail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("physics.log"),
            "\u{1b}[2m2026\u{1b}[0m \u{1b}[31mERROR\u{1b}[0m lost\npart",
        )
        .unwrap();
        std::fs::write(dir.join("record.log"), "mine\n").unwrap();
        let mut tail = LogTail::new(&dir, "record");
        let mut got = Vec::new();
        tail.poll(|l| got.push(l));
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].message, "2026 ERROR lost");
        assert_eq!(got[0].name, "physics");
        assert_eq!(got[0].level, Level::Error as i32);
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join("physics.log"))
            .unwrap();
        f.write_all(b"ial  INFO  ok\n").unwrap();
        got.clear();
        tail.poll(|l| got.push(l));
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].message, "partial  INFO  ok");
        assert_eq!(got[0].level, Level::Info as i32);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
