//! The sweep: an unpushed reference run per controller, then a bisection per cell, `jobs`
//! trials at a time (cells in parallel, each cell's trials in sequence), one progress line per
//! trial.
//!
//! A trial that lost lockstep (physics stepped on without the controller, see
//! [`crate::trial`]) is run again alone — no other trial of the sweep at the same time — up to
//! [`LOCKSTEP_ATTEMPTS`] attempts in all; if it still loses lockstep it counts as not run.
//!
//! A controller whose reference run does not succeed (the robot falls with no push at all) has
//! its cells skipped: every push would "fail" and the limits would say nothing. A trial that
//! cannot be run (launcher or report error) ends its cell's search and is listed in
//! [`SweepResult::failures`]; the other cells go on.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, RwLock};
use std::time::Instant;

use serde::Serialize;

use crate::bisect::{BisectSettings, Bisection, Limit};
use crate::plan::{Cell, Controller, Direction, Phase, PushSpec, cells};
use crate::trial::{MAX_NAME_LEN, Runner, TrialError, TrialRun, TrialSpec};

/// Attempts per trial when it loses lockstep (the reruns run alone).
pub const LOCKSTEP_ATTEMPTS: u32 = 2;
use crate::verdict::Verdict;

/// What to sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepConfig {
    /// Controllers (rows).
    pub controllers: Vec<Controller>,
    /// Directions (rows).
    pub directions: Vec<Direction>,
    /// Phases (rows).
    pub phases: Vec<Phase>,
    /// Push durations (columns, s).
    pub durations_s: Vec<f64>,
    /// The search of each cell.
    pub bisect: BisectSettings,
    /// Trials at once (≥ 1).
    pub jobs: usize,
    /// Run the unpushed reference run of each controller first.
    pub reference: bool,
}

impl SweepConfig {
    /// Every cell, numbered from 1.
    pub fn cells(&self) -> Vec<Cell> {
        cells(
            self.controllers.len(),
            &self.directions,
            &self.phases,
            &self.durations_s,
        )
    }

    /// The most trials the sweep can take (reference runs included).
    pub fn worst_case_runs(&self) -> usize {
        let refs = if self.reference {
            self.controllers.len()
        } else {
            0
        };
        refs + self.cells().len() * Bisection::worst_case_runs(self.bisect) as usize
    }
}

/// One trial as recorded in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialRecord {
    /// Run name (its folder under `trials/`).
    pub name: String,
    /// Cell number (`None`: a reference run).
    pub cell: Option<usize>,
    /// Push magnitude (N; 0 for a reference run).
    pub force_n: f64,
    /// The push as scheduled.
    pub push: Option<PushSpec>,
    /// The verdict, if the trial ran.
    pub verdict: Option<Verdict>,
    /// Why it could not run.
    pub error: Option<String>,
    /// Wall time (s), every attempt.
    pub wall_s: f64,
    /// Attempts (more than 1: an earlier one lost lockstep).
    pub attempts: u32,
    /// Steps physics took without the controller's answer in the attempt kept (`None`: not
    /// known).
    pub missed_commands: Option<u64>,
}

impl TrialRecord {
    /// Survived (false if it did not run).
    pub fn survived(&self) -> bool {
        self.verdict.is_some_and(|v| v.survived)
    }
}

/// One cell's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellResult {
    /// The cell.
    pub cell: Cell,
    /// Its controller, spelled out.
    pub controller: Controller,
    /// The limit found.
    pub limit: Limit,
    /// The verdicts were monotone in the force (what bisection assumes).
    pub monotone: bool,
    /// Why the cell was not searched (its controller's reference run failed).
    pub skipped: Option<String>,
    /// A trial could not run, which ended the search.
    pub error: Option<String>,
    /// The trials, in order.
    pub trials: Vec<TrialRecord>,
}

/// A trial that could not run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// Run name.
    pub name: String,
    /// The error (names the log).
    pub message: String,
}

/// Everything the sweep found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepResult {
    /// The reference run of each controller (in controller order; empty if none ran).
    pub references: Vec<TrialRecord>,
    /// Every cell, in table order.
    pub cells: Vec<CellResult>,
    /// Trials that could not run.
    pub failures: Vec<Failure>,
    /// Trials run.
    pub runs: usize,
    /// Wall time of the whole sweep (s).
    pub wall_s: f64,
}

/// Receives the progress lines (stdout in the binary).
pub type Progress<'a> = &'a (dyn Fn(&str) + Sync);

