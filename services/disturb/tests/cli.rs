//! The `aerobot-disturb` binary against a stand-in physics subscriber (unique iceoryx2 prefix).
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use aerobot_msgs::{Disturbance, DisturbanceProfile, StartMode, topics};
use aerobot_transport::{ENV_PREFIX, PubSubQos, Transport, TransportConfig};

const BIN: &str = env!("CARGO_BIN_EXE_aerobot-disturb");
static COUNTER: AtomicU32 = AtomicU32::new(0);

fn repo_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn prefix(tag: &str) -> String {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("ad{tag}{}x{n}_", std::process::id())
}

fn disturb(prefix: &str, args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .current_dir(repo_root())
        .env(ENV_PREFIX, prefix);
    c
}

fn cleanup(prefix: &str) {
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs the binary while a stand-in physics node subscribes to the disturbance topic; returns
/// the binary's output and what the subscriber received.
fn with_physics(tag: &str, args: &[&str]) -> (Output, Vec<Disturbance>) {
    let prefix = prefix(tag);
    let received;
    let output;
    {
        let t = Transport::open(&TransportConfig::new("physics").with_prefix(&prefix)).unwrap();
        let mut sub = t
            .subscriber::<Disturbance>(topics::DISTURBANCE, &PubSubQos::default())
            .unwrap();
        let child = disturb(&prefix, args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Drain like physics does, every millisecond, while the injector runs.
        let mut got = Vec::new();
        let start = Instant::now();
        let mut child = Some(child);
        let mut out = None;
        while start.elapsed() < Duration::from_secs(20) {
            while let Some(d) = sub.try_receive().unwrap() {
                got.push(d);
            }
            if let Some(c) = child.as_mut()
                && c.try_wait().unwrap().is_some()
            {
                out = Some(child.take().unwrap().wait_with_output().unwrap());
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        while let Some(d) = sub.try_receive().unwrap() {
            got.push(d);
        }
        output = out.expect("aerobot-disturb did not exit");
        received = got;
    }
    cleanup(&prefix);
    (output, received)
}

#[test]
fn a_push_reaches_the_physics_subscriber() {
    let (out, got) = with_physics(
        "p",
        &[
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "300",
            "--fz",
            "-20",
            "--duration",
            "0.2",
            "--at",
            "2.5",
            "--id",
            "9",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(got.len(), 1);
    let d = got[0];
    assert_eq!(d.link_name(), Ok("torso"));
    assert_eq!((d.id, d.header.seq), (9, 1));
    assert_eq!(d.force, [300.0, -20.0]);
    assert_eq!(d.point, [0.0, 0.0]);
    assert_eq!(d.start_mode(), Ok(StartMode::AtSimTime));
    assert_eq!((d.start_ns, d.duration_ns), (2_500_000_000, 200_000_000));
    assert!(d.header.wall_ns > 0);
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(line["id"], 9);
    assert_eq!(line["start"], "at_sim_time");
    assert_eq!(line["force"], serde_json::json!([300.0, -20.0]));
}

#[test]
fn a_schedule_is_sent_in_order() {
    let dir = std::env::temp_dir().join(format!("aerobot-disturb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pushes.toml");
    std::fs::write(
        &file,
        "[[push]]\nlink = \"torso\"\npoint = \"com\"\nfx = 100\nduration = 0.1\ndelay = 0.5\n\n\
         [[push]]\nlink = \"head\"\npoint = \"0,0.1\"\nfx = -50\nduration = 0.01\nprofile = \"impulse\"\n\n\
         [[push]]\nlink = \"torso\"\npoint = \"origin\"\nfx = 20\nduration = 1\nprofile = \"sine\"\nfrequency = 2\nat = 4\n",
    )
    .unwrap();
    let (out, got) = with_physics("s", &["run", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(got.len(), 3);
    let seqs: Vec<u64> = got.iter().map(|d| d.header.seq).collect();
    assert_eq!(seqs, [1, 2, 3]);
    let ids: Vec<u32> = got.iter().map(|d| d.id).collect();
    assert_eq!(ids, [1, 2, 3]);
    assert_eq!(got[1].profile_kind(), Ok(DisturbanceProfile::Impulse));
    assert_eq!(got[2].frequency_hz, 2.0);
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 3);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn without_a_physics_server_the_push_fails() {
    let prefix = prefix("n");
    let out = disturb(
        &prefix,
        &[
            "push",
            "--link",
            "torso",
            "--point",
            "hip",
            "--fx",
            "300",
            "--duration",
            "0.2",
            "--connect-timeout-s",
            "0.3",
        ],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains(
            "aerobot-disturb: error: no physics server is listening on aerobot/disturbance \
             (waited 0.3 s)"
        ),
        "{}",
        stderr(&out)
    );
    assert!(out.stdout.is_empty());
    cleanup(&prefix);
}

#[test]
fn invalid_requests_fail_before_touching_the_transport() {
    let prefix = prefix("v");
    let base = [
        "push",
        "--link",
        "torso",
        "--point",
        "hip",
        "--duration",
        "0.2",
    ];
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        disturb(&prefix, &args).output().unwrap()
    };
    let o = run(&["--fx", "NaN"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--fx is NaN; expected a finite number"),
        "{}",
        stderr(&o)
    );
    let o = run(&["--fx", "1500"]);
    assert!(
        stderr(&o).contains("exceeds the interlock limit of 1000 N"),
        "{}",
        stderr(&o)
    );
    let o = run(&["--fx", "1500", "--interlock-n", "2000", "--dry-run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(line["force"][0], 1500.0);
    assert_eq!(line["seq"], 1);
    let o = run(&["--fx", "100", "--urdf", "/nonexistent.urdf"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("/nonexistent.urdf"), "{}", stderr(&o));
    let o = run(&["--fx", "-100", "--delay", "1", "--at", "2"]);
    assert_eq!(o.status.code(), Some(2), "clap rejects the conflict");
    let o = disturb(
        &prefix,
        &["push", "--point", "hip", "--fx", "1", "--duration", "1"],
    )
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(2), "missing --link");
    let o = run(&["--fx", "10", "--profile", "kick"]);
    assert_eq!(o.status.code(), Some(2));
    // No node was ever created under this prefix.
    assert!(
        !std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(&prefix)),
        "validation failures must not open the transport"
    );
}
