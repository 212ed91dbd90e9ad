//! Experiment results from an Aerobot recording: the metrics of the results table
//! ([`summarize`] → [`Summary`]), the time series of the Fig. 2-style figure ([`time_series`] →
//! [`TimeSeries`]) and the markdown table over several experiments ([`results_table`]).
//!
//! Everything is computed from the recorded samples (never from constants): the caller reads
//! the recording (e.g. `aerobot_recording::read_recording`) and hands slices of its samples over
//! in a [`RecordingView`]. The crate does no I/O and reads no clock; times are the samples'
//! `header.sim_time_ns`, reported in seconds of simulated time.
//!
//! Which sample each metric comes from:
//!
//! | metric | source |
//! |---|---|
//! | contacts kept (flags and normal forces > 0), base pitch, torso tilt, hip height, torques | `SensorSample` (measured) |
//! | COM, ZMP, support segment | `StateEstimate` (valid estimates only) |
//! | motion start, tracking errors, solve times | `ControllerStatus` |
//! | target hip height | `Plan::qn` of the plan answering the motion's `PlanRequest` (FK), or `MotionCommand::height` |
//! | push intervals | `SensorSample::disturbance` (what physics applied) |
//!
//! Hip height is the z of the torso joint origin ([`aerobot_model::aerobot::HIP_FRAME`]) and the
//! torso angle is the torso frame's absolute angle about +y (0 = upright, positive = leaning
//! forward), both by forward kinematics of the model on the measured `q`.

mod criteria;
mod error;
mod estimation;
mod kinematics;
mod planned;
mod plants;
mod push;
mod series;
mod settings;
mod stats;
mod summary;
mod table;
mod truth;
mod view;

pub use criteria::criteria_markdown;
pub use error::AnalysisError;
pub use estimation::{EstimationError, estimation_error};
pub use kinematics::HipKinematics;
pub use plants::plants_table;
pub use push::{ObserverAccuracy, PushResponse, PushSummary};
pub use series::{TimeSeries, time_series};
pub use settings::AnalysisSettings;
pub use stats::{percentile_nearest_rank, rms};
pub use summary::{
    Contact, ContactLoss, ContactLossReason, Extremum, MotionSummary, Summary, TipEvent, summarize,
};
pub use table::{Experiment, UPRIGHT_TILT_RAD, comparison, results_table};
pub use truth::{q_true, v_true};
pub use view::RecordingView;
