//! A run's iceoryx2 prefix, derived so that it fits iceoryx2's limits for any scenario name.
//!
//! iceoryx2 names every resource of a run with the prefix: shared-memory objects in
//! `/dev/shm`, node and service files below the root, and one unix datagram socket per event
//! listener, `<root>/<prefix><u128 id>.event`. That socket path must fit `sockaddr_un`'s
//! 108-byte `sun_path` (107 characters and the NUL), so a prefix that carried the whole
//! scenario name (`aerobot_<name>_<pid>_`) broke runs whose name was ~35 characters or longer
//! (`ListenerCreateError::ResourceCreationFailed` at the first subscriber).
//!
//! [`run_prefix`] keeps the prefix short whatever the name: `aerobot_`, the first
//! [`NAME_FRAGMENT_LEN`] letters and digits of the name (a hint for whoever lists
//! `/dev/shm`), and an 8-hex-digit hash of the whole name and the launcher's pid (what makes
//! it unique). The full name is used only for folders; a run is found by its name through
//! the run registry ([`crate::runs`]).

use std::path::Path;

/// Longest `sun_path` of a unix socket on Linux, without its terminating NUL.
pub const SUN_PATH_MAX: usize = 107;

/// What iceoryx2 0.10 appends to root and prefix for an event listener's socket: a `u128`
/// in decimal (at most 39 digits) and `.event` (the `event-connection-suffix` of
/// `launch/iceoryx2.toml`).
pub const EVENT_SOCKET_SUFFIX_MAX: usize = 39 + ".event".len();

/// How many characters of the scenario name appear in the prefix.
pub const NAME_FRAGMENT_LEN: usize = 8;

/// Longest prefix [`run_prefix`] returns: `aerobot_` + fragment + `_` + 8 hex digits + `_`.
pub const RUN_PREFIX_MAX_LEN: usize = "aerobot_".len() + NAME_FRAGMENT_LEN + 1 + 8 + 1;

/// The iceoryx2 prefix of run `name` started by process `pid`, e.g.
/// `aerobot_holdwith_1a2b3c4d_` for `hold-with-a-rather-long-descriptive-name`: at most
/// [`RUN_PREFIX_MAX_LEN`] characters, only ASCII letters, digits and `_`, for any `name`.
/// The same name and pid always give the same prefix (tests derive it from the launcher's
/// pid); two runs at the same time have different pids, so different hashes.
pub fn run_prefix(name: &str, pid: u32) -> String {
    let fragment: String = name
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .take(NAME_FRAGMENT_LEN)
        .collect();
    format!("aerobot_{fragment}_{:08x}_", run_hash(name, pid))
}

/// 32-bit FNV-1a of `name`, a 0 byte and `pid` (little-endian): stable across builds and
/// platforms, unlike `std`'s hasher.
fn run_hash(name: &str, pid: u32) -> u32 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h = OFFSET;
    for b in name.bytes().chain([0]).chain(pid.to_le_bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(PRIME);
    }
    (h ^ (h >> 32)) as u32
}

/// Why a root and prefix cannot hold a run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PrefixFitError {
    /// The event sockets' path would exceed [`SUN_PATH_MAX`].
    #[error(
        "iceoryx2 root {root:?} with prefix {prefix:?} makes event-socket paths of up to {len} \
         characters, more than a unix socket's {SUN_PATH_MAX}: choose a root of at most {max_root} \
         characters (AEROBOT_IOX_ROOT)"
    )]
    SocketPathTooLong {
        /// The root path.
        root: String,
        /// The prefix.
        prefix: String,
        /// Longest socket path they make.
        len: usize,
        /// Longest root that would fit with this prefix.
        max_root: usize,
    },
}

/// Checks that iceoryx2's event sockets of `prefix` below `root` fit a unix socket address.
pub fn check_prefix_fits(root: &Path, prefix: &str) -> Result<(), PrefixFitError> {
    let root_text = root.display().to_string();
    // iceoryx2 joins the root and the file name with one '/'.
    let root_len = root_text.trim_end_matches('/').len() + 1;
    let len = root_len + prefix.len() + EVENT_SOCKET_SUFFIX_MAX;
    if len > SUN_PATH_MAX {
        return Err(PrefixFitError::SocketPathTooLong {
            root: root_text,
            prefix: prefix.to_string(),
            len,
            max_root: SUN_PATH_MAX.saturating_sub(prefix.len() + EVENT_SOCKET_SUFFIX_MAX + 1),
        });
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::IOX_ROOT;

    #[test]
    fn any_name_gives_a_short_prefix_that_fits_the_default_root() {
        let long = "x".repeat(255);
        for name in [
            "h",
            "hold",
            "hold-with-a-rather-long-descriptive-name",
            "a-64-character-name-for-a-scenario-that-says-what-it-does-in-ful",
            long.as_str(),
            "é-ü-日本",
            "",
        ] {
            for pid in [1, 4_194_304, u32::MAX] {
                let p = run_prefix(name, pid);
                assert!(p.len() <= RUN_PREFIX_MAX_LEN, "{p}");
                assert!(p.starts_with("aerobot_") && p.ends_with('_'), "{p}");
                assert!(
                    p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                    "{p}"
                );
                check_prefix_fits(Path::new(IOX_ROOT), &p).unwrap();
            }
        }
        assert_eq!(
            run_prefix("hold-with-a-rather-long-descriptive-name", 7)[..17],
            *"aerobot_holdwith_"
        );
    }

    #[test]
    fn the_prefix_is_stable_and_differs_by_name_and_pid() {
        assert_eq!(run_prefix("hold", 42), run_prefix("hold", 42));
        assert_ne!(run_prefix("hold", 42), run_prefix("hold", 43));
        // Same first 8 characters, different names.
        assert_ne!(
            run_prefix("tsid-slow-push", 42),
            run_prefix("tsid-slow-push-fwd", 42)
        );
        // One pid, many names: no collision among a sweep's worth of names.
        let mut seen = std::collections::HashSet::new();
        for i in 0..10_000 {
            assert!(seen.insert(run_prefix(&format!("trial-{i}"), 4242)));
        }
    }

    #[test]
    fn a_root_too_long_for_the_sockets_is_refused_naming_it() {
        let p = run_prefix("hold", 1);
        let root = format!("/tmp/{}", "r".repeat(80));
        let e = check_prefix_fits(Path::new(&root), &p).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&root) && text.contains("AEROBOT_IOX_ROOT"),
            "{text}"
        );
        let PrefixFitError::SocketPathTooLong { max_root, .. } = e;
        let fitting = format!("/{}", "r".repeat(max_root - 1));
        check_prefix_fits(Path::new(&fitting), &p).unwrap();
        let too_long = format!("/{}", "r".repeat(max_root));
        assert!(check_prefix_fits(Path::new(&too_long), &p).is_err());
    }
}
