//! CSV export (`aerobot-record export`): a recording → one CSV file per topic.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::messages::Topic;
use crate::reader::{ReadError, Recording, read_recording};

/// Failure of [`export_csv`].
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The output directory could not be created.
    #[error("cannot create CSV directory {path}: {source}")]
    Dir {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A CSV file could not be written.
    #[error("cannot write CSV file {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// One CSV file written by [`export_csv`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvFile {
    /// The topic.
    pub topic: Topic,
    /// `DIR/<topic>.csv`.
    pub path: PathBuf,
    /// Data rows (without the header row).
    pub rows: usize,
}

/// Appends `cell` to `line`, quoted if it holds a comma, a quote or a line break (RFC 4180).
fn push_cell(line: &mut String, cell: &str) {
    if cell.contains([',', '"', '\n', '\r']) {
        line.push('"');
        line.push_str(&cell.replace('"', "\"\""));
        line.push('"');
    } else {
        line.push_str(cell);
    }
}

fn push_row(line: &mut String, cells: &[String]) {
    line.clear();
    for (i, c) in cells.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        push_cell(line, c);
    }
    line.push('\n');
}

/// Writes one topic's CSV: a header row of [`Topic::csv_columns`], then one row per sample.
pub fn write_topic_csv(rec: &Recording, topic: Topic, path: &Path) -> Result<usize, ExportError> {
    let write_err = |source| ExportError::Write {
        path: path.to_path_buf(),
        source,
    };
    let mut out = BufWriter::new(File::create(path).map_err(write_err)?);
    let mut line = String::new();
    push_row(&mut line, &topic.csv_columns());
    out.write_all(line.as_bytes()).map_err(write_err)?;
    let mut rows = 0;
    let mut result = Ok(());
    rec.for_each_row(topic, |cells| {
        if result.is_ok() {
            push_row(&mut line, cells);
            result = out.write_all(line.as_bytes());
            rows += 1;
        }
    });
    result.map_err(write_err)?;
    out.flush().map_err(write_err)?;
    Ok(rows)
}

/// Reads `mcap` with [`read_recording`] and writes `dir/<topic>.csv` for each of the nine
/// topics (`sensor.csv`, `estimate.csv`, `command.csv`, `disturbance.csv`,
/// `controller_status.csv`, `heartbeat.csv`, `plan_request.csv`, `plan.csv`, `motion.csv`;
/// a topic without samples gets the header row only), creating `dir` if needed.
pub fn export_csv(mcap: &Path, dir: &Path) -> Result<Vec<CsvFile>, ExportError> {
    let rec = read_recording(mcap)?;
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Dir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = Vec::with_capacity(Topic::ALL.len());
    for topic in Topic::ALL {
        let path = dir.join(format!("{}.csv", topic.csv_stem()));
        let rows = write_topic_csv(&rec, topic, &path)?;
        files.push(CsvFile { topic, path, rows });
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_with_separators_are_quoted() {
        let mut line = String::new();
        push_row(
            &mut line,
            &["a".to_owned(), "b,c".to_owned(), "say \"hi\"".to_owned()],
        );
        assert_eq!(line, "a,\"b,c\",\"say \"\"hi\"\"\"\n");
    }
}
