//! [`AnalysisSettings`]: thresholds of the metrics.

use crate::AnalysisError;

/// Thresholds of [`crate::summarize`]. Angles in rad, lengths in m, times in s of simulated
/// time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisSettings {
    /// Samples before `first sensor time + settle_s` are not judged (contacts, tip, ZMP, forces,
    /// torques). Default 0.005 s: the first sample is the start pose before physics has
    /// resolved the contacts once, so its contact flags and forces are not yet meaningful.
    pub settle_s: f64,
    /// The robot has tipped when `|base_pitch|` exceeds this. Default 1.2 rad (69°): the shank
    /// sits at about 0.5 rad and stands near 0; beyond 1.2 rad it is falling.
    pub max_base_pitch_rad: f64,
    /// The robot has tipped when the torso's tilt from vertical exceeds this. Default 1.4 rad
    /// (80°): the upper body is then lying almost flat, a fall even with both contacts held.
    /// A smaller lean is a posture, not a tip — the paper's TSID (no torso task) leans the
    /// torso forward by up to ~60° on the fast descent while the robot stays on both contacts;
    /// the table reports the tilt in its own column. Widened from 0.8 rad on 2026-12-14
    /// (9d338f2) for that reason; every criterion and its history: `criteria_markdown`.
    pub max_torso_tilt_rad: f64,
    /// A motion has reached its height once the hip stays within this of the motion's final
    /// hip height. Default 0.01 m.
    pub reach_tolerance_m: f64,
    /// Length of the window after the squat start in which the early ZMP swing
    /// ([`crate::Summary::max_abs_zmp_com_x_start_m`]) is measured. Default 0.5 s.
    pub start_window_s: f64,
    /// The ZMP is not judged while a push acts and for this long after it ends. Default
    /// 0.01 s: the estimated ZMP comes from filtered accelerations (the estimator's 100 Hz
    /// first-order filter, time constant 1.2 ms; 1.6 ms with the backward-Euler filters before
    /// 2026-12-17) that still carry the force step for a few
    /// ticks after the push switches off.
    pub push_zmp_settle_s: f64,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            settle_s: 0.005,
            max_base_pitch_rad: 1.2,
            max_torso_tilt_rad: 1.4,
            reach_tolerance_m: 0.01,
            start_window_s: 0.5,
            push_zmp_settle_s: 0.01,
        }
    }
}

impl AnalysisSettings {
    /// Checks every field (finite; `settle_s` and `push_zmp_settle_s` `>= 0`, the others
    /// `> 0`).
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let check = |field: &'static str, value: f64, allow_zero: bool| {
            // Written so that NaN fails.
            let ok = value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0));
            if ok {
                Ok(())
            } else {
                Err(AnalysisError::Setting {
                    field,
                    value,
                    expected: if allow_zero {
                        "a finite number >= 0"
                    } else {
                        "a finite number > 0"
                    },
                })
            }
        };
        check("settle_s", self.settle_s, true)?;
        check("max_base_pitch_rad", self.max_base_pitch_rad, false)?;
        check("max_torso_tilt_rad", self.max_torso_tilt_rad, false)?;
        check("reach_tolerance_m", self.reach_tolerance_m, false)?;
        check("start_window_s", self.start_window_s, false)?;
        check("push_zmp_settle_s", self.push_zmp_settle_s, true)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_name_the_field() {
        assert_eq!(AnalysisSettings::default().validate(), Ok(()));
        let s = AnalysisSettings {
            reach_tolerance_m: f64::NAN,
            ..Default::default()
        };
        let e = s
            .validate()
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("reach_tolerance_m") && e.contains("> 0"), "{e}");
        let s = AnalysisSettings {
            settle_s: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            s.validate(),
            Err(AnalysisError::Setting {
                field: "settle_s",
                ..
            })
        ));
        let s = AnalysisSettings {
            settle_s: 0.0,
            ..Default::default()
        };
        assert_eq!(s.validate(), Ok(()));
    }
}
