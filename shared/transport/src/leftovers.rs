//! What a run left behind: the files of one iceoryx2 prefix in `/dev/shm` and under the
//! iceoryx2 root. After every process of a run (or test) has gone and the instance's node
//! counter is removed ([`crate::Transport::remove_instance_segment`]), [`leftovers`] must be
//! empty; the launcher, the integration tests and the benchmarks check it.

use std::path::{Path, PathBuf};

/// Where POSIX shared-memory objects appear as files.
pub const SHM_DIR: &str = "/dev/shm";

/// The iceoryx2 root of `launch/iceoryx2.toml` (`root-path`, [`crate::EMBEDDED_CONFIG`]):
/// node, service and socket files live below it.
pub const IOX_ROOT: &str = "/tmp/aerobot-iceoryx2";

/// Files and folders whose name contains `prefix` in [`SHM_DIR`] and anywhere below
/// [`IOX_ROOT`] (folders that cannot be read are skipped).
pub fn leftovers(prefix: &str) -> Vec<PathBuf> {
    leftovers_in(prefix, &[Path::new(SHM_DIR), Path::new(IOX_ROOT)])
}

/// [`leftovers`] below other folders: every file or folder whose name contains `prefix`, in
/// `roots` and their sub-folders.
pub fn leftovers_in(prefix: &str, roots: &[&Path]) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for root in roots {
        let mut stack = vec![root.to_path_buf()];
        while let Some(dir) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p.clone());
                }
                if e.file_name().to_string_lossy().contains(prefix) {
                    found.push(p);
                }
            }
        }
    }
    found
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_root_is_the_shipped_configs() {
        let config: toml::Table = toml::from_str(crate::EMBEDDED_CONFIG).unwrap();
        let root = config["global"]["root-path"].as_str().unwrap();
        assert_eq!(root.trim_end_matches('/'), IOX_ROOT);
    }

    #[test]
    fn finds_names_containing_the_prefix_at_any_depth() {
        let dir = std::env::temp_dir().join(format!("aerobot-leftovers-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("a/b")).unwrap();
        std::fs::write(dir.join("iox2_xyz_run1_node"), b"").unwrap();
        std::fs::write(dir.join("a/b/xyz_run1_.service"), b"").unwrap();
        std::fs::write(dir.join("a/other"), b"").unwrap();
        let mut found = leftovers_in("xyz_run1_", &[&dir, Path::new("/no/such/folder")]);
        found.sort();
        assert_eq!(
            found,
            vec![
                dir.join("a/b/xyz_run1_.service"),
                dir.join("iox2_xyz_run1_node")
            ]
        );
        assert!(leftovers_in("absent_prefix_", &[&dir]).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
