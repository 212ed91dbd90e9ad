//! Shared helpers of the physics-service tests: the model, the sitting statics, run configs
//! with a unique iceoryx2 prefix.
#![allow(dead_code, clippy::unwrap_used)]

use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{ContactModel, Data, Model, static_equilibrium};
use aerobot_msgs::{ActuatorCommand, Header};
use aerobot_physics::{Args, PhysicsCore, RunConfig};
use aerobot_sim::{SimConfig, Simulator};
use clap::Parser;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

pub fn urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf")
}

pub fn aerobot() -> (Model, ContactModel) {
    aerobot_process::load_aerobot(&urdf()).unwrap()
}

/// Sitting pose and its static torques (actuated order).
pub fn sitting() -> ([f64; 9], [f64; 6]) {
    let (model, contacts) = aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let s = static_equilibrium(&model, &contacts, &mut data, &q).unwrap();
    let mut tau = [0.0; 6];
    tau.copy_from_slice(s.tau.as_slice());
    (q, tau)
}

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A unique iceoryx2 prefix (short: unix socket paths are limited to 108 bytes).
pub fn unique_prefix(tag: &str) -> String {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("ph{tag}{}x{n}_", std::process::id())
}

/// A run config from command-line arguments (the URDF and `--iceoryx-prefix` added).
pub fn run_config(prefix: &str, extra: &[&str]) -> RunConfig {
    let urdf = urdf();
    let mut argv = vec![
        "aerobot-physics".to_string(),
        "--urdf".into(),
        urdf.display().to_string(),
        "--iceoryx-prefix".into(),
        prefix.into(),
    ];
    argv.extend(extra.iter().map(|s| s.to_string()));
    RunConfig::from_args(&Args::try_parse_from(argv).unwrap()).unwrap()
}

/// Removes the instance's node counter and asserts that nothing of `prefix` is left in
/// `/dev/shm` or under the iceoryx2 root. Call after every transport of the test is dropped.
pub fn finish(prefix: &str) {
    use aerobot_transport::{Transport, TransportConfig};
    Transport::remove_instance_segment(&TransportConfig::new("cleanup").with_prefix(prefix))
        .unwrap();
    let mut left = Vec::new();
    for dir in [
        "/dev/shm",
        "/tmp/aerobot-iceoryx2",
        "/tmp/aerobot-iceoryx2/services",
        "/tmp/aerobot-iceoryx2/nodes",
    ] {
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(prefix) {
                    left.push(e.path());
                }
            }
        }
    }
    assert!(
        left.is_empty(),
        "files of prefix {prefix} left behind: {left:#?}"
    );
}

/// A physics core at the sitting pose, 1 ms period.
pub fn core() -> PhysicsCore {
    core_with(aerobot_physics::SafeModeConfig::default())
}

/// [`core`] with the given safe-mode settings.
pub fn core_with(safe: aerobot_physics::SafeModeConfig) -> PhysicsCore {
    let (model, contacts) = aerobot();
    let (q, _) = sitting();
    let sim = Simulator::new(model, contacts, SimConfig::default(), &q).unwrap();
    PhysicsCore::with_safe_mode(sim, 1_000_000, safe)
}

/// A command `seq` answering sensor sample `source_seq` with torques `tau`.
pub fn command(seq: u64, source_seq: u64, tau: [f64; 6]) -> ActuatorCommand {
    ActuatorCommand {
        header: Header {
            seq,
            source_seq,
            ..Header::default()
        },
        tau,
        ..ActuatorCommand::default()
    }
}
