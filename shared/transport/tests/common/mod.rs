//! Shared test helpers: a unique iceoryx2 prefix per test and a check that nothing of it is
//! left behind.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use aerobot_transport::{Transport, TransportConfig};

/// Root path of `launch/iceoryx2.toml`.
pub const ROOT: &str = "/tmp/aerobot-iceoryx2";
/// Where Linux keeps POSIX shared-memory objects.
pub const SHM: &str = "/dev/shm";

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A unique iceoryx2 prefix for one test (short: unix socket paths are limited to 108 bytes).
#[derive(Debug)]
pub struct TestEnv {
    pub prefix: String,
}

impl TestEnv {
    pub fn new(tag: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        Self {
            prefix: format!("at{tag}{}x{n}_", std::process::id()),
        }
    }

    /// For a child process: the prefix handed down by the parent.
    pub fn with_prefix(prefix: &str) -> Self {
        Self {
            prefix: prefix.to_owned(),
        }
    }

    pub fn config(&self, node: &str) -> TransportConfig {
        TransportConfig::new(node).with_prefix(self.prefix.clone())
    }

    /// Files and directories under [`ROOT`] and in [`SHM`] whose name starts with the prefix.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        walk(Path::new(ROOT), &self.prefix, &mut out);
        walk(Path::new(SHM), &self.prefix, &mut out);
        out
    }

    /// Removes the instance's node counter and asserts that nothing of this prefix remains.
    /// Call after every transport and port of the test has been dropped.
    pub fn finish(self) {
        Transport::remove_instance_segment(&self.config("cleanup")).unwrap();
        let left = self.leftovers();
        assert!(
            left.is_empty(),
            "files of prefix {} left behind: {left:#?}",
            self.prefix
        );
    }
}

fn walk(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        if e.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path.clone());
        }
        if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            walk(&path, prefix, out);
        }
    }
}
