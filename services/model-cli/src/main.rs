//! `aerobot-model`: inspect the planar Aerobot model from the command line.
//!
//! - `aerobot-model info` — coordinates, masses, limits;
//! - `aerobot-model eval --q .. --v .. [--a ..]` — one JSON object with `q, v, M, h, g, com,
//!   J_com, J_c, Jc_dot_v` (and `a, rnea, zmp_x` with `--a`);
//! - `aerobot-model eval --states FILE` — JSON lines of `{"q": [..], "v": [..]}` in, a JSON
//!   array of such objects out;
//! - `aerobot-model statics --pose sitting|FILE` — the torques and contact forces that hold a pose.

use aerobot_model_cli::{Cli, run};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli, &mut std::io::stdout().lock()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("aerobot-model: error: {e}");
            ExitCode::FAILURE
        }
    }
}
