//! [`time_series`]: the figure's series, one row per valid state estimate.

use crate::truth::{q_true, q_true_field};
use aerobot_model::aerobot::NU;
use aerobot_model::{ContactModel, Model};
use aerobot_msgs::{estimate_flags, idx};

use crate::planned::PlannedCom;

use crate::error::finite;
use crate::summary::secs;
use crate::{AnalysisError, HipKinematics, RecordingView};

/// The series of the Fig. 2-style figure, one entry per valid [`aerobot_msgs::StateEstimate`]
/// joined with the [`aerobot_msgs::SensorSample`] it was computed from (its
/// `header.source_seq`). All columns have the same length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimeSeries {
    /// Simulated time (s).
    pub t_s: Vec<f64>,
    /// Estimated COM x (m).
    pub com_x_m: Vec<f64>,
    /// Estimated COM z (m).
    pub com_z_m: Vec<f64>,
    /// Estimated ZMP x (m); NaN where the ZMP is undefined (free fall).
    pub zmp_x_m: Vec<f64>,
    /// Support segment's rear end (castor) x (m).
    pub support_min_m: Vec<f64>,
    /// Support segment's front end (wheel) x (m).
    pub support_max_m: Vec<f64>,
    /// Hip (torso joint origin) height from FK on the measured `q` (m).
    pub hip_z_m: Vec<f64>,
    /// Absolute torso angle from FK on the measured `q` (rad; 0 = upright).
    pub torso_angle_rad: Vec<f64>,
    /// Measured wheel normal force (N).
    pub wheel_fz_n: Vec<f64>,
    /// Measured castor normal force (N).
    pub castor_fz_n: Vec<f64>,
    /// Applied push force x (N; 0 without a push).
    pub push_fx_n: Vec<f64>,
    /// Whether a push was being applied (1) or not (0).
    pub push_active: Vec<u8>,
    /// Planned COM x (m): what the controller was following this tick (the TSID's COM
    /// reference, the COM of the TO plan's state); NaN while holding.
    pub planned_com_x_m: Vec<f64>,
    /// Planned COM z (m), as [`Self::planned_com_x_m`].
    pub planned_com_z_m: Vec<f64>,
    /// `|τ_applied| / effort limit` of each actuator (actuator order, see
    /// [`TimeSeries::ACTUATORS`]), from the sensor sample.
    pub torque_ratio: Vec<[f64; NU]>,
}

impl TimeSeries {
    /// The actuators of [`Self::torque_ratio`], in order (the URDF's actuated joints).
    pub const ACTUATORS: [&'static str; NU] = [
        "wheel",
        "stabiliser",
        "thigh",
        "torso",
        "left_shoulder",
        "right_shoulder",
    ];

    /// CSV column names of [`Self::row`], with units. The planned COM and the torque ratios
    /// are not CSV columns (yet): `timeseries.csv`'s header is a format other tools and tests
    /// read.
    pub const COLUMNS: [&'static str; 12] = [
        "t_s",
        "com_x_m",
        "com_z_m",
        "zmp_x_m",
        "support_min_m",
        "support_max_m",
        "hip_z_m",
        "torso_angle_rad",
        "wheel_fz_n",
        "castor_fz_n",
        "push_fx_n",
        "push_active",
    ];

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Row `i` in [`Self::COLUMNS`] order; `None` past the end.
    pub fn row(&self, i: usize) -> Option<[f64; 12]> {
        Some([
            *self.t_s.get(i)?,
            *self.com_x_m.get(i)?,
            *self.com_z_m.get(i)?,
            *self.zmp_x_m.get(i)?,
            *self.support_min_m.get(i)?,
            *self.support_max_m.get(i)?,
            *self.hip_z_m.get(i)?,
            *self.torso_angle_rad.get(i)?,
            *self.wheel_fz_n.get(i)?,
            *self.castor_fz_n.get(i)?,
            *self.push_fx_n.get(i)?,
            f64::from(*self.push_active.get(i)?),
        ])
    }

    fn with_capacity(n: usize) -> Self {
        TimeSeries {
            t_s: Vec::with_capacity(n),
            com_x_m: Vec::with_capacity(n),
            com_z_m: Vec::with_capacity(n),
            zmp_x_m: Vec::with_capacity(n),
            support_min_m: Vec::with_capacity(n),
            support_max_m: Vec::with_capacity(n),
            hip_z_m: Vec::with_capacity(n),
            torso_angle_rad: Vec::with_capacity(n),
            wheel_fz_n: Vec::with_capacity(n),
            castor_fz_n: Vec::with_capacity(n),
            push_fx_n: Vec::with_capacity(n),
            push_active: Vec::with_capacity(n),
            planned_com_x_m: Vec::with_capacity(n),
            planned_com_z_m: Vec::with_capacity(n),
            torque_ratio: Vec::with_capacity(n),
        }
    }
}

