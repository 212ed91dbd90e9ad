//! [`summarize`]: the metrics of one experiment ([`Summary`]).

use crate::truth::{q_true, q_true_field};
use aerobot_model::Model;
use aerobot_model::aerobot::{BASE_PITCH, NQ, NU};
use aerobot_msgs::{
    ACTUATED_OFFSET, ControlMode, ControllerStatus, MotionCommand, MotionMethod, MotionTarget,
    PlanStatus, ProfileName, SensorSample, contact_flags, controller_flags, estimate_flags, idx,
};
use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::push::{PushSummary, push_end, push_runs, push_summaries};
use crate::stats::percentile_nearest_rank;
use crate::{AnalysisError, AnalysisSettings, HipKinematics, RecordingView, rms};

/// Nanoseconds → seconds (a division, so whole milliseconds give the nearest `f64`, e.g.
/// exactly `2.001`).
pub(crate) fn secs(ns: u64) -> f64 {
    ns as f64 / 1e9
}

/// One of the two ground contacts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Contact {
    /// The drive wheel.
    Wheel,
    /// The stabiliser's castor.
    Castor,
}

impl Contact {
    /// `"wheel"` or `"castor"`.
    pub fn name(self) -> &'static str {
        match self {
            Contact::Wheel => "wheel",
            Contact::Castor => "castor",
        }
    }
}

/// How a contact was seen to be lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactLossReason {
    /// Physics cleared the contact's in-contact flag.
    FlagCleared,
    /// The measured normal force was not > 0 N.
    NonPositiveForce,
}

/// The first tick on which a contact was lost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLoss {
    /// Simulated time (s).
    pub t_s: f64,
    /// Which contact.
    pub contact: Contact,
    /// Flag or force.
    pub reason: ContactLossReason,
    /// The contact's measured normal force on that tick (N).
    pub normal_force_n: f64,
}

/// The first tick on which the robot counted as tipped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TipEvent {
    /// Simulated time (s).
    pub t_s: f64,
    /// Base (shank) pitch on that tick (rad).
    pub base_pitch_rad: f64,
    /// Torso tilt from vertical on that tick (rad, ≥ 0).
    pub torso_tilt_rad: f64,
}

/// The extreme value of a metric and the simulated time (s) it occurred at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extremum {
    /// The value (unit in the field name that holds it).
    pub value: f64,
    /// When (s).
    pub t_s: f64,
}

impl Extremum {
    fn keep_max(slot: &mut Option<Extremum>, value: f64, t_s: f64) {
        if slot.is_none_or(|e| value > e.value) {
            *slot = Some(Extremum { value, t_s });
        }
    }
    fn keep_min(slot: &mut Option<Extremum>, value: f64, t_s: f64) {
        if slot.is_none_or(|e| value < e.value) {
            *slot = Some(Extremum { value, t_s });
        }
    }
}

/// One motion of the run (a `MotionCommand`), judged over its window: from its start to the
/// next motion's start (or the end of the recording).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionSummary {
    /// The command's id.
    pub id: u32,
    /// `stand`, `sit` or `height`.
    pub target: String,
    /// `to`, `tsid` or `tsid-improved`.
    pub method: String,
    /// `slow` or `fast` (meaningful for the TSID methods).
    pub profile: String,
    /// Start time asked for (`at_sim_ns`, or the command's own time when 0), s.
    pub commanded_at_s: f64,
    /// When the controller asked the planner for it (its `PlanRequest`), s.
    pub requested_at_s: Option<f64>,
    /// First controller tick tracking it (mode `track-to` or `track-com`), s: the motion's
    /// start.
    pub started_at_s: Option<f64>,
    /// End of the window: the next motion's start or the start of a push before it, whichever
    /// comes first; `None` for the end of the recording.
    pub window_end_s: Option<f64>,
    /// Horizon of the plan that answered it (s).
    pub plan_duration_s: Option<f64>,
    /// Hip height at the start (m).
    pub hip_height_start_m: Option<f64>,
    /// Hip height at the end of the window (m).
    pub hip_height_final_m: Option<f64>,
    /// Hip height of the plan's final pose (forward kinematics of `Plan::qn`), or the commanded
    /// height for a `height` motion without a plan (m).
    pub hip_height_target_m: Option<f64>,
    /// `final − start` (m).
    pub height_change_m: Option<f64>,
    /// `final − target` (m).
    pub target_error_m: Option<f64>,
    /// Time from the start until the hip stays within the reach tolerance of its final height
    /// (s).
    pub time_to_height_s: Option<f64>,
}

