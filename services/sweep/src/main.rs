//! `aerobot-sweep [--quick] [--out DIR] [--jobs N] ...`: the push-recovery map (see `--help`).
use std::process::ExitCode;

use aerobot_sweep::cli::{Cli, ExecuteError, execute};
use clap::Parser;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let command = std::iter::once("aerobot-sweep".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    match execute(&cli, &command, &mut std::io::stdout()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerobot-sweep: error: {e}");
            match e {
                ExecuteError::Usage(_) => ExitCode::from(2),
                _ => ExitCode::FAILURE,
            }
        }
    }
}
