//! A soak that loses nothing (issue 17): the real process set in realtime, stand/sit cycles
//! (TO), a 100 N hip push every 5 s (each from a live injector), the recorder on. While it
//! runs, every process's `VmRSS` (`/proc/<pid>/status`) and open descriptors
//! (`/proc/<pid>/fd`) are sampled once a second; afterwards the recording is read back.
//!
//! Passes when every topic's `seq` is contiguous in the recording (per publisher: a live
//! injector numbers its one sample 1), the recorder dropped nothing, every process's RSS grew
//! by at most 1 MB after the warm-up, and its descriptors are back to their warm-up count.
//!
//! `cargo test --release -p aerobot-tests --test soak` runs the quick soak (40 s, in CI);
//! `launch/soak.sh` the 10-minute one (`AEROBOT_SOAK_S=600`). `AEROBOT_SOAK_OUT=DIR` keeps the
//! run and writes the report there (`soak.json`, `soak.md`); without it a passing run's folder
//! is removed.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use aerobot_recording::{GapCounter, SeqEvent, Topic, read_recording};
use aerobot_tests::launch_run;

/// Largest RSS growth after the warm-up, kB (the 1 MB).
const RSS_GROWTH_LIMIT_KB: i64 = 1024;

/// One process's samples: `(seconds since start, VmRSS kB, open fds)`.
type Series = Vec<(f64, i64, i64)>;

fn soak_seconds() -> u32 {
    std::env::var("AEROBOT_SOAK_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40)
}

/// The scenario: realtime, stand/sit cycles, pushes every 5 s. The controller queues at most
/// 32 motions and they are all injected before the start, so a long soak cycles more slowly:
/// at most 30 motions in all.
fn scenario(duration: u32) -> String {
    let period = (f64::from(duration) / 15.0).max(20.0);
    let mut text = format!(
        "name = \"soak\"\ndescription = \"issue 17: stand/sit cycles and pushes, realtime\"\n\
         duration = {duration}.0\nclock = \"realtime\"\n[outputs]\ncsv = false\n"
    );
    let mut t = 1.0;
    while t + period / 2.0 < f64::from(duration) {
        for (dt, target) in [(0.0, "stand"), (period / 2.0, "sit")] {
            text.push_str(&format!(
                "\n[[motion]]\nat = {:.1}\ntarget = \"{target}\"\nmethod = \"to\"\n",
                t + dt
            ));
        }
        t += period;
    }
    let mut k = 0;
    let mut at = 3.0;
    while at + 0.2 < f64::from(duration) {
        let fx = if k % 2 == 0 { 100.0 } else { -100.0 };
        text.push_str(&format!(
            "\n[[push]]\nat = {at:.1}\nfx = {fx:.1}\nduration = 0.1\nlive = true\n"
        ));
        k += 1;
        at += 5.0;
    }
    text
}

/// The stack's processes below `launcher` (and the launcher itself), by name. Short-lived
/// injectors (`aerobot-disturb`, `aerobot-ctl`) are left out.
fn stack_pids(launcher: u32) -> BTreeMap<String, u32> {
    let mut out = BTreeMap::from([("aerobot-launch".to_string(), launcher)]);
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let Some(close) = stat.rfind(')') else {
            continue;
        };
        let comm = stat[stat.find('(').map_or(0, |i| i + 1)..close].to_string();
        let ppid: Option<u32> = stat[close + 1..]
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok());
        if ppid == Some(launcher) && !matches!(comm.as_str(), "aerobot-disturb" | "aerobot-ctl") {
            out.insert(comm, pid);
        }
    }
    out
}

fn rss_kb(pid: u32) -> Option<i64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

fn fd_count(pid: u32) -> Option<i64> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as i64)
}

