//! Real-time settings of a process from the environment: `AEROBOT_RT=cpu=1,fifo=80,mlock`.
//!
//! The launcher turns a scenario's `[rt.<process>]` table (`cpu = 1`, `fifo = 80`,
//! `mlock = true`) into this variable for that child; every service calls
//! [`apply_rt_from_env`] first thing in `main`, so no service needs command-line flags for it.
//!
//! Format: a comma-separated list of settings, whitespace around each ignored; empty or unset
//! means "change nothing".
//!
//! | token | meaning |
//! |---|---|
//! | `cpu=N` | pin the process to CPU `N` (`sched_setaffinity`) |
//! | `fifo=P` | `SCHED_FIFO` at priority `P` in 1..=99 (`sched_setscheduler`) |
//! | `mlock`, `mlock=true`, `mlock=false` | lock all current and future pages (`mlockall`) |
//!
//! Each key at most once. A process-specific variable `AEROBOT_RT_<PROCESS>` (upper case,
//! `-` → `_`, e.g. `AEROBOT_RT_PHYSICS`) wins over `AEROBOT_RT` when it is set (even when set
//! to the empty string, which then means "nothing for this process"): it lets a benchmark or a
//! user place processes individually through an environment that all children inherit.

use crate::{RtConfig, RtOutcome, apply_rt};

/// Environment variable with the real-time settings of a process, see the [module docs](self).
pub const ENV_RT: &str = "AEROBOT_RT";

/// Number of CPUs a `cpu_set_t` can name (`CPU_SETSIZE`); `cpu=N` needs `N` below it.
pub const CPU_SET_CAPACITY: usize = 8 * std::mem::size_of::<libc::cpu_set_t>();

/// Why a real-time settings string is rejected. Every variant names the variable and the
/// offending token.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtEnvError {
    /// The variable's value is not UTF-8.
    #[error("{var}: the value is not valid UTF-8")]
    NotUnicode {
        /// The variable, e.g. `AEROBOT_RT`.
        var: String,
    },
    /// A token that is none of `cpu=`, `fifo=`, `mlock`.
    #[error(
        "{var}: unknown setting `{token}`: expected cpu=N, fifo=1..99 or mlock (comma-separated)"
    )]
    UnknownKey {
        /// The variable.
        var: String,
        /// The token as written.
        token: String,
    },
    /// An empty token (two commas in a row, or a trailing comma).
    #[error(
        "{var}: empty setting in `{value}`: expected cpu=N, fifo=1..99 or mlock separated by single commas"
    )]
    EmptyToken {
        /// The variable.
        var: String,
        /// The whole value.
        value: String,
    },
    /// A known key with a value out of range or of the wrong type.
    #[error("{var}: `{token}`: expected {expected}")]
    BadValue {
        /// The variable.
        var: String,
        /// The token as written.
        token: String,
        /// What the value must be.
        expected: &'static str,
    },
    /// The same key twice.
    #[error("{var}: `{token}`: {key} is already set earlier in the list")]
    Duplicate {
        /// The variable.
        var: String,
        /// The second token.
        token: String,
        /// The key.
        key: &'static str,
    },
}

/// Parses a settings string (the value of `var`, used in error messages). Pure; does not read
/// the environment.
///
/// ```
/// use aerobot_process::{RtConfig, parse_rt};
/// let c = parse_rt("AEROBOT_RT", "cpu=1,fifo=80,mlock").unwrap();
/// assert_eq!(c, RtConfig { cpu: Some(1), fifo_priority: Some(80), lock_memory: true });
/// assert_eq!(parse_rt("AEROBOT_RT", "").unwrap(), RtConfig::default());
/// assert!(parse_rt("AEROBOT_RT", "fifo=100").unwrap_err().to_string().contains("fifo=100"));
/// ```
pub fn parse_rt(var: &str, value: &str) -> Result<RtConfig, RtEnvError> {
    let mut config = RtConfig::default();
    if value.trim().is_empty() {
        return Ok(config);
    }
    let mut seen_mlock = false;
    for raw in value.split(',') {
        let token = raw.trim();
        if token.is_empty() {
            return Err(RtEnvError::EmptyToken {
                var: var.into(),
                value: value.into(),
            });
        }
        let (key, val) = match token.split_once('=') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (token, None),
        };
        let bad = |expected| RtEnvError::BadValue {
            var: var.into(),
            token: token.into(),
            expected,
        };
        let dup = |key| RtEnvError::Duplicate {
            var: var.into(),
            token: token.into(),
            key,
        };
        match key {
            "cpu" => {
                const EXPECTED: &str = "cpu=N with N a CPU number (0, 1, ...; see nproc)";
                let n: usize = val
                    .ok_or_else(|| bad(EXPECTED))?
                    .parse()
                    .map_err(|_| bad(EXPECTED))?;
                if n >= CPU_SET_CAPACITY {
                    return Err(bad(EXPECTED));
                }
                if config.cpu.replace(n).is_some() {
                    return Err(dup("cpu"));
                }
            }
            "fifo" => {
                const EXPECTED: &str = "fifo=P with P an integer priority in 1..=99";
                let p: i32 = val
                    .ok_or_else(|| bad(EXPECTED))?
                    .parse()
                    .map_err(|_| bad(EXPECTED))?;
                if !(1..=99).contains(&p) {
                    return Err(bad(EXPECTED));
                }
                if config.fifo_priority.replace(p).is_some() {
                    return Err(dup("fifo"));
                }
            }
            "mlock" => {
                const EXPECTED: &str = "mlock, mlock=true or mlock=false";
                let on = match val {
                    None | Some("true") => true,
                    Some("false") => false,
                    Some(_) => return Err(bad(EXPECTED)),
                };
                if seen_mlock {
                    return Err(dup("mlock"));
                }
                seen_mlock = true;
                config.lock_memory = on;
            }
            _ => {
                return Err(RtEnvError::UnknownKey {
                    var: var.into(),
                    token: token.into(),
                });
            }
        }
    }
    Ok(config)
}

