//! The Aerobot recording format: every topic in one MCAP file that Foxglove opens, written by
//! [`RecordingWriter`] and read back by [`read_recording`]. No iceoryx2 and no process here:
//! the recorder service (`aerobot-record run`) subscribes and hands samples to the writer;
//! tests, benches and reports read recordings through this crate.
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
//!   writer was built with).
//! * zstd-compressed chunks with message and chunk indexes.
//!
//! # Pieces
//!
//! * [`RecordingWriter`]: samples ([`Sample`]) → the MCAP file ([`WriteSummary`]).
//! * [`read_recording`] → [`Recording`]: typed samples per topic.
//! * [`GapCounter`]: received samples, sequence gaps and drops per topic ([`TopicStats`]).
//! * [`export_csv`]: one CSV per topic with flattened column names ([`Topic::csv_columns`]).

pub mod codec;
mod export;
mod messages;
mod reader;
mod seq;
mod writer;

pub use export::{CsvFile, ExportError, export_csv, write_topic_csv};
pub use messages::{Sample, TOPIC_COUNT, Topic, TopicMessage, joint_coeffs};
pub use reader::{ReadError, Recording, read_recording};
pub use seq::{GapCounter, HEARTBEAT_STREAMS, SeqEvent, SeqTracker, TopicStats};
pub use writer::{
    MESSAGE_ENCODING, META_LAYOUT_HASH, META_TYPE_NAME, RecordingWriter, SCHEMA_ENCODING,
    WriteError, WriteSummary,
};
