//! `aerobot-physics`: parse the command line, run, map the outcome to the exit code
//! (0: duration reached or SIGINT/SIGTERM; 1: run error; 2: invalid arguments).

use aerobot_physics::{Args, NODE_NAME, RunConfig, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let _rt = aerobot_service::init(NODE_NAME);
    let args = Args::parse();
    let config = match RunConfig::from_args(&args) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("aerobot-physics: {e}");
            return ExitCode::from(2);
        }
    };
    if args.service.print_settings {
        return match aerobot_physics::settings(&config) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                tracing::error!("aerobot-physics: {e}");
                ExitCode::FAILURE
            }
        };
    }
    match run(&config) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aerobot-physics: {e}");
            ExitCode::FAILURE
        }
    }
}