/// The settings string of `config`, the inverse of [`parse_rt`]: `cpu=N,fifo=P,mlock`, absent
/// settings left out (empty: none).
///
/// ```
/// use aerobot_process::{RtConfig, format_rt, parse_rt};
/// let c = RtConfig { cpu: Some(1), fifo_priority: Some(80), lock_memory: true };
/// assert_eq!(format_rt(&c), "cpu=1,fifo=80,mlock");
/// assert_eq!(parse_rt("AEROBOT_RT", &format_rt(&c)).unwrap(), c);
/// assert_eq!(format_rt(&RtConfig::default()), "");
/// ```
pub fn format_rt(config: &RtConfig) -> String {
    let mut parts = Vec::new();
    if let Some(c) = config.cpu {
        parts.push(format!("cpu={c}"));
    }
    if let Some(p) = config.fifo_priority {
        parts.push(format!("fifo={p}"));
    }
    if config.lock_memory {
        parts.push("mlock".to_string());
    }
    parts.join(",")
}

/// The process-specific variable of `process`: `AEROBOT_RT_` + upper case, `-` → `_`.
///
/// ```
/// assert_eq!(aerobot_process::process_rt_var("physics"), "AEROBOT_RT_PHYSICS");
/// ```
pub fn process_rt_var(process: &str) -> String {
    let mut var = String::from(ENV_RT);
    var.push('_');
    var.extend(process.chars().map(|c| match c {
        '-' => '_',
        c => c.to_ascii_uppercase(),
    }));
    var
}

/// Reads the settings of `process` from the environment (`AEROBOT_RT_<PROCESS>` if set, else
/// [`ENV_RT`]); returns the variable it used (`None`: neither is set) and the parsed settings.
pub fn rt_from_env(process: &str) -> Result<(Option<String>, RtConfig), RtEnvError> {
    for var in [process_rt_var(process), ENV_RT.to_string()] {
        if let Some(raw) = std::env::var_os(&var) {
            let value = raw
                .into_string()
                .map_err(|_| RtEnvError::NotUnicode { var: var.clone() })?;
            let config = parse_rt(&var, &value)?;
            return Ok((Some(var), config));
        }
    }
    Ok((None, RtConfig::default()))
}

