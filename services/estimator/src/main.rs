//! `aerobot-estimator`: filters the physics' sensor samples and publishes state estimates.
use aerobot_estimator::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_runtime::init_tracing();
    let _rt = aerobot_runtime::apply_rt_from_env("estimator");
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aerobot-estimator: {e}");
            ExitCode::FAILURE
        }
    }
}
