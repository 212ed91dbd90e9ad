//! [`AnalysisError`]: why a recording cannot be analysed.

use aerobot_model::aerobot::LayoutError;
use aerobot_msgs::EnumValueError;

/// Failure of [`crate::summarize`] and [`crate::time_series`] (and of building
/// [`crate::HipKinematics`]). Every variant names the topic, the sample index and the field, or
/// the setting, or the model part that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// A topic the analysis needs has no (usable) samples.
    #[error("the recording has no {what}; expected at least one")]
    Empty {
        /// What is missing, e.g. "sensor samples" or "valid state estimates".
        what: &'static str,
    },
    /// A sample holds a NaN or an infinity where a number is needed.
    #[error("{topic}[{index}].{field} = {value}: expected a finite number")]
    NonFinite {
        /// Topic, e.g. "sensor".
        topic: &'static str,
        /// 0-based index of the sample within its topic.
        index: usize,
        /// Field, e.g. `q[6]`.
        field: String,
        /// The value.
        value: f64,
    },
    /// A sample's simulated time goes backwards.
    #[error(
        "{topic}[{index}].header.sim_time_ns = {time_ns} is before the previous sample's {previous_ns}: expected non-decreasing times"
    )]
    TimeGoesBack {
        /// Topic.
        topic: &'static str,
        /// 0-based index of the sample.
        index: usize,
        /// Its time (ns).
        time_ns: u64,
        /// The previous sample's time (ns).
        previous_ns: u64,
    },
    /// An enumeration field holds an unknown value.
    #[error("{topic}[{index}].{field}: {source}")]
    Enum {
        /// Topic.
        topic: &'static str,
        /// 0-based index of the sample.
        index: usize,
        /// Field, e.g. "target".
        field: &'static str,
        /// The decoding error.
        source: EnumValueError,
    },
    /// The model does not have Aerobot's coordinate layout (the samples assume it).
    #[error("model: {0}")]
    Layout(#[from] LayoutError),
    /// The model has no frame of that name.
    #[error("model: no frame '{frame}' (expected the URDF link {purpose})")]
    MissingFrame {
        /// Frame (URDF link) name.
        frame: &'static str,
        /// What it is used for.
        purpose: &'static str,
    },
    /// An actuated joint's URDF effort limit cannot normalise torques.
    #[error("model: joint '{joint}' has effort limit {effort} N m; expected a finite limit > 0")]
    EffortLimit {
        /// Joint name.
        joint: String,
        /// Its effort limit.
        effort: f64,
    },
    /// A setting is out of range.
    #[error("setting {field} = {value}: expected {expected}")]
    Setting {
        /// Setting name.
        field: &'static str,
        /// The value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
}

/// `Ok(value)` when finite, else [`AnalysisError::NonFinite`] naming the sample and the field.
pub(crate) fn finite(
    topic: &'static str,
    index: usize,
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<f64, AnalysisError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(AnalysisError::NonFinite {
            topic,
            index,
            field: field(),
            value,
        })
    }
}
