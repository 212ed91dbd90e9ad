//! The shell of Aerobot's 1 kHz service processes (physics, estimator, controller): what each
//! of them does around its pure node, written once.
//!
//! * [`init`] — first thing in `main`: logging, then the **one** real-time set-up path, the
//!   `AEROBOT_RT` / `AEROBOT_RT_<PROCESS>` environment variable (set by the launcher from a
//!   scenario's `[rt.<process>]` table, and by the benchmarks); a malformed value exits 2.
//! * [`ServiceArgs`] (`--urdf`, `--ready-file`, `--wait`) and [`PhysicsLossArgs`]
//!   (`--on-physics-loss`) — flattened into each service's own `Args`.
//! * [`Shell`] — the transport, the single-instance check, the ready file, the heartbeat, the
//!   peer watchdog and the physics-loss policy (log, `Stopping` heartbeat, exit code 1). Its
//!   [`Shell::next`] hands the loop the next sample, so a service's loop reads
//!   `while let Some(s) = shell.next(&mut sub)? { publisher.publish(&node.update(&s))?; }`.
//!
//! The crate sits between `aerobot-transport` (the only iceoryx2 user) and the services;
//! `aerobot-process` keeps the start-up pieces without iceoryx2 (URDF loading, logging, RT
//! primitives, the wall clock) that CLIs and benchmarks use too.

mod args;
mod error;
mod shell;

pub use args::{OnPhysicsLoss, PhysicsLossArgs, SPIN, ServiceArgs, Wait, settings_text};
pub use error::{NextError, ReadyFileError, ShellOpenError};
pub use shell::{Next, PEER_CHECK, PHYSICS_NODE, Peer, Role, Shell, ShellConfig, qos};

/// Sets up process `name` (e.g. `"physics"`): logging to stderr (`RUST_LOG`, default `info`),
/// then the real-time settings of `AEROBOT_RT_<NAME>` or `AEROBOT_RT`
/// ([`aerobot_process::apply_rt_from_env`]: settings the system refuses are warnings; a
/// malformed value is printed and the process exits with status 2). Call it first thing in
/// `main`, before any thread is spawned, so every thread inherits the settings.
pub fn init(name: &str) -> aerobot_process::RtOutcome {
    aerobot_process::init_tracing();
    aerobot_process::apply_rt_from_env(name)
}
