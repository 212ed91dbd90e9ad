//! `aerobot-ctl`: start a motion on the running controller.
use aerobot_ctl::{Cli, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    aerobot_process::init_tracing();
    match run(&Cli::parse()) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("aerobot-ctl: error: {e}");
            ExitCode::FAILURE
        }
    }
}
