//! The pure planning function: statuses, kinds and the contents of the plans.
//!
//! Tests marked `#[cfg_attr(debug_assertions, ignore)]` run the trajectory optimisation (~0.3 s
//! in release, several seconds unoptimised): run them with
//! `cargo test --release -p aerobot-planner-service`.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_model::aerobot::{HIP_FRAME, NQ, TORSO};
use aerobot_model::{Data, center_of_mass_position, forward_kinematics};
use aerobot_msgs::{
    MotionMethod, MotionTarget, PLAN_MESSAGE_LEN, PlanKind, PlanStatus, ProfileName,
};
use aerobot_plan_codec::{decode_com_profile, decode_joint_plan};
use aerobot_planner::com_profile::{ComProfileConfig, ComProfileLimits};
use aerobot_planner_service::{Planner, PlannerSettings, accel_integral};
use common::{planner, planner_with, request};

/// A modification of a request under test.
type Edit = fn(&mut aerobot_msgs::PlanRequest);

fn status(plan: &aerobot_msgs::Plan) -> PlanStatus {
    PlanStatus::try_from(plan.status).unwrap()
}

fn hip_height(planner: &Planner, q: &[f64; NQ]) -> f64 {
    let model = planner.model();
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q);
    data.o_m_f[model.frame_id(HIP_FRAME).unwrap()].translation.y
}

#[test]
#[cfg_attr(debug_assertions, ignore = "TO: run with --release")]
fn to_stand_from_sitting_gives_a_checked_joint_plan() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let req = request(
        sit,
        MotionTarget::Stand,
        MotionMethod::To,
        ProfileName::Fast,
    );
    let t0 = std::time::Instant::now();
    let (plan, details) = p.plan_with_details(&req);
    eprintln!("TO stand: {:?}, {details:?}", t0.elapsed());
    assert_eq!(status(&plan), PlanStatus::Ok, "{}", plan.message());
    assert_eq!(plan.kind, u32::from(PlanKind::Joint));
    assert_eq!((plan.id, plan.method), (42, u32::from(MotionMethod::To)));
    assert_eq!(plan.header.source_seq, 17);
    assert!(plan.iterations > 0 && plan.objective.is_finite() && plan.objective > 0.0);
    // The dense check passed (2 % tolerance), and worst_ratio is the max of its parts.
    assert!(
        plan.worst_ratio > 0.3 && plan.worst_ratio <= 1.02,
        "{}",
        plan.worst_ratio
    );
    let max = details.ratios.iter().map(|r| r.1).fold(0.0, f64::max);
    assert_eq!(plan.worst_ratio, max);
    assert_eq!(details.ratios.len(), 4);
    let joint = decode_joint_plan(&plan).unwrap();
    assert!((joint.duration - 0.9).abs() < 1e-12);
    assert!(hip_height(&p, &joint.qn) > 0.75, "{:?}", details);
    assert_eq!(details.target_hip_height, Some(hip_height(&p, &joint.qn)));
    // The plan starts where the robot is.
    let y0 = joint.joint_state(0.0).unwrap();
    assert!((y0[2] - sit[TORSO]).abs() < 1e-9);
}

#[test]
#[cfg_attr(debug_assertions, ignore = "TO: run with --release")]
fn to_sit_from_standing_returns_to_the_sitting_joints() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let stand = p.plan(&request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    assert_eq!(status(&stand), PlanStatus::Ok, "{}", stand.message());
    let req = request(
        stand.qn,
        MotionTarget::Sit,
        MotionMethod::To,
        ProfileName::Fast,
    );
    let plan = p.plan(&req);
    assert_eq!(status(&plan), PlanStatus::Ok, "{}", plan.message());
    let joint = decode_joint_plan(&plan).unwrap();
    for j in aerobot_planner::sample::TO_JOINTS {
        assert!((joint.qn[j] - sit[j]).abs() < 1e-12, "joint {j}");
    }
    assert!((hip_height(&p, &joint.qn) - hip_height(&p, &sit)).abs() < 1e-9);
}