/// The figure's series (see [`TimeSeries`]). Estimates without the `VALID` flag, and estimates
/// whose sensor sample is not in the recording, are left out. A NaN `zmp_x` (the estimator's
/// "undefined ZMP") stays NaN; every other non-finite number is an error.
///
/// The planned COM comes from the controller status answering each estimate and the joint
/// plans of the run (see [`TimeSeries::planned_com_x_m`]), evaluated with `contacts`.
///
/// Errors: [`AnalysisError::Empty`] when no row can be formed; [`AnalysisError::NonFinite`]
/// for a NaN/∞ in a field used; model errors.
pub fn time_series(
    model: &Model,
    contacts: &ContactModel,
    view: &RecordingView<'_>,
) -> Result<TimeSeries, AnalysisError> {
    let mut kin = HipKinematics::new(model)?;
    let mut planned = PlannedCom::new(model, contacts, view.plan);
    let mut effort = [f64::INFINITY; NU];
    for (k, &j) in model.actuated.iter().take(NU).enumerate() {
        let e = model.joints[j].limits.effort;
        if e > 0.0 {
            effort[k] = e;
        }
    }
    let status = view.controller_status;
    let mut js = 0;
    let mut out = TimeSeries::with_capacity(view.estimate.len());
    let sensor = view.sensor;
    let mut j = 0;
    for (i, e) in view.estimate.iter().enumerate() {
        if e.flags & estimate_flags::VALID == 0 {
            continue;
        }
        // Both topics are in publication order, so their seqs increase: merge.
        while j < sensor.len() && sensor[j].header.seq < e.header.source_seq {
            j += 1;
        }
        let Some(s) = sensor
            .get(j)
            .filter(|s| s.header.seq == e.header.source_seq)
        else {
            continue;
        };
        const E: &str = "estimate";
        const S: &str = "sensor";
        for (k, &v) in q_true(s).iter().enumerate() {
            finite(S, j, || format!("{}[{k}]", q_true_field(s)), v)?;
        }
        let (hip, torso) = kin.hip(q_true(s));
        out.t_s.push(secs(e.header.sim_time_ns));
        out.com_x_m
            .push(finite(E, i, || "com[0]".into(), e.com[0])?);
        out.com_z_m
            .push(finite(E, i, || "com[1]".into(), e.com[1])?);
        // NaN = undefined ZMP (free fall), kept as NaN; infinities are errors.
        out.zmp_x_m.push(if e.zmp_x.is_nan() {
            f64::NAN
        } else {
            finite(E, i, || "zmp_x".into(), e.zmp_x)?
        });
        out.support_min_m
            .push(finite(E, i, || "support[0]".into(), e.support[0])?);
        out.support_max_m
            .push(finite(E, i, || "support[1]".into(), e.support[1])?);
        out.hip_z_m.push(hip[1]);
        out.torso_angle_rad.push(torso);
        out.wheel_fz_n.push(finite(
            S,
            j,
            || format!("contact_force[{}]", idx::WHEEL_FZ),
            s.contact_force[idx::WHEEL_FZ],
        )?);
        out.castor_fz_n.push(finite(
            S,
            j,
            || format!("contact_force[{}]", idx::CASTOR_FZ),
            s.contact_force[idx::CASTOR_FZ],
        )?);
        let active = s.disturbance.active != 0;
        out.push_fx_n.push(if active {
            finite(
                S,
                j,
                || "disturbance.force[0]".into(),
                s.disturbance.force[0],
            )?
        } else {
            0.0
        });
        out.push_active.push(u8::from(active));
        // The status answering this estimate (both in publication order: merge).
        while js < status.len() && status[js].header.source_seq < e.header.seq {
            js += 1;
        }
        let st = status
            .get(js)
            .filter(|st| st.header.source_seq == e.header.seq);
        let [px, pz] = planned.at(e, st);
        out.planned_com_x_m.push(px);
        out.planned_com_z_m.push(pz);
        let mut ratio = [0.0; NU];
        for (r, (t, lim)) in ratio.iter_mut().zip(s.tau_applied.iter().zip(&effort)) {
            *r = if t.is_finite() {
                t.abs() / lim
            } else {
                f64::NAN
            };
        }
        out.torque_ratio.push(ratio);
    }
    if out.is_empty() {
        return Err(AnalysisError::Empty {
            what: "valid state estimates matching a sensor sample",
        });
    }
    Ok(out)
}
