//! `aerobot-bench`: the latency benchmarks (see the crate docs and `launch/bench.sh`).
//!
//! - `aerobot-bench all [--quick] [--out DIR] [--duration S] [--soak S] [--profile S] ...` —
//!   transport, full loop and lockstep throughput, one report.
//! - `aerobot-bench transport [--quick] [--out DIR] ...` — the transport micro-benchmark only.
//! - `aerobot-bench loop [--quick] [--out DIR] [--duration S] [--configs a,b] ...` — the full
//!   loop only (with its floor, `--profile S` for the perf breakdown).
//! - `aerobot-bench lockstep [--scenarios a.toml,b.toml] [--repeat N]` — lockstep throughput.
//! - `aerobot-bench echo ...`, `aerobot-bench floor-node ...` — the transport benchmark's echo
//!   peer and the floor chain's processes (internal).
//!
//! Exit status: 0 done, 1 a benchmark failed, 2 invalid arguments.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use aerobot_benches::codec::SampleKind;
use aerobot_benches::full_loop::{
    LoopBenchOptions, launcher_has_rt_table, run_loop_config, standard_configs,
};
use aerobot_benches::report::{BenchReport, MachineInfo, write_report};
use aerobot_benches::stats::us;
use aerobot_benches::transport::{
    EchoArgs, Mechanism, Pacing, Placement, TransportBenchConfig, run_echo, run_transport_bench,
};
use clap::{Args, Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "aerobot-bench",
    version,
    about = "Aerobot latency benchmarks (transport round trips, full 1 kHz loop)"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Transport micro-benchmark and full loop, one report.
    All {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        transport: TransportOpts,
        #[command(flatten)]
        full: LoopOpts,
        #[command(flatten)]
        lockstep: LockstepOpts,
    },
    /// Lockstep throughput only: simulated seconds per wall second of deterministic runs.
    Lockstep {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        lockstep: LockstepOpts,
    },
    /// Transport micro-benchmark only.
    Transport {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        transport: TransportOpts,
    },
    /// Full loop only.
    Loop {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        full: LoopOpts,
    },
    /// Reads a stack run's misses against a kernel trace of it (`loop --kernel-trace` keeps
    /// the lines around each miss, `kernel-trace-misses.txt`, in the run's folder).
    TraceMisses {
        /// The run's folder (`<out>/loop/bench-<config>`, with `recording.mcap`).
        #[arg(long)]
        run: PathBuf,
        /// The trace (text, `trace_clock` = `mono`; default: the run's
        /// `kernel-trace-misses.txt`).
        #[arg(long)]
        trace: Option<PathBuf>,
    },
    /// One process of the full loop's floor chain (started by `loop`).
    #[command(hide = true)]
    FloorNode(aerobot_benches::floor::FloorNodeArgs),
    /// Echo peer of the transport benchmark (started by it).
    #[command(hide = true)]
    Echo {
        #[arg(long, value_enum)]
        mechanism: Mechanism,
        #[arg(long, value_enum)]
        sample: SampleKind,
        #[arg(long)]
        cpu: usize,
        #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
        fifo: Option<i32>,
        #[arg(long, default_value_t = 200)]
        spin_us: u64,
        #[arg(long)]
        socket_dir: PathBuf,
    },
}

#[derive(Debug, Args)]
struct Common {
    /// Output folder of the report (bench.json, report.md, latency.svg) and the runs.
    #[arg(long, default_value = "results/bench")]
    out: PathBuf,
    /// Short variant that checks the machinery (a few seconds per case), not the numbers.
    #[arg(long)]
    quick: bool,
}

#[derive(Debug, Args)]
struct TransportOpts {
    /// Seconds of each 1 kHz case (default 5; --quick 0.2).
    #[arg(long)]
    paced_s: Option<f64>,
    /// Round trips of each flat-out case (default 20000; --quick 500).
    #[arg(long)]
    flat: Option<u64>,
    /// Mechanisms (default all).
    #[arg(long, value_enum, value_delimiter = ',')]
    mechanisms: Vec<Mechanism>,
    /// Sample types (default all; --quick: sensor, command).
    #[arg(long, value_enum, value_delimiter = ',')]
    samples: Vec<SampleKind>,
    /// Pacings (default both).
    #[arg(long, value_enum, value_delimiter = ',')]
    pacings: Vec<Pacing>,
    /// Placements (default both).
    #[arg(long, value_enum, value_delimiter = ',')]
    placements: Vec<Placement>,
    /// Both ends under SCHED_FIFO at this priority.
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    transport_fifo: Option<i32>,
}

