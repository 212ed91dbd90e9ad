//! `aerobot-planner`: the planner process (`serve`) and its offline CLI (`solve`, `show`, `bench`).
use aerobot_planner_service::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_process::init_tracing();
    let _rt = aerobot_process::apply_rt_from_env("planner");
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerobot-planner: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
