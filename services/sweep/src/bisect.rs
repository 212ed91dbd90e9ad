//! The search of one cell: the largest push magnitude survived, by bisection.
//!
//! The bracket starts at `[min, max]` (N), `min` taken as survived (the unpushed reference run
//! checks it once per controller). The goal force (the paper's 300 N) is probed first when it
//! lies inside the bracket, so the table's ✓/✗ against the goal is measured rather than
//! inferred (and a cell that fails it needs no run at `max`); then `max` (survived: the limit
//! is "≥ max"); then the bracket is halved until it is at most `tolerance` wide or `max_runs`
//! trials have run. The lower end is the largest force survived, the upper end the smallest
//! failed. Bisection assumes survival is monotone in the force; [`Bisection::monotone`] says
//! whether the probes were.

use serde::Serialize;

/// How one cell is searched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BisectSettings {
    /// Lower end of the starting bracket (N), taken as survived. Default 0.
    pub min_n: f64,
    /// Upper end of the starting bracket (N), probed once the goal survived. Default 1000 (the
    /// launcher's interlock).
    pub max_n: f64,
    /// Stop when the bracket is at most this wide (N). Default 10.
    pub tolerance_n: f64,
    /// Most trials per cell. Default 10.
    pub max_runs: u32,
    /// Probed first when it lies inside the bracket (N), if set. Default 300 (the paper's
    /// load).
    pub goal_n: Option<f64>,
}

impl Default for BisectSettings {
    fn default() -> Self {
        BisectSettings {
            min_n: 0.0,
            max_n: 1000.0,
            tolerance_n: 10.0,
            max_runs: 10,
            goal_n: Some(300.0),
        }
    }
}

/// Why [`BisectSettings`] are rejected (the name is the CLI option's).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BisectSettingsError {
    /// A value out of range.
    #[error("--{option} = {value}: expected {expected}")]
    Range {
        /// CLI option.
        option: &'static str,
        /// The value.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
}

impl BisectSettings {
    /// Checks the ranges (written so that NaN fails). `interlock_n` is the largest force a
    /// trial may use.
    pub fn validate(&self, interlock_n: f64) -> Result<(), BisectSettingsError> {
        let range = |option, value: f64, expected| BisectSettingsError::Range {
            option,
            value: value.to_string(),
            expected,
        };
        if !(self.min_n >= 0.0 && self.min_n.is_finite()) {
            return Err(range("min-force-n", self.min_n, "a force ≥ 0 N"));
        }
        if !(self.max_n > self.min_n && self.max_n <= interlock_n) {
            return Err(range(
                "max-force-n",
                self.max_n,
                "above --min-force-n and at most the launcher's 1000 N interlock",
            ));
        }
        if !(self.tolerance_n > 0.0 && self.tolerance_n.is_finite()) {
            return Err(range("tolerance-n", self.tolerance_n, "a width > 0 N"));
        }
        if self.max_runs == 0 {
            return Err(range("max-runs", 0.0, "at least 1 run per cell"));
        }
        if let Some(g) = self.goal_n
            && !g.is_finite()
        {
            return Err(range("goal-n", g, "a finite force (N)"));
        }
        Ok(())
    }
}

/// The outcome of a cell's search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Limit {
    /// The upper end of the bracket was survived: the limit is at least `survived_n`.
    AtLeast {
        /// The largest force tried (N).
        survived_n: f64,
    },
    /// The limit lies in `[survived_n, failed_n)`: `survived_n` survived (or is the bracket's
    /// lower end, never failed), `failed_n` did not.
    Between {
        /// Largest force survived (N); the bracket's lower end if none was.
        survived_n: f64,
        /// Smallest force failed (N).
        failed_n: f64,
        /// Whether some trial survived (false: every probe failed, the limit is below
        /// `failed_n`).
        any_survived: bool,
    },
    /// No trial has run.
    Untested,
}

impl Limit {
    /// The force the cell is known to survive (N): the lower end (0 or `min` if none did).
    pub fn survived_n(&self) -> Option<f64> {
        match *self {
            Limit::AtLeast { survived_n } => Some(survived_n),
            Limit::Between {
                survived_n,
                any_survived: true,
                ..
            } => Some(survived_n),
            _ => None,
        }
    }

    /// Whether the cell survives `force_n`: known yes, known no, or `None` (undecided: the
    /// force lies inside the bracket, or nothing ran).
    pub fn survives(&self, force_n: f64) -> Option<bool> {
        match *self {
            Limit::AtLeast { survived_n } => (force_n <= survived_n).then_some(true),
            Limit::Between {
                survived_n,
                failed_n,
                any_survived,
            } => {
                if force_n >= failed_n {
                    Some(false)
                } else if any_survived && force_n <= survived_n {
                    Some(true)
                } else {
                    None
                }
            }
            Limit::Untested => None,
        }
    }
}