/// The name of trial `trial` (1-based) of cell `cell`.
pub fn trial_name(cell: usize, trial: usize) -> String {
    format!("sw-{cell}-{trial}")
}

/// The name of controller `k`'s (0-based) reference run.
pub fn reference_name(k: usize) -> String {
    format!("sw-r{}", k + 1)
}

struct Shared<'a> {
    runner: &'a dyn Runner,
    progress: Progress<'a>,
    done: AtomicUsize,
    total: usize,
    failures: Mutex<Vec<Failure>>,
    /// Start of the sweep (the progress lines show the time since).
    start: Instant,
    /// Trials hold it shared; a rerun after a lost lockstep holds it alone.
    exclusive: RwLock<()>,
}

impl Shared<'_> {
    /// Runs one trial, prints its progress line, records a failure.
    fn trial(&self, spec: TrialSpec, cell: Option<usize>, what: &str, force_n: f64) -> TrialRecord {
        debug_assert!(spec.name.len() <= MAX_NAME_LEN);
        let start = Instant::now();
        let (result, attempts) = self.attempts(&spec, what, force_n);
        let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        let wall_s = start.elapsed().as_secs_f64();
        let (verdict, error, missed_commands) = match result {
            Ok(run) => (Some(run.verdict), None, run.missed_commands),
            Err(e) => (None, Some(e.to_string()), None),
        };
        let outcome = match (&verdict, &error) {
            (Some(v), _) if v.survived => "survived".to_string(),
            (Some(_), _) => "failed".to_string(),
            (None, Some(e)) => format!("NOT RUN: {e}"),
            (None, None) => "NOT RUN".to_string(),
        };
        (self.progress)(&format!(
            "[{n:>4}/≤{total} {elapsed:5.1} min] {what}  {force_n:>7.1} N  {outcome:<8}  wall {wall_s:5.1} s  ({name})",
            total = self.total,
            elapsed = self.start.elapsed().as_secs_f64() / 60.0,
            name = spec.name,
        ));
        if let Some(message) = &error
            && let Ok(mut f) = self.failures.lock()
        {
            f.push(Failure {
                name: spec.name.clone(),
                message: message.clone(),
            });
        }
        TrialRecord {
            name: spec.name,
            cell,
            force_n,
            push: spec.push,
            verdict,
            error,
            wall_s,
            attempts,
            missed_commands,
        }
    }

    /// Runs `spec` until it keeps lockstep, at most [`LOCKSTEP_ATTEMPTS`] times (the reruns
    /// alone); the result and the attempts made.
    fn attempts(
        &self,
        spec: &TrialSpec,
        what: &str,
        force_n: f64,
    ) -> (Result<TrialRun, TrialError>, u32) {
        let mut attempt = 1;
        loop {
            let result = if attempt == 1 {
                let _shared = self.exclusive.read().unwrap_or_else(|p| p.into_inner());
                self.runner.run(spec)
            } else {
                let _alone = self.exclusive.write().unwrap_or_else(|p| p.into_inner());
                self.runner.run(spec)
            };
            let run = match result {
                Ok(run) => run,
                Err(e) => return (Err(e), attempt),
            };
            let missed = run.missed_commands.unwrap_or(0);
            if missed == 0 {
                return (Ok(run), attempt);
            }
            if attempt >= LOCKSTEP_ATTEMPTS {
                let log = run.dir.join("logs/physics.log");
                return (
                    Err(TrialError::LockstepLost {
                        attempts: attempt,
                        missed,
                        log,
                    }),
                    attempt,
                );
            }
            (self.progress)(&format!(
                "[    rerun {:5.1} min] {what}  {force_n:>7.1} N  lost lockstep ({missed} steps \
                 without the controller's answer): running it again alone  ({})",
                self.start.elapsed().as_secs_f64() / 60.0,
                spec.name
            ));
            attempt += 1;
        }
    }
}

/// Runs `work` items on `jobs` threads, each item once, results in item order.
fn parallel<T: Sync, R: Send>(jobs: usize, items: &[T], work: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, items.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(item) = items.get(i) else { break };
                    let r = work(item);
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
        .into_iter()
        .flatten()
        .collect()
}

