//! `aerobot-sweep`: the push-recovery map (issue 13). For each controller × push direction ×
//! phase × duration, the largest hip push the robot survives, found by bisection over lockstep
//! runs of the real process set.
//!
//! - [`plan`]: controllers, directions, phases, durations, cells, each trial's scenario text.
//! - [`bisect`]: one cell's search (pure).
//! - [`verdict`]: a trial's verdict from its `summary.json`.
//! - [`trial`]: one trial with `aerobot-launch run` and `aerobot-record report`.
//! - [`sweep`]: reference runs, then every cell, `jobs` trials at a time.
//! - [`report`], [`figure`]: `README.md`, `sweep.json`, `figure.svg` / `figure.png`.
//! - [`cli`]: the command line.

pub mod bisect;
pub mod cli;
pub mod figure;
pub mod plan;
pub mod report;
pub mod sweep;
pub mod trial;
pub mod verdict;