/// The metrics of one experiment, every one computed from the recording. Times are simulated
/// seconds since the start of the run; `None` marks a metric the run has no data for (e.g. no
/// motion, or no TSID tick for the COM tracking error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Simulated time covered by the sensor samples (s).
    pub duration_s: f64,
    /// Number of sensor samples.
    pub sensor_ticks: usize,
    /// No contact lost and no tip.
    pub success: bool,
    /// Judged ticks on which a contact was lost.
    pub contact_lost_ticks: usize,
    /// The first loss.
    pub first_contact_loss: Option<ContactLoss>,
    /// Base pitch or torso tilt went past its bound.
    pub tipped: bool,
    /// The first tipped tick.
    pub first_tip: Option<TipEvent>,
    /// Start of the first motion (s): the paper's squat start.
    pub squat_start_s: Option<f64>,
    /// Hip height at the first judged tick (m).
    pub hip_height_start_m: f64,
    /// Hip height at the last tick (m).
    pub hip_height_final_m: f64,
    /// First motion's target hip height (m).
    pub hip_height_target_m: Option<f64>,
    /// First motion's achieved hip height change (m).
    pub height_change_m: Option<f64>,
    /// First motion's time to reach its height (s).
    pub time_to_height_s: Option<f64>,
    /// The reach tolerance used for the times to height (m).
    pub reach_tolerance_m: f64,
    /// The start window used for [`Self::max_abs_zmp_com_x_start_m`] (s).
    pub start_window_s: f64,
    /// Largest `|ZMP x − COM x|` over the run, ticks with a defined ZMP and no push acting (m).
    pub max_abs_zmp_com_x_m: Extremum,
    /// Largest `|ZMP x − COM x|` in the start window after the squat start (m).
    pub max_abs_zmp_com_x_start_m: Option<Extremum>,
    /// Smallest distance of the ZMP to the ends of the support segment, no push acting (m;
    /// negative when outside).
    pub min_support_margin_m: Extremum,
    /// Valid estimates (no push acting) with the ZMP outside the support segment (undefined
    /// ones included).
    pub zmp_outside_ticks: usize,
    /// Valid estimates whose ZMP is undefined (NaN: no vertical ground reaction, free fall).
    pub zmp_undefined_ticks: usize,
    /// Valid estimates judged.
    pub estimate_ticks: usize,
    /// Valid estimates left out of the ZMP metrics because a push was acting, or had ended
    /// less than `push_zmp_settle_s` before (the estimated ZMP ignores the external force, so
    /// it is not the centre of pressure then).
    pub zmp_push_ticks_excluded: usize,
    /// Smallest measured wheel normal force (N).
    pub min_wheel_normal_force_n: Extremum,
    /// Smallest measured castor normal force (N).
    pub min_castor_normal_force_n: Extremum,
    /// Largest torso tilt from vertical (rad, absolute torso angle from FK).
    pub max_torso_tilt_rad: Extremum,
    /// Largest `|base pitch|` (rad).
    pub max_abs_base_pitch_rad: Extremum,
    /// RMS of the COM position error `|[e_x, e_z]|` over the `track-com` (TSID) ticks (m).
    pub rms_com_error_m: Option<f64>,
    /// RMS of the joint error norm `|q_d − q|` (stabiliser, thigh, torso) over the `track-to`
    /// ticks (rad).
    pub rms_joint_error_rad: Option<f64>,
    /// Largest `|tau_applied| / URDF effort limit` over the actuated joints.
    pub peak_torque_ratio: Extremum,
    /// The joint of the peak torque ratio.
    pub peak_torque_joint: String,
    /// Median controller tick time (`ControllerStatus::solve_time_ns`), µs.
    pub solve_time_p50_us: Option<f64>,
    /// 99th percentile of the controller tick time, µs.
    pub solve_time_p99_us: Option<f64>,
    /// Largest controller tick time, µs.
    pub solve_time_max_us: Option<f64>,
    /// Controller status samples.
    pub controller_ticks: usize,
    /// Controller ticks answered by the fallback.
    pub fallback_ticks: usize,
    /// Every motion, in start order.
    pub motions: Vec<MotionSummary>,
    /// Every push physics applied, in time order.
    pub pushes: Vec<PushSummary>,
    /// The estimator against the truth (`None` for a recording without truth fields).
    #[serde(default)]
    pub estimation: Option<crate::EstimationError>,
}

