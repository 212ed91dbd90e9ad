//! `aerobot-launch run SCENARIO.toml [--out DIR] [--realtime] [--live [ADDR]] [--live-rate-hz HZ] [--plant FILE] [--push-limits model|margin]`:
//! one scenario, end to end (`--live`: watch it in Foxglove).
//! `aerobot-launch check SCENARIO.toml [--out DIR] [--urdf URDF]`: validate only (the scenario,
//! its links and points against the URDF, `--out`); `run` does the same checks first.
//! `aerobot-launch list`: the running stacks (clock, simulated time, processes).
use aerobot_launch::{LaunchOptions, install_signal_handlers, run, validate};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "aerobot-launch",
    version,
    about = "Runs an Aerobot scenario with the whole process set"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Run a scenario.
    Run {
        /// Scenario file (launch/scenarios/*.toml).
        scenario: PathBuf,
        /// Output folder (the run writes OUT/<name>/).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Folder of the aerobot-* binaries (default: this binary's folder).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
        /// Robot description.
        #[arg(long, default_value = "launch/aerobot.urdf")]
        urdf: PathBuf,
        /// Wall-clock 1 kHz instead of the scenario's clock.
        #[arg(long)]
        realtime: bool,
        /// Wall-time limit of the run (s).
        #[arg(long)]
        timeout: Option<f64>,
        /// A realtime run without [rt.*] tables: no default placement (unpinned, SCHED_OTHER,
        /// blocking waits).
        #[arg(long)]
        no_rt: bool,
        /// Serve the run live: open Foxglove's "Open connection" on ws://ADDR (default
        /// 127.0.0.1:8765), in realtime and in lockstep.
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
        live: Option<std::net::SocketAddr>,
        /// Rate of the live view's 1 kHz topics, /tf and /scene, Hz (default 50; the
        /// recording has every sample).
        #[arg(long, value_name = "HZ", requires = "live")]
        live_rate_hz: Option<f64>,
        /// The simulated robot: a plant file (launch/plants/*.toml) replacing the scenario's
        /// plant (default: the scenario's, else the ideal plant, the URDF as it is).
        #[arg(long)]
        plant: Option<PathBuf>,
        /// The push response's contact limits, replacing the scenario's `[controller]
        /// push_limits`: `model` (25 N, the model's μ) or `margin` (60 N over a push's first
        /// 50 ms, 0.7 μ: for a plant that is not the model).
        #[arg(long, value_enum)]
        push_limits: Option<aerobot_launch::scenario::PushLimits>,
        /// The state a plan request starts from, replacing the scenario's `[controller]
        /// plan_start`: `rest` (a motion from hold, no push acting, starts with q̇ = q̈ = 0)
        /// or `measured` (the estimate's q, q̇, q̈ always, as before 2026-12-17).
        #[arg(long, value_enum)]
        plan_start: Option<aerobot_launch::scenario::PlanStart>,
    },
    /// List the running stacks: name, clock, simulated time, launcher pid, prefix,
    /// processes (address one with `aerobot-disturb --run NAME`, `aerobot-ctl --run NAME`).
    List,
    /// Validate a scenario (with the run's --out and --urdf) without starting anything.
    Check {
        /// Scenario file.
        scenario: PathBuf,
        /// Output folder the run would write to.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Robot description the links and points are checked against.
        #[arg(long, default_value = "launch/aerobot.urdf")]
        urdf: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Cmd::List => match aerobot_launch::runs::list() {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("aerobot-launch: error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Check {
            scenario,
            out,
            urdf,
        } => match validate::check(&scenario, &out, &urdf) {
            Ok(s) => {
                println!(
                    "{}: ok ({} s, {:?}, {} motions, {} pushes, {} faults)",
                    scenario.display(),
                    s.duration,
                    s.clock,
                    s.motion.len(),
                    s.push.len(),
                    s.kill.len()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("aerobot-launch: error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Run {
            scenario,
            out,
            bin_dir,
            urdf,
            realtime,
            timeout,
            no_rt,
            live,
            live_rate_hz,
            plant,
            push_limits,
            plan_start,
        } => {
            install_signal_handlers();
            let bin_dir = bin_dir
                .or_else(|| {
                    std::env::current_exe()
                        .ok()
                        .and_then(|p| p.parent().map(|d| d.to_path_buf()))
                })
                .unwrap_or_else(|| PathBuf::from("target/release"));
            let opts = LaunchOptions {
                scenario,
                out,
                bin_dir,
                urdf,
                realtime,
                timeout,
                rt_defaults: !no_rt,
                live: live.map(|a| a.to_string()),
                live_rate_hz,
                plant,
                push_limits,
                plan_start,
            };
            match run(&opts) {
                Ok(report) => {
                    println!(
                        "{{\"run\": \"{}\", \"recording\": \"{}\", \"wall_s\": {:.2}, \"restarts\": {}, \"recorder\": {}, \"physics\": {}}}",
                        report.dir.display(),
                        report.recording.display(),
                        report.wall_s,
                        report.restarts,
                        report
                            .recorder_summary
                            .as_deref()
                            .map(str::trim)
                            .unwrap_or("null"),
                        report
                            .physics_summary
                            .as_deref()
                            .map(str::trim)
                            .unwrap_or("null")
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("aerobot-launch: error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}
