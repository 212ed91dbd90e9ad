//! A motion request as written by a person (`aerobot-ctl stand --method tsid`, or the same
//! fields in remote JSON) → a validated [`MotionCommand`] sample.

use aerobot_msgs::{MotionCommand, MotionMethod, MotionTarget, ProfileName};
use serde::{Deserialize, Serialize};

/// Where to go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Goal {
    /// Stand up to the tallest static pose.
    Stand,
    /// Sit down to the sitting pose.
    Sit,
    /// The most stable pose with the hip at [`MotionSpec::height`].
    Height,
}

/// Execution method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// TO joint plan, inverse dynamics + PD.
    To,
    /// TSID on a COM profile (the paper's tasks).
    Tsid,
    /// TSID with torso and posture tasks.
    TsidImproved,
}

/// COM profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Decelerated.
    Slow,
    /// Accelerated.
    Fast,
}

/// One motion request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// Where to go.
    pub goal: Goal,
    /// Hip height for [`Goal::Height`], m.
    #[serde(default)]
    pub height: Option<f64>,
    /// How to execute it.
    pub method: Method,
    /// COM profile of the TSID methods.
    pub profile: Profile,
    /// Start at this simulated time, s (`None`: as soon as the controller receives it).
    #[serde(default)]
    pub at: Option<f64>,
    /// Motion id (echoed in the controller's log).
    pub id: u32,
}

/// Why a motion request is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A number is out of range.
    #[error("{what} = {value}: expected {expected}")]
    Value {
        /// Argument.
        what: &'static str,
        /// Value.
        value: f64,
        /// Expectation.
        expected: &'static str,
    },
}

/// Largest `at`, s (about 11.6 days, as the pushes' [`crate::push::MAX_TIME_S`]).
pub const MAX_AT_S: f64 = crate::push::MAX_TIME_S;

/// Builds the command: the height finite in (0, 3) m for [`Goal::Height`], `at` finite and
/// in [0, [`MAX_AT_S`]] s.
pub fn motion_command(spec: &MotionSpec) -> Result<MotionCommand, MotionError> {
    let (target, height) = match spec.goal {
        Goal::Stand => (MotionTarget::Stand, 0.0),
        Goal::Sit => (MotionTarget::Sit, 0.0),
        Goal::Height => {
            let height = spec.height.unwrap_or(f64::NAN);
            if !(height.is_finite() && height > 0.0 && height < 3.0) {
                return Err(MotionError::Value {
                    what: "height",
                    value: height,
                    expected: "a finite hip height in (0, 3) m",
                });
            }
            (MotionTarget::Height, height)
        }
    };
    let at_sim_ns = match spec.at {
        None => 0,
        // Bounded like the push times: a larger value saturated the u64 nanoseconds (1e300 s
        // became 18446744073.7 s; found by tests/fuzz_requests.rs).
        Some(at) if at.is_finite() && (0.0..=MAX_AT_S).contains(&at) => (at * 1e9).round() as u64,
        Some(at) => {
            return Err(MotionError::Value {
                what: "--at",
                value: at,
                expected: "a finite simulated time in [0, 1e6] s",
            });
        }
    };
    Ok(MotionCommand {
        id: spec.id,
        target: target.into(),
        method: match spec.method {
            Method::To => MotionMethod::To,
            Method::Tsid => MotionMethod::Tsid,
            Method::TsidImproved => MotionMethod::TsidImproved,
        }
        .into(),
        profile: match spec.profile {
            Profile::Slow => ProfileName::Slow,
            Profile::Fast => ProfileName::Fast,
        }
        .into(),
        height,
        at_sim_ns,
        ..MotionCommand::default()
    })
}
