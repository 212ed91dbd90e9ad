//! `aerobot-planner bench`: times the planning problems of issue 15's table
//! ([`aerobot_planner::problems`]) and prints them as a markdown table beside the paper's
//! numbers and the goals. The criterion bench (`cargo bench -p aerobot-planner --bench
//! trajectory`) times the same problems with criterion's statistics; this one needs no
//! toolchain and runs on the robot's computer.

use crate::{CliError, HessianArg};
use aerobot_planner::com_profile::ComQpMethod;
use aerobot_planner::problems::{CHECKS_EVERY_5MS, Problem, StandardProblems};
use aerobot_planner::to::{ToObjective, ToSettings};
use aerobot_process::{DEFAULT_URDF, load_aerobot};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// `aerobot-planner bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Timed runs of each problem, after one untimed warm-up run; 1 to 10000.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Only the problems whose name contains this text (e.g. `re-plan`, `COM`).
    #[arg(long)]
    pub filter: Option<String>,
    /// The TO SQP's Hessian model (as `solve --hessian`).
    #[arg(long, value_enum, default_value = "gauss-newton-secant")]
    pub hessian: HessianArg,
    /// Robot description.
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
}

/// What the table shows of a problem: its name, the paper's time and the goal.
fn describe(problem: Problem) -> (String, &'static str, f64) {
    let objective = |o: ToObjective| match o {
        ToObjective::Paper => "eq. 12 as written",
        ToObjective::PerLink => "per-link",
    };
    match problem {
        Problem::StandUp {
            objective: o,
            checks_per_interval,
        } if checks_per_interval == CHECKS_EVERY_5MS => (
            format!(
                "TO stand-up, constraints every 5 ms (181 points), {}",
                objective(o)
            ),
            "— (IPOPT: 17 s)",
            200.0,
        ),
        Problem::StandUp {
            objective: o,
            checks_per_interval,
        } => (
            format!(
                "TO stand-up: final pose + SQP, 10 waypoints, {checks_per_interval} checks per \
                 interval, {}",
                objective(o)
            ),
            "2940 ms (fmincon)",
            20.0,
        ),
        Problem::FinalPose => ("final pose (tallest)".to_string(), "—", 0.5),
        Problem::Replan { objective: o } => (
            format!(
                "re-plan from the moving state (0.2 s into the stand-up, to a 0.75 m hip), {}",
                objective(o)
            ),
            "—",
            20.0,
        ),
        Problem::ComProfileFast { method } => (
            match method {
                ComQpMethod::ActiveSet => "fast COM profile (the COM solver), active set",
                ComQpMethod::Clarabel => "fast COM profile (the COM solver), clarabel",
            }
            .to_string(),
            "8.95 ms",
            0.2,
        ),
    }
}

/// A duration in ms, with the precision a table needs.
fn ms(v: f64) -> String {
    if v < 1.0 {
        format!("{v:.3} ms")
    } else {
        format!("{v:.1} ms")
    }
}

/// The machine's load average, as `/proc/loadavg` gives it (empty where there is none).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// Runs the bench and returns the table.
///
/// # Errors
/// [`CliError::Flag`] for `--runs` out of range or a `--filter` that matches nothing, model
/// loading errors, and a problem that fails ([`CliError::Bench`]).
pub fn bench(args: &BenchArgs) -> Result<String, CliError> {
    if !(1..=10_000).contains(&args.runs) {
        return Err(CliError::Flag {
            flag: "--runs",
            value: args.runs,
            expected: "1 to 10000",
        });
    }
    let rows: Vec<(Problem, (String, &str, f64))> = Problem::TABLE
        .iter()
        .map(|&p| (p, describe(p)))
        .filter(|(_, (name, _, _))| args.filter.as_ref().is_none_or(|f| name.contains(f)))
        .collect();
    if rows.is_empty() {
        return Err(CliError::Filter(args.filter.clone().unwrap_or_default()));
    }
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let mut problems = StandardProblems::new(model, contacts).map_err(Box::new)?;
    problems.set_sqp(args.hessian.apply(ToSettings::default().sqp));
    let cpus = std::thread::available_parallelism().map_or(0, usize::from);
    let mut out = format!(
        "aerobot-planner bench: {} timed runs of each problem after one warm-up; wall time; \
         TO Hessian {}; load average {} on {cpus} CPUs at the start\n\n\
         | problem | the paper | p50 | min | p90 | SQP iterations | goal |\n\
         |---|---|---|---|---|---|---|\n",
        args.runs,
        args.hessian.name(),
        load_average(),
    );
    let mut times = Vec::with_capacity(args.runs);
    for (problem, (name, paper, goal)) in rows {
        let iterations = problems.solve(problem).map_err(Box::new)?;
        times.clear();
        for _ in 0..args.runs {
            let t0 = Instant::now();
            problems.solve(problem).map_err(Box::new)?;
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let at = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
        let p50 = at(0.5);
        let verdict = if p50 <= goal { "met" } else { "not met" };
        let iterations = if iterations == 0 {
            "—".to_string()
        } else {
            iterations.to_string()
        };
        // Writing to a String cannot fail.
        let _ = writeln!(
            out,
            "| {name} | {paper} | {} | {} | {} | {iterations} | ≤ {}: {verdict} |",
            ms(p50),
            ms(at(0.0)),
            ms(at(0.9)),
            ms(goal),
        );
    }
    Ok(out)
}
