//! [`RecordingWriter`]: samples → MCAP file, through the Foxglove SDK's MCAP sink.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::{Context, FoxgloveError, McapAttachment, McapCompression, McapWriteOptions};

use crate::messages::{Sample, TOPIC_COUNT};
use crate::outlet::Outlet;
use crate::visual::{VisualError, Visuals};

/// Name of the MCAP attachment holding the URDF text.
pub const URDF_ATTACHMENT: &str = "robot_description.urdf";
/// MCAP metadata record naming the recording layout ([`LAYOUT_KEY`] = [`LAYOUT`]).
pub const META_RECORDING: &str = "aerobot.recording";
/// Key of [`META_RECORDING`] holding the layout.
pub const LAYOUT_KEY: &str = "layout";
/// The layout this crate writes: protobuf stack topics (schemas from the derive), `/tf`,
/// `/scene`, `/robot_description`, `/log`.
pub const LAYOUT: &str = "aerobot-protobuf-2";

/// Period of `/scene` in the file, ns of sim time (100 Hz: the markers cost a fifth of the
/// writer's CPU at 1 kHz; `/tf` and the stack topics have every sample).
pub const SCENE_PERIOD_NS: u64 = 10_000_000;

/// Compression of the chunks: lz4. Measured with the recorder's own `cpu_us_per_tick` on
/// realtime `tsid-slow` runs (2026-12-17, 2-vCPU VM, load 6–7 from other builds): lz4 23–28 µs
/// per 1 kHz tick, zstd level 1 32–39 µs, none ~20 µs; a 6.5 s run takes 9.1, 7.2 and 15.8 MB.
/// Foxglove, the `mcap` CLI and Python's `mcap` reader (with the `lz4` package) read all three.
pub const CHUNK_COMPRESSION: McapCompression = McapCompression::Lz4;
/// [`CHUNK_COMPRESSION`]'s name in the [`META_RECORDING`] metadata record.
pub const CHUNK_COMPRESSION_NAME: &str = "lz4";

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
    /// The MCAP sink failed (disk full, I/O error, ...).
    #[error("cannot write recording file {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The SDK's error (its I/O cause is in the source chain).
        source: FoxgloveError,
    },
    /// Flushing or syncing the finished file failed.
    #[error("cannot flush recording file {path}: {source}")]
    Flush {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The robot description is not a usable URDF.
    #[error("recording file {path}: {source}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// What is wrong with it (boxed: a URDF error is large).
        source: Box<VisualError>,
    },
}

/// What [`RecordingWriter::finish`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteSummary {
    /// Messages written per topic, indexed by [`crate::Topic::index`].
    pub messages: [u64; TOPIC_COUNT],
}

impl WriteSummary {
    /// Messages written in total.
    pub fn total(&self) -> u64 {
        self.messages.iter().sum()
    }
}

/// What a recording says about the run besides its samples.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunDescription {
    /// The URDF text: `/tf`, `/scene` and `/robot_description` are written only with it.
    pub urdf: Option<String>,
    /// MCAP metadata records, name → key → value (scenario, settings, versions, commit).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// Writes samples to an MCAP file through the Foxglove SDK: every stack topic as protobuf