/// One trial's force and verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Probe {
    /// Push magnitude (N).
    pub force_n: f64,
    /// Survived.
    pub survived: bool,
}

/// The state of one cell's search.
#[derive(Debug, Clone, PartialEq)]
pub struct Bisection {
    settings: BisectSettings,
    probes: Vec<Probe>,
}

impl Bisection {
    /// A search with nothing tried yet.
    pub fn new(settings: BisectSettings) -> Bisection {
        Bisection {
            settings,
            probes: Vec::new(),
        }
    }

    /// The trials so far, in order.
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// `(largest survived below the smallest failed, or min; smallest failed)`; `None` for the
    /// upper end if nothing failed. A survived force above a failed one (non-monotone, see
    /// [`Bisection::monotone`]) does not move the lower end.
    fn bracket(&self) -> (f64, Option<f64>) {
        let hi = self
            .probes
            .iter()
            .filter(|p| !p.survived)
            .map(|p| p.force_n)
            .reduce(f64::min);
        let lo = self
            .probes
            .iter()
            .filter(|p| p.survived && hi.is_none_or(|hi| p.force_n < hi))
            .map(|p| p.force_n)
            .fold(self.settings.min_n, f64::max);
        (lo, hi)
    }

    /// The next force to try (N), or `None` when the search is done.
    pub fn next_force(&self) -> Option<f64> {
        if self.probes.len() >= self.settings.max_runs as usize {
            return None;
        }
        let (lo, hi) = self.bracket();
        if let Some(g) = self.settings.goal_n
            && lo < g
            && hi.is_none_or(|hi| g < hi)
            && g < self.settings.max_n
            && !self.probes.iter().any(|p| p.force_n == g)
        {
            return Some(g);
        }
        let Some(hi) = hi else {
            // Nothing failed yet: the upper end, once; if it survived, the limit is "≥ max".
            let tried_max = self.probes.iter().any(|p| p.force_n == self.settings.max_n);
            return (!tried_max).then_some(self.settings.max_n);
        };
        if hi - lo <= self.settings.tolerance_n {
            return None;
        }
        let mid = 0.5 * (lo + hi);
        // Whole newtons read better in the table, as long as they stay inside the bracket.
        let whole = mid.round();
        Some(if lo < whole && whole < hi { whole } else { mid })
    }

    /// Records the verdict of a trial at `force_n`.
    pub fn record(&mut self, force_n: f64, survived: bool) {
        self.probes.push(Probe { force_n, survived });
    }

    /// The limit found so far.
    pub fn limit(&self) -> Limit {
        if self.probes.is_empty() {
            return Limit::Untested;
        }
        match self.bracket() {
            (lo, None) => Limit::AtLeast { survived_n: lo },
            (lo, Some(hi)) => Limit::Between {
                survived_n: lo,
                failed_n: hi,
                any_survived: self.probes.iter().any(|p| p.survived && p.force_n < hi),
            },
        }
    }

    /// Whether every survived force is below every failed one (what bisection assumes).
    pub fn monotone(&self) -> bool {
        let (_, hi) = self.bracket();
        hi.is_none_or(|hi| self.probes.iter().all(|p| !p.survived || p.force_n < hi))
    }

