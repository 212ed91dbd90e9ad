//! `aerobot-sweep [--quick] [--out DIR] [--jobs N] ...`: the push-recovery map (see `--help`).
use std::io::Write;
use std::process::ExitCode;

use aerobot_sweep::cli::{Cli, plan_line};
use aerobot_sweep::report::{goal_sentences, write_outputs};
use aerobot_sweep::sweep::run_sweep;
use clap::Parser;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (config, runner) = match cli.resolve() {
        Ok(x) => x,
        Err(e) => {
            eprintln!("aerobot-sweep: error: {e}");
            return ExitCode::from(2);
        }
    };
    let command = std::iter::once("aerobot-sweep".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    println!("{}", plan_line(&config));
    let progress = |line: &str| {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    };
    let result = run_sweep(&config, &runner, &progress);
    let mut code = ExitCode::SUCCESS;
    match write_outputs(&cli.out, &config, &result, &command) {
        Ok(()) => {
            println!(
                "aerobot-sweep: {} runs in {:.1} min; map in {}",
                result.runs,
                result.wall_s / 60.0,
                cli.out.join("README.md").display()
            );
            for line in goal_sentences(&config, &result).lines() {
                if !line.is_empty() {
                    println!("  {}", line.replace("**", ""));
                }
            }
        }
        Err(e) => {
            eprintln!("aerobot-sweep: error: {e}");
            code = ExitCode::FAILURE;
        }
    }
    if !result.failures.is_empty() {
        eprintln!(
            "aerobot-sweep: {} trial(s) could not be run:",
            result.failures.len()
        );
        for f in &result.failures {
            eprintln!("  {}: {}", f.name, f.message);
        }
        code = ExitCode::FAILURE;
    }
    code
}
