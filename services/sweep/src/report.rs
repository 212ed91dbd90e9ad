//! The sweep's outputs: `README.md` (the map as a table, in N and N·s, with the paper's 300 N
//! marked), `sweep.json` (the settings and every trial) and the figure ([`crate::figure`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::bisect::Limit;
use crate::plan::{
    DURATION_S, SIT_AT_S, SIT_DOWN_PUSH_AT_S, STAND_AT_S, STAND_UP_PUSH_AT_S, STANDING_PUSH_AT_S,
};
use crate::sweep::{CellResult, SweepConfig, SweepResult};

/// The goal's push duration (s): the issue asks for ≥ 300 N × 0.1 s everywhere.
pub const GOAL_DURATION_S: f64 = 0.1;

/// A force for the table: whole newtons without decimals, others with one.
pub fn force_text(f: f64) -> String {
    if f.fract() == 0.0 {
        format!("{f:.0}")
    } else {
        format!("{f:.1}")
    }
}

/// An impulse (N·s) for the table.
pub fn impulse_text(j: f64) -> String {
    let tenths = j * 10.0;
    if (tenths - tenths.round()).abs() < 1e-6 {
        format!("{j:.1}")
    } else {
        format!("{j:.2}")
    }
}

/// ✓ / ✗ / ? : whether the cell survives `goal_n` (`?`: inside the final bracket).
fn goal_mark(limit: &Limit, goal_n: Option<f64>) -> &'static str {
    match goal_n.map(|g| limit.survives(g)) {
        Some(Some(true)) => " ✓",
        Some(Some(false)) => " ✗",
        Some(None) => " ?",
        None => "",
    }
}

/// One table cell: the limit in N and N·s, the goal mark, and what else the reader needs.
pub fn cell_text(r: &CellResult, tolerance_n: f64, goal_n: Option<f64>) -> String {
    if let Some(why) = &r.skipped {
        return format!("— ({why})");
    }
    let d = r.cell.duration_s;
    let mut s = match r.limit {
        Limit::Untested if r.error.is_some() => return "not run (see sweep.json)".to_string(),
        Limit::Untested => "not run".to_string(),
        Limit::AtLeast { survived_n } => format!(
            "≥ {} N · ≥ {} N·s",
            force_text(survived_n),
            impulse_text(survived_n * d)
        ),
        Limit::Between {
            failed_n,
            any_survived: false,
            ..
        } => format!(
            "< {} N · < {} N·s",
            force_text(failed_n),
            impulse_text(failed_n * d)
        ),
        Limit::Between {
            survived_n,
            failed_n,
            any_survived: true,
        } => {
            let mut s = format!(
                "{} N · {} N·s",
                force_text(survived_n),
                impulse_text(survived_n * d)
            );
            if failed_n - survived_n > tolerance_n {
                let _ = write!(s, " (fails at {} N)", force_text(failed_n));
            }
            s
        }
    };
    if r.limit != Limit::Untested {
        s.push_str(goal_mark(&r.limit, goal_n));
    }
    if !r.monotone {
        s.push_str(" (non-monotone)");
    }
    if r.error.is_some() {
        s.push_str(" (a trial did not run)");
    }
    s
}

/// Durations as column headers: `0.1 s`.
fn duration_text(d: f64) -> String {
    format!("{d} s")
}

