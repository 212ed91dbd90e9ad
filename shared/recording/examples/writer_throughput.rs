//! Writer-thread throughput: how many samples per second `RecordingWriter` turns into
//! protobuf and lz4 MCAP, for the mix of the four 1 kHz topics (sensor, estimate, command,
//! controller status) plus, with a URDF, `/tf` and `/scene`; the wall time per 1 kHz tick and
//! the file size per simulated second.
//!
//! `cargo run --release -p aerobot-recording --example writer_throughput -- [TICKS] [URDF]`

use std::time::Instant;

use aerobot_msgs::{ActuatorCommand, ControllerStatus, SensorSample, StateEstimate};
use aerobot_recording::{RecordingWriter, RunDescription, Sample, read_recording};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let ticks: u64 = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 20_000,
    };
    let path = std::env::temp_dir().join(format!(
        "aerobot-writer-throughput-{}.mcap",
        std::process::id()
    ));
    let run = RunDescription {
        urdf: std::env::args()
            .nth(2)
            .map(std::fs::read_to_string)
            .transpose()?,
        ..Default::default()
    };
    let mut w = RecordingWriter::create_with(&path, &run)?;
    let start = Instant::now();
    let cpu0 = thread_cpu_ns();
    for seq in 1..=ticks {
        let t = seq as f64 * 1e-3;
        let header = aerobot_msgs::Header {
            seq,
            sim_time_ns: seq * 1_000_000,
            source_seq: seq.saturating_sub(1),
            wall_ns: 1_000_000_000 + seq * 1_000_017,
        };
        let mut s = SensorSample {
            header,
            ..Default::default()
        };
        let sitting = [
            0.0,
            0.1,
            0.52,
            0.0,
            -0.82,
            -2.09,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
        ];
        for (i, q) in s.q.iter_mut().enumerate() {
            *q = sitting[i] + 0.1 * (t * (i as f64 + 1.0)).sin();
        }
        s.v = s.q.map(|x| x * 0.5);
        s.contact_force = [299.5 + t.sin(), 1.0, 159.6];
        let e = StateEstimate {
            header,
            q: s.q,
            v: s.v,
            a: s.v.map(|x| x * 0.1),
            com: [-0.108, 0.532 + 0.01 * t.sin()],
            ..Default::default()
        };
        let c = ActuatorCommand {
            header,
            tau: [1.0, -49.6, 118.5 + t.cos(), 3.0, 0.1, 0.1],
            ..Default::default()
        };
        let st = ControllerStatus {
            header,
            solve_time_ns: 120_000 + seq % 1000,
            iterations: 9,
            com_error: [1e-3 * t.sin(); 2],
            q_desired: [0.1 * t.cos(); 9],
            ..Default::default()
        };
        w.write(&Sample::Sensor(s))?;
        w.write(&Sample::Estimate(e))?;
        w.write(&Sample::Command(c))?;
        w.write(&Sample::ControllerStatus(st))?;
    }
    let summary = w.finish()?;
    let elapsed = start.elapsed().as_secs_f64();
    let cpu_s = (thread_cpu_ns() - cpu0) as f64 * 1e-9;
    let bytes = std::fs::metadata(&path)?.len();
    let n = summary.total();
    let read_start = Instant::now();
    let rec = read_recording(&path)?;
    let read_s = read_start.elapsed().as_secs_f64();
    println!(
        "{{\"samples\": {n}, \"write_s\": {elapsed:.3}, \"samples_per_s\": {:.0}, \
         \"us_per_tick\": {:.2}, \"cpu_us_per_tick\": {:.2}, \"realtime_factor\": {:.1}, \"file_bytes\": {bytes}, \
         \"bytes_per_sim_s\": {:.0}, \"read_s\": {read_s:.3}, \"read_samples\": {}}}",
        n as f64 / elapsed,
        elapsed / ticks as f64 * 1e6,
        cpu_s / ticks as f64 * 1e6,
        ticks as f64 * 1e-3 / elapsed,
        bytes as f64 / (ticks as f64 * 1e-3),
        rec.total(),
    );
    std::fs::remove_file(&path)?;
    Ok(())
}

/// CPU time of this thread, ns (`/proc/thread-self/schedstat`'s first field: robust to the
/// machine's load, unlike the wall time); 0 where it is not available.
fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}
