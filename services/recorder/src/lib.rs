//! `aerobot-record`: the recording process and its command line.
//!
//! * [`run`]: subscribes to every Aerobot topic and records it into an MCAP file
//!   ([`RecordOptions`], [`RecordSummary`]); the receiving loop copies samples into a bounded
//!   queue, a writer thread ([`aerobot_recording::RecordingWriter`]) does the protobuf and MCAP
//!   work; [`aerobot_recording::GapCounter`] counts received samples, sequence gaps and drops
//!   per topic.
//! * [`live`]: the live view, a Foxglove WebSocket server fed at a decimated rate by the same
//!   writer thread; [`log_layer`]: the process's tracing output on `/log`.
//! * [`cli`]: `run`, and the offline subcommands over the library crates: `export --csv`
//!   ([`aerobot_recording::export_csv`]), `report` and `table` ([`aerobot_report`]).
//!
//! The file format, its writer and reader live in `aerobot_recording` (read recordings through
//! it, not through this crate); reports, figures and tables in `aerobot_report`.

pub mod cli;
pub mod live;
pub mod log_layer;
mod recorder;

pub use recorder::{
    CHANNEL_CAPACITY, DEEP_QUEUE, FALLBACK_BUFFERS, FINAL_DRAIN_PASSES, HEARTBEAT_PERIOD,
    IDLE_WAIT, IDLE_WAIT_SHALLOW, LIVE_IDLE_WAIT, LOG_PERIOD, MAX_BATCH, MIN_WAIT, RecordError,
    RecordOptions, RecordSummary, adaptive_wait, block_drain_requests, recorder_buffer,
    recorder_qos, run, summary_path,
};
