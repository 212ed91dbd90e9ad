//! The 1 kHz chain of pure nodes — physics core → estimator → controller → physics core —
//! allocates nothing per tick after start-up, holding and while the improved TSID stands the
//! robot up and sits it down (the planner's work is counted apart: it runs off the 1 kHz path,
//! in its own process). Checked with the counting global allocator, in lockstep, in-process.
//!
//! One test only in this binary: it counts the calling thread's allocations.
#![allow(clippy::unwrap_used)] // tests may unwrap

use aerobot_model::Data;
use aerobot_model::aerobot::sitting_pose;
use aerobot_msgs::{MotionCommand, MotionMethod, MotionTarget, ProfileName};
use aerobot_nodes::controller::{self, ControllerNode};
use aerobot_nodes::estimator::{self, Estimator};
use aerobot_nodes::physics::{self, PhysicsCore, SafeModeConfig};
use aerobot_nodes::planner::{Planner, PlannerSettings};
use aerobot_sim::{SimConfig, Simulator};
use aerobot_test_support::alloc::{Counting, count};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn motion(id: u32, target: MotionTarget, at_s: f64) -> MotionCommand {
    MotionCommand {
        id,
        target: target.into(),
        method: MotionMethod::TsidImproved.into(),
        profile: ProfileName::Fast.into(),
        at_sim_ns: (at_s * 1e9) as u64,
        ..MotionCommand::default()
    }
}

#[test]
fn the_chain_of_nodes_allocates_nothing_per_tick() {
    let path = std::path::Path::new(aerobot_test_support::urdf::PATH);
    let (model, contacts) = aerobot_process::load_aerobot(&path).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    let period_ns = physics::DEFAULT_PERIOD_NS;
    let sim = Simulator::new(
        model.clone(),
        contacts.clone(),
        SimConfig {
            dt: period_ns as f64 * 1e-9,
            ..SimConfig::default()
        },
        &q0,
    )
    .unwrap();
    let mut core = PhysicsCore::with_safe_mode(sim, period_ns, SafeModeConfig::default());
    let (filters, observer) = estimator::default_settings();
    let mut est = Estimator::new(model.clone(), contacts.clone(), &filters, observer).unwrap();
    let mut node = ControllerNode::new(
        model.clone(),
        contacts.clone(),
        controller::default_settings(),
    );
    let mut planner = Planner::new(model, contacts, PlannerSettings::default()).unwrap();
    node.queue_motion(motion(1, MotionTarget::Stand, 0.5));
    node.queue_motion(motion(2, MotionTarget::Sit, 2.5));

    // 4.5 s: hold, stand up (fast profile, ~1.5 s), stand, sit down.
    let ticks = 4_500;
    let warm_up = 10;
    let (mut per_tick, mut plans, mut planner_allocs) = (0u64, 0u32, 0u64);
    let mut last_progress = 0.0;
    for k in 0..ticks {
        let (outcome, n) = count(|| {
            let sample = core.sensor_sample();
            core.sample_published();
            let e = est.update(&sample);
            let request = node.due_request(&e);
            (e, request)
        });
        let (e, request) = outcome;
        if k >= warm_up {
            per_tick += n;
        }
        if let Some(r) = request {
            // The planner process's work, off the 1 kHz path.
            let (plan, n) = count(|| planner.plan(&r));
            planner_allocs += n;
            let t = e.header.sim_time_ns as f64 * 1e-9;
            let (accepted, n) = count(|| node.on_plan(&plan, t));
            assert!(accepted, "plan {} accepted", plan.id);
            plans += 1;
            if k >= warm_up {
                per_tick += n;
            }
        }
        let ((), n) = count(|| {
            let (command, status) = node.update(&e).unwrap();
            last_progress = status.progress;
            core.offer_command(&command).unwrap();
            core.step().unwrap();
        });
        if k >= warm_up {
            per_tick += n;
        }
    }
    assert_eq!(plans, 2, "both motions were planned");
    assert!(
        planner_allocs > 0,
        "the count sees the planner's allocations"
    );
    assert_eq!(last_progress, 1.0, "the sit-down completed");
    assert_eq!(
        per_tick,
        0,
        "allocations in {} ticks of the chain after the first {warm_up}",
        ticks - warm_up
    );
}
