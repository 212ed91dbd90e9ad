//! `aerobot-planner`: the planner process (`serve`) and its offline CLI (`solve`, `show`).
use aerobot_planner_service::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_runtime::init_tracing();
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerobot-planner: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