/// Searches one cell.
fn search_cell(
    shared: &Shared<'_>,
    config: &SweepConfig,
    cell: &Cell,
    skipped: Option<String>,
) -> CellResult {
    let controller = config.controllers[cell.controller];
    let mut result = CellResult {
        cell: *cell,
        controller,
        limit: Limit::Untested,
        monotone: true,
        skipped,
        error: None,
        trials: Vec::new(),
    };
    if result.skipped.is_some() {
        return result;
    }
    let what = format!(
        "cell {:>2} {controller} {} {} {} s",
        cell.number,
        cell.direction.label(),
        cell.phase.label(),
        cell.duration_s
    );
    let mut search = Bisection::new(config.bisect);
    while let Some(force_n) = search.next_force() {
        let push = PushSpec::of(cell, force_n);
        let spec = TrialSpec {
            name: trial_name(cell.number, result.trials.len() + 1),
            controller,
            push: Some(push),
        };
        let record = shared.trial(spec, Some(cell.number), &what, force_n);
        let (survived, error) = (record.survived(), record.error.clone());
        result.trials.push(record);
        if let Some(e) = error {
            result.error = Some(e);
            break;
        }
        search.record(force_n, survived);
    }
    result.limit = search.limit();
    result.monotone = search.monotone();
    result
}