fn median(mut v: Vec<i64>) -> i64 {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

/// One process's verdict: RSS and fds at the warm-up (medians over 5 s after it) and at the
/// end (over the last 5 s sampled).
#[derive(Debug)]
struct Verdict {
    process: String,
    samples: usize,
    rss_warm_kb: i64,
    rss_end_kb: i64,
    rss_max_kb: i64,
    fd_warm: i64,
    fd_end: i64,
    fd_max: i64,
}

impl Verdict {
    fn rss_growth_kb(&self) -> i64 {
        self.rss_end_kb - self.rss_warm_kb
    }
    fn ok(&self) -> bool {
        self.rss_growth_kb() <= RSS_GROWTH_LIMIT_KB && self.fd_end <= self.fd_warm
    }
}

fn verdict(process: &str, s: &Series, warm_up: f64) -> Option<Verdict> {
    let after: Vec<&(f64, i64, i64)> = s.iter().filter(|x| x.0 >= warm_up).collect();
    if after.len() < 10 {
        return None;
    }
    let warm = &after[..5];
    let end = &after[after.len() - 5..];
    Some(Verdict {
        process: process.to_string(),
        samples: s.len(),
        rss_warm_kb: median(warm.iter().map(|x| x.1).collect()),
        rss_end_kb: median(end.iter().map(|x| x.1).collect()),
        rss_max_kb: after.iter().map(|x| x.1).max().unwrap_or(0),
        fd_warm: median(warm.iter().map(|x| x.2).collect()),
        fd_end: end.iter().map(|x| x.2).min().unwrap_or(0),
        fd_max: after.iter().map(|x| x.2).max().unwrap_or(0),
    })
}

/// Every topic's gaps in the recording, per publisher (heartbeats by process).
fn seq_gaps(recording: &Path) -> (BTreeMap<&'static str, (u64, u64)>, u64) {
    let rec = read_recording(recording).expect("the soak's recording reads back");
    let mut gaps = GapCounter::new();
    let mut found: BTreeMap<&'static str, (u64, u64)> = BTreeMap::new();
    let mut note = |topic: Topic, stream: usize, seq: u64| {
        let e = found.entry(topic.name()).or_default();
        e.0 += 1;
        if let SeqEvent::Gap { missing } = gaps.observe(topic, stream, seq) {
            e.1 += missing.max(1);
        }
    };
    for s in &rec.sensor {
        note(Topic::Sensor, 0, s.header.seq);
    }
    for s in &rec.estimate {
        note(Topic::Estimate, 0, s.header.seq);
    }
    for s in &rec.command {
        note(Topic::Command, 0, s.header.seq);
    }
    for s in &rec.controller_status {
        note(Topic::ControllerStatus, 0, s.header.seq);
    }
    for s in &rec.heartbeat {
        note(Topic::Heartbeat, s.process as usize, s.header.seq);
    }
    for s in &rec.plan_request {
        note(Topic::PlanRequest, 0, s.header.seq);
    }
    for s in &rec.plan {
        note(Topic::Plan, 0, s.header.seq);
    }
    // Each push and each motion comes from an injector of its own (one publisher, one
    // sample): its seq is 1.
    let mut single = |topic: Topic, seqs: Vec<u64>| {
        let e = found.entry(topic.name()).or_default();
        e.0 += seqs.len() as u64;
        e.1 += seqs.iter().filter(|&&s| s != 1).count() as u64;
    };
    single(
        Topic::Disturbance,
        rec.disturbance.iter().map(|s| s.header.seq).collect(),
    );
    single(
        Topic::Motion,
        rec.motion.iter().map(|s| s.header.seq).collect(),
    );
    (found, rec.disturbance.len() as u64)
}

fn report(out: &Path, duration: u32, verdicts: &[Verdict], topics: &BTreeMap<&str, (u64, u64)>) {
    let mut json = format!("{{\"duration_s\": {duration}, \"processes\": [");
    let mut md = format!(
        "# Soak ({duration} s realtime)\n\n| process | samples | RSS at warm-up (kB) | at end | growth | max | fds at warm-up | at end | max | ok |\n|---|--:|--:|--:|--:|--:|--:|--:|--:|---|\n"
    );
    for (i, v) in verdicts.iter().enumerate() {
        let _ = write!(
            json,
            "{}{{\"process\": \"{}\", \"samples\": {}, \"rss_warm_kb\": {}, \"rss_end_kb\": {}, \"rss_max_kb\": {}, \"fd_warm\": {}, \"fd_end\": {}, \"fd_max\": {}, \"ok\": {}}}",
            if i > 0 { ", " } else { "" },
            v.process,
            v.samples,
            v.rss_warm_kb,
            v.rss_end_kb,
            v.rss_max_kb,
            v.fd_warm,
            v.fd_end,
            v.fd_max,
            v.ok()
        );
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:+} | {} | {} | {} | {} | {} |",
            v.process,
            v.samples,
            v.rss_warm_kb,
            v.rss_end_kb,
            v.rss_growth_kb(),
            v.rss_max_kb,
            v.fd_warm,
            v.fd_end,
            v.fd_max,
            if v.ok() { "✓" } else { "✗" }
        );
    }
    json.push_str("], \"topics\": {");
    md.push_str("\n| topic | samples | seq gaps |\n|---|--:|--:|\n");
    for (i, (t, (n, g))) in topics.iter().enumerate() {
        let _ = write!(
            json,
            "{}\"{t}\": {{\"samples\": {n}, \"gaps\": {g}}}",
            if i > 0 { ", " } else { "" }
        );
        let _ = writeln!(md, "| {t} | {n} | {g} |");
    }
    json.push_str("}}\n");
    std::fs::write(out.join("soak.json"), json).unwrap();
    std::fs::write(out.join("soak.md"), md).unwrap();
}

