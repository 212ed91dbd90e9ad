//! `aerobot-record report`: a recording → the experiment's results ([`report`]:
//! `summary.json`, `timeseries.csv`, `figure.svg`, `figure.png`).
//!
//! The numbers come from [`aerobot_analysis`] (pure); this module does the file work.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use aerobot_analysis::{
    AnalysisError, AnalysisSettings, Experiment, RecordingView, TimeSeries, summarize, time_series,
};
use aerobot_model::{ContactModel, Model};
use aerobot_process::LoadModelError;
use aerobot_recording::{ReadError, Recording, read_recording};

use crate::figure::{FigureError, write_figures};

/// File names written by [`report`] into its output folder.
pub const SUMMARY_FILE: &str = "summary.json";
/// See [`SUMMARY_FILE`].
pub const TIMESERIES_FILE: &str = "timeseries.csv";
/// See [`SUMMARY_FILE`].
pub const FIGURE_SVG: &str = "figure.svg";
/// See [`SUMMARY_FILE`].
pub const FIGURE_PNG: &str = "figure.png";

/// What [`report`] reads and writes.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// The recording (`recording.mcap`).
    pub mcap: PathBuf,
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Experiment name; default: the recording's folder name (`results/<name>/recording.mcap`),
    /// or its file stem.
    pub name: Option<String>,
    /// Aerobot's URDF (for forward kinematics and the effort limits).
    pub urdf: PathBuf,
    /// Metric thresholds.
    pub settings: AnalysisSettings,
}

impl ReportOptions {
    /// Options for `mcap` → `out` with the default URDF path and settings.
    pub fn new(mcap: PathBuf, out: PathBuf) -> Self {
        ReportOptions {
            mcap,
            out,
            name: None,
            urdf: PathBuf::from(aerobot_process::DEFAULT_URDF),
            settings: AnalysisSettings::default(),
        }
    }

    /// The experiment name: [`Self::name`], else the recording's folder or file stem.
    pub fn experiment_name(&self) -> String {
        if let Some(n) = &self.name {
            return n.clone();
        }
        let dir = self
            .mcap
            .canonicalize()
            .ok()
            .and_then(|p| p.parent().and_then(|d| d.file_name()).map(|s| s.to_owned()));
        let stem = self.mcap.file_stem().map(|s| s.to_owned());
        match (self.mcap.file_stem().and_then(|s| s.to_str()), dir) {
            // results/<name>/recording.mcap
            (Some("recording"), Some(d)) => d.to_string_lossy().into_owned(),
            _ => stem.map_or_else(|| "experiment".into(), |s| s.to_string_lossy().into_owned()),
        }
    }
}

/// The files [`report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFiles {
    /// `summary.json`.
    pub summary: PathBuf,
    /// `timeseries.csv`.
    pub timeseries: PathBuf,
    /// `figure.svg`.
    pub svg: PathBuf,
    /// `figure.png`.
    pub png: PathBuf,
}

/// Result of [`report`].
#[derive(Debug, Clone)]
pub struct ReportOutput {
    /// The experiment's name and metrics (what `summary.json` holds).
    pub experiment: Experiment,
    /// Rows of `timeseries.csv`.
    pub rows: usize,
    /// The files written.
    pub files: ReportFiles,
}

/// Failure of [`report`]. Every variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The recording cannot be read (missing, not MCAP, corrupt).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The URDF cannot be loaded.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// The recording's samples cannot be analysed (e.g. an empty recording).
    #[error("{path}: {source}")]
    Analysis {
        /// The recording.
        path: PathBuf,
        /// What is wrong.
        source: AnalysisError,
    },
    /// The output folder cannot be created.
    #[error("cannot create output folder {path}: {source}")]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An output file cannot be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The figure cannot be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// The analysis view of every stream of `rec`.
pub fn recording_view(rec: &Recording) -> RecordingView<'_> {
    RecordingView {
        sensor: &rec.sensor,
        estimate: &rec.estimate,
        controller_status: &rec.controller_status,
        motion: &rec.motion,
        plan_request: &rec.plan_request,
        plan: &rec.plan,
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    std::fs::write(path, bytes).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// `timeseries.csv`: a header of [`TimeSeries::COLUMNS`], one row per sample (`f64` written
/// with Rust's shortest round-trip formatting).
pub fn timeseries_csv(ts: &TimeSeries) -> String {
    let mut out = String::with_capacity(ts.len() * 160);
    out.push_str(&TimeSeries::COLUMNS.join(","));
    out.push('\n');
    for i in 0..ts.len() {
        if let Some(row) = ts.row(i) {
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                let _ = write!(out, "{v}");
            }
            out.push('\n');
        }
    }
    out
}

