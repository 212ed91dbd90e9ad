//! `aerobot-disturb`: push the simulated Aerobot.
//!
//! - `aerobot-disturb [--run NAME] push --link torso --point hip --fx 300 [--fz 0] --duration 0.2
//!   [--delay 1.0 | --at 2.5] [--profile step|ramp|sine|impulse] [--frequency 2.0] [--id N]
//!   [--urdf PATH] [--interlock-n 1000] [--connect-timeout-s 2] [--dry-run]`
//! - `aerobot-disturb run FILE.toml [--urdf PATH] [--interlock-n 1000] ...`
//!
//! Prints one JSON line per push sent. Exit status: 0 on success (and on SIGINT/SIGTERM,
//! reporting what was not sent), 1 on an invalid request or when no physics server listens,
//! 2 on a command-line syntax error.

use std::process::ExitCode;

use aerobot_disturb::SendOutcome;
use aerobot_disturb::cli::{Cli, execute};
use clap::Parser;

fn main() -> ExitCode {
    let cli = Cli::parse();
    aerobot_process::init_tracing();
    match execute(&cli, &mut std::io::stdout().lock()) {
        Ok(SendOutcome::Sent(_)) => ExitCode::SUCCESS,
        Ok(SendOutcome::Interrupted { sent, total }) => {
            eprintln!("aerobot-disturb: interrupted: {sent} of {total} pushes sent");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("aerobot-disturb: error: {e}");
            ExitCode::FAILURE
        }
    }
}
