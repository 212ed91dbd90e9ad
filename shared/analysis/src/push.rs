//! The metrics of each push of an experiment ([`PushSummary`]): the force and impulse applied,
//! survival, the posture's return and the base's drift (issue 13's criteria), the observer's
//! estimate against the true push and what the controller's push response did. Part of
//! [`crate::summarize`].

use aerobot_model::aerobot::{BASE_PITCH, NQ};
use aerobot_msgs::{
    ACTUATED_OFFSET, ControlMode, SensorSample, controller_flags, disturbance_phase,
    estimate_flags, idx,
};
use serde::{Deserialize, Serialize};

use crate::summary::{MotionSummary, Tick, contact_loss, first_at_or_after};
use crate::truth::{q_true, v_true};
use crate::{AnalysisSettings, RecordingView};

/// One push physics applied (a run of ticks with `SensorSample::disturbance.active`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PushSummary {
    /// The disturbance request's id.
    pub id: u32,
    /// First active tick (s).
    pub start_s: f64,
    /// First tick after it (s).
    pub end_s: f64,
    /// Applied force of largest magnitude `[f_x, f_z]` (N).
    pub peak_force_n: [f64; 2],
    /// Transferred impulse `Σ f dt` `[J_x, J_z]` (N s).
    pub impulse_ns: [f64; 2],
    /// No contact lost and no tip from the push's start to the end of its recovery window
    /// (the next push or motion, or the end of the recording).
    pub survived: bool,
    /// Largest change of a posture joint (stabiliser, thigh, torso, shoulders) between the
    /// push's start and the end of its recovery window (rad): small when the robot went back
    /// to its pose.
    pub posture_return_error_rad: f64,
    /// Hip x at the end of the recovery window minus at the push's start (m): how far the
    /// robot rolled.
    pub hip_drift_x_m: f64,
    /// End of the recovery window (s).
    pub recovery_end_s: f64,
    /// The controller's posture error (`max |q_d − q|` of stabiliser, thigh and torso, from
    /// its status) 1.5 s after the push's end, or at the end of the recovery window if that
    /// comes first (rad); `None` if the recording ends before. The reference is the
    /// controller's: the hold pose, the TO plan, or TSID's posture reference (which the paper's
    /// TSID does not track: its posture task has no stiffness).
    pub posture_error_after_rad: Option<f64>,
    /// `posture_error_after_rad` ≤ 0.1 rad: the posture is back at its reference within 1.5 s
    /// (issue 13's criterion); false without the data. `None` when the check falls in a motion
    /// of the paper's TSID (method `tsid`), whose posture task has no stiffness: it tracks no
    /// posture reference even unpushed, so the criterion does not apply (the motion's
    /// completion is checked instead).
    pub posture_recovered: Option<bool>,
    /// Time from the push's end until the base's speed stays below 0.05 m/s for 0.1 s (s);
    /// `None` if it never does inside the recovery window.
    pub drift_settle_s: Option<f64>,
    /// `drift_settle_s` ≤ 1.5 s: the robot comes back to a stop (issue 13's criterion).
    pub drift_settled: bool,
    /// Base x when the drift settled (or at the end of the recovery window) minus at the
    /// push's start (m): the distance the push rolled the robot.
    pub rolled_m: f64,
    /// The estimator's external-force observer against the applied push; `None` without
    /// observer estimates.
    pub observer: Option<ObserverAccuracy>,
    /// The controller's push response: the largest phase it reported during the recovery
    /// window (0 nominal, 1 pushed, 2 braking) and whether it re-planned an interrupted motion.
    pub response: PushResponse,
}

/// The observer's estimate of one push (its `push_estimate`, the force at the hip) against the
/// force physics applied.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObserverAccuracy {
    /// Estimated force along x of largest magnitude, from the push's start to 50 ms after
    /// its end (N).
    pub peak_estimate_n: f64,
    /// `|peak estimate − true peak| / |true peak|` (x).
    pub peak_error: f64,
    /// Time from the push's start until the estimate reaches half the true peak (s).
    pub delay_s: Option<f64>,
    /// `|Σ estimate dt − true impulse| / |true impulse|` (x), the estimate summed from the
    /// push's start to 50 ms after its end.
    pub impulse_error: f64,
}

/// What the controller's push response did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PushResponse {
    /// A controller status reported the push (phase `pushed`).
    pub detected: bool,
    /// An interrupted motion was re-planned.
    pub replanned: bool,
}