#[derive(Debug, Args)]
struct LockstepOpts {
    /// Lockstep scenarios to time (default: tsid-slow, to, improved-slow-push).
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<PathBuf>,
    /// Runs of each scenario (default 5; --quick 1); the report gives the median.
    #[arg(long)]
    repeat: Option<usize>,
    /// Folder of the aerobot-* binaries (default: this binary's folder).
    #[arg(long = "lockstep-bin-dir")]
    bin_dir: Option<PathBuf>,
}

fn run_lockstep(common: &Common, l: &LockstepOpts, report: &mut BenchReport) -> Result<(), String> {
    let bin_dir = match &l.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(|d| d.to_path_buf()))
            .ok_or("cannot find this executable's folder; pass --lockstep-bin-dir")?,
    };
    let scenarios: Vec<PathBuf> = if l.scenarios.is_empty() {
        aerobot_benches::lockstep::DEFAULT_SCENARIOS
            .iter()
            .map(PathBuf::from)
            .collect()
    } else {
        l.scenarios.clone()
    };
    for s in &scenarios {
        if !s.is_file() {
            return Err(format!(
                "--scenarios {}: no such scenario file",
                s.display()
            ));
        }
    }
    let repeat = l.repeat.unwrap_or(if common.quick { 1 } else { 5 });
    if !(1..=100).contains(&repeat) {
        return Err(format!("--repeat {repeat}: expected 1..=100"));
    }
    let out = common.out.join("lockstep");
    eprintln!(
        "== lockstep throughput: {} scenarios x {repeat}",
        scenarios.len()
    );
    for s in &scenarios {
        for _ in 0..repeat {
            match aerobot_benches::lockstep::time_scenario(&bin_dir, s, &out) {
                Ok(r) => {
                    eprintln!(
                        "   {:<40} stepping {:5.1}x real time ({:6.1} µs/tick), whole run {:4.1}x",
                        s.display(),
                        r.stepping_speed(),
                        r.us_per_tick(),
                        r.total_speed()
                    );
                    report.lockstep.push(r);
                }
                Err(e) => {
                    eprintln!("   {}: FAILED: {e}", s.display());
                    report
                        .failures
                        .push((s.display().to_string(), e.to_string()));
                }
            }
        }
    }
    Ok(())
}

#[derive(Debug, Args)]
struct LoopOpts {
    /// Wall seconds of each full-loop configuration (default 60; --quick 3).
    #[arg(long)]
    duration: Option<f64>,
    /// Configurations to run (default all; --quick: floor, default, none).
    #[arg(long, value_delimiter = ',')]
    configs: Vec<String>,
    /// After the configurations, run this one for --soak seconds (the zero-miss goal).
    #[arg(long, default_value = "default")]
    soak_config: String,
    /// Length of the soak run, s (0: none; default none).
    #[arg(long, default_value_t = 0.0)]
    soak: f64,
    /// After the configurations, run each of --profile-configs once more with `perf record`
    /// on the loop processes for this long (s; 0: no breakdown), for the report's "where the
    /// CPU goes" table. Kept apart so that profiling never disturbs the measured runs.
    #[arg(long, default_value_t = 0.0)]
    profile: f64,
    /// Configurations to profile.
    #[arg(long, value_delimiter = ',', default_value = "floor,default")]
    profile_configs: Vec<String>,
    /// Record a kernel trace (tracefs; root) of the soak run and read each of its misses
    /// against it: the report then says which misses a host stall explains (the loop CPU dark
    /// while it owed the loop work). Costs the loop a few µs per cycle.
    #[arg(long)]
    kernel_trace: bool,
    /// Inject stalls of this many ms (0 < MS ≤ 50) on the loop CPU in every run: a thread at
    /// SCHED_FIFO 99 spins there (root), as the host stops the virtual CPU. The report then
    /// says how many misses each stall costs, which of them it explains and how long the loop
    /// takes to recover; the goals are not judged on such runs.
    #[arg(long)]
    inject_stall_ms: Option<f64>,
    /// Mean interval between injected stalls, s (each drawn in 0.5–1.5 × this).
    #[arg(long, default_value_t = 1.0)]
    inject_every_s: f64,
    /// Folder of the aerobot-* binaries (default: this binary's folder).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Template scenario.
    #[arg(long, default_value = "launch/bench/standsit.toml")]
    template: PathBuf,
    /// Robot description.
    #[arg(long, default_value = "launch/aerobot.urdf")]
    urdf: PathBuf,
}

