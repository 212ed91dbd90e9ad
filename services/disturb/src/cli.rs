//! Command line of `aerobot-disturb` (parsed by `main.rs`, run here).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use aerobot_model::Model;
use aerobot_msgs::Disturbance;
use aerobot_runtime::{DEFAULT_URDF, LoadModelError, load_aerobot};
use aerobot_transport::{OpenError, Transport, TransportConfig};
use clap::{Args, Parser, Subcommand};

use crate::push::{
    DEFAULT_INTERLOCK_N, Limits, PushError, PushSpec, Style, build_disturbance, describe,
};
use crate::schedule::{ScheduleError, load_schedule};
use crate::send::{SendError, SendOptions, SendOutcome, send};

/// iceoryx2 node name of the injector.
pub const NODE_NAME: &str = "disturb";

/// `aerobot-disturb`: push the simulated robot (an external force on a link for a while).
#[derive(Debug, Parser)]
#[command(name = "aerobot-disturb", version, about)]
pub struct Cli {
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
    /// `--connect-timeout-s` is not a finite number >= 0.
    #[error("--connect-timeout-s is {0}; expected a finite number of seconds >= 0")]
    ConnectTimeout(f64),
    /// The push is invalid.
    #[error(transparent)]
    Push(#[from] PushError),
    /// The schedule is invalid.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    /// The transport could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Sending failed.
    #[error(transparent)]
    Send(#[from] SendError),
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
    let timeout = common.connect_timeout_s;
    if !timeout.is_finite() || timeout < 0.0 {
        return Err(CliError::ConnectTimeout(timeout));
    }
    let pushes = requests(cli)?;
    if common.dry_run {
        for (i, d) in pushes.iter().enumerate() {
            let mut d = *d;
            d.header.seq = i as u64 + 1;
            writeln!(out, "{}", describe(&d)).map_err(CliError::Stdout)?;
        }
        return Ok(SendOutcome::Sent(pushes.len()));
    }
    let transport = Transport::open(&TransportConfig::new(NODE_NAME))?;
    let opts = SendOptions {
        connect_timeout: Duration::from_secs_f64(timeout),
        ..SendOptions::default()
    };
    Ok(send(&transport, &pushes, &opts, out)?)
}