/// with the derived schema, `/tf` and `/scene` (with a [`RunDescription::urdf`]),
/// `/robot_description` (also an attachment), metadata records; lz4-compressed chunks with
/// message indexes. Log time = `header.sim_time_ns`.
///
/// Call [`Self::finish`]: dropping the writer closes the file but cannot report a failure.
pub struct RecordingWriter {
    ctx: Arc<Context>,
    mcap: Option<foxglove::McapWriterHandle<BufWriter<File>>>,
    outlet: Outlet,
    visuals: Option<Visuals>,
    path: PathBuf,
    summary: WriteSummary,
    next_scene_ns: u64,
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
    /// Creates (truncates) `path`, creating missing parent directories, with no robot
    /// description (stack topics only).
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        Self::create_with(path, &RunDescription::default())
    }

    /// Creates (truncates) `path` and writes what `run` describes: the layout and every
    /// metadata record, the URDF attachment and the first `/robot_description`.
    pub fn create_with(path: &Path, run: &RunDescription) -> Result<Self, WriteError> {
        let create_err = |source| WriteError::Create {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(create_err)?;
        }
        let visuals = run
            .urdf
            .as_deref()
            .map(Visuals::new)
            .transpose()
            .map_err(|source| WriteError::Urdf {
                path: path.to_path_buf(),
                source: Box::new(source),
            })?;
        let file = File::create(path).map_err(create_err)?;
        let mcap_err = |source| WriteError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let options = McapWriteOptions::new()
            .compression(Some(CHUNK_COMPRESSION))
            // lz4's default (fast) level; the chunk size is the SDK's 1 MiB (256 KiB and 4 MiB
            // changed nothing measurable).
            .profile("")
            // Compress in the writer thread itself: the machine's cores belong to the 1 kHz
            // processes.
            .compression_threads(0);
        let ctx = Context::new();
        let mcap = ctx
            .mcap_writer_with_options(options)
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err)?;
        let mut layout = BTreeMap::new();
        layout.insert(LAYOUT_KEY.to_owned(), LAYOUT.to_owned());
        layout.insert(
            "layout_hash".to_owned(),
            format!("{:016x}", aerobot_msgs::layout_hash()),
        );
        layout.insert(
            "layout_version".to_owned(),
            aerobot_msgs::LAYOUT_VERSION.to_string(),
        );
        layout.insert("compression".to_owned(), CHUNK_COMPRESSION_NAME.to_owned());
        layout.insert(
            "writer".to_owned(),
            concat!("aerobot-recording ", env!("CARGO_PKG_VERSION")).to_owned(),
        );
        mcap.write_metadata(META_RECORDING, layout)
            .map_err(mcap_err)?;
        for (name, map) in &run.metadata {
            mcap.write_metadata(name, map.clone()).map_err(mcap_err)?;
        }
        let mut outlet = Outlet::new(&ctx);
        if let Some(v) = &visuals {
            outlet.log_tf_static(v, 0);
        }
        if let Some(urdf) = &run.urdf {
            mcap.attach(&McapAttachment {
                log_time: 0,
                create_time: 0,
                name: URDF_ATTACHMENT.to_owned(),
                media_type: "application/xml".to_owned(),
                data: Cow::Borrowed(urdf.as_bytes()),
            })
            .map_err(mcap_err)?;
            outlet.log_robot_description(urdf, 0);
        }
        Ok(RecordingWriter {
            ctx,
            mcap: Some(mcap),
            outlet,
            visuals,
            path: path.to_path_buf(),
            summary: WriteSummary::default(),
            next_scene_ns: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The channels (to log `/log` lines into the file).
    pub fn outlet(&self) -> &Outlet {
        &self.outlet
    }

    /// Encodes `sample` (and, for an estimate, `/tf` and every [`SCENE_PERIOD_NS`] `/scene`)
    /// into the file.
    pub fn write(&mut self, sample: &Sample) -> Result<(), WriteError> {
        let mut scene = false;
        if let Sample::Estimate(e) = sample {
            let t = e.header.sim_time_ns;
            if t >= self.next_scene_ns || t + SCENE_PERIOD_NS < self.next_scene_ns {
                scene = true;
                self.next_scene_ns = t - t % SCENE_PERIOD_NS + SCENE_PERIOD_NS;
            }
        }
        self.outlet.log_sample(sample, self.visuals.as_mut(), scene);
        self.summary.messages[sample.topic().index()] += 1;
        Ok(())
    }

    /// Writes the summary section and footer, flushes and syncs the file.
    pub fn finish(mut self) -> Result<WriteSummary, WriteError> {
        let path = self.path.clone();
        let Some(mcap) = self.mcap.take() else {
            return Ok(self.summary);
        };
        let writer = mcap.close().map_err(|source| WriteError::Mcap {
            path: path.clone(),
            source,
        })?;
        let flush_err = |source| WriteError::Flush {
            path: path.clone(),
            source,
        };
        let file = writer.into_inner().map_err(|e| flush_err(e.into_error()))?;
        file.sync_all().map_err(flush_err)?;
        drop(self.ctx);
        Ok(self.summary)
    }
}