fn bad_args(msg: String) -> ExitCode {
    eprintln!("aerobot-bench: error: {msg}");
    ExitCode::from(2)
}

fn transport_config(common: &Common, t: &TransportOpts) -> Result<TransportBenchConfig, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let paced = t.paced_s.unwrap_or(if common.quick { 0.2 } else { 5.0 });
    if !(paced.is_finite() && paced > 0.0 && paced <= 600.0) {
        return Err(format!("--paced-s {paced}: expected seconds in (0, 600]"));
    }
    let flat = t.flat.unwrap_or(if common.quick { 500 } else { 20_000 });
    if flat == 0 {
        return Err("--flat 0: expected at least 1 round trip".into());
    }
    let mut cfg = TransportBenchConfig::new(exe, Duration::from_secs_f64(paced), flat);
    if common.quick {
        cfg.flat_max_duration = Duration::from_millis(300);
        cfg.warmup = 20;
        cfg.samples = vec![SampleKind::Sensor, SampleKind::Command];
    }
    if !t.mechanisms.is_empty() {
        cfg.mechanisms = t.mechanisms.clone();
    }
    if !t.samples.is_empty() {
        cfg.samples = t.samples.clone();
    }
    if !t.pacings.is_empty() {
        cfg.pacings = t.pacings.clone();
    }
    if !t.placements.is_empty() {
        cfg.placements = t.placements.clone();
    }
    cfg.fifo = t.transport_fifo;
    if aerobot_benches::cpu::online_cpus() < 2 {
        cfg.same_cpu = 0;
        cfg.split_cpus = (0, 0);
    }
    Ok(cfg)
}

fn run_transport(
    common: &Common,
    t: &TransportOpts,
    report: &mut BenchReport,
) -> Result<(), String> {
    let cfg = transport_config(common, t)?;
    eprintln!(
        "== transport: {} mechanisms x {} samples x {} pacings x {} placements",
        cfg.mechanisms.len(),
        cfg.samples.len(),
        cfg.pacings.len(),
        cfg.placements.len()
    );
    let r = run_transport_bench(&cfg, |c| {
        if let Some(why) = &c.skipped {
            eprintln!(
                "   {:<17} {:<8} {:<11} {:<11} skipped: {why}",
                c.sample.name(),
                c.pacing.name(),
                c.placement.name(),
                c.mechanism.name()
            );
        } else {
            eprintln!(
                "   {:<17} {:<8} {:<11} {:<11} rtt p50 {:>8} p99 {:>8} max {:>9} µs  one-way p50 {:>7} µs  n {} lost {}",
                c.sample.name(),
                c.pacing.name(),
                c.placement.name(),
                c.mechanism.name(),
                us(c.round_trip.p50_ns),
                us(c.round_trip.p99_ns),
                us(c.round_trip.max_ns),
                us(c.one_way.p50_ns),
                c.round_trip.count,
                c.lost
            );
        }
    })
    .map_err(|e| format!("transport benchmark: {e}"))?;
    report.transport = Some(r);
    Ok(())
}

