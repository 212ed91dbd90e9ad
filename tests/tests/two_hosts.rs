//! Issue 18, "two hosts, tested on one": two stack instances, each with its own iceoryx2 root,
//! prefix and run registry (standing in for two machines), each with its `aerobot-bridge`,
//! linked by Zenoh over loopback (B's bridge connects to A's). From "host B" the test commands
//! a stand-up (`aerobot-ctl --remote`) and a push (`aerobot-disturb --remote`) on A, receives
//! A's estimates through Zenoh (counting forwarded-seq loss and latency), sends a malformed
//! payload and a 1 kHz flood, and checks in A's recording that the stand-up and the push
//! happened, once each, and that B saw none of it.
//!
//! Needs the release binaries next to this test's executable (`cargo test --workspace
//! --release` builds them first).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use aerobot_recording::read_recording;
use aerobot_remote::ZenohSettings;
use aerobot_remote::zenoh::Wait;
use aerobot_tests::{bin_dir, launch_run, repo_root};
use aerobot_transport::{ENV_ROOT, SHM_DIR, leftovers_in, monotonic_ns, run_prefix};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const DURATION_S: f64 = 10.0;

struct Host {
    root: PathBuf,
    runs: PathBuf,
    out: PathBuf,
}

impl Host {
    fn new(base: &Path, tag: &str) -> Host {
        let h = Host {
            root: base.join(format!("iox-{tag}")),
            runs: base.join(format!("runs-{tag}")),
            out: base.join(format!("out-{tag}")),
        };
        std::fs::create_dir_all(&h.out).unwrap();
        h
    }

    fn launch(&self, name: &str, bridge: &str) -> Child {
        let file = self.out.join(format!("{name}.toml"));
        std::fs::write(
            &file,
            format!(
                "name = \"{name}\"\nduration = {DURATION_S}\nclock = \"realtime\"\nstart_pose = \"sitting\"\n\n[bridge]\n{bridge}\n"
            ),
        )
        .unwrap();
        launch_run(&file, &self.out)
            .args(["--no-rt", "--timeout", "90"])
            .env(ENV_ROOT, &self.root)
            .env(aerobot_runs::ENV_RUNS_DIR, &self.runs)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("launcher runs")
    }

