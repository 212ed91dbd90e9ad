//! The estimator against the truth (issue 19): how far its `q`, `v`, COM and ZMP are from the
//! simulated robot's. On the ideal plant only its filters' lag shows; on a realistic plant the
//! sensors' noise, quantisation and delay and the model's mass errors add to it.

use crate::truth::{q_true, v_true};
use aerobot_msgs::{ACTUATED_OFFSET, NQ, SensorSample, StateEstimate, estimate_flags};
use serde::{Deserialize, Serialize};

/// RMS and largest estimation errors over the judged estimates. Each is the error of one
/// estimate against the truth of the sensor sample it was computed from (same tick), so a
/// sensor delay shows as error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimationError {
    /// Estimates compared (valid, after the settle time, with their sensor sample).
    pub ticks: usize,
    /// RMS over the ticks of `|q̂ − q|` over the six actuated joints (rad).
    pub rms_q_rad: f64,
    /// Largest `|q̂ − q|` (rad).
    pub max_q_rad: f64,
    /// RMS of `|v̂ − v|` over the six actuated joints (rad/s).
    pub rms_v_rad_s: f64,
    /// Largest `|v̂ − v|` (rad/s).
    pub max_v_rad_s: f64,
    /// RMS of `|COM̂ − COM|` (`[x, z]`; the truth from the plant's own masses) (m).
    pub rms_com_m: f64,
    /// Largest `|COM̂ − COM|` (m).
    pub max_com_m: f64,
    /// RMS of `|ZMP̂ x − ZMP x|`, the truth the centre of pressure of the contact forces, over
    /// the ticks with both defined and no push acting (the estimate is blind to the push) (m).
    pub rms_zmp_m: Option<f64>,
    /// Largest `|ZMP̂ x − ZMP x|` on those ticks (m).
    pub max_zmp_m: Option<f64>,
}

/// The estimation errors of the valid estimates at or after `judge_from` (s) whose sensor
/// sample is in `sensor` (matched by `source_seq`); `None` if there is none, or the samples
/// carry no truth fields.
pub fn estimation_error(
    sensor: &[SensorSample],
    estimate: &[StateEstimate],
    judge_from: f64,
) -> Option<EstimationError> {
    let first_seq = sensor.first()?.header.seq;
    let (mut sq, mut sv, mut sc, mut sz) = (0.0, 0.0, 0.0, 0.0);
    let (mut mq, mut mv, mut mc, mut mz) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut n, mut nz) = (0usize, 0usize);
    for e in estimate {
        if e.flags & estimate_flags::VALID == 0 || (e.header.sim_time_ns as f64 / 1e9) < judge_from
        {
            continue;
        }
        let Some(s) = e
            .header
            .source_seq
            .checked_sub(first_seq)
            .and_then(|j| sensor.get(j as usize))
            .filter(|s| s.header.seq == e.header.source_seq)
        else {
            continue;
        };
        let (q, v) = (q_true(s), v_true(s));
        let norm = |a: &[f64; NQ], b: &[f64; NQ]| {
            (ACTUATED_OFFSET..NQ)
                .map(|i| (a[i] - b[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let (eq, ev) = (norm(&e.q, q), norm(&e.v, v));
        let com = if s.q_true == [0.0; NQ] {
            // No truth recorded (a recording from before issue 19): no COM truth either.
            return None;
        } else {
            s.com_true
        };
        let ec = (e.com[0] - com[0]).hypot(e.com[1] - com[1]);
        if !(eq.is_finite() && ev.is_finite() && ec.is_finite()) {
            continue;
        }
        n += 1;
        (sq, sv, sc) = (sq + eq * eq, sv + ev * ev, sc + ec * ec);
        (mq, mv, mc) = (mq.max(eq), mv.max(ev), mc.max(ec));
        let ez = (e.zmp_x - s.zmp_true).abs();
        if s.disturbance.active == 0 && ez.is_finite() {
            nz += 1;
            sz += ez * ez;
            mz = mz.max(ez);
        }
    }
    if n == 0 {
        return None;
    }
    let rms = |sum: f64, k: usize| (sum / k as f64).sqrt();
    Some(EstimationError {
        ticks: n,
        rms_q_rad: rms(sq, n),
        max_q_rad: mq,
        rms_v_rad_s: rms(sv, n),
        max_v_rad_s: mv,
        rms_com_m: rms(sc, n),
        max_com_m: mc,
        rms_zmp_m: (nz > 0).then(|| rms(sz, nz)),
        max_zmp_m: (nz > 0).then_some(mz),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_msgs::Header;

    fn pair(seq: u64, q_err: f64, zmp_err: f64) -> (SensorSample, StateEstimate) {
        let header = Header {
            seq,
            sim_time_ns: seq * 1_000_000,
            ..Header::default()
        };
        let mut s = SensorSample {
            header,
            ..SensorSample::default()
        };
        s.q_true[1] = 0.3;
        s.q_true[5] = 1.0;
        s.com_true = [0.1, 0.5];
        s.zmp_true = 0.05;
        let mut e = StateEstimate {
            header: Header {
                source_seq: seq,
                ..header
            },
            q: s.q_true,
            com: [0.1, 0.5],
            zmp_x: 0.05 + zmp_err,
            flags: estimate_flags::VALID,
            ..StateEstimate::default()
        };
        e.q[5] += q_err;
        (s, e)
    }

    #[test]
    fn errors_against_the_truth() {
        let (s1, e1) = pair(1, 0.003, 0.0);
        let (s2, e2) = pair(2, -0.004, 0.002);
        let r = estimation_error(&[s1, s2], &[e1, e2], 0.0).unwrap();
        assert_eq!(r.ticks, 2);
        assert!((r.rms_q_rad - (12.5e-6f64).sqrt()).abs() < 1e-12, "{r:?}");
        assert!((r.max_q_rad - 0.004).abs() < 1e-15);
        assert_eq!(r.rms_v_rad_s, 0.0);
        assert_eq!(r.max_com_m, 0.0);
        assert!((r.max_zmp_m.unwrap() - 0.002).abs() < 1e-12);
        // No truth recorded: no errors.
        let (mut s, e) = pair(1, 0.0, 0.0);
        s.q_true = [0.0; NQ];
        assert_eq!(estimation_error(&[s], &[e], 0.0), None);
    }
}