    /// The most trials a search with `settings` can take, over every sequence of verdicts.
    pub fn worst_case_runs(settings: BisectSettings) -> u32 {
        fn explore(b: &Bisection) -> u32 {
            match b.next_force() {
                None => b.probes.len() as u32,
                Some(f) => [true, false]
                    .into_iter()
                    .map(|survived| {
                        let mut next = b.clone();
                        next.record(f, survived);
                        explore(&next)
                    })
                    .max()
                    .unwrap_or(0),
            }
        }
        explore(&Bisection::new(settings))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a search against a cell that survives every force up to `limit_n`.
    fn search(settings: BisectSettings, limit_n: f64) -> Bisection {
        let mut b = Bisection::new(settings);
        while let Some(f) = b.next_force() {
            b.record(f, f <= limit_n);
        }
        b
    }

    #[test]
    fn the_upper_end_surviving_ends_the_search() {
        let b = search(BisectSettings::default(), 5000.0);
        assert_eq!(b.probes().len(), 2);
        let no_goal = BisectSettings {
            goal_n: None,
            ..BisectSettings::default()
        };
        assert_eq!(search(no_goal, 5000.0).probes().len(), 1);
        assert_eq!(b.limit(), Limit::AtLeast { survived_n: 1000.0 });
        assert_eq!(b.limit().survives(300.0), Some(true));
    }

    #[test]
    fn the_goal_is_probed_first_then_the_upper_end_then_the_bracket_halves() {
        let b = search(BisectSettings::default(), 437.0);
        let forces: Vec<f64> = b.probes().iter().map(|p| p.force_n).collect();
        assert_eq!(&forces[..4], &[300.0, 1000.0, 650.0, 475.0]);
        let Limit::Between {
            survived_n,
            failed_n,
            any_survived,
        } = b.limit()
        else {
            panic!("a bracket: {:?}", b.limit());
        };
        assert!(any_survived);
        assert!(survived_n <= 437.0 && 437.0 < failed_n);
        assert!(failed_n - survived_n <= 10.0);
        assert!(b.monotone());
        assert_eq!(b.limit().survives(300.0), Some(true));
    }

    #[test]
    fn bisection_converges_on_any_limit_within_the_tolerance() {
        let s = BisectSettings::default();
        for limit in [0.5, 7.0, 99.0, 299.0, 300.0, 301.0, 612.3, 995.0, 999.9] {
            let b = search(s, limit);
            let l = b.limit();
            match l {
                Limit::Between {
                    survived_n,
                    failed_n,
                    ..
                } => {
                    assert!(survived_n <= limit && limit < failed_n, "{limit}: {l:?}");
                    assert!(failed_n - survived_n <= s.tolerance_n, "{limit}: {l:?}");
                }
                other => panic!("{limit}: {other:?}"),
            }
            assert!(b.probes().len() as u32 <= Bisection::worst_case_runs(s));
            assert_eq!(l.survives(300.0), Some(limit >= 300.0), "{limit}");
        }
    }

    #[test]
    fn everything_failing_reports_below_the_smallest_force() {
        let b = search(BisectSettings::default(), -1.0);
        let Limit::Between {
            survived_n,
            failed_n,
            any_survived,
        } = b.limit()
        else {
            panic!("{:?}", b.limit());
        };
        assert!(!any_survived);
        assert_eq!(survived_n, 0.0);
        assert!(failed_n <= 10.0);
        assert_eq!(b.limit().survived_n(), None);
        assert_eq!(b.limit().survives(300.0), Some(false));
    }

    #[test]
    fn max_runs_stops_early_with_a_wide_bracket() {
        let s = BisectSettings {
            max_runs: 3,
            ..BisectSettings::default()
        };
        let b = search(s, 800.0);
        assert_eq!(b.probes().len(), 3);
        assert_eq!(
            b.limit(),
            Limit::Between {
                survived_n: 650.0,
                failed_n: 1000.0,
                any_survived: true
            }
        );
        // 300 survived, 650 survived: the goal is decided even though the bracket is wide.
        assert_eq!(b.limit().survives(300.0), Some(true));
        assert_eq!(b.limit().survives(700.0), None);
        assert_eq!(Bisection::worst_case_runs(s), 3);
    }

    #[test]
    fn worst_case_runs_counts_the_longest_branch() {
        // 300, then 1000; [300, 1000] needs 7 halvings to 5.5 N. A cell failing 300 N needs
        // 5 halvings of [0, 300] to 9.4 N: 6 runs.
        assert_eq!(Bisection::worst_case_runs(BisectSettings::default()), 9);
        assert_eq!(search(BisectSettings::default(), 100.0).probes().len(), 6);
        let no_goal = BisectSettings {
            goal_n: None,
            ..BisectSettings::default()
        };
        // 1000, then 7 halvings of [0, 1000] to 7.8 N.
        assert_eq!(Bisection::worst_case_runs(no_goal), 8);
    }

    #[test]
    fn midpoints_are_whole_newtons_unless_the_bracket_is_narrower() {
        let s = BisectSettings {
            tolerance_n: 0.1,
            goal_n: None,
            max_runs: 20,
            ..BisectSettings::default()
        };
        let b = search(s, 0.3);
        let last = b.probes().last().expect("probes");
        assert!(
            last.force_n.fract() != 0.0,
            "sub-newton probes: {:?}",
            b.probes()
        );
        assert!(b.probes().iter().take(4).all(|p| p.force_n.fract() == 0.0));
    }

    #[test]
    fn non_monotone_verdicts_are_flagged() {
        let mut b = Bisection::new(BisectSettings::default());
        b.record(1000.0, false);
        b.record(300.0, false);
        b.record(650.0, true);
        assert!(!b.monotone());
    }

    #[test]
    fn settings_are_validated_with_the_option_name() {
        let ok = BisectSettings::default();
        assert_eq!(ok.validate(1000.0), Ok(()));
        let too_big = BisectSettings {
            max_n: 1200.0,
            ..ok
        };
        let e = too_big.validate(1000.0).expect_err("above the interlock");
        assert!(e.to_string().starts_with("--max-force-n = 1200"), "{e}");
        for bad in [
            BisectSettings {
                tolerance_n: f64::NAN,
                ..ok
            },
            BisectSettings { min_n: -1.0, ..ok },
            BisectSettings { max_runs: 0, ..ok },
            BisectSettings { max_n: 0.0, ..ok },
        ] {
            assert!(bad.validate(1000.0).is_err(), "{bad:?}");
        }
    }
}
