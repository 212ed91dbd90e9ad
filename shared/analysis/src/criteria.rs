//! [`criteria_markdown`]: every success criterion and threshold of the analysis, with its
//! value (read from the code: [`AnalysisSettings::default`] and the constants of the push
//! metrics), what it judges, and the date and reason of each change, for `results/README.md`
//! (a list, so that the results table stays the file's only table).

use std::fmt::Write as _;

use crate::AnalysisSettings;
use crate::push::{
    OBSERVER_TAIL_S, POSTURE_RECOVERED_RAD, RECOVERY_S, SETTLE_HOLD_S, SETTLE_SPEED,
};
use crate::table::UPRIGHT_TILT_RAD;

/// One criterion or threshold: name, value with unit, what it judges, its history.
struct Criterion {
    name: &'static str,
    value: String,
    judges: &'static str,
    history: &'static str,
}

/// The markdown section listing every criterion and threshold (a heading, a table and a
/// note), from the values the code uses.
pub fn criteria_markdown() -> String {
    let s = AnalysisSettings::default();
    let deg = |r: f64| r.to_degrees();
    let rows = [
        Criterion {
            name: "success",
            value: "both contacts kept and no tip".into(),
            judges: "an experiment (the `success` column; `launch/run.sh` compares it with the scenario's `expect`)",
            history: "2026-12-14: introduced (97744ef)",
        },
        Criterion {
            name: "contact kept",
            value: "contact flag set and measured normal force > 0 N on every tick".into(),
            judges: "wheel and castor, from the sensor samples",
            history: "2026-12-14: introduced (97744ef)",
        },
        Criterion {
            name: "`max_base_pitch_rad` (tip)",
            value: format!(
                "{:.1} rad ({:.0}°)",
                s.max_base_pitch_rad,
                deg(s.max_base_pitch_rad)
            ),
            judges: "a tip: |base pitch| above it (the shank sits at ~0.5 rad, stands near 0)",
            history: "2026-12-14: introduced (97744ef), unchanged",
        },
        Criterion {
            name: "`max_torso_tilt_rad` (tip)",
            value: format!(
                "{:.1} rad ({:.0}°)",
                s.max_torso_tilt_rad,
                deg(s.max_torso_tilt_rad)
            ),
            judges: "a tip: the torso's tilt from vertical above it",
            history: "2026-12-14: introduced at 0.8 rad (46°, 97744ef); **widened to 1.4 rad** the same day (9d338f2) after the paper's TSID leaned its torso 59° (1.03 rad) on the fast descent while keeping both contacts and sitting down: a torso lean is a posture, reported in its own column, not a fall. At 0.8 rad `tsid-fast` would count as tipped",
        },
        Criterion {
            name: "`settle_s`",
            value: format!("{} s", s.settle_s),
            judges: "samples before the first sensor time + this are not judged (the start pose before physics resolved the contacts once)",
            history: "2026-12-14: introduced (97744ef), unchanged",
        },
        Criterion {
            name: "`reach_tolerance_m`",
            value: format!("{} m", s.reach_tolerance_m),
            judges: "a motion has reached its height once the hip stays within this of its final height (time to height)",
            history: "2026-12-14: introduced (97744ef), unchanged",
        },
        Criterion {
            name: "`start_window_s`",
            value: format!("{} s", s.start_window_s),
            judges: "the window after the squat start of the early ZMP swing",
            history: "2026-12-14: introduced (97744ef), unchanged",
        },
        Criterion {
            name: "`push_zmp_settle_s`",
            value: format!("{} s", s.push_zmp_settle_s),
            judges: "the ZMP metrics skip the ticks of a push and this long after it (the estimated ZMP ignores the external force, and its filtered accelerations carry the step a few ticks)",
            history: "2026-12-14: introduced (33a479d), unchanged",
        },
        Criterion {
            name: "upright torso (comparison)",
            value: format!("{:.0}°", deg(UPRIGHT_TILT_RAD)),
            judges: "the generated comparison calls a torso upright below this tilt (a description, not a pass/fail)",
            history: "2026-12-14: introduced (97744ef), unchanged",
        },
        Criterion {
            name: "push `survived`",
            value:
                "no contact lost and no tip from the push's start to the end of its recovery window"
                    .into(),
            judges: "each push (`pushes[].survived`; the push-recovery map's survival also needs `posture_recovered` and `drift_settled`)",
            history: "2026-12-17: introduced (df22a2c)",
        },
        Criterion {
            name: "recovery window",
            value: format!("{RECOVERY_S} s"),
            judges: "the posture back and the base at rest within this of the push's end",
            history: "2026-12-17: introduced (df22a2c), issue 13's criterion",
        },
        Criterion {
            name: "`posture_recovered`",
            value: format!("≤ {POSTURE_RECOVERED_RAD} rad"),
            judges: "each push: every actuated joint within this of the controller's reference 1.5 s after the push (or before the next motion); `null` inside a motion of the paper's TSID, which tracks no posture",
            history: "2026-12-17: introduced (df22a2c); `null` for the paper's TSID inside a motion the same day (cc311d7): it has no posture stiffness, so the criterion does not apply",
        },
        Criterion {
            name: "`drift_settled`",
            value: format!("|ẋ| < {SETTLE_SPEED} m/s for {SETTLE_HOLD_S} s"),
            judges: "each push: the base at rest within the recovery window",
            history: "2026-12-17: introduced (df22a2c), unchanged",
        },
        Criterion {
            name: "observer tail",
            value: format!("{OBSERVER_TAIL_S} s"),
            judges: "the observer's push estimate is compared with the applied push until this long after the push's end",
            history: "2026-12-17: introduced (df22a2c), unchanged",
        },
    ];
    let mut md = String::from(
        "\n## Success criteria and thresholds\n\nEvery criterion and threshold of \
         `shared/analysis`, with the value this table was computed with and each change \
         (dates and commits from `git log -S`). The one \
         widening, the torso tilt of a tip, is stated here and in the top README.\n\n",
    );
    for c in rows {
        let _ = writeln!(
            md,
            "- **{}**: {}. Judges {}. Changes: {}.",
            c.name, c.value, c.judges, c.history
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_the_values_the_code_uses() {
        let md = criteria_markdown();
        let s = AnalysisSettings::default();
        assert!(md.contains(&format!("{:.1} rad", s.max_torso_tilt_rad)));
        assert!(md.contains(&format!("{:.1} rad", s.max_base_pitch_rad)));
        assert!(md.contains(&format!("{RECOVERY_S} s")));
        assert!(md.contains("widened to 1.4 rad"));
        // One item per criterion, each with its value, what it judges and its changes; no
        // table rows (the results table is the file's only table).
        let items: Vec<&str> = md.lines().filter(|l| l.starts_with("- **")).collect();
        assert!(items.len() >= 14, "{md}");
        assert!(
            items
                .iter()
                .all(|l| l.contains(". Judges ") && l.contains(". Changes: ")),
            "{md}"
        );
        assert!(!md.lines().any(|l| l.starts_with('|')), "{md}");
    }
}
