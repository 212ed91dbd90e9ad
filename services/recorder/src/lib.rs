//! `aerobot-record`: records every Aerobot topic into an MCAP file that Foxglove opens, reads
//! recordings back for tests and CSV export, and turns them into experiment reports.
//!
//! # File format
//!
//! * One MCAP channel per topic, named like the iceoryx2 service with a leading slash
//!   (`/aerobot/sensor`, `/aerobot/estimate`, ... — [`Topic::channel`]).
//! * Message encoding `json`: each sample is one JSON object with the wire struct's fields
//!   (padding left out; `Disturbance::link` and `Plan::message` as strings; `Plan::coeffs` as
//!   an object with one array per TO joint; non-finite floats as `"NaN"`, `"Infinity"`,
//!   `"-Infinity"`). Written and read by [`codec`]; `f64` values round-trip bit for bit.
//! * Schema encoding `jsonschema`: one JSON Schema per topic ([`Topic::json_schema`], schema
//!   name `aerobot.SensorSample`, ...), in the subset Foxglove's parser accepts.
//! * Log time = `header.sim_time_ns` (Foxglove plots against simulated time), publish time =
//!   `header.wall_ns`, MCAP sequence = low 32 bits of `header.seq`.
//! * Channel metadata `aerobot.type_name` and `aerobot.layout_hash` (the wire layout the
//!   recorder was built with).
//! * zstd-compressed chunks with message and chunk indexes.
//!
//! # Pieces
//!
//! * [`run`]: the recording process ([`RecordOptions`], [`RecordSummary`]); the receiving loop
//!   copies samples into a bounded queue, a writer thread ([`RecordingWriter`]) does the JSON
//!   and MCAP work; [`GapCounter`] counts received samples, sequence gaps and drops per topic.
//! * [`read_recording`] → [`Recording`]: typed samples per topic.
//! * [`export_csv`]: one CSV per topic with flattened column names ([`Topic::csv_columns`]).
//! * [`report::report`]: a recording → the experiment's `summary.json`, `timeseries.csv` and
//!   Fig. 2-style figure (`figure.svg`, `figure.png`, drawn by [`figure`]); the metrics come
//!   from `aerobot_analysis`. [`report::table`]: every `DIR/*/summary.json` → `DIR/README.md`.

pub mod cli;
pub mod codec;
mod export;
pub mod figure;
mod messages;
mod reader;
mod recorder;
pub mod report;
mod seq;
mod writer;

pub use export::{CsvFile, ExportError, export_csv, write_topic_csv};
pub use messages::{Sample, TOPIC_COUNT, Topic, TopicMessage, joint_coeffs};
pub use reader::{ReadError, Recording, read_recording};
pub use recorder::{
    CHANNEL_CAPACITY, DEEP_QUEUE, FALLBACK_BUFFERS, FINAL_DRAIN_PASSES, HEARTBEAT_PERIOD,
    IDLE_WAIT, IDLE_WAIT_SHALLOW, MAX_BATCH, RecordError, RecordOptions, RecordSummary,
    recorder_buffer, recorder_qos, run, summary_path,
};
pub use seq::{GapCounter, HEARTBEAT_STREAMS, SeqEvent, SeqTracker, TopicStats};
pub use writer::{
    MESSAGE_ENCODING, META_LAYOUT_HASH, META_TYPE_NAME, RecordingWriter, SCHEMA_ENCODING,
    WriteError, WriteSummary,
};