/// `a`, `a and b`, `a, b and c`.
fn join(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The goal sentences: how many cells meet ≥ goal × 0.1 s, and how the other durations do.
pub fn goal_sentences(config: &SweepConfig, result: &SweepResult) -> String {
    let Some(goal) = config.bisect.goal_n else {
        return String::new();
    };
    let mut out = String::new();
    for &d in &config.durations_s {
        let cells: Vec<&CellResult> = result
            .cells
            .iter()
            .filter(|c| c.cell.duration_s == d)
            .collect();
        let met = cells
            .iter()
            .filter(|c| c.skipped.is_none() && c.limit.survives(goal) == Some(true))
            .count();
        let searched = |c: &&&CellResult| c.skipped.is_none() && c.error.is_none();
        let undecided = cells
            .iter()
            .filter(searched)
            .filter(|c| c.limit.survives(goal).is_none())
            .count();
        let broken = cells.iter().filter(|c| c.error.is_some()).count();
        let skipped = cells.iter().filter(|c| c.skipped.is_some()).count();
        let mut s = if d == GOAL_DURATION_S {
            format!(
                "**Goal (≥ {} N × {} s everywhere): met in {met} of {} cells.**",
                force_text(goal),
                d,
                cells.len()
            )
        } else {
            format!(
                "At {d} s, {met} of {} cells survive {} N ({} N·s).",
                cells.len(),
                force_text(goal),
                impulse_text(goal * d)
            )
        };
        if undecided > 0 {
            let _ = write!(
                s,
                " {undecided} undecided (the search stopped around the goal)."
            );
        }
        if broken > 0 {
            let _ = write!(s, " {broken} not fully searched (a trial did not run).");
        }
        if skipped > 0 {
            let _ = write!(s, " {skipped} skipped (the unpushed reference run fails).");
        }
        let _ = writeln!(out, "{s}");
        out.push('\n');
    }
    out
}

/// The README of the sweep. `command` is how it was run.
pub fn render_readme(config: &SweepConfig, result: &SweepResult, command: &str) -> String {
    let b = &config.bisect;
    let mut s = String::new();
    s.push_str("# Push-recovery map\n\n");
    let _ = writeln!(
        s,
        "Generated by `aerobot-sweep` (`{command}`): {} runs in {:.1} min of wall time, {} at a time.\n",
        result.runs,
        result.wall_s / 60.0,
        config.jobs
    );
    let _ = writeln!(
        s,
        "The largest horizontal push at the hip (torso joint origin) each controller survives, per \
         direction, phase and push duration, found by bisection over lockstep runs of the real \
         process set (`aerobot-launch run` + `aerobot-record report`). Every trial is the \
         experiments' schedule: sitting start, stand-up at {STAND_AT_S} s, sit-down at {SIT_AT_S} s, \
         {DURATION_S} s in all, one step push starting at {STAND_UP_PUSH_AT_S} s (mid stand-up), \
         {STANDING_PUSH_AT_S} s (standing) or {SIT_DOWN_PUSH_AT_S} s (mid sit-down). **Survived** = \
         the run's `success` (both contacts kept on every tick, no tip, over the whole run: the \
         scheduled motions must still complete) and the push's `survived` in `summary.json`, and \
         its `posture_recovered` and `drift_settled` where the summary reports them.\n"
    );
    let _ = writeln!(
        s,
        "Bisection per cell: the bracket [{}, {}] N, the paper's {} N tried first, the upper \
         end next if it survived, then halved until at most {} N wide or {} runs. A cell \
         shows the largest force survived and its impulse (force × duration); \"≥\": the upper \
         end survived; \"<\": every force tried failed. ✓ / ✗: the cell survives / does not \
         survive {} N at that duration (? : undecided). The search assumes survival is monotone \
         in the force; a cell where it was not is marked.\n",
        force_text(b.min_n),
        force_text(b.max_n),
        b.goal_n.map_or("—".to_string(), force_text),
        force_text(b.tolerance_n),
        b.max_runs,
        b.goal_n.map_or("—".to_string(), force_text),
    );
    s.push_str("| controller | direction | phase |");
    for &d in &config.durations_s {
        let _ = write!(s, " {} |", duration_text(d));
    }
    s.push_str("\n|---|---|---|");
    for _ in &config.durations_s {
        s.push_str("---|");
    }
    s.push('\n');
    for (k, controller) in config.controllers.iter().enumerate() {
        for &direction in &config.directions {
            for &phase in &config.phases {
                let _ = write!(
                    s,
                    "| {controller} | {} | {} |",
                    direction.label(),
                    phase.label()
                );
                for &d in &config.durations_s {
                    let text = result
                        .cells
                        .iter()
                        .find(|c| {
                            c.cell.controller == k
                                && c.cell.direction == direction
                                && c.cell.phase == phase
                                && c.cell.duration_s == d
                        })
                        .map_or("—".to_string(), |c| cell_text(c, b.tolerance_n, b.goal_n));
                    let _ = write!(s, " {text} |");
                }
                s.push('\n');
            }
        }
    }
    s.push('\n');
    s.push_str(&goal_sentences(config, result));
    if !result.references.is_empty() {
        let refs: Vec<String> = result
            .references
            .iter()
            .zip(&config.controllers)
            .map(|(r, c)| {
                let outcome = match (&r.verdict, &r.error) {
                    (Some(v), _) if v.survived => "succeeds",
                    (Some(_), _) => "fails (its cells are skipped)",
                    (None, _) => "did not run",
                };
                format!("{c} {outcome} (`{}`)", r.name)
            })
            .collect();
        let _ = writeln!(
            s,
            "Unpushed reference runs (the same schedule without a push): {}.\n",
            join(&refs)
        );
    }
    let trials: Vec<&crate::sweep::TrialRecord> = result
        .references
        .iter()
        .chain(result.cells.iter().flat_map(|c| &c.trials))
        .collect();
    let rerun: Vec<String> = trials
        .iter()
        .filter(|t| t.attempts > 1)
        .map(|t| format!("`{}`", t.name))
        .collect();
    if !rerun.is_empty() {
        let lost = trials
            .iter()
            .filter(|t| t.attempts > 1 && t.verdict.is_none())
            .count();
        let _ = writeln!(
            s,
            "{} trial(s) lost lockstep (physics stepped on without the controller's answer, \
             having waited longer than its `--lockstep-wait-ms`, e.g. for a slow TO plan on a \
             loaded machine: the result would depend on the load) and were run again alone: \
             {}; {lost} of them lost it again and count as not run.\n",
            rerun.len(),
            join(&rerun)
        );
    }
    if !result.failures.is_empty() {
        let names: Vec<String> = result
            .failures
            .iter()
            .map(|f| format!("`{}` ({})", f.name, f.message))
            .collect();
        let _ = writeln!(s, "Trials that could not run: {}.\n", join(&names));
    }
    s.push_str(
        "![push-recovery map](figure.png)\n\n([SVG](figure.svg); every trial, with its verdict \
         and the applied impulse, in [sweep.json](sweep.json); each trial's scenario, summary and \
         logs in `trials/<name>/`, recordings deleted.)\n",
    );
    s
}

/// The schedule of every trial, as recorded in `sweep.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Schedule {
    /// Simulated length (s).
    pub duration_s: f64,
    /// Stand-up start (s).
    pub stand_at_s: f64,
    /// Sit-down start (s).
    pub sit_at_s: f64,
    /// Push start mid stand-up (s).
    pub stand_up_push_at_s: f64,
    /// Push start standing (s).
    pub standing_push_at_s: f64,
    /// Push start mid sit-down (s).
    pub sit_down_push_at_s: f64,
}

