//! Command line of `aerobot-record` (parsed by `main.rs`, run here).

use std::collections::BTreeMap;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use aerobot_transport::{OpenError, Transport, TransportConfig};
use clap::{Parser, Subcommand};

use aerobot_recording::{ExportError, export_csv};
use aerobot_report::{ReportError, ReportOptions, TableError, report, table};

use crate::live::LiveOptions;
use crate::log_layer::LogLines;
use crate::{RecordError, RecordOptions, run};

/// iceoryx2 node name of the recorder.
pub const NODE_NAME: &str = "recorder";

/// `aerobot-record`: record every Aerobot topic to MCAP, export recordings to CSV, turn them
/// into experiment reports and a results table.
#[derive(Debug, Parser)]
#[command(name = "aerobot-record", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Record every topic into an MCAP file until SIGINT/SIGTERM or --duration-s; prints a
    /// one-line JSON summary and writes it to FILE.summary.json.
    Run {
        /// Output MCAP file (required unless --live is given).
        #[arg(long, value_name = "FILE.mcap", required_unless_present = "live")]
        out: Option<PathBuf>,
        /// Also serve the run live to Foxglove ("Open connection", ws://ADDR), default
        /// 127.0.0.1:8765.
        #[arg(long, value_name = "ADDR", num_args = 0..=1,
              default_missing_value = crate::live::DEFAULT_LIVE_ADDR)]
        live: Option<SocketAddr>,
        /// Rate of the 1 kHz topics, /tf and /scene in the live view, Hz of sim time (the
        /// file has every sample).
        #[arg(long, value_name = "HZ", default_value_t = crate::live::DEFAULT_LIVE_RATE_HZ)]
        live_rate_hz: f64,
        /// The robot's URDF for /tf, /scene and /robot_description (default: launch/aerobot.urdf
        /// if it exists; without one only the stack's topics are recorded).
        #[arg(long, value_name = "PATH")]
        urdf: Option<PathBuf>,
        /// A JSON object of objects of strings: one MCAP metadata record per entry (the
        /// launcher's scenario, settings, versions, commit).
        #[arg(long, value_name = "FILE.json")]
        metadata: Option<PathBuf>,
        /// Put the other processes' `*.log` files of this folder on /log (the launcher's
        /// `<run>/logs/`).
        #[arg(long, value_name = "DIR")]
        log_dir: Option<PathBuf>,
        /// Stop after this many seconds of wall time (> 0).
        #[arg(long, value_name = "S", value_parser = parse_duration_s)]
        duration_s: Option<Duration>,
        /// Created once every topic is subscribed (the launcher waits for it).
        #[arg(long, value_name = "PATH")]
        ready_file: Option<PathBuf>,
    },
    /// Write one CSV per topic (DIR/sensor.csv, ...) from a recording.
    Export {
        /// The recording.
        #[arg(value_name = "FILE.mcap")]
        mcap: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
    },
    /// Compute an experiment's results from its recording: DIR/summary.json, DIR/timeseries.csv,
    /// DIR/figure.svg and DIR/figure.png. Prints a one-line JSON summary.
    Report {
        /// The recording.
        #[arg(value_name = "REC.mcap")]
        mcap: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Experiment name (default: the recording's folder name, or its file stem).
        #[arg(long, value_name = "NAME")]
        name: Option<String>,
        /// Aerobot's URDF (forward kinematics, effort limits).
        #[arg(long, value_name = "PATH", default_value = aerobot_process::DEFAULT_URDF)]
        urdf: PathBuf,
    },
    /// Read every DIR/*/summary.json and write DIR/README.md: one table over all experiments
    /// and a generated comparison.
    Table {
        /// The results folder.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
    },
}

/// Parses `--duration-s`: a finite number of seconds > 0.
pub fn parse_duration_s(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    if !v.is_finite() || v <= 0.0 {
        return Err(format!("{s} s: expected a finite duration > 0"));
    }
    Duration::try_from_secs_f64(v).map_err(|e| format!("{s} s: {e}"))
}