/// Runs the sweep with `runner`, printing one line per trial to `progress`.
pub fn run_sweep(config: &SweepConfig, runner: &dyn Runner, progress: Progress<'_>) -> SweepResult {
    let start = Instant::now();
    let shared = Shared {
        runner,
        progress,
        done: AtomicUsize::new(0),
        total: config.worst_case_runs(),
        failures: Mutex::new(Vec::new()),
        start,
        exclusive: RwLock::new(()),
    };
    let references = if config.reference {
        let ks: Vec<usize> = (0..config.controllers.len()).collect();
        parallel(config.jobs, &ks, |&k| {
            let controller = config.controllers[k];
            let spec = TrialSpec {
                name: reference_name(k),
                controller,
                push: None,
            };
            shared.trial(spec, None, &format!("reference {controller}, no push"), 0.0)
        })
    } else {
        Vec::new()
    };
    let skip = |k: usize| -> Option<String> {
        let r = references.get(k)?;
        match (&r.verdict, &r.error) {
            (Some(v), _) if v.survived => None,
            (Some(_), _) => Some(format!("the unpushed reference run {} fails", r.name)),
            (None, _) => Some(format!("the reference run {} did not run", r.name)),
        }
    };
    let cells = config.cells();
    let results = parallel(config.jobs, &cells, |cell| {
        search_cell(&shared, config, cell, skip(cell.controller))
    });
    let mut failures = shared
        .failures
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    failures.sort_by(|a, b| a.name.cmp(&b.name));
    SweepResult {
        references,
        cells: results,
        failures,
        runs: shared.done.into_inner(),
        wall_s: start.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial::{TrialError, TrialRun};

    /// A robot model: every controller survives pushes up to a limit that depends on the
    /// cell's direction; controller 2 falls even unpushed; a named trial cannot run.
    struct Model {
        broken: &'static str,
        /// Loses lockstep on its first attempt only.
        flaky: &'static str,
        /// Loses lockstep every time.
        unsynced: &'static str,
        attempts: Mutex<Vec<String>>,
    }

    impl Model {
        fn new(broken: &'static str, flaky: &'static str, unsynced: &'static str) -> Model {
            Model {
                broken,
                flaky,
                unsynced,
                attempts: Mutex::new(Vec::new()),
            }
        }
    }

    fn verdict(survived: bool) -> Verdict {
        Verdict {
            survived,
            success: survived,
            tipped: Some(!survived),
            push_survived: Some(survived),
            posture_recovered: None,
            drift_settled: None,
            peak_fx_n: None,
            impulse_x_ns: None,
            posture_return_error_rad: None,
            hip_drift_x_m: None,
        }
    }

    impl Runner for Model {
        fn run(&self, spec: &TrialSpec) -> Result<TrialRun, TrialError> {
            let earlier = {
                let mut a = self.attempts.lock().expect("attempts");
                a.push(spec.name.clone());
                a.iter().filter(|n| **n == spec.name).count() - 1
            };
            let missed = if spec.name == self.unsynced || (spec.name == self.flaky && earlier == 0)
            {
                Some(100)
            } else {
                Some(0)
            };
            if spec.name == self.broken {
                use std::os::unix::process::ExitStatusExt;
                return Err(TrialError::Launch {
                    status: std::process::ExitStatus::from_raw(1 << 8),
                    log: format!("trials/{}/launch.log", spec.name).into(),
                });
            }
            let survived = match (spec.controller.method, spec.push) {
                (crate::plan::Method::TsidImproved, _) => false,
                (_, None) => true,
                (_, Some(p)) if p.fx_n > 0.0 => p.fx_n <= 120.0,
                (_, Some(p)) => -p.fx_n <= 450.0,
            };
            Ok(TrialRun {
                verdict: verdict(survived),
                wall_s: 0.01,
                missed_commands: missed,
                dir: format!("trials/{}", spec.name).into(),
            })
        }
    }

    fn config() -> SweepConfig {
        SweepConfig {
            controllers: Controller::DEFAULTS.to_vec(),
            directions: Direction::ALL.to_vec(),
            phases: vec![Phase::Standing],
            durations_s: vec![0.1],
            bisect: BisectSettings::default(),
            jobs: 2,
            reference: true,
        }
    }

    #[test]
    fn cells_are_searched_skipped_and_failures_named() {
        let lines = Mutex::new(Vec::new());
        let progress = |l: &str| lines.lock().expect("lines").push(l.to_string());
        let cfg = config();
        let r = run_sweep(&cfg, &Model::new("sw-3-2", "sw-1-2", "sw-2-3"), &progress);
        assert_eq!(r.references.len(), 3);
        assert_eq!(r.cells.len(), 6);
        // to, toward wheel: 120 N within the tolerance.
        let c1 = &r.cells[0];
        assert_eq!(c1.cell.number, 1);
        let Limit::Between {
            survived_n,
            failed_n,
            ..
        } = c1.limit
        else {
            panic!("{:?}", c1.limit)
        };
        assert!(survived_n <= 120.0 && 120.0 < failed_n && failed_n - survived_n <= 10.0);
        assert_eq!(c1.limit.survives(300.0), Some(false));
        // to, toward castor: 300 N survived before the search ended.
        assert_eq!(r.cells[1].limit.survives(300.0), Some(true));
        // tsid, toward wheel: its second trial could not run.
        let c3 = &r.cells[2];
        assert_eq!(c3.trials.len(), 2);
        assert!(
            c3.error
                .as_deref()
                .is_some_and(|e| e.contains("launch.log"))
        );
        // sw-1-2 lost lockstep once and was rerun; sw-2-3 lost it twice: not run.
        assert_eq!(r.cells[0].trials[1].attempts, 2);
        assert_eq!(r.cells[0].trials[1].missed_commands, Some(0));
        assert!(r.cells[0].trials[1].verdict.is_some());
        let c2 = &r.cells[1];
        assert_eq!(c2.trials.len(), 3);
        assert!(
            c2.error
                .as_deref()
                .is_some_and(|e| e.contains("lost lockstep in 2 attempts")
                    && e.contains("trials/sw-2-3/logs/physics.log"))
        );
        let failed: Vec<&str> = r.failures.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(failed, ["sw-2-3", "sw-3-2"]);
        // tsid-improved falls unpushed: its cells are skipped, none of their trials ran.
        for c in &r.cells[4..] {
            assert!(c.skipped.as_deref().is_some_and(|s| s.contains("sw-r3")));
            assert!(c.trials.is_empty());
        }
        let lines = lines.into_inner().expect("lines");
        let reruns = lines
            .iter()
            .filter(|l| l.contains("running it again alone"))
            .count();
        assert_eq!(reruns, 2, "{lines:#?}");
        assert_eq!(lines.len(), r.runs + reruns);
        assert!(r.runs <= cfg.worst_case_runs());
        assert!(
            lines
                .iter()
                .any(|l| l.contains("NOT RUN") && l.contains("sw-3-2"))
        );
        // Trial names are unique and short.
        let mut names: Vec<&str> = r
            .cells
            .iter()
            .flat_map(|c| c.trials.iter().map(|t| t.name.as_str()))
            .chain(r.references.iter().map(|t| t.name.as_str()))
            .collect();
        assert!(names.iter().all(|n| n.len() <= MAX_NAME_LEN));
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
    }

    #[test]
    fn without_reference_runs_every_cell_is_searched() {
        let cfg = SweepConfig {
            reference: false,
            jobs: 1,
            ..config()
        };
        let r = run_sweep(&cfg, &Model::new("", "", ""), &|_: &str| {});
        assert!(r.references.is_empty());
        assert!(r.cells.iter().all(|c| c.skipped.is_none()));
        // tsid-improved fails everything: below the smallest probe.
        assert_eq!(r.cells[4].limit.survived_n(), None);
        assert_eq!(cfg.worst_case_runs(), 6 * 9);
    }
}
