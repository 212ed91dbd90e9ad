//! `aerobot-estimator`: filters the physics' sensor samples and publishes state estimates.
use aerobot_estimator::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_runtime::init_tracing();
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aerobot-estimator: {e}");
            ExitCode::FAILURE
        }
    }
}
