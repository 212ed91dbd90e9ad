//! Latency benchmarks of the Aerobot stack, run by `launch/bench.sh` through the
//! `aerobot-bench` binary:
//!
//! * [`transport`] — round trips of the real wire samples between two processes over iceoryx2
//!   (each `WaitStrategy` of `aerobot-transport`), against a Unix datagram socket with bincode
//!   (the baseline measured in the same run) and crossbeam channels between two threads, at
//!   1 kHz and flat out, on one core and on two.
//! * [`full_loop`] — the real process set under `aerobot-launch --realtime` with repeated
//!   improved-TSID stand/sit motions, in several real-time configurations; [`analysis`] turns
//!   the recording's time stamps into per-hop latencies, misses and tick lateness.
//!   [`loop_configs`] lists the configurations.
//! * [`floor`] — the same three-process chain with only each process's pure compute: the
//!   floor every configuration is compared with, in the same run.
//! * [`profile`] — `perf record`/`perf stat` of the loop processes: CPU per cycle by stage,
//!   system calls per cycle.
//! * [`lockstep`] — simulated seconds per wall second of deterministic runs.
//! * [`cpu_samples`] — the CPU time of a run's processes from `/proc`, misses attributed.
//! * [`kernel_trace`] — a kernel trace of a run: which misses a host stall explains.
//! * [`stall`] — stalls injected on the loop CPU: what one costs, and the recovery.
//! * [`report`] — `bench.json`, `report.md` and `latency.svg` (drawn by [`figure`]).
//!
//! Percentiles come from [`hdrhistogram`] histograms in ns ([`stats`]).

pub mod analysis;
pub mod codec;
pub mod cpu;
pub mod cpu_samples;
pub mod figure;
pub mod floor;
pub mod full_loop;
pub mod kernel_trace;
pub mod lockstep;
pub mod loop_configs;
pub mod profile;
pub mod report;
pub mod stall;
pub mod stats;
pub mod transport;

pub use analysis::{LoopHistograms, LoopStats, analyze_loop};
pub use codec::{BenchSample, SampleKind};
pub use full_loop::{
    LoopBenchOptions, LoopConfig, LoopResult, RtSpec, run_loop_config, standard_configs,
};
pub use report::{BenchReport, MachineInfo, ReportFiles, write_report};
pub use stats::LatencySummary;
pub use transport::{
    CaseResult, EchoArgs, Mechanism, Pacing, Placement, TransportBenchConfig, TransportReport,
    run_echo, run_transport_bench,
};