/// Failure of [`execute`].
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The transport could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Recording failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Export failed.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// The report failed.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The table failed.
    #[error(transparent)]
    Table(#[from] TableError),
    /// The URDF or the metadata file could not be read.
    #[error("cannot read {path}: {source}")]
    Input {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The metadata file is not a JSON object of objects of strings.
    #[error("{path}: {what}")]
    Metadata {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Printing the summary failed.
    #[error("cannot write to stdout: {0}")]
    Stdout(std::io::Error),
}

/// The URDF text: `path`, else [`aerobot_process::DEFAULT_URDF`] if it exists, else none.
fn read_urdf(path: Option<&Path>) -> Result<Option<String>, CliError> {
    let (path, required) = match path {
        Some(p) => (p.to_path_buf(), true),
        None => (PathBuf::from(aerobot_process::DEFAULT_URDF), false),
    };
    match std::fs::read_to_string(&path) {
        Ok(t) => Ok(Some(t)),
        Err(e) if !required && e.kind() == std::io::ErrorKind::NotFound => {
            tracing::warn!(
                path = %path.display(),
                "no URDF: recording without /tf, /scene and /robot_description (pass --urdf)"
            );
            Ok(None)
        }
        Err(source) => Err(CliError::Input { path, source }),
    }
}

/// Reads `--metadata`: `{"name": {"key": "value", ...}, ...}`.
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, CliError> {
    let text = std::fs::read_to_string(path).map_err(|source| CliError::Input {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |what: String| CliError::Metadata {
        path: path.to_path_buf(),
        what,
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let obj = value
        .as_object()
        .ok_or_else(|| bad("expected a JSON object of records".to_owned()))?;
    let mut out = BTreeMap::new();
    for (name, rec) in obj {
        let rec = rec
            .as_object()
            .ok_or_else(|| bad(format!("record {name:?}: expected an object of strings")))?;
        let mut map = BTreeMap::new();
        for (k, v) in rec {
            let v = v
                .as_str()
                .ok_or_else(|| bad(format!("record {name:?}, key {k:?}: expected a string")))?;
            map.insert(k.clone(), v.to_owned());
        }
        out.insert(name.clone(), map);
    }
    Ok(out)
}

/// Runs `cli`, printing its one-line JSON result to `out`.
pub fn execute(cli: &Cli, out: &mut dyn Write) -> Result<(), CliError> {
    execute_with_log(cli, out, None)
}

/// [`execute`] with the `/log` lines of the process's tracing layer (`run` records them).
pub fn execute_with_log(
    cli: &Cli,
    out: &mut dyn Write,
    log_lines: Option<LogLines>,
) -> Result<(), CliError> {
    match &cli.command {
        Command::Run {
            out: file,
            live,
            live_rate_hz,
            urdf,
            metadata,
            log_dir,
            duration_s,
            ready_file,
        } => {
            let transport = Transport::open(&TransportConfig::new(NODE_NAME))?;
            let mut opts = RecordOptions::new(file.clone().unwrap_or_default());
            opts.live_only = file.is_none();
            opts.duration = *duration_s;
            opts.ready_file = ready_file.clone();
            opts.live = live.map(|addr| LiveOptions {
                addr,
                rate_hz: *live_rate_hz,
            });
            opts.description.urdf = read_urdf(urdf.as_deref())?;
            if let Some(m) = metadata {
                opts.description.metadata = read_metadata(m)?;
            }
            opts.log_lines = log_lines;
            opts.log_dir = log_dir.clone();
            let summary = run(&transport, &opts)?;
            if opts.live_only {
                let mut j = summary.to_json();
                j["file"] = serde_json::Value::Null;
                writeln!(out, "{j}").map_err(CliError::Stdout)?;
            } else {
                writeln!(out, "{}", summary.to_json()).map_err(CliError::Stdout)?;
            }
        }
        Command::Export { mcap, csv } => {
            let files = export_csv(mcap, csv)?;
            let list: Vec<serde_json::Value> = files
                .iter()
                .map(|f| {
                    serde_json::json!({
                        "topic": f.topic.name(),
                        "path": f.path.display().to_string(),
                        "rows": f.rows,
                    })
                })
                .collect();
            writeln!(out, "{}", serde_json::json!({ "files": list })).map_err(CliError::Stdout)?;
        }
        Command::Report {
            mcap,
            out: dir,
            name,
            urdf,
        } => {
            let mut opts = ReportOptions::new(mcap.clone(), dir.clone());
            opts.name = name.clone();
            opts.urdf = urdf.clone();
            let r = report(&opts)?;
            let s = &r.experiment.summary;
            let line = serde_json::json!({
                "name": r.experiment.name,
                "success": s.success,
                "height_change_m": s.height_change_m,
                "time_to_height_s": s.time_to_height_s,
                "max_abs_zmp_com_x_m": s.max_abs_zmp_com_x_m.value,
                "min_support_margin_m": s.min_support_margin_m.value,
                "rows": r.rows,
                "summary": r.files.summary.display().to_string(),
                "figure": r.files.png.display().to_string(),
            });
            writeln!(out, "{line}").map_err(CliError::Stdout)?;
        }
        Command::Table { dir } => {
            let t = table(dir)?;
            let line = serde_json::json!({
                "table": t.path.display().to_string(),
                "experiments": t.experiments,
            });
            writeln!(out, "{line}").map_err(CliError::Stdout)?;
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn duration_must_be_finite_and_positive() {
        assert_eq!(parse_duration_s("2.5"), Ok(Duration::from_millis(2500)));
        for bad in ["0", "-1", "NaN", "inf", "abc", ""] {
            let err = parse_duration_s(bad).unwrap_err();
            assert!(
                err.contains("expected a finite duration > 0") || err.contains("not a number"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn cli_parses_both_subcommands() {
        let cli = Cli::try_parse_from([
            "aerobot-record",
            "run",
            "--out",
            "x.mcap",
            "--duration-s",
            "3",
            "--ready-file",
            "r",
        ])
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(
            cli.command,
            Command::Run { duration_s: Some(d), .. } if d == Duration::from_secs(3)
        ));
        let cli = Cli::try_parse_from(["aerobot-record", "export", "x.mcap", "--csv", "d"])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(cli.command, Command::Export { .. }));
        let cli = Cli::try_parse_from(["aerobot-record", "report", "r.mcap", "--out", "d"])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(
            cli.command,
            Command::Report { ref urdf, name: None, .. } if urdf == &PathBuf::from("launch/aerobot.urdf")
        ));
        let cli = Cli::try_parse_from([
            "aerobot-record",
            "report",
            "r.mcap",
            "--out",
            "d",
            "--name",
            "to",
            "--urdf",
            "u.urdf",
        ])
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(cli.command, Command::Report { name: Some(ref n), .. } if n == "to"));
        assert!(Cli::try_parse_from(["aerobot-record", "report", "r.mcap"]).is_err());
        let cli = Cli::try_parse_from(["aerobot-record", "table", "results"])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(cli.command, Command::Table { .. }));
        assert!(
            Cli::try_parse_from(["aerobot-record", "run", "--out", "x", "--duration-s", "0"])
                .is_err()
        );
    }
}
