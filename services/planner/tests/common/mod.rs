//! Shared test helpers: the shipped model, a planner, requests.
#![allow(dead_code, clippy::unwrap_used)]

use aerobot_msgs::{MotionMethod, MotionTarget, NQ, PlanRequest, ProfileName};
use aerobot_planner_service::{Planner, PlannerSettings};
use std::path::PathBuf;

/// `launch/aerobot.urdf` of the repository.
pub fn urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf")
}

/// A planner with default settings.
pub fn planner() -> Planner {
    planner_with(PlannerSettings::default())
}

/// A planner with `settings`.
pub fn planner_with(settings: PlannerSettings) -> Planner {
    let (model, contacts) = aerobot_process::load_aerobot(&urdf()).unwrap();
    Planner::new(model, contacts, settings).unwrap()
}

/// A request from `q0` (at rest).
pub fn request(
    q0: [f64; NQ],
    target: MotionTarget,
    method: MotionMethod,
    profile: ProfileName,
) -> PlanRequest {
    let mut r = PlanRequest {
        id: 42,
        target: target.into(),
        method: method.into(),
        profile: profile.into(),
        q0,
        ..PlanRequest::default()
    };
    r.header.seq = 17;
    r.header.sim_time_ns = 2_500_000_000;
    r
}

/// A fresh directory under the system temp dir.
pub fn temp_dir(tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir().join(format!(
        "aerobot-planner-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