/// Applies the real-time settings of `process` from the environment ([`rt_from_env`]) to the
/// calling thread — call it first thing in `main`, after logging is set up and before any
/// thread is spawned, so every thread inherits them. Settings the system refuses (no
/// permission, no such CPU) are warnings in the returned [`RtOutcome`] (and logged), never a
/// crash.
///
/// A malformed value is a configuration error: it is printed to stderr (naming the variable
/// and the token) and **the process exits with status 2**, the services' exit code for invalid
/// arguments. Use [`rt_from_env`] + [`apply_rt`] to handle the error yourself.
pub fn apply_rt_from_env(process: &str) -> RtOutcome {
    match rt_from_env(process) {
        Ok((None, _)) => RtOutcome::default(),
        Ok((Some(var), config)) => {
            if config != RtConfig::default() {
                tracing::info!(
                    process,
                    var = %var,
                    cpu = ?config.cpu,
                    fifo = ?config.fifo_priority,
                    mlock = config.lock_memory,
                    "applying real-time settings"
                );
            }
            apply_rt(&config)
        }
        Err(e) => {
            tracing::error!("{process}: {e}");
            eprintln!("aerobot-{process}: error: {e}");
            std::process::exit(2);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn p(v: &str) -> Result<RtConfig, RtEnvError> {
        parse_rt(ENV_RT, v)
    }

    #[test]
    fn the_launcher_format_parses() {
        assert_eq!(
            p("cpu=1,fifo=80,mlock").unwrap(),
            RtConfig {
                cpu: Some(1),
                fifo_priority: Some(80),
                lock_memory: true
            }
        );
        assert_eq!(
            p(" fifo = 10 , cpu=0 ").unwrap(),
            RtConfig {
                cpu: Some(0),
                fifo_priority: Some(10),
                lock_memory: false
            }
        );
        assert_eq!(p("mlock=false").unwrap(), RtConfig::default());
        assert!(p("mlock=true").unwrap().lock_memory);
        assert_eq!(p("").unwrap(), RtConfig::default());
        assert_eq!(p("   ").unwrap(), RtConfig::default());
    }

    #[test]
    fn errors_name_the_variable_and_the_token() {
        for (value, token) in [
            ("cpu=x", "cpu=x"),
            ("cpu", "cpu"),
            ("cpu=-1", "cpu=-1"),
            ("cpu=100000", "cpu=100000"),
            ("fifo=0", "fifo=0"),
            ("fifo=100", "fifo=100"),
            ("fifo=high", "fifo=high"),
            ("cpu=1,prio=3", "prio=3"),
            ("mlock=yes", "mlock=yes"),
            ("cpu=1,cpu=0", "cpu=0"),
            ("mlock,mlock=false", "mlock=false"),
        ] {
            let e = p(value).unwrap_err().to_string();
            assert!(e.starts_with("AEROBOT_RT: "), "{value}: {e}");
            assert!(e.contains(&format!("`{token}`")), "{value}: {e}");
        }
        let e = p("cpu=1,,mlock").unwrap_err();
        assert!(matches!(e, RtEnvError::EmptyToken { .. }), "{e}");
        assert!(matches!(
            p("cpu=1,").unwrap_err(),
            RtEnvError::EmptyToken { .. }
        ));
        assert!(matches!(
            p("fifo=1,fifo=2").unwrap_err(),
            RtEnvError::Duplicate { key: "fifo", .. }
        ));
        assert!(matches!(
            p("nice=3").unwrap_err(),
            RtEnvError::UnknownKey { .. }
        ));
    }

    #[test]
    fn process_variable_name() {
        assert_eq!(process_rt_var("physics"), "AEROBOT_RT_PHYSICS");
        assert_eq!(process_rt_var("my-proc"), "AEROBOT_RT_MY_PROC");
    }

    #[test]
    fn environment_lookup_prefers_the_process_variable() {
        // Unique process names: tests of this binary run in parallel threads sharing the
        // environment, and only these names are touched here.
        // SAFETY (edition 2024 `set_var`): no other thread of this test binary reads or writes
        // these variables; the generic AEROBOT_RT is never set by the tests.
        unsafe {
            std::env::set_var("AEROBOT_RT_RTENV_TEST_A", "cpu=0,mlock");
            std::env::set_var("AEROBOT_RT_RTENV_TEST_B", "fifo=abc");
            std::env::set_var("AEROBOT_RT_RTENV_TEST_C", "");
        }
        let (var, c) = rt_from_env("rtenv-test-a").unwrap();
        assert_eq!(var.as_deref(), Some("AEROBOT_RT_RTENV_TEST_A"));
        assert_eq!(c.cpu, Some(0));
        assert!(c.lock_memory);
        let e = rt_from_env("rtenv-test-b").unwrap_err().to_string();
        assert!(
            e.contains("AEROBOT_RT_RTENV_TEST_B") && e.contains("fifo=abc"),
            "{e}"
        );
        let (var, c) = rt_from_env("rtenv-test-c").unwrap();
        assert_eq!(var.as_deref(), Some("AEROBOT_RT_RTENV_TEST_C"));
        assert_eq!(c, RtConfig::default());
        if std::env::var_os(ENV_RT).is_none() {
            assert_eq!(
                rt_from_env("rtenv-test-unset").unwrap(),
                (None, RtConfig::default())
            );
        }
    }

    #[test]
    fn applying_the_empty_config_does_nothing() {
        let out = apply_rt(&RtConfig::default());
        assert!(out.all_applied());
        assert_eq!(out.requested, RtConfig::default());
    }

    #[test]
    fn an_impossible_cpu_is_a_warning_not_a_crash() {
        // Run in a thread: a successful pin would otherwise stick to the test harness thread.
        let out = std::thread::spawn(|| {
            apply_rt(&RtConfig {
                cpu: Some(CPU_SET_CAPACITY + 5),
                ..RtConfig::default()
            })
        })
        .join()
        .unwrap();
        assert_eq!(out.warnings.len(), 1);
        assert!(out.warnings[0].contains("cannot pin"), "{:?}", out.warnings);
        let out = std::thread::spawn(|| {
            apply_rt(&RtConfig {
                cpu: Some(CPU_SET_CAPACITY - 1),
                ..RtConfig::default()
            })
        })
        .join()
        .unwrap();
        assert_eq!(out.warnings.len(), 1, "no machine here has 1024 CPUs");
    }
}
