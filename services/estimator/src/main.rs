//! `aerobot-estimator`: filters the physics' sensor samples and publishes state estimates.
//! Exit codes: 0 on SIGINT/SIGTERM, 1 on an error (the physics' loss included), 2 on invalid
//! arguments.
use aerobot_estimator::{Args, NODE_NAME, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let _rt = aerobot_service::init(NODE_NAME);
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aerobot-estimator: {e}");
            ExitCode::FAILURE
        }
    }
}
