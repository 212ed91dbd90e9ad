//! [`read_recording`]: an MCAP file written by `aerobot-record` → typed samples.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use aerobot_msgs::{
    ActuatorCommand, ControllerStatus, Disturbance, Heartbeat, MotionCommand, Plan, PlanRequest,
    SensorSample, StateEstimate,
};

use crate::codec::JsonField;
use crate::messages::Topic;
use crate::outlet::MESSAGE_ENCODING;
use crate::proto::{ProtoDecode, ProtoError};

/// Every sample of a recording, per topic, in the order they were recorded (the order the
/// recorder received them; within a topic that is publication order).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// `aerobot/sensor`: physics, one per tick.
    pub sensor: Vec<SensorSample>,
    /// `aerobot/estimate`: estimator, one per sensor sample.
    pub estimate: Vec<StateEstimate>,
    /// `aerobot/command`: controller → physics.
    pub command: Vec<ActuatorCommand>,
    /// `aerobot/disturbance`: push requests.
    pub disturbance: Vec<Disturbance>,
    /// `aerobot/controller_status`: one per controller tick.
    pub controller_status: Vec<ControllerStatus>,
    /// `aerobot/heartbeat`: every process.
    pub heartbeat: Vec<Heartbeat>,
    /// `aerobot/plan_request`: controller → planner.
    pub plan_request: Vec<PlanRequest>,
    /// `aerobot/plan`: planner → controller.
    pub plan: Vec<Plan>,
    /// `aerobot/motion`: `aerobot-ctl` → controller.
    pub motion: Vec<MotionCommand>,
    /// Messages on channels this build does not know (channel topic → count); they are
    /// skipped, not decoded.
    pub skipped: BTreeMap<String, u64>,
}

impl Recording {
    /// Number of samples of `topic`.
    pub fn len(&self, topic: Topic) -> usize {
        match topic {
            Topic::Sensor => self.sensor.len(),
            Topic::Estimate => self.estimate.len(),
            Topic::Command => self.command.len(),
            Topic::Disturbance => self.disturbance.len(),
            Topic::ControllerStatus => self.controller_status.len(),
            Topic::Heartbeat => self.heartbeat.len(),
            Topic::PlanRequest => self.plan_request.len(),
            Topic::Plan => self.plan.len(),
            Topic::Motion => self.motion.len(),
        }
    }

    /// Total number of decoded samples.
    pub fn total(&self) -> usize {
        Topic::ALL.iter().map(|&t| self.len(t)).sum()
    }

    /// Calls `f` with the CSV cells of every sample of `topic`, in order (one call per row;
    /// the cells match [`Topic::csv_columns`]).
    pub fn for_each_row(&self, topic: Topic, mut f: impl FnMut(&[String])) {
        fn rows<T: JsonField>(samples: &[T], f: &mut impl FnMut(&[String])) {
            let mut cells = Vec::new();
            for s in samples {
                cells.clear();
                s.cells(&mut cells);
                f(&cells);
            }
        }
        match topic {
            Topic::Sensor => rows(&self.sensor, &mut f),
            Topic::Estimate => rows(&self.estimate, &mut f),
            Topic::Command => rows(&self.command, &mut f),
            Topic::Disturbance => rows(&self.disturbance, &mut f),
            Topic::ControllerStatus => rows(&self.controller_status, &mut f),
            Topic::Heartbeat => rows(&self.heartbeat, &mut f),
            Topic::PlanRequest => rows(&self.plan_request, &mut f),
            Topic::Plan => rows(&self.plan, &mut f),
            Topic::Motion => rows(&self.motion, &mut f),
        }
    }
}

/// Failure of [`read_recording`].
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read recording {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid MCAP (bad magic, truncated, CRC mismatch, ...).
    #[error("{path} is not a valid MCAP file: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP reader's error.
        source: mcap::McapError,
    },
    /// The file is a recording of the JSON layout (`aerobot-record` before the Foxglove SDK
    /// recordings): it cannot be read by this build.
    #[error(
        "{path}: channel {channel} is in the old JSON recording layout (message encoding \"json\"); \
         this build reads the {layout} layout (protobuf). Record the run again."
    )]
    OldLayout {
        /// The file.
        path: PathBuf,
        /// The channel topic.
        channel: String,
        /// The layout this build reads ([`crate::LAYOUT`]).
        layout: &'static str,
    },
    /// A stack channel was written by a build with another wire layout (its channel metadata
    /// `aerobot.layout_hash` differs from this build's): its fields would be misread.
    #[error(
        "{path}: channel {channel} was recorded with wire layout hash {found}; this build reads \
         layout hash {expected} (recording layout {layout}). Record the run again, or read it with \
         the build that wrote it."
    )]
    LayoutHash {
        /// The file.
        path: PathBuf,
        /// The channel topic.
        channel: String,
        /// The channel's `aerobot.layout_hash`.
        found: String,
        /// This build's [`aerobot_msgs::layout_hash`] (16 hex digits).
        expected: String,
        /// The layout this build reads ([`crate::LAYOUT`]).
        layout: &'static str,
    },
    /// A known channel uses another message encoding than `protobuf`.
    #[error("{path}: channel {channel} has message encoding {encoding:?}; expected \"protobuf\"")]
    Encoding {
        /// The file.
        path: PathBuf,
        /// The channel topic.
        channel: String,
        /// Its message encoding.
        encoding: String,
    },
    /// A message body is not the topic's record.
    #[error("{path}: message {index} of {channel}: {source}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The channel topic.
        channel: &'static str,
        /// 0-based index of the message within its channel.
        index: usize,
        /// Which field is wrong.
        source: ProtoError,
    },
}