    fn wait_up(&self, name: &str) {
        let ready = self.out.join(name).join(".ready");
        let end = Instant::now() + Duration::from_secs(60);
        while !(ready.join("go").exists() && ready.join("bridge").exists()) {
            assert!(Instant::now() < end, "{name} did not come up");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn tool(&self, name: &str, args: &[&str]) -> Output {
        Command::new(bin_dir().join(name))
            .current_dir(repo_root())
            .env(ENV_ROOT, &self.root)
            .env(aerobot_runs::ENV_RUNS_DIR, &self.runs)
            .args(args)
            .output()
            .expect("tool runs")
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// One query on `key` with `payload`; the answer (`Ok`) or error reply (`Err`).
fn query(
    session: &aerobot_remote::zenoh::Session,
    key: &str,
    payload: Vec<u8>,
) -> Result<String, String> {
    let replies = session
        .get(key)
        .payload(payload)
        .timeout(Duration::from_secs(2))
        .wait()
        .unwrap();
    match replies.recv() {
        Ok(r) => match r.result() {
            Ok(s) => Ok(String::from_utf8_lossy(&s.payload().to_bytes()).into()),
            Err(e) => Err(String::from_utf8_lossy(&e.payload().to_bytes()).into()),
        },
        Err(_) => Err("no answer".into()),
    }
}

#[test]
fn host_b_commands_host_a_through_zenoh_and_receives_its_estimates() {
    let base = std::env::temp_dir().join(format!("aerobot-2h-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let (a, b) = (Host::new(&base, "a"), Host::new(&base, "b"));
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let launcher_a = a.launch("host-a", &format!("listen = [\"{endpoint}\"]"));
    a.wait_up("host-a");
    let launcher_b = b.launch(
        "host-b",
        &format!("connect = [\"{endpoint}\"]\naccept = []"),
    );
    b.wait_up("host-b");
    let (pid_a, pid_b) = (launcher_a.id(), launcher_b.id());

    // Host B's view of A's estimates: (bridge_seq, age on arrival in us), stamped in Zenoh's
    // callback. The age runs from the estimator's publication (header.wall_ns, the same
    // monotonic clock here) and includes up to one bridge period of waiting for the poll.
    let session = ZenohSettings::connect_to(&endpoint).open().unwrap();
    let received = std::sync::Arc::new(std::sync::Mutex::new(Vec::<(u64, f64)>::new()));
    let sink = received.clone();
    let _estimates = session
        .declare_subscriber("aerobot/host-a/estimate")
        .callback(move |s| {
            let now = monotonic_ns();
            if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&s.payload().to_bytes()) {
                let seq = v["bridge_seq"].as_u64().unwrap_or(0);
                let wall = v["sample"]["header"]["wall_ns"].as_u64().unwrap_or(0);
                sink.lock()
                    .unwrap()
                    .push((seq, now.saturating_sub(wall) as f64 * 1e-3));
            }
        })
        .wait()
        .unwrap();

    let stand = b.tool(
        "aerobot-ctl",
        &[
            "--remote",
            &endpoint,
            "--run",
            "host-a",
            "stand",
            "--connect-timeout",
            "5",
        ],
    );
    assert!(stand.status.success(), "stand: {}", text(&stand));
    assert!(
        text(&stand).contains("accepted: motion"),
        "{}",
        text(&stand)
    );
    let push = b.tool(
        "aerobot-disturb",
        &[
            "--remote",
            &endpoint,
            "--run",
            "host-a",
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "80",
            "--duration",
            "0.2",
            "--connect-timeout-s",
            "5",
        ],
    );
    assert!(push.status.success(), "push: {}", text(&push));
    assert!(text(&push).contains("accepted: push"), "{}", text(&push));
    // A push over the interlock, asked remotely: refused by the bridge with the local reason.
    let over = b.tool(
        "aerobot-disturb",
        &[
            "--remote",
            &endpoint,
            "--run",
            "host-a",
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "900",
            "--fz",
            "900",
            "--duration",
            "0.2",
        ],
    );
    assert!(!over.status.success(), "{}", text(&over));

    // Bad network: a malformed payload, a repeat, and a 1 kHz flood for 1 s of tiny pushes.
    let cmd = "aerobot/host-a/cmd/disturbance";
    // A peer that vanishes right after asking: the bridge goes on.
    {
        let gone = ZenohSettings::connect_to(&endpoint).open().unwrap();
        let _ = gone
            .get(cmd)
            .payload(br#"{"origin":"vanished","seq":1,"request":{"link":"torso","point":"hip","fx":1,"duration":0.001}}"#.to_vec())
            .wait();
        gone.close().wait().unwrap();
    }
    let bad = query(&session, cmd, b"{not json".to_vec()).unwrap_err();
    assert!(bad.contains("malformed"), "{bad}");
    let tiny = |seq: u64| {
        format!(
            r#"{{"origin":"test-flood","seq":{seq},"request":{{"link":"torso","point":"hip","fx":1,"duration":0.001}}}}"#
        )
        .into_bytes()
    };
    assert!(query(&session, cmd, tiny(1)).unwrap().contains("accepted"));
    let again = query(&session, cmd, tiny(1)).unwrap_err();
    assert!(again.contains("duplicate"), "{again}");
    let t0 = Instant::now();
    let mut pending = Vec::new();
    for i in 0..1000u64 {
        let due = t0 + Duration::from_millis(i);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        pending.push(
            session
                .get(cmd)
                .payload(tiny(i + 2))
                .timeout(Duration::from_secs(3))
                .wait()
                .unwrap(),
        );
    }
    let (mut ok, mut limited, mut other) = (0, 0, 0);
    for r in pending {
        match r.recv().map(|r| r.into_result()) {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e))
                if String::from_utf8_lossy(&e.payload().to_bytes()).contains("rate limit") =>
            {
                limited += 1
            }
            _ => other += 1,
        }
    }
    println!("flood: {ok} accepted, {limited} rate-limited, {other} other");
    assert!(
        limited > 800 && ok + limited + other == 1000,
        "{ok} {limited} {other}"
    );

    // The forwarded estimates: count what arrived, what was lost, and how late.
    let got = received.lock().unwrap().clone();
    let seqs: Vec<u64> = got.iter().map(|g| g.0).collect();
    let mut latency_us: Vec<f64> = got.iter().map(|g| g.1).collect();
    drop(session); // host B's test peer vanishes; A's bridge keeps going.
    let lost: u64 = seqs.windows(2).map(|w| w[1].saturating_sub(w[0] + 1)).sum();
    latency_us.sort_by(f64::total_cmp);
    let p = |q: f64| latency_us[((latency_us.len() - 1) as f64 * q) as usize];
    println!(
        "estimates over zenoh: {} received, {lost} lost between the first and last (bridge_seq {}..{}); latency p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        seqs.len(),
        seqs[0],
        seqs[seqs.len() - 1],
        p(0.5),
        p(0.99),
        p(1.0)
    );
    assert!(seqs.len() > 50, "{} estimates", seqs.len());
    assert_eq!(lost, 0, "forwarded estimates lost");

    let done_a = launcher_a.wait_with_output().unwrap();
    let done_b = launcher_b.wait_with_output().unwrap();
    assert!(
        done_a.status.success(),
        "A: {}",
        String::from_utf8_lossy(&done_a.stderr)
    );
    assert!(
        done_b.status.success(),
        "B: {}",
        String::from_utf8_lossy(&done_b.stderr)
    );

    // The effect on A, once each; nothing on B.
    let rec_a = read_recording(&a.out.join("host-a/recording.mcap")).unwrap();
    let rec_b = read_recording(&b.out.join("host-b/recording.mcap")).unwrap();
    assert_eq!(rec_a.motion.len(), 1, "A's motions");
    assert!(
        rec_b.motion.is_empty() && rec_b.disturbance.is_empty(),
        "B was commanded"
    );
    let pushes_80: Vec<_> = rec_a
        .disturbance
        .iter()
        .filter(|d| d.force[0] == 80.0)
        .collect();
    assert_eq!(pushes_80.len(), 1, "the 80 N push, once");
    assert!(
        rec_a.sensor.iter().any(|s| s.disturbance.force[0] == 80.0),
        "push not applied"
    );
    let first = &rec_a.sensor[1].q;
    let last = &rec_a.sensor.last().unwrap().q;
    let moved = (3..9)
        .map(|j| (last[j] - first[j]).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.2,
        "A did not stand up: largest joint change {moved} rad"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(a.out.join("host-a/logs/bridge.summary.json")).unwrap(),
    )
    .unwrap();
    println!("bridge A: {summary}");
    assert_eq!(summary["rejected"]["malformed"], 1, "{summary}");
    assert_eq!(summary["rejected"]["duplicate"], 1, "{summary}");
    assert!(
        summary["rejected"]["rate_limited"].as_u64().unwrap() >= limited,
        "{summary}"
    );
    let log = std::fs::read_to_string(a.out.join("host-a/logs/bridge.log")).unwrap();
    assert!(
        log.contains("remote motion applied") && log.contains("origin"),
        "{log}"
    );

    // Nothing left of either instance.
    for (host, name, pid) in [(&a, "host-a", pid_a), (&b, "host-b", pid_b)] {
        let prefix = run_prefix(name, pid);
        let left = leftovers_in(&prefix, &[Path::new(SHM_DIR), &host.root]);
        assert!(left.is_empty(), "files of {prefix} remain: {left:#?}");
    }
    std::fs::remove_dir_all(&base).ok();
}

/// The topic `events` (a launcher's `events.jsonl`): every line appended, in order, once, on
/// `aerobot/<instance>/events`, to a Zenoh subscriber on another session. The bridge runs by
/// hand here, following a file the test writes.
#[test]
fn the_bridge_forwards_every_new_line_of_the_events_file() {
    let base = std::env::temp_dir().join(format!("aerobot-2h-ev-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let events = base.join("events.jsonl");
    std::fs::write(&events, "{\"event\":\"started\",\"process\":\"record\"}\n").unwrap();
    let ready = base.join("bridge.ready");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut bridge = Command::new(bin_dir().join("aerobot-bridge"))
        .current_dir(repo_root())
        .env(ENV_ROOT, base.join("iox"))
        .args([
            "--instance",
            "ev",
            "--listen",
            &endpoint,
            "--topics",
            "events",
        ])
        .args(["--accept", "none", "--rate-hz", "200"])
        .arg("--events")
        .arg(&events)
        .arg("--ready-file")
        .arg(&ready)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("bridge runs");
    let end = Instant::now() + Duration::from_secs(30);
    while !ready.exists() {
        assert!(Instant::now() < end, "the bridge did not come up");
        std::thread::sleep(Duration::from_millis(20));
    }
    let session = ZenohSettings::connect_to(&endpoint).open().unwrap();
    let got = std::sync::Arc::new(std::sync::Mutex::new(Vec::<serde_json::Value>::new()));
    let sink = got.clone();
    let _sub = session
        .declare_subscriber("aerobot/ev/events")
        .callback(move |s| {
            let v = serde_json::from_slice(&s.payload().to_bytes()).unwrap_or_default();
            sink.lock().unwrap().push(v);
        })
        .wait()
        .unwrap();
    // Let the subscription reach the bridge, then append: two whole lines, one in two writes.
    std::thread::sleep(Duration::from_millis(500));
    let append = |text: &str| {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&events)
            .unwrap();
        f.write_all(text.as_bytes()).unwrap();
    };
    append("{\"event\":\"killed\",\"process\":\"estimator\",\"sim_s\":0.5}\n{\"event\":\"dr");
    std::thread::sleep(Duration::from_millis(100));
    append("ained\",\"process\":\"estimator\"}\n");
    let end = Instant::now() + Duration::from_secs(10);
    while got.lock().unwrap().len() < 2 && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    unsafe { libc::kill(bridge.id() as libc::pid_t, libc::SIGTERM) };
    let status = bridge.wait().unwrap();
    // The line written before the subscription went out at the bridge's first poll, most
    // likely before the subscription (Zenoh keeps no history); the two after arrive whole, in
    // order, numbered after it.
    let got: Vec<_> = got
        .lock()
        .unwrap()
        .iter()
        .filter(|v| v["event"]["event"] != "started")
        .cloned()
        .collect();
    let names: Vec<_> = got.iter().map(|v| v["event"]["event"].clone()).collect();
    assert_eq!(names, ["killed", "drained"], "{got:?}");
    let seqs: Vec<_> = got.iter().map(|v| v["bridge_seq"].as_u64()).collect();
    assert_eq!(seqs, [Some(2), Some(3)], "{got:?}");
    assert_eq!(got[0]["event"]["sim_s"], 0.5);
    assert!(status.success(), "bridge exit {status}");
    std::fs::remove_dir_all(&base).ok();
}