fn check_times(topic: &'static str, times: impl Iterator<Item = u64>) -> Result<(), AnalysisError> {
    let mut previous: Option<u64> = None;
    for (index, t) in times.enumerate() {
        if let Some(p) = previous
            && t < p
        {
            return Err(AnalysisError::TimeGoesBack {
                topic,
                index,
                time_ns: t,
                previous_ns: p,
            });
        }
        previous = Some(t);
    }
    Ok(())
}

/// What one sensor tick says, after validation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tick {
    pub(crate) t: f64,
    pub(crate) hip: [f64; 2],
    pub(crate) torso_angle: f64,
}

fn check_sensor(index: usize, s: &SensorSample) -> Result<(), AnalysisError> {
    const T: &str = "sensor";
    for (k, &v) in q_true(s).iter().enumerate() {
        finite(T, index, || format!("{}[{k}]", q_true_field(s)), v)?;
    }
    for (k, &v) in s.tau_applied.iter().enumerate() {
        finite(T, index, || format!("tau_applied[{k}]"), v)?;
    }
    for (k, &v) in s.contact_force.iter().enumerate() {
        finite(T, index, || format!("contact_force[{k}]"), v)?;
    }
    if s.disturbance.active != 0 {
        for (k, &v) in s.disturbance.force.iter().enumerate() {
            finite(T, index, || format!("disturbance.force[{k}]"), v)?;
        }
    }
    Ok(())
}

fn motion_names(
    index: usize,
    m: &MotionCommand,
) -> Result<(MotionTarget, MotionMethod, ProfileName), AnalysisError> {
    let enum_err = |field, source| AnalysisError::Enum {
        topic: "motion",
        index,
        field,
        source,
    };
    Ok((
        MotionTarget::try_from(m.target).map_err(|e| enum_err("target", e))?,
        MotionMethod::try_from(m.method).map_err(|e| enum_err("method", e))?,
        ProfileName::try_from(m.profile).map_err(|e| enum_err("profile", e))?,
    ))
}

/// Lower-case names as the scenario files and `aerobot-ctl` spell them.
fn target_name(t: MotionTarget) -> &'static str {
    match t {
        MotionTarget::Stand => "stand",
        MotionTarget::Sit => "sit",
        MotionTarget::Height => "height",
        MotionTarget::Pose => "pose",
    }
}
fn method_name(m: MotionMethod) -> &'static str {
    match m {
        MotionMethod::To => "to",
        MotionMethod::Tsid => "tsid",
        MotionMethod::TsidImproved => "tsid-improved",
    }
}
fn profile_name(p: ProfileName) -> &'static str {
    match p {
        ProfileName::Slow => "slow",
        ProfileName::Fast => "fast",
    }
}

fn status_mode(index: usize, s: &ControllerStatus) -> Result<ControlMode, AnalysisError> {
    ControlMode::try_from(s.mode).map_err(|source| AnalysisError::Enum {
        topic: "controller_status",
        index,
        field: "mode",
        source,
    })
}

