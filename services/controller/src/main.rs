//! `aerobot-controller`: answers every state estimate with an actuator command.
use aerobot_controller::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_runtime::init_tracing();
    let _rt = aerobot_runtime::apply_rt_from_env("controller");
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("aerobot-controller: {e}");
            ExitCode::FAILURE
        }
    }
}
