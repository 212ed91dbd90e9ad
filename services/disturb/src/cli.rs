//! Command line of `aerobot-disturb` (parsed by `main.rs`, run here).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use aerobot_model::Model;
use aerobot_msgs::Disturbance;
use aerobot_process::{DEFAULT_URDF, LoadModelError, load_aerobot};
use aerobot_transport::{OpenError, Transport, TransportConfig};
use clap::{Args, Parser, Subcommand};

use crate::push::{
    DEFAULT_INTERLOCK_N, Limits, PushError, PushSpec, Style, build_disturbance, describe,
};
use crate::schedule::{ScheduleError, load_schedule};
use crate::send::{SendError, SendOptions, SendOutcome, send};

/// Longest accepted `--connect-timeout-s`, s.
pub const MAX_CONNECT_TIMEOUT_S: f64 = 3600.0;

/// iceoryx2 node name of the injector.
pub const NODE_NAME: &str = "disturb";

/// `aerobot-disturb`: push the simulated robot (an external force on a link for a while).
#[derive(Debug, Parser)]
#[command(name = "aerobot-disturb", version, about)]
pub struct Cli {
    /// The running stack to push, by its scenario name (`NAME`, or `NAME@PID` when two runs
    /// share it; `aerobot-launch list` shows them). Default: the stack of
    /// `AEROBOT_IOX_PREFIX` / `AEROBOT_IOX_ROOT`.
    #[arg(long, global = true, value_name = "NAME")]
    pub run: Option<String>,
    /// Send through Zenoh to the `aerobot-bridge` reachable at ENDPOINT (e.g.
    /// tcp/192.168.1.20:7447) instead of into a local stack; `--run NAME` is then the
    /// bridge's instance. The bridge applies the same validation and answers.
    #[arg(long, global = true, value_name = "ENDPOINT", requires = "run")]
    pub remote: Option<String>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Send one push.
    Push {
        /// The push.
        #[command(flatten)]
        spec: PushSpec,
        /// Options shared with `run`.
        #[command(flatten)]
        common: Common,
    },
    /// Send the pushes of a TOML schedule ([[push]] tables with the fields of `push`).
    Run {
        /// The schedule.
        #[arg(value_name = "FILE.toml")]
        file: PathBuf,
        /// Options shared with `push`.
        #[command(flatten)]
        common: Common,
    },
}

/// Options of both subcommands.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct Common {
    /// Robot description (links, their COMs).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// Largest accepted force magnitude |F|, N.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_INTERLOCK_N, allow_negative_numbers = true)]
    pub interlock_n: f64,
    /// How long to wait for the physics server to subscribe, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    pub connect_timeout_s: f64,
    /// Validate and print the requests without sending them.
    #[arg(long)]
    pub dry_run: bool,
}

