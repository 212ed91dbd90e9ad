//! `/log`: a `tracing` layer that turns this process's events into `foxglove.Log` lines for
//! the writer thread (a bounded queue: a full queue drops lines, never blocks the caller).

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
/// [`aerobot_runtime::init_tracing`], `RUST_LOG`, default `info`) plus the `/log` layer.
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