/// Reads `path` whole and checks it within bounds ([`crate::guard`]) before the MCAP reader
/// sees it.
fn read_bytes(path: &Path) -> Result<Vec<u8>, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    crate::guard::check(&bytes).map_err(|source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(bytes)
}

fn push<T: ProtoDecode>(
    out: &mut Vec<T>,
    body: &[u8],
    path: &Path,
    topic: Topic,
) -> Result<(), ReadError> {
    let sample = T::decode_proto(body).map_err(|source| ReadError::Decode {
        path: path.to_path_buf(),
        channel: topic.channel(),
        index: out.len(),
        source,
    })?;
    out.push(sample);
    Ok(())
}

/// Reads a recording written by `aerobot-record run` (or [`crate::RecordingWriter`]) back into
/// typed samples. The whole file is read into memory and every message is decoded (CRCs are
/// checked), so a corrupt or foreign file fails with an error naming the file, the channel,
/// the message index and the field.
///
/// Messages on channels other than the nine `/aerobot/...` topics are counted in
/// [`Recording::skipped`].
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let bytes = read_bytes(path)?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    })?;
    let mut rec = Recording::default();
    let expected = format!("{:016x}", aerobot_msgs::layout_hash());
    let mut checked: Vec<u16> = Vec::new();
    for message in stream {
        let message = message.map_err(|source| ReadError::Mcap {
            path: path.to_path_buf(),
            source,
        })?;
        let Some(topic) = Topic::from_channel(&message.channel.topic) else {
            *rec.skipped
                .entry(message.channel.topic.clone())
                .or_insert(0) += 1;
            continue;
        };
        if message.channel.message_encoding == "json" {
            return Err(ReadError::OldLayout {
                path: path.to_path_buf(),
                channel: message.channel.topic.clone(),
                layout: crate::writer::LAYOUT,
            });
        }
        if message.channel.message_encoding != MESSAGE_ENCODING {
            return Err(ReadError::Encoding {
                path: path.to_path_buf(),
                channel: message.channel.topic.clone(),
                encoding: message.channel.message_encoding.clone(),
            });
        }
        if !checked.contains(&message.channel.id) {
            if let Some(found) = message.channel.metadata.get(crate::META_LAYOUT_HASH)
                && *found != expected
            {
                return Err(ReadError::LayoutHash {
                    path: path.to_path_buf(),
                    channel: message.channel.topic.clone(),
                    found: found.clone(),
                    expected,
                    layout: crate::writer::LAYOUT,
                });
            }
            checked.push(message.channel.id);
        }
        let value: &[u8] = &message.data;
        match topic {
            Topic::Sensor => push(&mut rec.sensor, value, path, topic)?,
            Topic::Estimate => push(&mut rec.estimate, value, path, topic)?,
            Topic::Command => push(&mut rec.command, value, path, topic)?,
            Topic::Disturbance => push(&mut rec.disturbance, value, path, topic)?,
            Topic::ControllerStatus => push(&mut rec.controller_status, value, path, topic)?,
            Topic::Heartbeat => push(&mut rec.heartbeat, value, path, topic)?,
            Topic::PlanRequest => push(&mut rec.plan_request, value, path, topic)?,
            Topic::Plan => push(&mut rec.plan, value, path, topic)?,
            Topic::Motion => push(&mut rec.motion, value, path, topic)?,
        }
    }
    Ok(rec)
}

/// Every message of one channel (`/tf`, `/scene`, …) as `(log time, body)`, in file order.
pub fn read_channel(path: &Path, channel: &str) -> Result<Vec<(u64, Vec<u8>)>, ReadError> {
    let bytes = read_bytes(path)?;
    let mcap_err = |source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let mut out = Vec::new();
    for message in mcap::MessageStream::new(&bytes).map_err(mcap_err)? {
        let message = message.map_err(mcap_err)?;
        if message.channel.topic == channel {
            out.push((message.log_time, message.data.into_owned()));
        }
    }
    Ok(out)
}

/// What a recording says about its run: the metadata records (name → key → value) and the
/// attachments (name → bytes).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunRecord {
    /// MCAP metadata records.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// MCAP attachments.
    pub attachments: BTreeMap<String, Vec<u8>>,
}

/// Reads the metadata records and attachments of a recording.
pub fn read_run_record(path: &Path) -> Result<RunRecord, ReadError> {
    let bytes = read_bytes(path)?;
    let mcap_err = |source| ReadError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let mut run = RunRecord::default();
    for record in mcap::read::LinearReader::new(&bytes).map_err(mcap_err)? {
        match record.map_err(mcap_err)? {
            mcap::records::Record::Metadata(m) => {
                run.metadata.insert(m.name, m.metadata);
            }
            mcap::records::Record::Attachment { header, data, .. } => {
                run.attachments.insert(header.name, data.into_owned());
            }
            _ => {}
        }
    }
    Ok(run)
}