#[test]
fn a_realtime_soak_loses_no_sample_and_grows_no_memory_or_descriptors() {
    let duration = soak_seconds();
    let keep = std::env::var_os("AEROBOT_SOAK_OUT").map(PathBuf::from);
    let out = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("aerobot-soak-{}", std::process::id()))
    });
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("soak.toml");
    std::fs::write(&file, scenario(duration)).unwrap();
    let log = std::fs::File::create(out.join("launch.log")).unwrap();
    let mut child = launch_run(&file, &out)
        .args(["--timeout", &(duration + 120).to_string()])
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .expect("launcher starts");
    let start = Instant::now();
    let mut series: BTreeMap<String, Series> = BTreeMap::new();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        let t = start.elapsed().as_secs_f64();
        for (name, pid) in stack_pids(child.id()) {
            if let (Some(rss), Some(fds)) = (rss_kb(pid), fd_count(pid)) {
                series.entry(name).or_default().push((t, rss, fds));
            }
        }
        std::thread::sleep(Duration::from_secs(1));
    };
    assert!(
        status.success(),
        "the soak run failed: {status} (see {})",
        out.join("launch.log").display()
    );

    // Warm-up: the start, the first stand-up and sit-down (the first plans, the recorder's
    // buffers), then RSS is compared over the rest. 1/4 of the run, 10–60 s.
    let warm_up = (f64::from(duration) / 4.0).clamp(10.0, 60.0);
    let verdicts: Vec<Verdict> = series
        .iter()
        // Sampled while it ran: drop the shutdown's last samples (the run ends 1 s early).
        .filter_map(|(name, s)| {
            let until = f64::from(duration) - 2.0;
            let s: Series = s.iter().copied().filter(|x| x.0 <= until).collect();
            verdict(name, &s, warm_up)
        })
        .collect();
    let (topics, pushes) = seq_gaps(&out.join("soak/recording.mcap"));
    report(&out, duration, &verdicts, &topics);

    let names: Vec<&str> = verdicts.iter().map(|v| v.process.as_str()).collect();
    for p in [
        "aerobot-launch",
        "aerobot-physics",
        "aerobot-estimat",
        "aerobot-control",
        "aerobot-planner",
        "aerobot-record",
    ] {
        assert!(
            names.iter().any(|n| n.starts_with(p)),
            "{p} was not sampled: {names:?}"
        );
    }
    let bad: Vec<&Verdict> = verdicts.iter().filter(|v| !v.ok()).collect();
    assert!(
        bad.is_empty(),
        "RSS grew by more than {RSS_GROWTH_LIMIT_KB} kB or descriptors did not return: {bad:#?} \
         (report in {})",
        out.join("soak.md").display()
    );
    let gappy: Vec<_> = topics.iter().filter(|(_, (_, g))| *g > 0).collect();
    assert!(gappy.is_empty(), "seq gaps in the recording: {gappy:?}");
    let expected_pushes = scenario(duration).matches("[[push]]").count() as u64;
    assert_eq!(pushes, expected_pushes, "pushes recorded");
    assert!(
        topics["aerobot/sensor"].0 >= u64::from(duration) * 1000 - 100,
        "{} sensor samples in {duration} s",
        topics["aerobot/sensor"].0
    );
    eprintln!(
        "{}",
        std::fs::read_to_string(out.join("soak.md")).unwrap_or_default()
    );
    if keep.is_none() {
        std::fs::remove_dir_all(&out).unwrap();
    }
}