/// Runs of ticks with a push applied: `(first index, one past the last)`. A new request id
/// without an inactive tick between starts a new run.
pub(crate) fn push_runs(sensor: &[SensorSample]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut open: Option<usize> = None;
    for (i, s) in sensor.iter().enumerate() {
        let active = s.disturbance.active != 0;
        match (open, active) {
            (None, true) => open = Some(i),
            (Some(a), false) => {
                runs.push((a, i));
                open = None;
            }
            // A new request id without an inactive tick between: a new push.
            (Some(a), true) if s.disturbance.id != sensor[a].disturbance.id => {
                runs.push((a, i));
                open = Some(i);
            }
            _ => {}
        }
    }
    if let Some(a) = open {
        runs.push((a, sensor.len()));
    }
    runs
}

/// Mean tick period of the recording (s; 0 with fewer than two ticks).
fn nominal_dt(ticks: &[Tick]) -> f64 {
    if ticks.len() >= 2 {
        (ticks[ticks.len() - 1].t - ticks[0].t) / (ticks.len() - 1) as f64
    } else {
        0.0
    }
}

/// End time of a push run ending before tick `b`: tick `b`'s time, or one period after the
/// last tick.
pub(crate) fn push_end(ticks: &[Tick], b: usize) -> f64 {
    ticks
        .get(b)
        .map_or_else(|| ticks[b - 1].t + nominal_dt(ticks), |k| k.t)
}

/// Issue 13's recovery time: the posture back and the base at rest within this of the push's
/// end (s).
pub(crate) const RECOVERY_S: f64 = 1.5;
/// Issue 13's posture criterion (rad).
pub(crate) const POSTURE_RECOVERED_RAD: f64 = 0.1;
/// Base speed below which the robot is at rest (m/s) ...
pub(crate) const SETTLE_SPEED: f64 = 0.05;
/// ... for this long (s).
pub(crate) const SETTLE_HOLD_S: f64 = 0.1;
/// How long after a push's end its estimate is still summed (s).
pub(crate) const OBSERVER_TAIL_S: f64 = 0.05;

/// The observer's `push_estimate` over `[start, end + 50 ms]` against the true push.
fn observer_accuracy(
    view: &RecordingView<'_>,
    ticks: &[Tick],
    a: usize,
    end_s: f64,
    true_peak: f64,
    true_impulse: f64,
) -> Option<ObserverAccuracy> {
    let start_ns = view.sensor[a].header.sim_time_ns;
    let stop_ns = ((end_s + OBSERVER_TAIL_S) * 1e9).round() as u64;
    let dt = nominal_dt(ticks);
    let mut any = false;
    let (mut peak, mut sum, mut delay) = (0.0_f64, 0.0, None);
    for e in view.estimate.iter().filter(|e| {
        (start_ns..=stop_ns).contains(&e.header.sim_time_ns)
            && e.flags & estimate_flags::OBSERVER_VALID != 0
    }) {
        any = true;
        let f = e.push_estimate[0];
        if f.abs() > peak.abs() {
            peak = f;
        }
        sum += f * dt;
        if delay.is_none() && f.abs() >= 0.5 * true_peak.abs() && f * true_peak > 0.0 {
            delay = Some((e.header.sim_time_ns - start_ns) as f64 * 1e-9);
        }
    }
    let rel = |x: f64, truth: f64| {
        if truth.abs() > 0.0 {
            (x - truth).abs() / truth.abs()
        } else {
            f64::NAN
        }
    };
    any.then_some(ObserverAccuracy {
        peak_estimate_n: peak,
        peak_error: rel(peak, true_peak),
        delay_s: delay,
        impulse_error: rel(sum, true_impulse),
    })
}