/// The schedule of this build.
pub const SCHEDULE: Schedule = Schedule {
    duration_s: DURATION_S,
    stand_at_s: STAND_AT_S,
    sit_at_s: SIT_AT_S,
    stand_up_push_at_s: STAND_UP_PUSH_AT_S,
    standing_push_at_s: STANDING_PUSH_AT_S,
    sit_down_push_at_s: SIT_DOWN_PUSH_AT_S,
};

#[derive(Serialize)]
struct SweepJson<'a> {
    command: &'a str,
    schedule: Schedule,
    config: &'a SweepConfig,
    #[serde(flatten)]
    result: &'a SweepResult,
}

/// `sweep.json`: the command, schedule, settings, reference runs and every cell's trials.
pub fn sweep_json(config: &SweepConfig, result: &SweepResult, command: &str) -> String {
    let doc = SweepJson {
        command,
        schedule: SCHEDULE,
        config,
        result,
    };
    // Serializing plain data with string keys cannot fail; NaN would become null.
    serde_json::to_string_pretty(&doc).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// Why the outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// File.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] crate::figure::FigureError),
}

/// Writes `OUT/README.md`, `OUT/sweep.json`, `OUT/figure.svg` and `OUT/figure.png`.
pub fn write_outputs(
    out: &Path,
    config: &SweepConfig,
    result: &SweepResult,
    command: &str,
) -> Result<(), OutputError> {
    let write = |name: &str, text: String| {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|source| OutputError::Write { path, source })
    };
    std::fs::create_dir_all(out).map_err(|source| OutputError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    write("sweep.json", sweep_json(config, result, command))?;
    write("README.md", render_readme(config, result, command))?;
    crate::figure::write_figures(
        config,
        result,
        &out.join("figure.svg"),
        &out.join("figure.png"),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bisect::BisectSettings;
    use crate::plan::{Cell, Controller, Direction, Phase};

    fn cell(number: usize, direction: Direction, duration_s: f64, limit: Limit) -> CellResult {
        CellResult {
            cell: Cell {
                number,
                controller: 0,
                direction,
                phase: Phase::Standing,
                duration_s,
            },
            controller: Controller::DEFAULTS[0],
            limit,
            monotone: true,
            skipped: None,
            error: None,
            trials: Vec::new(),
        }
    }

    fn between(s: f64, f: f64) -> Limit {
        Limit::Between {
            survived_n: s,
            failed_n: f,
            any_survived: true,
        }
    }

    #[test]
    fn cells_show_newtons_impulse_and_the_goal_mark() {
        let g = Some(300.0);
        let c = |d, l| cell_text(&cell(1, Direction::Wheel, d, l), 10.0, g);
        assert_eq!(c(0.1, between(437.0, 445.0)), "437 N · 43.7 N·s ✓");
        assert_eq!(c(0.5, between(125.0, 131.0)), "125 N · 62.5 N·s ✗");
        assert_eq!(
            c(0.1, Limit::AtLeast { survived_n: 1000.0 }),
            "≥ 1000 N · ≥ 100.0 N·s ✓"
        );
        assert_eq!(
            c(
                0.1,
                Limit::Between {
                    survived_n: 0.0,
                    failed_n: 9.0,
                    any_survived: false
                }
            ),
            "< 9 N · < 0.9 N·s ✗"
        );
        // Stopped by --max-runs: the bracket is shown; 300 is inside it.
        assert_eq!(
            c(0.1, between(250.0, 500.0)),
            "250 N · 25.0 N·s (fails at 500 N) ?"
        );
        assert_eq!(c(0.1, between(296.9, 304.7)), "296.9 N · 29.69 N·s ?");
        let mut skipped = cell(1, Direction::Wheel, 0.1, Limit::Untested);
        skipped.skipped = Some("the unpushed reference run sw-r1 fails".into());
        assert_eq!(
            cell_text(&skipped, 10.0, g),
            "— (the unpushed reference run sw-r1 fails)"
        );
    }

    fn config() -> SweepConfig {
        SweepConfig {
            controllers: vec![Controller::DEFAULTS[0]],
            directions: Direction::ALL.to_vec(),
            phases: vec![Phase::Standing],
            durations_s: vec![0.1, 0.5],
            bisect: BisectSettings::default(),
            jobs: 2,
            reference: false,
        }
    }

    fn result() -> SweepResult {
        SweepResult {
            references: Vec::new(),
            cells: vec![
                cell(1, Direction::Wheel, 0.1, between(120.0, 128.0)),
                cell(2, Direction::Wheel, 0.5, between(60.0, 66.0)),
                cell(
                    3,
                    Direction::Castor,
                    0.1,
                    Limit::AtLeast { survived_n: 1000.0 },
                ),
                cell(4, Direction::Castor, 0.5, between(310.0, 318.0)),
            ],
            failures: Vec::new(),
            runs: 30,
            wall_s: 90.0,
        }
    }

    #[test]
    fn the_table_has_a_row_per_direction_and_phase_and_a_column_per_duration() {
        let md = render_readme(&config(), &result(), "launch/push-sweep.sh");
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| to |")).collect();
        assert_eq!(
            rows,
            [
                "| to | toward wheel (+fx) | standing | 120 N · 12.0 N·s ✗ | 60 N · 30.0 N·s ✗ |",
                "| to | toward castor (−fx) | standing | ≥ 1000 N · ≥ 100.0 N·s ✓ | 310 N · 155.0 N·s ✓ |",
            ]
        );
        assert!(md.contains("| controller | direction | phase | 0.1 s | 0.5 s |"));
        assert!(md.contains("**Goal (≥ 300 N × 0.1 s everywhere): met in 1 of 2 cells.**"));
        assert!(md.contains("At 0.5 s, 1 of 2 cells survive 300 N (150.0 N·s)."));
        assert!(md.contains("30 runs in 1.5 min"));
        let mut r = result();
        r.cells[0].error = Some("aerobot-launch failed; see trials/sw-1-2/launch.log".into());
        r.cells[0].limit = Limit::Untested;
        let md = render_readme(&config(), &r, "aerobot-sweep");
        assert!(md.contains("| to | toward wheel (+fx) | standing | not run (see sweep.json) |"));
        assert!(md.contains("met in 1 of 2 cells.** 1 not fully searched (a trial did not run)."));
        let rerun = crate::sweep::TrialRecord {
            name: "sw-4-2".into(),
            cell: Some(4),
            force_n: 650.0,
            push: None,
            verdict: None,
            error: Some("lost lockstep in 2 attempts".into()),
            wall_s: 20.0,
            attempts: 2,
            missed_commands: None,
        };
        r.cells[3].trials.push(rerun);
        let md = render_readme(&config(), &r, "aerobot-sweep");
        assert!(
            md.contains("1 trial(s) lost lockstep")
                && md.contains("run again alone: `sw-4-2`; 1 of them lost it again"),
            "{md}"
        );
        assert!(md.contains("figure.png"));
    }

    #[test]
    fn sweep_json_holds_the_settings_and_cells() {
        let text = sweep_json(&config(), &result(), "aerobot-sweep");
        let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        assert_eq!(v["cells"].as_array().map(Vec::len), Some(4));
        assert_eq!(v["config"]["bisect"]["max_n"], 1000.0);
        assert_eq!(v["schedule"]["standing_push_at_s"], 2.5);
        assert_eq!(v["cells"][2]["limit"]["kind"], "at_least");
        assert_eq!(v["cells"][0]["cell"]["direction"], "wheel");
        assert_eq!(v["runs"], 30);
    }
}