/// The metrics of one experiment (see [`Summary`] for each field and the crate docs for the
/// sample each comes from).
///
/// Judged ticks are those at or after `first sensor time + settings.settle_s`. A contact is
/// lost on a tick whose in-contact flag is cleared or whose measured normal force is not > 0;
/// the robot has tipped on a tick whose `|base pitch|` or torso tilt exceeds its bound.
///
/// Errors: [`AnalysisError::Empty`] without sensor samples (or none judged) or without valid
/// estimates; [`AnalysisError::NonFinite`] for a NaN/∞ in a field used; [`AnalysisError::Enum`]
/// for an unknown motion or mode value; [`AnalysisError::TimeGoesBack`]; model and settings
/// errors.
pub fn summarize(
    model: &Model,
    view: &RecordingView<'_>,
    settings: &AnalysisSettings,
) -> Result<Summary, AnalysisError> {
    settings.validate()?;
    let mut kin = HipKinematics::new(model)?;
    let effort = effort_limits(model)?;
    let sensor = view.sensor;
    let first = sensor.first().ok_or(AnalysisError::Empty {
        what: "sensor samples",
    })?;
    check_times("sensor", sensor.iter().map(|s| s.header.sim_time_ns))?;
    check_times(
        "estimate",
        view.estimate.iter().map(|s| s.header.sim_time_ns),
    )?;
    check_times(
        "controller_status",
        view.controller_status.iter().map(|s| s.header.sim_time_ns),
    )?;
    let t0 = secs(first.header.sim_time_ns);
    let judge_from = t0 + settings.settle_s;

    // Sensor pass: kinematics per tick and the per-tick judgements.
    let mut ticks = Vec::with_capacity(sensor.len());
    let mut contact_lost_ticks = 0;
    let mut first_contact_loss = None;
    let mut first_tip = None;
    let (mut min_wheel, mut min_castor, mut max_tilt, mut max_pitch, mut peak_torque) =
        (None, None, None, None, None);
    let mut peak_joint = 0;
    let mut hip_start = None;
    for (i, s) in sensor.iter().enumerate() {
        check_sensor(i, s)?;
        let t = secs(s.header.sim_time_ns);
        let (hip, torso_angle) = kin.hip(q_true(s));
        ticks.push(Tick {
            t,
            hip,
            torso_angle,
        });
        if t < judge_from {
            continue;
        }
        hip_start.get_or_insert(hip[1]);
        let loss = contact_loss(s);
        if let Some((contact, reason, normal_force_n)) = loss {
            contact_lost_ticks += 1;
            first_contact_loss.get_or_insert(ContactLoss {
                t_s: t,
                contact,
                reason,
                normal_force_n,
            });
        }
        let pitch = q_true(s)[BASE_PITCH];
        let tilt = torso_angle.abs();
        if first_tip.is_none()
            && (pitch.abs() > settings.max_base_pitch_rad || tilt > settings.max_torso_tilt_rad)
        {
            first_tip = Some(TipEvent {
                t_s: t,
                base_pitch_rad: pitch,
                torso_tilt_rad: tilt,
            });
        }
        Extremum::keep_min(&mut min_wheel, s.contact_force[idx::WHEEL_FZ], t);
        Extremum::keep_min(&mut min_castor, s.contact_force[idx::CASTOR_FZ], t);
        Extremum::keep_max(&mut max_tilt, tilt, t);
        Extremum::keep_max(&mut max_pitch, pitch.abs(), t);
        for (k, (&tau, &limit)) in s.tau_applied.iter().zip(&effort).enumerate() {
            let ratio = tau.abs() / limit;
            if peak_torque.is_none_or(|e: Extremum| ratio > e.value) {
                peak_torque = Some(Extremum {
                    value: ratio,
                    t_s: t,
                });
                peak_joint = k;
            }
        }
    }
    let empty_judged = AnalysisError::Empty {
        what: "sensor samples after the settle time",
    };
    let (Some(hip_height_start_m), Some(min_wheel), Some(min_castor), Some(max_tilt)) =
        (hip_start, min_wheel, min_castor, max_tilt)
    else {
        return Err(empty_judged);
    };
    let (Some(max_pitch), Some(peak_torque)) = (max_pitch, peak_torque) else {
        return Err(empty_judged);
    };
    let hip_height_final_m = ticks.last().map_or(hip_height_start_m, |k| k.hip[1]);

    // Pushes physics applied, as runs of ticks and as [start, end) times.
    let runs = push_runs(sensor);
    let intervals: Vec<(f64, f64)> = runs
        .iter()
        .map(|&(a, b)| (ticks[a].t, push_end(&ticks, b)))
        .collect();

    // Motions and their windows.
    let push_starts: Vec<f64> = intervals.iter().map(|&(a, _)| a).collect();
    let motions = motion_summaries(&mut kin, view, &ticks, &push_starts, settings)?;
    let squat_start_s = motions.first().map(|m| {
        m.started_at_s
            .or(m.requested_at_s)
            .unwrap_or(m.commanded_at_s)
    });

    // Estimate pass: ZMP against COM and the support segment.
    let zmp = zmp_metrics(view, judge_from, squat_start_s, &intervals, settings)?;

    // Controller status: tracking errors, solve times, fallbacks.
    let ctl = controller_metrics(view.controller_status)?;

    let pushes = push_summaries(view, &ticks, &runs, &motions, judge_from, settings);

    let tipped = first_tip.is_some();
    let head = motions.first();
    Ok(Summary {
        duration_s: ticks.last().map_or(0.0, |k| k.t) - t0,
        sensor_ticks: sensor.len(),
        success: first_contact_loss.is_none() && !tipped,
        contact_lost_ticks,
        first_contact_loss,
        tipped,
        first_tip,
        squat_start_s,
        hip_height_start_m,
        hip_height_final_m,
        hip_height_target_m: head.and_then(|m| m.hip_height_target_m),
        height_change_m: head.and_then(|m| m.height_change_m),
        time_to_height_s: head.and_then(|m| m.time_to_height_s),
        reach_tolerance_m: settings.reach_tolerance_m,
        start_window_s: settings.start_window_s,
        max_abs_zmp_com_x_m: zmp.max_offset,
        max_abs_zmp_com_x_start_m: zmp.max_offset_start,
        min_support_margin_m: zmp.min_margin,
        zmp_outside_ticks: zmp.outside,
        zmp_undefined_ticks: zmp.undefined,
        estimate_ticks: zmp.judged,
        zmp_push_ticks_excluded: zmp.excluded,
        min_wheel_normal_force_n: min_wheel,
        min_castor_normal_force_n: min_castor,
        max_torso_tilt_rad: max_tilt,
        max_abs_base_pitch_rad: max_pitch,
        rms_com_error_m: ctl.rms_com,
        rms_joint_error_rad: ctl.rms_joint,
        peak_torque_ratio: peak_torque,
        peak_torque_joint: model.joints[ACTUATED_OFFSET + peak_joint].name.clone(),
        solve_time_p50_us: ctl.p50_us,
        solve_time_p99_us: ctl.p99_us,
        solve_time_max_us: ctl.max_us,
        controller_ticks: view.controller_status.len(),
        fallback_ticks: ctl.fallback,
        motions,
        pushes,
        estimation: crate::estimation_error(sensor, view.estimate, judge_from),
    })
}