#[test]
fn tsid_fast_stand_from_sitting_gives_a_com_profile_to_the_standing_com() {
    let mut p = planner();
    let sit = p.sitting_pose();
    for method in [MotionMethod::Tsid, MotionMethod::TsidImproved] {
        let req = request(sit, MotionTarget::Stand, method, ProfileName::Fast);
        let (plan, details) = p.plan_with_details(&req);
        assert_eq!(status(&plan), PlanStatus::Ok, "{}", plan.message());
        assert_eq!(plan.kind, u32::from(PlanKind::Com));
        assert_eq!(plan.method, u32::from(method));
        assert_eq!(plan.profile, u32::from(ProfileName::Fast));
        assert_eq!(plan.q0, sit);
        assert!(hip_height(&p, &plan.qn) > 0.75);
        assert!(details.final_pose_iterations > 0);
        let profile = decode_com_profile(&plan).unwrap();
        assert!((profile.duration() - 0.9).abs() < 1e-12);
        let model = p.model();
        let mut data = Data::new(model);
        let c0 = center_of_mass_position(model, &mut data, &sit);
        let c1 = center_of_mass_position(model, &mut data, &plan.qn);
        assert!((profile.x0() - c0.x).abs() < 1e-12);
        assert!((profile.start_height() - c0.y).abs() < 1e-12);
        assert!(
            (profile.end_height() - c1.y).abs() < 1e-9,
            "{} vs {}",
            profile.end_height(),
            c1.y
        );
        assert!(c1.y - c0.y > 0.2, "the COM rises: {} -> {}", c0.y, c1.y);
        // ∫ z̈² dt: exact Gauss rule vs a fine midpoint sum.
        let n = 20_000;
        let dt = profile.duration() / n as f64;
        let mid: f64 = (0..n)
            .map(|i| profile.eval((i as f64 + 0.5) * dt).unwrap().zdd.powi(2) * dt)
            .sum();
        assert!(
            (plan.objective - mid).abs() < 1e-6 * mid,
            "{} vs {mid}",
            plan.objective
        );
        assert_eq!(plan.objective, accel_integral(&profile));
        let accel = details.ratios.iter().find(|r| r.0 == "accel").unwrap().1;
        assert!((accel - profile.peak_abs_accel() / 8.0).abs() < 1e-12);
        assert!(plan.worst_ratio > 0.0 && plan.worst_ratio < 1.0);
    }
}

#[test]
fn tsid_slow_profile_is_longer_and_gentler() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let fast = p.plan(&request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    let slow = p.plan(&request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Slow,
    ));
    assert_eq!(status(&slow), PlanStatus::Ok, "{}", slow.message());
    assert_eq!(slow.profile, u32::from(ProfileName::Slow));
    assert!((slow.duration - 1.6).abs() < 1e-12);
    let (f, s) = (
        decode_com_profile(&fast).unwrap(),
        decode_com_profile(&slow).unwrap(),
    );
    assert!(s.peak_abs_accel() < f.peak_abs_accel());
    assert!(slow.objective < fast.objective);
}

#[test]
fn height_target_reaches_the_requested_hip_height() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let mut req = request(
        sit,
        MotionTarget::Height,
        MotionMethod::Tsid,
        ProfileName::Slow,
    );
    req.height = 0.7;
    let (plan, details) = p.plan_with_details(&req);
    assert_eq!(status(&plan), PlanStatus::Ok, "{}", plan.message());
    assert!((hip_height(&p, &plan.qn) - 0.7).abs() < 1e-5, "{details:?}");
}

#[test]
fn unreachable_height_is_infeasible_with_a_message() {
    let mut p = planner();
    let sit = p.sitting_pose();
    for method in [MotionMethod::To, MotionMethod::Tsid] {
        let mut req = request(sit, MotionTarget::Height, method, ProfileName::Fast);
        req.height = 3.0;
        let plan = p.plan(&req);
        assert_eq!(status(&plan), PlanStatus::Infeasible);
        assert!(plan.message().contains("final-pose"), "{}", plan.message());
        assert_eq!(
            (plan.id, plan.method, plan.header.source_seq),
            (42, u32::from(method), 17)
        );
        assert_eq!(plan.iterations, 0);
    }
}