/// Failure of [`execute`].
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The URDF could not be loaded.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// `--connect-timeout-s` is not a finite number of seconds in `0..=MAX_CONNECT_TIMEOUT_S`.
    #[error(
        "--connect-timeout-s is {0}; expected a finite number of seconds in 0..={MAX_CONNECT_TIMEOUT_S}"
    )]
    ConnectTimeout(f64),
    /// The push is invalid.
    #[error(transparent)]
    Push(#[from] PushError),
    /// The schedule is invalid.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    /// `--run` names no single running stack.
    #[error(transparent)]
    Run(#[from] aerobot_runs::FindError),
    /// The transport could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Sending failed.
    #[error(transparent)]
    Send(#[from] SendError),
    /// The remote request failed (no bridge, or rejected).
    #[error(transparent)]
    Remote(#[from] aerobot_remote::RemoteError),
    /// `--remote` takes one push, not a schedule.
    #[error("--remote sends one push (`push`), not a schedule")]
    RemoteSchedule,
    /// Printing failed.
    #[error("cannot write to stdout: {0}")]
    Stdout(std::io::Error),
}

/// Loads the model and builds the requests of `cli` (validation only, no transport).
pub fn requests(cli: &Cli) -> Result<Vec<Disturbance>, CliError> {
    let common = match &cli.command {
        Command::Push { common, .. } | Command::Run { common, .. } => common,
    };
    let limits = Limits::new(common.interlock_n)?;
    let (model, _) = load_aerobot(&common.urdf)?;
    requests_with(&cli.command, &model, &limits)
}

fn requests_with(
    cmd: &Command,
    model: &Model,
    limits: &Limits,
) -> Result<Vec<Disturbance>, CliError> {
    match cmd {
        Command::Push { spec, .. } => {
            Ok(vec![build_disturbance(spec, model, limits, 1, Style::Cli)?])
        }
        Command::Run { file, .. } => Ok(load_schedule(Path::new(file), model, limits)?),
    }
}

/// Validates, then sends (or with `--dry-run` prints) the requests of `cli`; one JSON line per
/// push goes to `out`.
pub fn execute(cli: &Cli, out: &mut dyn Write) -> Result<SendOutcome, CliError> {
    let common = match &cli.command {
        Command::Push { common, .. } | Command::Run { common, .. } => common,
    };
    let timeout_s = common.connect_timeout_s;
    // Written so that NaN fails.
    if !(0.0..=MAX_CONNECT_TIMEOUT_S).contains(&timeout_s) {
        return Err(CliError::ConnectTimeout(timeout_s));
    }
    let connect_timeout = Duration::from_secs_f64(timeout_s);
    let pushes = requests(cli)?;
    if common.dry_run {
        for (i, d) in pushes.iter().enumerate() {
            let mut d = *d;
            d.header.seq = i as u64 + 1;
            writeln!(out, "{}", describe(&d)).map_err(CliError::Stdout)?;
        }
        return Ok(SendOutcome::Sent(pushes.len()));
    }
    if let (Some(endpoint), Some(instance)) = (&cli.remote, &cli.run) {
        let Command::Push { spec, .. } = &cli.command else {
            return Err(CliError::RemoteSchedule);
        };
        let envelope = aerobot_requests::remote::Envelope {
            origin: aerobot_requests::remote::default_origin(),
            seq: 1,
            request: spec.clone(),
        };
        let payload = serde_json::to_vec(&envelope).map_err(|e| CliError::Stdout(e.into()))?;
        let session = aerobot_remote::ZenohSettings::connect_to(endpoint).open()?;
        let answer = aerobot_remote::send_request(
            &session,
            instance,
            aerobot_requests::remote::PUSH_KEY,
            &payload,
            endpoint,
            connect_timeout.max(Duration::from_millis(500)),
        )?;
        writeln!(
            out,
            "{{\"remote\": {:?}, \"answer\": {:?}}}",
            endpoint, answer
        )
        .map_err(CliError::Stdout)?;
        return Ok(SendOutcome::Sent(1));
    }
    let mut config = TransportConfig::new(NODE_NAME);
    if let Some(run) = &cli.run {
        let entry = aerobot_runs::find(run)?;
        config = config.with_prefix(entry.prefix).with_root_path(entry.root);
    }
    let transport = Transport::open(&config)?;
    let opts = SendOptions {
        connect_timeout,
        ..SendOptions::default()
    };
    Ok(send(&transport, &pushes, &opts, out)?)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/aerobot.urdf");

    fn cli_with(urdf: &str, extra: &[&str]) -> Cli {
        let mut args = vec![
            "aerobot-disturb",
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "300",
            "--duration",
            "0.2",
            "--dry-run",
            "--urdf",
            urdf,
        ];
        args.extend_from_slice(extra);
        Cli::try_parse_from(args).unwrap()
    }

    fn cli(extra: &[&str]) -> Cli {
        cli_with(URDF, extra)
    }

    #[test]
    fn dry_run_prints_one_numbered_line_per_push() {
        let mut out = Vec::new();
        let outcome = execute(&cli(&[]), &mut out).unwrap();
        assert_eq!(outcome, SendOutcome::Sent(1));
        let line: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(
            (line["seq"].as_u64(), line["id"].as_u64()),
            (Some(1), Some(1))
        );
    }

    #[test]
    fn bad_connect_timeouts_and_interlocks_are_rejected() {
        for bad in ["nan", "-1", "1e30", "inf"] {
            let err = execute(&cli(&["--connect-timeout-s", bad]), &mut Vec::new()).unwrap_err();
            assert!(
                err.to_string().starts_with("--connect-timeout-s is ")
                    && err
                        .to_string()
                        .ends_with("expected a finite number of seconds in 0..=3600"),
                "{bad}: {err}"
            );
        }
        let err = execute(&cli(&["--interlock-n", "-5"]), &mut Vec::new()).unwrap_err();
        assert_eq!(err.to_string(), "--interlock-n is -5 N; expected > 0");
        let err = execute(&cli_with("/nonexistent.urdf", &[]), &mut Vec::new()).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("cannot read URDF file /nonexistent.urdf"),
            "{err}"
        );
    }
}