/// The URDF effort limits of the actuated joints, in actuated order (N m).
fn effort_limits(model: &Model) -> Result<[f64; NU], AnalysisError> {
    let mut effort = [0.0; NU];
    for (k, e) in effort.iter_mut().enumerate() {
        let joint = &model.joints[ACTUATED_OFFSET + k];
        let limit = joint.limits.effort;
        if !(limit.is_finite() && limit > 0.0) {
            return Err(AnalysisError::EffortLimit {
                joint: joint.name.clone(),
                effort: limit,
            });
        }
        *e = limit;
    }
    Ok(effort)
}

/// The first lost contact of a tick (wheel checked first), if any.
pub(crate) fn contact_loss(s: &SensorSample) -> Option<(Contact, ContactLossReason, f64)> {
    let checks = [
        (
            Contact::Wheel,
            contact_flags::WHEEL_IN_CONTACT,
            s.contact_force[idx::WHEEL_FZ],
        ),
        (
            Contact::Castor,
            contact_flags::CASTOR_IN_CONTACT,
            s.contact_force[idx::CASTOR_FZ],
        ),
    ];
    checks.into_iter().find_map(|(contact, flag, force)| {
        if s.contact_flags & flag == 0 {
            Some((contact, ContactLossReason::FlagCleared, force))
        } else if force <= 0.0 {
            Some((contact, ContactLossReason::NonPositiveForce, force))
        } else {
            None
        }
    })
}

struct ZmpMetrics {
    max_offset: Extremum,
    max_offset_start: Option<Extremum>,
    min_margin: Extremum,
    outside: usize,
    undefined: usize,
    excluded: usize,
    judged: usize,
}

