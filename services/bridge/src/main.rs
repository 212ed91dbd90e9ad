//! `aerobot-bridge --instance NAME [--zenoh-config FILE] [--mode peer] [--listen EP]
//! [--connect EP] [--topics estimate,controller_status,heartbeat] [--rate-hz 100]
//! [--accept disturbance,motion] [--clock lockstep|realtime]`: see the library.
//! Exit status 0 on SIGINT/SIGTERM (printing its summary), 1 on a set-up error.
use aerobot_bridge::{Args, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = Args::parse();
    aerobot_process::init_tracing();
    match run(&args) {
        Ok(summary) => {
            println!("{summary}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("aerobot-bridge: error: {e}");
            ExitCode::FAILURE
        }
    }
}
