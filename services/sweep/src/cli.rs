//! Command line of `aerobot-sweep` (parsed by `main.rs`, turned into a sweep here).

use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;

use clap::Parser;

use crate::bisect::{BisectSettings, BisectSettingsError};
use crate::plan::{Controller, Direction, MAX_PUSH_DURATION_S, Phase};
use crate::report::{OutputError, goal_sentences, write_outputs};
use crate::sweep::{Failure, SweepConfig, run_sweep};
use crate::trial::ProcessRunner;

/// The launcher's push interlock (N): a trial cannot push harder.
pub const INTERLOCK_N: f64 = 1000.0;

/// Runs at most this many trials in `--quick`.
pub const QUICK_MAX_RUNS: u32 = 3;

/// Expected wall time of one lockstep trial, launch + report (s), for the estimate printed at
/// the start: measured on the 2-core development machine, 2 trials at a time, 2.3–3 s on a
/// quiet machine (a falling robot takes longer), a median of 4–5 s while other builds ran.
pub const EXPECTED_TRIAL_WALL_S: f64 = 4.0;

/// `aerobot-sweep`: the push-recovery map. For each controller × direction × phase ×
/// duration, the largest hip push survived, found by bisection over lockstep runs of the real
/// process set (`aerobot-launch run` + `aerobot-record report`). Writes OUT/README.md (the
/// table), OUT/sweep.json (every trial), OUT/figure.svg and OUT/figure.png; each trial's
/// scenario, summary and logs stay in OUT/trials/<name>/ (recordings deleted). Run it from the
/// repository root (the URDF and the iceoryx2 config are named relative to it). Exit status 1
/// if a trial could not be run (the map is still written), 2 on a usage error.
#[derive(Debug, Parser)]
#[command(name = "aerobot-sweep", version, about, long_about = None)]
pub struct Cli {
    /// Controllers, `METHOD[:PROFILE]` (method to | tsid | tsid-improved; profile slow | fast,
    /// for the TSID methods).
    #[arg(
        long = "controller",
        value_name = "METHOD[:PROFILE]",
        value_delimiter = ',',
        default_values = ["to", "tsid:slow", "tsid-improved:fast"]
    )]
    pub controllers: Vec<Controller>,
    /// Push directions: wheel (+fx, forward), castor (−fx, backward).
    #[arg(
        long = "direction",
        value_enum,
        value_delimiter = ',',
        default_values = ["wheel", "castor"]
    )]
    pub directions: Vec<Direction>,
    /// Phases: standing (push at 2.5 s), stand-up (0.8 s, 0.3 s into it), sit-down (4.3 s).
    #[arg(
        long = "phase",
        value_enum,
        value_delimiter = ',',
        default_values = ["standing", "stand-up", "sit-down"]
    )]
    pub phases: Vec<Phase>,
    /// Push durations (s), each in (0, 1.5].
    #[arg(
        long = "duration-s",
        value_name = "S",
        value_delimiter = ',',
        default_values = ["0.1", "0.5"]
    )]
    pub durations_s: Vec<f64>,
    /// Lower end of the bisection bracket (N), taken as survived.
    #[arg(long, value_name = "N", default_value_t = 0.0)]
    pub min_force_n: f64,
    /// Upper end of the bracket (N), tried once the goal survived; at most the launcher's
    /// 1000 N interlock.
    #[arg(long, value_name = "N", default_value_t = 1000.0)]
    pub max_force_n: f64,
    /// Stop a cell's search when its bracket is at most this wide (N).
    #[arg(long, value_name = "N", default_value_t = 10.0)]
    pub tolerance_n: f64,
    /// Most trials per cell.
    #[arg(long, value_name = "RUNS", default_value_t = 10)]
    pub max_runs: u32,
    /// The goal force, marked in the table and figure and tried first (N).
    #[arg(long, value_name = "N", default_value_t = 300.0)]
    pub goal_n: f64,
    /// Trials at once (each lockstep run uses about one core).
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub jobs: usize,
    /// Skip the unpushed reference run of each controller (which otherwise skips the cells
    /// of a controller that falls without a push).
    #[arg(long)]
    pub no_reference: bool,
    /// Check the machinery in under a minute: the first controller, toward the castor, mid
    /// sit-down (its plan is made before the push, so no slow re-plan), the first duration, at
    /// most 3 runs, no reference run.
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "results/push-sweep")]
    pub out: PathBuf,
    /// Folder of the aerobot-* release binaries (default: this binary's folder).
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Robot description.
    #[arg(long, value_name = "PATH", default_value = "launch/aerobot.urdf")]
    pub urdf: PathBuf,
    /// The simulated robot of every trial: a plant file (`launch/plants/*.toml`,
    /// `aerobot-launch run --plant`; default: the ideal plant, the URDF as it is).
    #[arg(long, value_name = "FILE")]
    pub plant: Option<PathBuf>,
    /// The push response's contact limits of every trial (`aerobot-launch run --push-limits`):
    /// `model` (the default) or `margin` (for a plant that is not the model).
    #[arg(long, value_name = "LIMITS", value_parser = ["model", "margin"])]
    pub push_limits: Option<String>,
    /// Wall-time limit of one trial's launcher run (s).
    #[arg(long, value_name = "S", default_value_t = 120.0)]
    pub trial_timeout_s: f64,
    /// Keep each trial's recording, time series and figures (large: ~7 MB a trial).
    #[arg(long)]
    pub keep_recordings: bool,
}

