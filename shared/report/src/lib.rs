//! Experiment reports from Aerobot recordings: the file work around the pure metrics of
//! `aerobot_analysis`.
//!
//! * [`report()`]: a recording (read with `aerobot_recording`) → the experiment's
//!   `summary.json`, `timeseries.csv` and the Fig. 2-style figure (`figure.svg`, `figure.png`,
//!   drawn by [`figure`] with plotters).
//! * [`table()`]: every `DIR/*/summary.json` → `DIR/README.md`, the results table over all
//!   experiments with its generated comparison.
//!
//! * [`comparison::write_comparison`] (called by [`table()`]): the Fig. 2-style comparison of
//!   the TO follower and both TSIDs, slow and fast, with and without a push
//!   (`DIR/comparison.png`, `.svg`).
//!
//! `aerobot-record report` and `aerobot-record table` are thin command lines over these two.

pub mod comparison;
pub mod figure;
pub mod plants;
mod report;
mod table;

pub use report::{
    FIGURE_PNG, FIGURE_SVG, ReportError, ReportFiles, ReportOptions, ReportOutput, SUMMARY_FILE,
    TIMESERIES_FILE, analyse, recording_view, report, timeseries_csv,
};
pub use table::{TABLE_FILE, TableError, TableOutput, table};