/// The metrics of each push run of `runs` ([`PushSummary`]), judged from `judge_from` (s).
pub(crate) fn push_summaries(
    view: &RecordingView<'_>,
    ticks: &[Tick],
    runs: &[(usize, usize)],
    motions: &[MotionSummary],
    judge_from: f64,
    settings: &AnalysisSettings,
) -> Vec<PushSummary> {
    let sensor = view.sensor;
    let nominal_dt = nominal_dt(ticks);
    let mut out = Vec::with_capacity(runs.len());
    for (n, &(a, b)) in runs.iter().enumerate() {
        let start_s = ticks[a].t;
        let end_s = push_end(ticks, b);
        let mut peak = [0.0_f64; 2];
        let mut impulse = [0.0; 2];
        for i in a..b {
            let f = sensor[i].disturbance.force;
            let dt = ticks.get(i + 1).map_or(nominal_dt, |k| k.t - ticks[i].t);
            impulse[0] += f[0] * dt;
            impulse[1] += f[1] * dt;
            if f[0].hypot(f[1]) > peak[0].hypot(peak[1]) {
                peak = f;
            }
        }
        // Recovery window: up to the next push or the next motion start, or the end.
        let next_push = runs.get(n + 1).map(|&(a2, _)| ticks[a2].t);
        let next_motion = motions
            .iter()
            .filter_map(|m| m.started_at_s.or(m.requested_at_s))
            .find(|&t| t > start_s);
        let recovery_end = match (next_push, next_motion) {
            (Some(p), Some(m)) => Some(p.min(m)),
            (p, m) => p.or(m),
        };
        let last = recovery_end
            .map_or(ticks.len(), |e| first_at_or_after(ticks, e))
            .saturating_sub(1)
            .max(a);
        let mut survived = true;
        for (s, k) in sensor[a..=last].iter().zip(&ticks[a..=last]) {
            if k.t < judge_from {
                continue;
            }
            let tipped = q_true(s)[BASE_PITCH].abs() > settings.max_base_pitch_rad
                || k.torso_angle.abs() > settings.max_torso_tilt_rad;
            if tipped || contact_loss(s).is_some() {
                survived = false;
                break;
            }
        }
        let q0 = q_true(&sensor[a]);
        let q1 = q_true(&sensor[last]);
        let posture_return_error_rad = (ACTUATED_OFFSET + 1..NQ)
            .map(|j| (q1[j] - q0[j]).abs())
            .fold(0.0, f64::max);
        // The controller's posture error 1.5 s after the push, or just before the next motion
        // starts if that is sooner (the motion then sets another reference).
        let check_s = match recovery_end {
            Some(e) => (end_s + RECOVERY_S).min(e - 1e-3),
            None => end_s + RECOVERY_S,
        };
        let check_ns = (check_s * 1e9).round() as u64;
        // In a TSID motion of the paper's formulation at the check (its mode then TrackCom)?
        let in_com_mode = view
            .controller_status
            .iter()
            .find(|s| s.header.sim_time_ns >= check_ns)
            .is_some_and(|s| s.mode == u32::from(ControlMode::TrackCom));
        let untracked = in_com_mode
            && motions
                .iter()
                .rfind(|m| {
                    m.started_at_s
                        .or(m.requested_at_s)
                        .is_some_and(|t| t <= check_s)
                })
                .is_some_and(|m| m.method == "tsid");
        let posture_error_after_rad = view
            .controller_status
            .iter()
            .find(|s| s.header.sim_time_ns >= check_ns)
            .map(|s| s.joint_error.iter().map(|e| e.abs()).fold(0.0, f64::max))
            .filter(|e| e.is_finite());
        // The base at rest again: |ẋ| < 0.05 m/s for 0.1 s, inside the recovery window.
        let b_idx = first_at_or_after(ticks, end_s).min(last);
        let mut calm_from = None;
        let mut settle = None;
        for (i, s) in sensor.iter().enumerate().take(last + 1).skip(b_idx) {
            if v_true(s)[idx::BASE_X].abs() < SETTLE_SPEED {
                let from = *calm_from.get_or_insert(i);
                if ticks[i].t - ticks[from].t >= SETTLE_HOLD_S {
                    settle = Some(from);
                    break;
                }
            } else {
                calm_from = None;
            }
        }
        let drift_settle_s = settle.map(|i| (ticks[i].t - end_s).max(0.0));
        let rolled_m =
            q_true(&sensor[settle.unwrap_or(last)])[idx::BASE_X] - q_true(&sensor[a])[idx::BASE_X];
        let observer = observer_accuracy(view, ticks, a, end_s, peak[0], impulse[0]);
        let (a_ns, last_ns) = (
            sensor[a].header.sim_time_ns,
            sensor[last].header.sim_time_ns,
        );
        let window = view
            .controller_status
            .iter()
            .filter(|s| (a_ns..=last_ns).contains(&s.header.sim_time_ns));
        let mut response = PushResponse::default();
        for s in window {
            response.detected |= s.disturbance == disturbance_phase::PUSHED;
            response.replanned |= s.flags & controller_flags::REPLANNED != 0;
        }
        out.push(PushSummary {
            id: sensor[a].disturbance.id,
            start_s,
            end_s,
            peak_force_n: peak,
            impulse_ns: impulse,
            survived,
            posture_return_error_rad,
            hip_drift_x_m: ticks[last].hip[0] - ticks[a].hip[0],
            recovery_end_s: recovery_end.unwrap_or(ticks[last].t),
            posture_error_after_rad,
            posture_recovered: (!untracked)
                .then(|| posture_error_after_rad.is_some_and(|e| e <= POSTURE_RECOVERED_RAD)),
            drift_settle_s,
            drift_settled: drift_settle_s.is_some_and(|t| t <= RECOVERY_S),
            rolled_m,
            observer,
            response,
        });
    }
    out
}