/// Why the command line is rejected (each names its option).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A bisection setting out of range.
    #[error(transparent)]
    Bisect(#[from] BisectSettingsError),
    /// A list option is empty or repeats an entry.
    #[error("--{option}: {problem}")]
    List {
        /// The option.
        option: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// A push duration out of range.
    #[error(
        "--duration-s {value}: expected a duration in (0, {MAX_PUSH_DURATION_S}] s (a standing push must end before the sit-down)"
    )]
    Duration {
        /// The value.
        value: f64,
    },
    /// `--jobs 0`.
    #[error("--jobs 0: expected at least 1")]
    Jobs,
    /// A bad trial timeout.
    #[error("--trial-timeout-s {0}: expected a finite time > 0 s")]
    Timeout(f64),
    /// No binary folder.
    #[error("cannot tell this binary's folder (give --bin-dir): {0}")]
    CurrentExe(std::io::Error),
    /// A needed binary is missing.
    #[error(
        "{0} is missing: build the release binaries first (cargo build --release --locked --workspace --bins), or give --bin-dir"
    )]
    MissingBinary(PathBuf),
    /// `--plant` names no file.
    #[error("--plant {0}: no such file (expected a plant file, e.g. launch/plants/realistic.toml)")]
    MissingPlant(PathBuf),
}

fn unique<T: PartialEq + std::fmt::Debug>(
    option: &'static str,
    items: &[T],
) -> Result<(), CliError> {
    if items.is_empty() {
        return Err(CliError::List {
            option,
            problem: "empty".into(),
        });
    }
    for (i, a) in items.iter().enumerate() {
        if items[..i].contains(a) {
            return Err(CliError::List {
                option,
                problem: format!("{a:?} given twice"),
            });
        }
    }
    Ok(())
}

/// The binaries a trial runs (the launcher starts the rest from the same folder).
pub const NEEDED_BINARIES: [&str; 2] = ["aerobot-launch", "aerobot-record"];