fn run_loops(common: &Common, l: &LoopOpts, report: &mut BenchReport) -> Result<(), String> {
    let duration = l.duration.unwrap_or(if common.quick { 3.0 } else { 60.0 });
    let bin_dir = match &l.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(|d| d.to_path_buf()))
            .ok_or("cannot find this executable's folder; pass --bin-dir")?,
    };
    let all = standard_configs();
    let names: Vec<String> = if !l.configs.is_empty() {
        l.configs.clone()
    } else if common.quick {
        vec!["floor".into(), "default".into(), "none".into()]
    } else {
        all.iter().map(|c| c.name.clone()).collect()
    };
    let mut chosen = Vec::new();
    for n in &names {
        match all.iter().find(|c| &c.name == n) {
            Some(c) => chosen.push(c.clone()),
            None => {
                return Err(format!(
                    "--configs {n}: expected one of {}",
                    all.iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
        }
    }
    let mut profiled = Vec::new();
    if l.profile > 0.0 {
        for n in &l.profile_configs {
            match all.iter().find(|c| &c.name == n) {
                Some(c) => profiled.push(c.clone()),
                None => return Err(format!("--profile-configs {n}: unknown configuration")),
            }
        }
    }
    let soak = if l.soak > 0.0 {
        match all.iter().find(|c| c.name == l.soak_config) {
            Some(c) => Some(c.clone()),
            None => {
                return Err(format!(
                    "--soak-config {}: unknown configuration",
                    l.soak_config
                ));
            }
        }
    } else {
        None
    };
    std::fs::create_dir_all(&common.out).map_err(|e| format!("{}: {e}", common.out.display()))?;
    let stalls = match l.inject_stall_ms {
        None => None,
        Some(ms) => {
            if !(ms.is_finite() && ms > 0.0 && ms <= 50.0) {
                return Err(format!("--inject-stall-ms {ms}: expected ms in (0, 50]"));
            }
            if !(l.inject_every_s.is_finite() && l.inject_every_s > 0.0 && l.inject_every_s <= 60.0)
            {
                return Err(format!(
                    "--inject-every-s {}: expected seconds in (0, 60]",
                    l.inject_every_s
                ));
            }
            let plan = aerobot_benches::stall::StallPlan {
                stall: Duration::from_secs_f64(ms * 1e-3),
                every: Duration::from_secs_f64(l.inject_every_s),
            };
            plan.validate()
                .map_err(|e| format!("--inject-stall-ms / --inject-every-s: {e}"))?;
            Some(plan)
        }
    };
    let rt_table = launcher_has_rt_table(&bin_dir, &common.out);
    eprintln!(
        "== full loop: {} configurations x {duration} s; per-process settings via {}",
        chosen.len(),
        if rt_table {
            "[rt.*] scenario tables"
        } else {
            "AEROBOT_RT_<PROCESS> (the launcher has no [rt.*] yet)"
        }
    );
    let opts = LoopBenchOptions {
        bin_dir,
        out: common.out.clone(),
        template: l.template.clone(),
        urdf: l.urdf.clone(),
        duration_s: duration,
        profile_s: None,
        kernel_trace: false,
        stalls,
    };
    #[derive(PartialEq)]
    enum Kind {
        Measured,
        Soak,
        Profile,
    }
    let mut runs: Vec<(aerobot_benches::LoopConfig, f64, Kind)> = chosen
        .into_iter()
        .map(|c| (c, duration, Kind::Measured))
        .collect();
    if let Some(c) = soak {
        runs.push((c, l.soak, Kind::Soak));
    }
    let profile_len = l.profile + aerobot_benches::full_loop::PROFILE_START_S + 2.0;
    for mut c in profiled {
        c.name = format!("{}-profile", c.name);
        runs.push((c, profile_len, Kind::Profile));
    }
    for (cfg, d, kind) in runs {
        let o = LoopBenchOptions {
            duration_s: d,
            profile_s: (kind == Kind::Profile).then_some(l.profile),
            kernel_trace: kind == Kind::Soak && l.kernel_trace,
            ..opts.clone()
        };
        eprintln!(
            "   {} ({d} s){} ...",
            cfg.name,
            match kind {
                Kind::Measured => "",
                Kind::Soak => " [soak]",
                Kind::Profile => " [perf profile]",
            }
        );
        match run_loop_config(&o, &cfg, rt_table) {
            Ok(r) => {
                let s = &r.stats;
                eprintln!(
                    "   {:<16} e2e p50 {:>7} p99 {:>7} p99.9 {:>7} max {:>8} µs  misses {}  lateness p99 {} µs  loop CPU {:.1} %",
                    cfg.name,
                    us(s.sensor_to_command.p50_ns),
                    us(s.sensor_to_command.p99_ns),
                    us(s.sensor_to_command.p999_ns),
                    us(s.sensor_to_command.max_ns),
                    s.physics_missed,
                    us(s.tick_lateness.p99_ns),
                    r.loop_cpu_percent
                );
                for w in &r.rt_warnings {
                    eprintln!("     warning: {w}");
                }
                match kind {
                    Kind::Measured => report.loops.push(r),
                    Kind::Soak => report.soak = Some(r),
                    Kind::Profile => report.profiles.push(r),
                }
            }
            Err(e) => {
                eprintln!("   {}: FAILED: {e}", cfg.name);
                report.failures.push((cfg.name.clone(), e.to_string()));
            }
        }
    }
    Ok(())
}

fn finish(common: &Common, mut report: BenchReport) -> ExitCode {
    report.machine.finish();
    match write_report(&report, &common.out) {
        Ok(files) => {
            println!(
                "{{\"json\": \"{}\", \"markdown\": \"{}\", \"figure\": \"{}\", \"failures\": {}}}",
                files.json.display(),
                files.markdown.display(),
                files.figure.display(),
                report.failures.len()
            );
            if report.failures.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            eprintln!("aerobot-bench: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    aerobot_process::init_tracing();
    let _rt = aerobot_process::apply_rt_from_env("bench");
    let mut report = BenchReport {
        machine: MachineInfo::now(),
        ..BenchReport::default()
    };
    match cli.command {
        Cmd::TraceMisses { run, trace } => {
            let trace = trace.unwrap_or_else(|| run.join("kernel-trace-misses.txt"));
            match aerobot_benches::full_loop::trace_misses(&run, &trace) {
                Ok(t) => {
                    use std::io::Write as _;
                    let mut out = std::io::stdout().lock();
                    let _ = writeln!(
                        out,
                        "{} misses of the running loop, {} explained by a host stall, {} outside the trace; {} with a loop process preempted before their deadline ({} by a task outside the loop); {} preemptions of a loop process in the running loop ({} by a task outside the loop{}); {} dark stretches, {:.1} ms, the longest {:.0} µs; {} waits behind an unpreempted task, the longest {:.0} µs",
                        t.misses,
                        t.host_stall,
                        t.untraced,
                        t.preempted,
                        t.preempted_by_other,
                        t.preemptions.0,
                        t.preemptions.1,
                        t.preemptors_list(),
                        t.dark_count,
                        t.dark_total_ms,
                        t.dark_max_us,
                        t.behind_count,
                        t.behind_max_us
                    );
                    for m in &t.by_miss {
                        let _ = writeln!(
                            out,
                            "  tick {} at {:.6} s: answer {} µs after its tick, dark {:.0} µs{}{}",
                            m.seq,
                            m.sensor_wall_ns as f64 * 1e-9,
                            m.answer_us.map_or("–".into(), |a| format!("{a:.0}")),
                            m.dark_us,
                            m.mark(),
                            m.preempted_mark()
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("aerobot-bench trace-misses: error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::FloorNode(args) => match aerobot_benches::floor::run_floor_node(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("aerobot-bench floor-node: error: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::Echo {
            mechanism,
            sample,
            cpu,
            fifo,
            spin_us,
            socket_dir,
        } => {
            let args = EchoArgs {
                mechanism,
                sample,
                cpu,
                fifo,
                spin: Duration::from_micros(spin_us),
                socket_dir,
            };
            match run_echo(&args) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("aerobot-bench echo: error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::Transport { common, transport } => {
            if let Err(e) = run_transport(&common, &transport, &mut report) {
                return exit_for(e);
            }
            finish(&common, report)
        }
        Cmd::Loop { common, full } => {
            if let Err(e) = run_loops(&common, &full, &mut report) {
                return exit_for(e);
            }
            finish(&common, report)
        }
        Cmd::Lockstep { common, lockstep } => {
            if let Err(e) = run_lockstep(&common, &lockstep, &mut report) {
                return exit_for(e);
            }
            finish(&common, report)
        }
        Cmd::All {
            common,
            transport,
            full,
            lockstep,
        } => {
            if let Err(e) = run_transport(&common, &transport, &mut report) {
                return exit_for(e);
            }
            if let Err(e) = run_loops(&common, &full, &mut report) {
                return exit_for(e);
            }
            if let Err(e) = run_lockstep(&common, &lockstep, &mut report) {
                return exit_for(e);
            }
            finish(&common, report)
        }
    }
}

/// Exit status of a failed part: 2 for invalid arguments (their messages start with the
/// option, `--...`), 1 otherwise.
fn exit_for(e: String) -> ExitCode {
    if e.starts_with("--") {
        bad_args(e)
    } else {
        fail(e)
    }
}

fn fail(e: String) -> ExitCode {
    eprintln!("aerobot-bench: error: {e}");
    ExitCode::FAILURE
}
