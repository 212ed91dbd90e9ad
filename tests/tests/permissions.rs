//! Nothing let in (issue 17): while a stack runs, every shared-memory and socket file of its
//! iceoryx2 prefix (in `/dev/shm` and below the iceoryx2 root) is owner-only, and a process of
//! another user (`nobody`, through `setpriv`) can neither publish on it (`aerobot-ctl stand`)
//! nor subscribe to it (`aerobot-record run`). Afterwards no file of the run remains.
//!
//! The other-user half needs root and `setpriv`: without them it is skipped with a message
//! saying so (the permission check still runs).
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_recording::read_recording;
use aerobot_tests::{bin_dir, launch_run};
use aerobot_transport::leftovers;

const NOBODY: u32 = 65534;

/// The `AEROBOT_IOX_PREFIX` of a child of `launcher` (the run's prefix, whatever its form).
fn run_prefix(launcher: u32) -> Option<String> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        let ppid = stat
            .rfind(')')
            .and_then(|i| stat[i + 1..].split_whitespace().nth(1))
            .and_then(|s| s.parse::<u32>().ok());
        if ppid != Some(launcher) {
            continue;
        }
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        for var in env.split(|&b| b == 0) {
            if let Some(v) = var.strip_prefix(b"AEROBOT_IOX_PREFIX=") {
                return Some(String::from_utf8_lossy(v).into_owned());
            }
        }
    }
    None
}

/// The files of `prefix` that someone other than their owner may read or write.
fn open_to_others(files: &[PathBuf]) -> Vec<String> {
    let mut bad = Vec::new();
    for f in files {
        let Ok(m) = std::fs::symlink_metadata(f) else {
            continue; // gone meanwhile
        };
        let t = m.file_type();
        if (t.is_file() || t.is_socket()) && m.permissions().mode() & 0o077 != 0 {
            bad.push(format!(
                "{} ({:o})",
                f.display(),
                m.permissions().mode() & 0o777
            ));
        }
    }
    bad
}

/// Whether this test can run a command as `nobody`.
fn can_switch_user() -> Result<(), String> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Err("not root: cannot run a process as another user".into());
    }
    let ok = Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "true"])
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        Ok(())
    } else {
        Err("`setpriv --reuid=65534 ... true` failed: no usable other user".into())
    }
}

/// `bin` copied where `nobody` can run it (the build folders may not be open to it).
fn runnable_copy(bin: &str, dir: &Path) -> PathBuf {
    let to = dir.join(bin);
    std::fs::copy(bin_dir().join(bin), &to).unwrap();
    std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o755)).unwrap();
    to
}

fn as_nobody(prefix: &str, program: &Path, args: &[&str]) -> std::process::Output {
    Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(program)
        .args(args)
        .env("AEROBOT_IOX_PREFIX", prefix)
        .current_dir("/")
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn a_running_stack_is_owner_only_and_closed_to_other_users() {
    let out = std::env::temp_dir().join(format!("aerobot-permissions-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    // Sitting for 15 s of wall time: long enough to look at it and to try it as nobody.
    let file = out.join("perm.toml");
    std::fs::write(
        &file,
        "name = \"perm\"\nduration = 15.0\nclock = \"realtime\"\n[outputs]\ncsv = false\n",
    )
    .unwrap();
    let log = std::fs::File::create(out.join("launch.log")).unwrap();
    let mut child = launch_run(&file, &out)
        .args(["--no-rt", "--timeout", "120"])
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap();

    // Running: the recorder is ready (its ready file) and the prefix is known.
    let ready = out.join("perm/.ready/record");
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut prefix = None;
    while Instant::now() < deadline && (prefix.is_none() || !ready.exists()) {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        prefix = prefix.or_else(|| run_prefix(child.id()));
        std::thread::sleep(Duration::from_millis(100));
    }
    let prefix = prefix.expect("the run's AEROBOT_IOX_PREFIX");
    assert!(ready.exists(), "the stack did not become ready");
    std::thread::sleep(Duration::from_millis(500));

    let files = leftovers(&prefix);
    assert!(
        files
            .iter()
            .any(|f| std::fs::symlink_metadata(f).is_ok_and(|m| m.file_type().is_socket())),
        "no socket of the run found: {files:?}"
    );
    assert!(
        files.iter().any(|f| f.starts_with("/dev/shm")),
        "no shared memory of the run found: {files:?}"
    );
    let bad = open_to_others(&files);
    assert!(
        bad.is_empty(),
        "shared-memory or socket files others can open: {bad:?}"
    );
    // The owner is this user.
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    for f in &files {
        if let Ok(m) = std::fs::symlink_metadata(f) {
            assert_eq!(m.uid(), me, "{} is owned by uid {}", f.display(), m.uid());
        }
    }

    match can_switch_user() {
        Err(why) => eprintln!("SKIPPED the other-user half: {why}"),
        Ok(()) => {
            let tools = out.join("tools");
            std::fs::create_dir_all(&tools).unwrap();
            std::fs::set_permissions(&tools, std::fs::Permissions::from_mode(0o777)).unwrap();
            let ctl = runnable_copy("aerobot-ctl", &tools);
            let record = runnable_copy("aerobot-record", &tools);
            // Publish: a motion for the controller.
            let o = as_nobody(&prefix, &ctl, &["stand", "--connect-timeout", "2"]);
            assert!(
                !o.status.success(),
                "aerobot-ctl as nobody published on the stack: {}",
                String::from_utf8_lossy(&o.stdout)
            );
            // Subscribe: record the stack's topics for 2 s.
            let rec = tools.join("nobody.mcap");
            let o = as_nobody(
                &prefix,
                &record,
                &["run", "--duration-s", "2", "--out", rec.to_str().unwrap()],
            );
            let got = read_recording(&rec).ok().map_or(0, |r| r.total());
            assert!(
                !o.status.success() && got == 0,
                "aerobot-record as nobody: {} with {got} samples: {}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            );
            eprintln!(
                "as nobody: aerobot-ctl and aerobot-record refused ({})",
                String::from_utf8_lossy(&o.stderr)
                    .lines()
                    .last()
                    .unwrap_or_default()
            );
            // Nothing of nobody's attempts remains in the stack's folders.
            for f in leftovers(&prefix) {
                if let Ok(m) = std::fs::symlink_metadata(&f) {
                    assert_ne!(m.uid(), NOBODY, "{} was made by nobody", f.display());
                }
            }
        }
    }

    let status = child.wait().unwrap();
    assert!(
        status.success(),
        "the run failed: {status} (see {})",
        out.join("launch.log").display()
    );
    // The stack received no motion: the controller's motion topic stayed empty.
    let rec = read_recording(&out.join("perm/recording.mcap")).unwrap();
    assert!(rec.motion.is_empty(), "a motion reached the stack");
    assert!(
        leftovers(&prefix).is_empty(),
        "files of the run remain: {:?}",
        leftovers(&prefix)
    );
    std::fs::remove_dir_all(&out).unwrap();
}
