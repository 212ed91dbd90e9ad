//! [`RecordingWriter`]: samples → MCAP file (JSON messages, `jsonschema` schemas).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;

use crate::messages::{Sample, TOPIC_COUNT, Topic};

/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Channel metadata key holding the wire type name (`aerobot::SensorSample`).
pub const META_TYPE_NAME: &str = "aerobot.type_name";
/// Channel metadata key holding [`aerobot_msgs::layout_hash`] (16 hex digits) of the
/// recorder's build: which wire layout the samples were read with.
pub const META_LAYOUT_HASH: &str = "aerobot.layout_hash";

/// Failure of [`RecordingWriter`].
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The output file (or its directory) could not be created.
    #[error("cannot create recording file {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Writing MCAP records failed (disk full, I/O error, ...).
    #[error("cannot write recording file {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP writer's error (its I/O cause is in the source chain).
        source: mcap::McapError,
    },
    /// Flushing or syncing the finished file failed.
    #[error("cannot flush recording file {path}: {source}")]
    Flush {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A sample could not be serialised (never expected: the encoding is total).
    #[error("cannot serialise a {topic} sample for {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The sample's topic.
        topic: &'static str,
        /// serde_json's error.
        source: serde_json::Error,
    },
}

/// What [`RecordingWriter::finish`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteSummary {
    /// Messages written per topic, indexed by [`Topic::index`].
    pub messages: [u64; TOPIC_COUNT],
}

impl WriteSummary {
    /// Messages written in total.
    pub fn total(&self) -> u64 {
        self.messages.iter().sum()
    }
}

/// Writes samples to an MCAP file: one schema (JSON Schema) and one channel (`/aerobot/...`,
/// JSON messages) per topic, all declared up front, zstd-compressed chunks with message
/// indexes, so Foxglove can seek in the file. Log time = `header.sim_time_ns`, publish time =
/// `header.wall_ns`, MCAP sequence = `header.seq` (low 32 bits).
///
/// Call [`Self::finish`]: without it the file has no summary section (dropping the writer
/// tries to finish it but cannot report a failure).
pub struct RecordingWriter {
    mcap: mcap::Writer<BufWriter<File>>,
    channels: [u16; TOPIC_COUNT],
    path: PathBuf,
    buf: Vec<u8>,
    summary: WriteSummary,
}

impl core::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

impl RecordingWriter {
    /// Creates (truncates) `path`, creating missing parent directories, and writes the MCAP
    /// header, the schemas and the channels.
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let create_err = |source| WriteError::Create {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(create_err)?;
        }
        let file = File::create(path).map_err(create_err)?;
        let mcap_err = |source| WriteError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!("aerobot-record ", env!("CARGO_PKG_VERSION")))
            // Compress in the writer thread itself: the machine's cores belong to the 1 kHz
            // processes.
            .compression_threads(0);
        let mut mcap = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err)?;
        let layout = format!("{:016x}", aerobot_msgs::layout_hash());
        let mut channels = [0u16; TOPIC_COUNT];
        for topic in Topic::ALL {
            let schema =
                serde_json::to_vec(&topic.json_schema()).map_err(|source| WriteError::Json {
                    path: path.to_path_buf(),
                    topic: topic.name(),
                    source,
                })?;
            let schema_id = mcap
                .add_schema(&topic.schema_name(), SCHEMA_ENCODING, &schema)
                .map_err(mcap_err)?;
            let mut meta = BTreeMap::new();
            meta.insert(META_TYPE_NAME.to_owned(), topic.type_name().to_owned());
            meta.insert(META_LAYOUT_HASH.to_owned(), layout.clone());
            channels[topic.index()] = mcap
                .add_channel(schema_id, topic.channel(), MESSAGE_ENCODING, &meta)
                .map_err(mcap_err)?;
        }
        Ok(RecordingWriter {
            mcap,
            channels,
            path: path.to_path_buf(),
            buf: Vec::with_capacity(16 * 1024),
            summary: WriteSummary::default(),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Serialises `sample` to JSON and appends it to the file.
    pub fn write(&mut self, sample: &Sample) -> Result<(), WriteError> {
        let topic = sample.topic();
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, &sample.to_json()).map_err(|source| {
            WriteError::Json {
                path: self.path.clone(),
                topic: topic.name(),
                source,
            }
        })?;
        let h = sample.header();
        let header = MessageHeader {
            channel_id: self.channels[topic.index()],
            // MCAP sequences are 32 bits; the full seq is in the JSON body.
            sequence: h.seq as u32,
            log_time: h.sim_time_ns,
            publish_time: h.wall_ns,
        };
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| WriteError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        self.summary.messages[topic.index()] += 1;
        Ok(())
    }

    /// Writes the summary section and footer, flushes and syncs the file.
    pub fn finish(mut self) -> Result<WriteSummary, WriteError> {
        self.mcap.finish().map_err(|source| WriteError::Mcap {
            path: self.path.clone(),
            source,
        })?;
        let RecordingWriter {
            mcap,
            path,
            summary,
            ..
        } = self;
        let flush_err = |source| WriteError::Flush {
            path: path.clone(),
            source,
        };
        let file = mcap
            .into_inner()
            .into_inner()
            .map_err(|e| flush_err(e.into_error()))?;
        file.sync_all().map_err(flush_err)?;
        Ok(summary)
    }
}