impl Cli {
    /// The sweep and the trial runner the command line asks for.
    pub fn resolve(&self) -> Result<(SweepConfig, ProcessRunner), CliError> {
        let mut bisect = BisectSettings {
            min_n: self.min_force_n,
            max_n: self.max_force_n,
            tolerance_n: self.tolerance_n,
            max_runs: self.max_runs,
            goal_n: Some(self.goal_n),
        };
        bisect.validate(INTERLOCK_N)?;
        unique("controller", &self.controllers)?;
        unique("direction", &self.directions)?;
        unique("phase", &self.phases)?;
        unique("duration-s", &self.durations_s)?;
        for &d in &self.durations_s {
            if !(d > 0.0 && d <= MAX_PUSH_DURATION_S) {
                return Err(CliError::Duration { value: d });
            }
        }
        if self.jobs == 0 {
            return Err(CliError::Jobs);
        }
        if !(self.trial_timeout_s.is_finite() && self.trial_timeout_s > 0.0) {
            return Err(CliError::Timeout(self.trial_timeout_s));
        }
        let mut config = SweepConfig {
            controllers: self.controllers.clone(),
            directions: self.directions.clone(),
            phases: self.phases.clone(),
            durations_s: self.durations_s.clone(),
            bisect,
            jobs: self.jobs,
            reference: !self.no_reference,
        };
        if self.quick {
            config.controllers.truncate(1);
            config.directions = vec![Direction::Castor];
            config.phases = vec![Phase::SitDown];
            config.durations_s.truncate(1);
            bisect.max_runs = bisect.max_runs.min(QUICK_MAX_RUNS);
            config.bisect = bisect;
            config.reference = false;
        }
        let bin_dir = match &self.bin_dir {
            Some(d) => d.clone(),
            None => std::env::current_exe()
                .map_err(CliError::CurrentExe)?
                .parent()
                .map(std::path::Path::to_path_buf)
                .unwrap_or_default(),
        };
        for b in NEEDED_BINARIES {
            let p = bin_dir.join(b);
            if !p.is_file() {
                return Err(CliError::MissingBinary(p));
            }
        }
        if let Some(p) = &self.plant
            && !p.is_file()
        {
            return Err(CliError::MissingPlant(p.clone()));
        }
        let runner = ProcessRunner {
            bin_dir,
            urdf: self.urdf.clone(),
            plant: self.plant.clone(),
            push_limits: self.push_limits.clone(),
            trials_dir: self.out.join("trials"),
            timeout_s: self.trial_timeout_s,
            keep_outputs: self.keep_recordings,
        };
        Ok((config, runner))
    }
}

/// The line printed at the start: what will run, how many runs at most, how long.
pub fn plan_line(config: &SweepConfig) -> String {
    let cells = config.cells().len();
    let per_cell = crate::bisect::Bisection::worst_case_runs(config.bisect);
    let refs = if config.reference {
        config.controllers.len()
    } else {
        0
    };
    let total = config.worst_case_runs();
    let minutes = total as f64 * EXPECTED_TRIAL_WALL_S / config.jobs as f64 / 60.0;
    format!(
        "aerobot-sweep: {cells} cells ({} controllers × {} directions × {} phases × {} durations) \
         × ≤ {per_cell} runs + {refs} reference runs = at most {total} runs; expect ≤ {minutes:.1} min \
         at ~{EXPECTED_TRIAL_WALL_S} s per run, {} at a time",
        config.controllers.len(),
        config.directions.len(),
        config.phases.len(),
        config.durations_s.len(),
        config.jobs,
    )
}

/// Why [`execute`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ExecuteError {
    /// The command line was rejected (exit status 2).
    #[error(transparent)]
    Usage(#[from] CliError),
    /// The map could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Some trials could not be run (the map was written).
    #[error("{}", not_run_message(.0))]
    NotRun(Vec<Failure>),
}

fn not_run_message(failures: &[Failure]) -> String {
    let mut s = format!("{} trial(s) could not be run:", failures.len());
    for f in failures {
        s.push_str(&format!("\n  {}: {}", f.name, f.message));
    }
    s
}

