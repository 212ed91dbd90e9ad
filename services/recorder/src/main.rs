//! `aerobot-record`: records every Aerobot topic to an MCAP file, exports recordings to CSV,
//! writes experiment reports and the results table.
//!
//! - `aerobot-record run [--out FILE.mcap] [--live [ADDR]] [--live-rate-hz HZ] [--urdf PATH]
//!   [--metadata FILE.json] [--duration-s S] [--ready-file PATH]`
//! - `aerobot-record export FILE.mcap --csv DIR`
//! - `aerobot-record report REC.mcap --out DIR [--name NAME] [--urdf PATH]`
//! - `aerobot-record table DIR`
//!
//! Exit status: 0 on success and on a requested stop (SIGINT/SIGTERM), 1 on an error (printed
//! to stderr, naming the file), 2 on a command-line error.

use std::process::ExitCode;

use aerobot_recorder::cli::{Cli, Command, execute_with_log};
use aerobot_recorder::log_layer::init_tracing_with_log;
use clap::Parser;

fn main() -> ExitCode {
    // Before any thread starts (see the function): SIGUSR1 asks the running recorder to take
    // what is queued now (the launcher does, before it removes a dead process's resources).
    if let Err(e) = aerobot_recorder::block_drain_requests() {
        eprintln!("aerobot-record: error: cannot block SIGUSR1 on the main thread: {e}");
        return ExitCode::FAILURE;
    }
    let cli = Cli::parse();
    // `run` puts its own tracing output on /log; the offline commands only print it.
    let log_lines = match cli.command {
        Command::Run { .. } => init_tracing_with_log("recorder"),
        _ => {
            aerobot_process::init_tracing();
            None
        }
    };
    let _rt = aerobot_process::apply_rt_from_env("record");
    match execute_with_log(&cli, &mut std::io::stdout().lock(), log_lines) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerobot-record: error: {e}");
            ExitCode::FAILURE
        }
    }
}