fn zmp_metrics(
    view: &RecordingView<'_>,
    judge_from: f64,
    squat_start_s: Option<f64>,
    pushes: &[(f64, f64)],
    settings: &AnalysisSettings,
) -> Result<ZmpMetrics, AnalysisError> {
    const T: &str = "estimate";
    let (mut max_offset, mut max_offset_start, mut min_margin) = (None, None, None);
    let (mut outside, mut judged, mut undefined, mut excluded) = (0, 0, 0, 0);
    for (i, e) in view.estimate.iter().enumerate() {
        let t = secs(e.header.sim_time_ns);
        if e.flags & estimate_flags::VALID == 0 || t < judge_from {
            continue;
        }
        // While a push acts (and shortly after), the estimated ZMP (from accelerations, blind
        // to the external force) is not the centre of pressure: not judged.
        if pushes
            .iter()
            .any(|&(a, b)| t >= a && t < b + settings.push_zmp_settle_s)
        {
            excluded += 1;
            continue;
        }
        let com_x = finite(T, i, || "com[0]".into(), e.com[0])?;
        let lo = finite(T, i, || "support[0]".into(), e.support[0])?;
        let hi = finite(T, i, || "support[1]".into(), e.support[1])?;
        judged += 1;
        // The estimator publishes NaN when the ZMP is undefined (no vertical ground reaction:
        // the robot is in free fall). Such a tick counts as outside the support segment.
        if e.zmp_x.is_nan() {
            undefined += 1;
            outside += 1;
            continue;
        }
        let zmp = finite(T, i, || "zmp_x".into(), e.zmp_x)?;
        let offset = (zmp - com_x).abs();
        let margin = (zmp - lo).min(hi - zmp);
        if margin < 0.0 {
            outside += 1;
        }
        Extremum::keep_max(&mut max_offset, offset, t);
        Extremum::keep_min(&mut min_margin, margin, t);
        if let Some(s0) = squat_start_s
            && t >= s0
            && t < s0 + settings.start_window_s
        {
            Extremum::keep_max(&mut max_offset_start, offset, t);
        }
    }
    let (Some(max_offset), Some(min_margin)) = (max_offset, min_margin) else {
        return Err(AnalysisError::Empty {
            what: "valid state estimates with a defined ZMP after the settle time",
        });
    };
    Ok(ZmpMetrics {
        max_offset,
        max_offset_start,
        min_margin,
        outside,
        undefined,
        excluded,
        judged,
    })
}

struct ControllerMetrics {
    rms_com: Option<f64>,
    rms_joint: Option<f64>,
    p50_us: Option<f64>,
    p99_us: Option<f64>,
    max_us: Option<f64>,
    fallback: usize,
}

fn controller_metrics(status: &[ControllerStatus]) -> Result<ControllerMetrics, AnalysisError> {
    const T: &str = "controller_status";
    let mut com_sq = Vec::new();
    let mut joint_sq = Vec::new();
    let mut fallback = 0;
    for (i, s) in status.iter().enumerate() {
        let mode = status_mode(i, s)?;
        match mode {
            ControlMode::TrackCom => {
                let err = |k: usize| finite(T, i, || format!("com_error[{k}]"), s.com_error[k]);
                let (ex, ez) = (err(0)?, err(1)?);
                com_sq.push((ex * ex + ez * ez).sqrt());
            }
            ControlMode::TrackTo => {
                let mut sum = 0.0;
                for (k, &x) in s.joint_error.iter().enumerate() {
                    let e = finite(T, i, || format!("joint_error[{k}]"), x)?;
                    sum += e * e;
                }
                joint_sq.push(sum.sqrt());
            }
            ControlMode::Hold | ControlMode::Fallback => {}
        }
        if mode == ControlMode::Fallback || s.flags & controller_flags::FALLBACK != 0 {
            fallback += 1;
        }
    }
    let mut times: Vec<u64> = status.iter().map(|s| s.solve_time_ns).collect();
    times.sort_unstable();
    let us = |p: f64| percentile_nearest_rank(&times, p).map(|ns| ns as f64 * 1e-3);
    Ok(ControllerMetrics {
        rms_com: rms(com_sq),
        rms_joint: rms(joint_sq),
        p50_us: us(50.0),
        p99_us: us(99.0),
        max_us: us(100.0),
        fallback,
    })
}

/// Index of the first tick with time ≥ `t`.
pub(crate) fn first_at_or_after(ticks: &[Tick], t: f64) -> usize {
    ticks.partition_point(|k| k.t < t)
}

