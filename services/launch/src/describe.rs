//! The run's self-description: `<run>/run.json` (the MCAP metadata records the recorder
//! writes, `aerobot-record run --metadata`), and copies of the scenario and the URDF in the
//! run folder, so a run folder or its recording alone tells how it was made.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use crate::process::Process;
use crate::{LaunchError, Run};

/// The run's description file in the run folder.
pub const RUN_JSON: &str = "run.json";
/// The copy of the scenario file in the run folder.
pub const SCENARIO_COPY: &str = "scenario.toml";
/// The copy of the URDF in the run folder.
pub const URDF_COPY: &str = "robot.urdf";

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
        .filter(|s| !s.is_empty())
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LaunchError + '_ {
    move |source| LaunchError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The processes that print their effective settings (`--print-settings`).
const SETTINGS_OF: [Process; 4] = [
    Process::Physics,
    Process::Planner,
    Process::Estimator,
    Process::Controller,
];

/// Every [`SETTINGS_OF`] process's effective settings: its binary, run with its command line
/// and `--print-settings`, prints the values its arguments select (gains, filter cut-offs,
/// solver and model settings) and exits without opening a port. A process that cannot print
/// them gets the reason instead (it will fail the same way when it starts).
fn effective_settings(run: &Run<'_>) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for p in SETTINGS_OF {
        let spec = crate::start::spec(run, p);
        let binary = run.opts.bin_dir.join(p.binary());
        let text = match Command::new(&binary)
            .args(&spec.args)
            .arg("--print-settings")
            .env_remove("AEROBOT_RT")
            .output()
        {
            Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).into_owned(),
            Ok(o) => {
                let why = format!(
                    "unavailable: `{} --print-settings` exited with {}: {}",
                    binary.display(),
                    o.status,
                    String::from_utf8_lossy(&o.stderr).trim()
                );
                eprintln!("aerobot-launch: warning: {why}");
                why
            }
            Err(e) => {
                let why = format!("unavailable: cannot run {}: {e}", binary.display());
                eprintln!("aerobot-launch: warning: {why}");
                why
            }
        };
        out.insert(p.name().to_owned(), text);
    }
    out
}

/// `binary --version` of every process's binary ("aerobot-physics 0.1.0"), or why not.
fn binary_versions(run: &Run<'_>) -> Vec<(String, String)> {
    Process::ALL
        .iter()
        .map(|p| {
            let binary = run.opts.bin_dir.join(p.binary());
            let version = match Command::new(&binary).arg("--version").output() {
                Ok(o) if o.status.success() => String::from_utf8_lossy(&o.stdout).trim().to_owned(),
                Ok(o) => format!("unavailable: `--version` exited with {}", o.status),
                Err(e) => format!("unavailable: cannot run {}: {e}", binary.display()),
            };
            (p.binary(), version)
        })
        .collect()
}

/// The metadata records of a run: `scenario` (path, text, clock), `robot_description` (path),
/// `processes` (each process's command line), `settings` (each 1 kHz process's and the
/// planner's effective settings, [`effective_settings`]), `versions` (the launcher's, every
/// process binary's `--version`, the wire layout), `git` (commit, `describe --dirty`).
pub(crate) fn run_metadata(
    run: &Run<'_>,
    scenario_text: &str,
) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut m: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let rec = |pairs: &[(&str, String)]| {
        pairs
            .iter()
            .map(|(k, v)| ((*k).to_owned(), v.clone()))
            .collect::<BTreeMap<_, _>>()
    };
    m.insert(
        "scenario".to_owned(),
        rec(&[
            ("name", run.scenario.name.clone()),
            ("path", run.opts.scenario.display().to_string()),
            ("clock", format!("{:?}", run.scenario.clock).to_lowercase()),
            ("text", scenario_text.to_owned()),
        ]),
    );
    m.insert(
        "robot_description".to_owned(),
        rec(&[
            ("path", run.urdf.clone()),
            ("attachment", "robot_description.urdf".to_owned()),
        ]),
    );
    let mut procs = BTreeMap::new();
    for p in Process::ALL {
        let spec = crate::start::spec(run, p);
        let mut line = p.binary();
        for a in &spec.args {
            line.push(' ');
            line.push_str(a);
        }
        procs.insert(p.name().to_owned(), line);
        if let Some(rt) = spec.rt {
            procs.insert(format!("{}.AEROBOT_RT", p.name()), rt);
        }
    }
    m.insert("processes".to_owned(), procs);
    m.insert("settings".to_owned(), effective_settings(run));
    let mut versions = rec(&[
        ("aerobot-launch", env!("CARGO_PKG_VERSION").to_owned()),
        ("layout_version", aerobot_msgs::LAYOUT_VERSION.to_string()),
        (
            "layout_hash",
            format!("{:016x}", aerobot_msgs::layout_hash()),
        ),
    ]);
    versions.extend(binary_versions(run));
    m.insert("versions".to_owned(), versions);
    m.insert(
        "git".to_owned(),
        rec(&[
            (
                "commit",
                git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".to_owned()),
            ),
            (
                "describe",
                git(&["describe", "--always", "--dirty"]).unwrap_or_else(|| "unknown".to_owned()),
            ),
        ]),
    );
    m
}

/// Writes `run.json`, `scenario.toml` and `robot.urdf` into the run folder.
pub(crate) fn write_run_description(run: &Run<'_>) -> Result<(), LaunchError> {
    let dir = &run.paths.dir;
    let scenario_text =
        std::fs::read_to_string(&run.opts.scenario).map_err(io(&run.opts.scenario))?;
    let copy = dir.join(SCENARIO_COPY);
    std::fs::write(&copy, &scenario_text).map_err(io(&copy))?;
    let copy = dir.join(URDF_COPY);
    if let Err(source) = std::fs::copy(&run.opts.urdf, &copy) {
        return Err(LaunchError::Io {
            path: run.opts.urdf.clone(),
            source,
        });
    }
    let meta = run_metadata(run, &scenario_text);
    let path = dir.join(RUN_JSON);
    let mut text = serde_json::to_string_pretty(&meta).unwrap_or_else(|_| "{}".to_owned());
    text.push('\n');
    std::fs::write(&path, text).map_err(io(&path))
}

/// The recorder's arguments beyond [`crate::process::record_args`]: the URDF (for `/tf`,
/// `/scene`, `/robot_description`), `run.json`, the process logs for `/log`, and the live
/// view if asked for.
pub(crate) fn record_extra_args(run: &Run<'_>) -> Vec<String> {
    let mut a = vec![
        "--urdf".to_owned(),
        run.urdf.clone(),
        "--metadata".to_owned(),
        run.paths.dir.join(RUN_JSON).display().to_string(),
        "--log-dir".to_owned(),
        run.paths.logs.display().to_string(),
    ];
    if let Some(addr) = &run.opts.live {
        a.push("--live".to_owned());
        a.push(addr.clone());
    }
    if let Some(hz) = run.opts.live_rate_hz {
        a.push("--live-rate-hz".to_owned());
        a.push(hz.to_string());
    }
    a
}