/// Analyses `model` (with its `contacts`, for the planned COM of TO plans) against the
/// recording `rec` (already read from `path`), without writing.
pub fn analyse(
    model: &Model,
    contacts: &ContactModel,
    rec: &Recording,
    path: &Path,
    name: String,
    settings: &AnalysisSettings,
) -> Result<(Experiment, TimeSeries), ReportError> {
    let wrap = |source| ReportError::Analysis {
        path: path.to_path_buf(),
        source,
    };
    let v = recording_view(rec);
    let summary = summarize(model, &v, settings).map_err(wrap)?;
    let series = time_series(model, contacts, &v).map_err(wrap)?;
    Ok((Experiment { name, summary }, series))
}

/// Reads the recording, computes the experiment's metrics and time series and writes
/// `summary.json`, `timeseries.csv`, `figure.svg` and `figure.png` into `opts.out`.
pub fn report(opts: &ReportOptions) -> Result<ReportOutput, ReportError> {
    let rec = read_recording(&opts.mcap)?;
    let (model, contacts) = aerobot_process::load_aerobot(&opts.urdf)?;
    let (experiment, series) = analyse(
        &model,
        &contacts,
        &rec,
        &opts.mcap,
        opts.experiment_name(),
        &opts.settings,
    )?;
    std::fs::create_dir_all(&opts.out).map_err(|source| ReportError::CreateDir {
        path: opts.out.clone(),
        source,
    })?;
    let files = ReportFiles {
        summary: opts.out.join(SUMMARY_FILE),
        timeseries: opts.out.join(TIMESERIES_FILE),
        svg: opts.out.join(FIGURE_SVG),
        png: opts.out.join(FIGURE_PNG),
    };
    let mut json = serde_json::to_vec_pretty(&experiment).map_err(|e| ReportError::Write {
        path: files.summary.clone(),
        source: std::io::Error::other(e),
    })?;
    json.push(b'\n');
    write_file(&files.summary, &json)?;
    write_file(&files.timeseries, timeseries_csv(&series).as_bytes())?;
    let title = figure_title(&experiment);
    write_figures(&series, &experiment.summary, &title, &files.svg, &files.png)?;
    Ok(ReportOutput {
        experiment,
        rows: series.len(),
        files,
    })
}

/// The controller of `method` (`to`, `tsid`, `tsid-improved`) in words.
fn method_words(method: &str, profile: &str, name: &str) -> String {
    let tokens: Vec<&str> = name.split(['-', '_']).collect();
    let controller = match method {
        "to" => "TO plan + inverse dynamics/PD".to_string(),
        "tsid" if tokens.contains(&"strict") => "paper's TSID as written (eqs. 15–17)".into(),
        "tsid" => "paper's TSID".into(),
        "tsid-improved" => "improved TSID".into(),
        other => other.to_string(),
    };
    if method == "to" {
        controller
    } else {
        format!("{controller}, {profile} profile")
    }
}

/// The figure's title, in words: the controller, the motions and the pushes, e.g. "Paper's
/// TSID, fast profile: stand up at 0.50 s, sit down at 4.00 s; 300 N push toward the castor at
/// 3.00 s". Variants the recording cannot tell apart are read from the experiment name's
/// words: `strict` (the paper's TSID as written), `ff500` (the TO feed-forward at 500 Hz),
/// `paper` after a push (without the push response).
fn figure_title(e: &Experiment) -> String {
    let name = e.name.as_str();
    let tokens: Vec<&str> = name.split(['-', '_']).collect();
    let mut t = match e.summary.motions.first() {
        Some(m) => method_words(&m.method, &m.profile, name),
        None => "Holding".to_string(),
    };
    if tokens.contains(&"ff500") {
        t.push_str(", feed-forward at 500 Hz");
    }
    if tokens.contains(&"paper") && !e.summary.pushes.is_empty() {
        t.push_str(", without the push response");
    }
    let motions: Vec<String> = e
        .summary
        .motions
        .iter()
        .map(|m| {
            let what = match m.target.as_str() {
                "stand" => "stand up",
                "sit" => "sit down",
                other => other,
            };
            format!("{what} at {:.2} s", m.commanded_at_s)
        })
        .collect();
    if !motions.is_empty() {
        let _ = write!(t, ": {}", motions.join(", "));
    }
    for p in &e.summary.pushes {
        let fx = p.peak_force_n[0];
        let toward = if fx > 0.0 {
            "toward the wheel"
        } else {
            "toward the castor"
        };
        let _ = write!(
            t,
            "; {:.0} N push {toward} at {:.2} s",
            p.peak_force_n[0].hypot(p.peak_force_n[1]),
            p.start_s
        );
    }
    let mut c = t.chars();
    match c.next() {
        Some(first) => first.to_uppercase().chain(c).collect(),
        None => t,
    }
}
