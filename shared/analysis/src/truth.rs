//! The ground truth of a sensor sample (issue 19): what the robot did, as opposed to what its
//! sensors read (`q`, `v`: noisy, quantised, delayed on a realistic plant). The analysis judges
//! the robot on the truth and the estimator against it.
//!
//! Recordings made before the sensor sample had truth fields decode them as zeros; their `q`
//! and `v` were the truth (the plant was ideal), so those are used instead.

use aerobot_msgs::{NQ, NV, SensorSample};

/// The sample carries a truth (a recording from before issue 19 does not).
fn has_truth(s: &SensorSample) -> bool {
    // The base height of a robot on its wheel is never exactly 0.
    s.q_true != [0.0; NQ]
}

/// The true generalised positions of the tick.
pub fn q_true(s: &SensorSample) -> &[f64; NQ] {
    if has_truth(s) { &s.q_true } else { &s.q }
}

/// The true generalised velocities of the tick.
pub fn v_true(s: &SensorSample) -> &[f64; NV] {
    if has_truth(s) { &s.v_true } else { &s.v }
}

/// The name of the field [`q_true`] reads (`q_true`, or `q` for a recording without truth).
pub fn q_true_field(s: &SensorSample) -> &'static str {
    if has_truth(s) { "q_true" } else { "q" }
}