#[test]
fn a_profile_beyond_its_acceleration_bound_is_infeasible() {
    let settings = PlannerSettings {
        com: ComProfileConfig {
            fast: ComProfileLimits {
                duration: 0.9,
                accel_max: 0.2,
            },
            ..ComProfileConfig::default()
        },
        ..PlannerSettings::default()
    };
    let mut p = planner_with(settings);
    let sit = p.sitting_pose();
    let plan = p.plan(&request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    assert_eq!(status(&plan), PlanStatus::Infeasible);
    assert!(plan.message().contains("COM profile"), "{}", plan.message());
}

#[test]
fn non_finite_state_is_an_invalid_request_naming_the_entry() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let mut req = request(
        sit,
        MotionTarget::Stand,
        MotionMethod::To,
        ProfileName::Fast,
    );
    req.q0[4] = f64::NAN;
    let plan = p.plan(&req);
    assert_eq!(status(&plan), PlanStatus::InvalidRequest);
    assert!(plan.message().contains("q0[4]"), "{}", plan.message());
    let mut req = request(
        sit,
        MotionTarget::Sit,
        MotionMethod::Tsid,
        ProfileName::Fast,
    );
    req.v0[8] = f64::INFINITY;
    let plan = p.plan(&req);
    assert_eq!(status(&plan), PlanStatus::InvalidRequest);
    assert!(plan.message().contains("v0[8]"), "{}", plan.message());
    assert_eq!((plan.id, plan.header.source_seq), (42, 17));
}

#[test]
fn unknown_enums_and_bad_heights_are_invalid_requests_naming_the_field() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let base = request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    );
    let cases: [(&str, Edit); 5] = [
        ("`target`", |r| r.target = 7),
        ("`method`", |r| r.method = 3),
        ("`profile`", |r| r.profile = 2),
        ("`height` = -0.5", |r| {
            r.target = MotionTarget::Height.into();
            r.height = -0.5;
        }),
        ("`height` = NaN", |r| {
            r.target = MotionTarget::Height.into();
            r.height = f64::NAN;
        }),
    ];
    for (needle, edit) in cases {
        let mut req = base;
        edit(&mut req);
        let plan = p.plan(&req);
        assert_eq!(status(&plan), PlanStatus::InvalidRequest, "{needle}");
        assert!(
            plan.message().contains(needle),
            "{needle}: {}",
            plan.message()
        );
        assert!(plan.message().len() <= PLAN_MESSAGE_LEN);
    }
    // The method is echoed as received, even when unknown.
    let mut req = base;
    req.method = 3;
    assert_eq!(p.plan(&req).method, 3);
}

#[test]
fn a_start_beyond_the_joint_limits_has_no_final_pose() {
    let mut p = planner();
    let mut q = p.sitting_pose();
    q[aerobot_model::aerobot::STABILISER] = 1.5; // beyond its upper limit
    let plan = p.plan(&request(
        q,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    assert_eq!(status(&plan), PlanStatus::Infeasible, "{}", plan.message());
    assert!(plan.message().contains("final-pose"), "{}", plan.message());
}

#[test]
fn sit_from_sitting_is_a_zero_com_profile() {
    let mut p = planner();
    let sit = p.sitting_pose();
    let plan = p.plan(&request(
        sit,
        MotionTarget::Sit,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    assert_eq!(status(&plan), PlanStatus::Ok, "{}", plan.message());
    for (j, (a, b)) in plan.qn.iter().zip(&sit).enumerate() {
        assert!((a - b).abs() < 1e-9, "q[{j}]");
    }
    let profile = decode_com_profile(&plan).unwrap();
    assert!(profile.peak_abs_accel() < 1e-9);
}