fn motion_summaries(
    kin: &mut HipKinematics<'_>,
    view: &RecordingView<'_>,
    ticks: &[Tick],
    push_starts: &[f64],
    settings: &AnalysisSettings,
) -> Result<Vec<MotionSummary>, AnalysisError> {
    // Decode and order by the time asked for.
    let mut motions = Vec::with_capacity(view.motion.len());
    for (i, m) in view.motion.iter().enumerate() {
        let names = motion_names(i, m)?;
        let at_ns = if m.at_sim_ns != 0 {
            m.at_sim_ns
        } else {
            m.header.sim_time_ns
        };
        if names.0 == MotionTarget::Height {
            finite("motion", i, || "height".into(), m.height)?;
        }
        motions.push((i, m, names, at_ns));
    }
    motions.sort_by_key(|&(i, _, _, at)| (at, i));

    // Each motion's plan request: the first unused request for the same motion at or after
    // its time; its plan: the OK plan answering that request id.
    let mut used = vec![false; view.plan_request.len()];
    let mut requests = Vec::with_capacity(motions.len());
    for &(_, m, _, at_ns) in &motions {
        let found = view.plan_request.iter().enumerate().position(|(k, r)| {
            !used[k]
                && r.header.sim_time_ns >= at_ns
                && r.target == m.target
                && r.method == m.method
                && r.profile == m.profile
        });
        if let Some(k) = found {
            used[k] = true;
        }
        requests.push(found);
    }
    let starts: Vec<f64> = motions
        .iter()
        .zip(&requests)
        .map(|(&(_, _, _, at_ns), r)| {
            secs(r.map_or(at_ns, |k| view.plan_request[k].header.sim_time_ns))
        })
        .collect();

    let mut out = Vec::with_capacity(motions.len());
    for (n, (&(_, m, (target, method, profile), at_ns), request)) in
        motions.iter().zip(&requests).enumerate()
    {
        let start = starts[n];
        // Up to the next motion, or to a push that comes first (the push's effect is judged
        // in its own summary).
        let next = starts.get(n + 1).copied();
        let push = push_starts
            .iter()
            .copied()
            .find(|&p| p > start && next.is_none_or(|e| p < e));
        let window_end = push.or(next);
        let in_window = |t: f64| t >= start && window_end.is_none_or(|e| t < e);
        let request = request.map(|k| &view.plan_request[k]);
        let plan = request.and_then(|r| {
            view.plan.iter().enumerate().find(|(_, p)| {
                p.id == r.id
                    && p.status == u32::from(PlanStatus::Ok)
                    && p.header.sim_time_ns >= r.header.sim_time_ns
            })
        });
        let mut hip_height_target_m = None;
        let mut plan_duration_s = None;
        if let Some((k, p)) = plan {
            let mut qn = [0.0; NQ];
            for (j, (dst, &v)) in qn.iter_mut().zip(&p.qn).enumerate() {
                *dst = finite("plan", k, || format!("qn[{j}]"), v)?;
            }
            hip_height_target_m = Some(kin.hip(&qn).0[1]);
            plan_duration_s = Some(finite("plan", k, || "duration".into(), p.duration)?);
        } else if target == MotionTarget::Height {
            hip_height_target_m = Some(m.height);
        }
        let started_at_s = view
            .controller_status
            .iter()
            .enumerate()
            .find_map(|(i, s)| {
                let t = secs(s.header.sim_time_ns);
                let tracking = matches!(
                    ControlMode::try_from(s.mode),
                    Ok(ControlMode::TrackTo | ControlMode::TrackCom)
                );
                (tracking && in_window(t)).then_some((i, t))
            });
        let reference = started_at_s.map_or(start, |(_, t)| t);
        let lo = first_at_or_after(ticks, reference);
        let hi = window_end.map_or(ticks.len(), |e| first_at_or_after(ticks, e));
        let window = ticks.get(lo..hi).unwrap_or(&[]);
        let hip_start = window.first().map(|k| k.hip[1]);
        let hip_final = window.last().map(|k| k.hip[1]);
        let time_to_height_s = hip_final.map(|f| {
            match window
                .iter()
                .rposition(|k| (k.hip[1] - f).abs() > settings.reach_tolerance_m)
            {
                // `j + 1` exists: the last tick is within the tolerance of itself.
                Some(j) => window.get(j + 1).map_or(0.0, |k| k.t - reference),
                None => 0.0,
            }
        });
        out.push(MotionSummary {
            id: m.id,
            target: target_name(target).into(),
            method: method_name(method).into(),
            profile: profile_name(profile).into(),
            commanded_at_s: secs(at_ns),
            requested_at_s: request.map(|r| secs(r.header.sim_time_ns)),
            started_at_s: started_at_s.map(|(_, t)| t),
            window_end_s: window_end,
            plan_duration_s,
            hip_height_start_m: hip_start,
            hip_height_final_m: hip_final,
            hip_height_target_m,
            height_change_m: hip_start.zip(hip_final).map(|(s, f)| f - s),
            target_error_m: hip_final.zip(hip_height_target_m).map(|(f, t)| f - t),
            time_to_height_s,
        });
    }
    Ok(out)
}