/// Runs the sweep `cli` asks for, printing the plan line, one line per trial and the result
/// to `out`; `command` is how it was started (for the README).
pub fn execute(cli: &Cli, command: &str, out: &mut (dyn Write + Send)) -> Result<(), ExecuteError> {
    let (config, runner) = cli.resolve()?;
    let out = Mutex::new(out);
    let print = |line: &str| {
        if let Ok(mut o) = out.lock() {
            let _ = writeln!(o, "{line}");
            let _ = o.flush();
        }
    };
    print(&plan_line(&config));
    let result = run_sweep(&config, &runner, &print);
    write_outputs(&cli.out, &config, &result, command)?;
    print(&format!(
        "aerobot-sweep: {} runs in {:.1} min; map in {}",
        result.runs,
        result.wall_s / 60.0,
        cli.out.join("README.md").display()
    ));
    for line in goal_sentences(&config, &result).lines() {
        if !line.is_empty() {
            print(&format!("  {}", line.replace("**", "")));
        }
    }
    if result.failures.is_empty() {
        Ok(())
    } else {
        Err(ExecuteError::NotRun(result.failures))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Cli {
        Cli::try_parse_from(std::iter::once("aerobot-sweep").chain(args.iter().copied()))
            .expect("parse")
    }

    /// A bin dir with (empty) stand-ins of the needed binaries.
    fn bins() -> PathBuf {
        let d = std::env::temp_dir().join(format!("aerobot-sweep-bins-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("mkdir");
        for b in NEEDED_BINARIES {
            std::fs::write(d.join(b), "").expect("write");
        }
        d
    }

    /// A bin dir whose `aerobot-launch` and `aerobot-record` are shell stand-ins: the launch
    /// leaves a recording; the report writes a summary survived up to 400 N (`fail`: the
    /// launch fails).
    fn fake_bins(tag: &str, fail: bool) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let d = std::env::temp_dir().join(format!("aerobot-sweep-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("mkdir");
        let launch = if fail {
            "#!/bin/sh\necho 'aerobot-launch: error: boom' >&2\nexit 1\n"
        } else {
            // run FILE --out DIR ...: the trial folder DIR/NAME exists, with FILE in it.
            r#"#!/bin/sh
name=$(sed -n 's/^name = "\(.*\)"$/\1/p' "$2")
touch "$4/$name/recording.mcap"
echo "$@" > "$4/$name/launch.args"
"#
        };
        // report REC --out DIR ...
        let record = r#"#!/bin/sh
fx=$(sed -n 's/^fx = //p' "$4/scenario.toml")
ok=$(echo "$fx" | awk '{ print ($1 <= 400 && $1 >= -400) ? "true" : "false" }')
echo "{\"success\": $ok, \"pushes\": [{\"id\": 1, \"survived\": $ok}]}" > "$4/summary.json"
"#;
        for (name, text) in [("aerobot-launch", launch), ("aerobot-record", record)] {
            let p = d.join(name);
            std::fs::write(&p, text).expect("write");
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).expect("chmod");
        }
        d
    }

    #[test]
    fn a_sweep_over_stand_in_tools_finds_their_limit_and_deletes_the_recordings() {
        let bins = fake_bins("fake-ok", false);
        let out = bins.join("out");
        let cli = parse(&[
            "--controller",
            "to",
            "--direction",
            "castor",
            "--phase",
            "standing",
            "--duration-s",
            "0.1",
            "--no-reference",
            "--bin-dir",
            bins.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        let mut printed = Vec::new();
        execute(&cli, "test", &mut printed).expect("sweep");
        let printed = String::from_utf8(printed).expect("utf-8");
        assert!(
            printed.lines().filter(|l| l.starts_with('[')).count() >= 3,
            "{printed}"
        );
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json"),
        )
        .expect("JSON");
        let limit = &json["cells"][0]["limit"];
        let (s, f) = (
            limit["survived_n"].as_f64().expect("survived"),
            limit["failed_n"].as_f64().expect("failed"),
        );
        assert!(s <= 400.0 && 400.0 < f && f - s <= 10.0, "{limit}");
        assert!(!out.join("trials/sw-1-1/recording.mcap").exists());
        assert!(out.join("trials/sw-1-1/summary.json").is_file());
        assert!(out.join("README.md").is_file());
        std::fs::remove_dir_all(&bins).expect("rm");
    }

    #[test]
    fn a_trial_that_cannot_run_is_named_with_its_log() {
        let bins = fake_bins("fake-fail", true);
        let out = bins.join("out");
        let cli = parse(&[
            "--quick",
            "--bin-dir",
            bins.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        let e = execute(&cli, "test", &mut Vec::new()).expect_err("not run");
        let text = e.to_string();
        assert!(
            matches!(e, ExecuteError::NotRun(ref f) if f.len() == 1),
            "{text}"
        );
        assert!(text.contains("sw-1-1: aerobot-launch failed"), "{text}");
        assert!(text.contains("trials/sw-1-1/launch.log"), "{text}");
        // The map is still written.
        assert!(out.join("README.md").is_file());
        std::fs::remove_dir_all(&bins).expect("rm");
    }

    #[test]
    fn defaults_are_the_full_map() {
        let bins = bins();
        let cli = parse(&["--bin-dir", bins.to_str().expect("utf-8")]);
        let (c, r) = cli.resolve().expect("resolve");
        assert_eq!(c.controllers, Controller::DEFAULTS.to_vec());
        assert_eq!(c.directions, Direction::ALL.to_vec());
        assert_eq!(c.phases, Phase::ALL.to_vec());
        assert_eq!(c.durations_s, vec![0.1, 0.5]);
        assert_eq!(c.bisect, BisectSettings::default());
        assert_eq!(c.cells().len(), 36);
        assert!(c.reference);
        assert_eq!(c.worst_case_runs(), 3 + 36 * 9);
        assert_eq!(r.trials_dir, PathBuf::from("results/push-sweep/trials"));
        let line = plan_line(&c);
        assert!(line.contains("at most 327 runs"), "{line}");
    }

    #[test]
    fn quick_is_one_cell_of_at_most_three_runs() {
        let bins = bins();
        let cli = parse(&[
            "--quick",
            "--controller",
            "tsid-improved:fast,to",
            "--bin-dir",
            bins.to_str().expect("utf-8"),
        ]);
        let (c, _) = cli.resolve().expect("resolve");
        assert_eq!(c.cells().len(), 1);
        assert_eq!(c.controllers, vec![Controller::DEFAULTS[2]]);
        assert_eq!(c.worst_case_runs(), 3);
        assert!(!c.reference);
    }

    #[test]
    fn bad_values_name_their_option() {
        let bins = bins();
        let b = bins.to_str().expect("utf-8");
        for (args, expect) in [
            (vec!["--max-force-n", "1200"], "--max-force-n"),
            (vec!["--duration-s", "2"], "--duration-s 2"),
            (vec!["--duration-s", "0.1,0.1"], "--duration-s"),
            (vec!["--jobs", "0"], "--jobs"),
            (vec!["--direction", "wheel,wheel"], "--direction"),
            (vec!["--trial-timeout-s", "nan"], "--trial-timeout-s"),
        ] {
            let mut all = args.clone();
            all.extend(["--bin-dir", b]);
            let e = parse(&all).resolve().expect_err("rejected");
            assert!(e.to_string().contains(expect), "{args:?}: {e}");
        }
        assert!(Cli::try_parse_from(["aerobot-sweep", "--controller", "lqr"]).is_err());
        let e = parse(&["--bin-dir", "/nonexistent"])
            .resolve()
            .expect_err("missing");
        assert!(e.to_string().contains("aerobot-launch is missing"), "{e}");
        let e = parse(&["--bin-dir", b, "--plant", "/nonexistent/plant.toml"])
            .resolve()
            .expect_err("no plant");
        assert!(
            e.to_string().contains("--plant /nonexistent/plant.toml"),
            "{e}"
        );
        assert!(
            Cli::try_parse_from(["aerobot-sweep", "--push-limits", "loose"]).is_err(),
            "push limits are model or margin"
        );
    }

    /// `--plant` and `--push-limits` reach every trial's `aerobot-launch run`; without them
    /// the launcher gets neither (the ideal plant, the scenario's limits).
    #[test]
    fn the_plant_and_the_push_limits_reach_every_trial() {
        let bins = fake_bins("fake-plant", false);
        let plant = bins.join("plant.toml");
        std::fs::write(&plant, "name = \"p\"\n").expect("plant");
        for with in [true, false] {
            let out = bins.join(format!("out-{with}"));
            let mut args = vec![
                "--quick".to_string(),
                "--bin-dir".into(),
                bins.to_str().expect("utf-8").into(),
                "--out".into(),
                out.to_str().expect("utf-8").into(),
            ];
            if with {
                args.extend([
                    "--plant".into(),
                    plant.to_str().expect("utf-8").into(),
                    "--push-limits".into(),
                    "margin".into(),
                ]);
            }
            let cli = parse(&args.iter().map(String::as_str).collect::<Vec<_>>());
            execute(&cli, "test", &mut Vec::new()).expect("sweep");
            let launched =
                std::fs::read_to_string(out.join("trials/sw-1-1/launch.args")).expect("args");
            let expected = format!("--plant {} --push-limits margin", plant.display());
            assert_eq!(launched.contains(&expected), with, "{launched}");
            assert_eq!(launched.contains("--plant"), with, "{launched}");
        }
        std::fs::remove_dir_all(&bins).expect("rm");
    }
}
