//! The controllers in closed loop with the physics (one process, lockstep): sit → stand → sit
//! with `track-to` and with `track-com` (paper and improved TSID, slow and fast profiles): no
//! contact lost, normal forces ≥ 0, and the controlled height reached within 1 cm standing and
//! sitting — the hip height for the TO follower (it tracks joint angles), the COM height for
//! TSID (it tracks the COM profile; the posture it stands in is its own).
use aerobot_planner::com_profile::ComProfileKind;
use aerobot_tests::{Method, closed_loop};

fn check(method: Method) {
    let (ticks, targets) = closed_loop(method, 2.5, 4.5);
    let lost = ticks.iter().filter(|t| !t.in_contact).count();
    let min_fz = ticks
        .iter()
        .map(|t| t.lambda[0].min(t.lambda[2]))
        .fold(f64::INFINITY, f64::min);
    let standing = ticks
        .iter()
        .find(|t| (t.t - 2.4).abs() < 1e-6)
        .expect("tick at 2.4 s");
    let end = ticks.last().expect("ticks");
    let faults = ticks.iter().filter(|t| t.fault).count();
    let (stand, stand_target, sit, sit_target) = match method {
        Method::To => (standing.hip, targets.stand_hip, end.hip, ticks[0].hip),
        _ => (
            standing.com[1],
            targets.stand_com_z,
            end.com[1],
            targets.sit_com_z,
        ),
    };
    eprintln!(
        "{method:?}: contact lost {lost} ticks, min normal {min_fz:.1} N, standing {stand:.4} \
         (target {stand_target:.4}), end {sit:.4} (target {sit_target:.4}), faults {faults}"
    );
    assert_eq!(lost, 0, "a contact was lost");
    assert!(min_fz >= 0.0);
    assert_eq!(faults, 0, "controller faults");
    assert!(
        (stand - stand_target).abs() < 0.01,
        "standing height {stand} vs {stand_target}"
    );
    assert!(
        (sit - sit_target).abs() < 0.01,
        "back to sitting: {sit} vs {sit_target}"
    );
}

#[test]
fn to_follower_stands_and_sits() {
    check(Method::To);
}

#[test]
fn tsid_paper_slow_stands_and_sits() {
    check(Method::Tsid(ComProfileKind::Slow));
}

#[test]
fn tsid_paper_fast_stands_and_sits() {
    check(Method::Tsid(ComProfileKind::Fast));
}

#[test]
fn tsid_improved_slow_stands_and_sits() {
    check(Method::TsidImproved(ComProfileKind::Slow));
}

#[test]
fn tsid_improved_fast_stands_and_sits() {
    check(Method::TsidImproved(ComProfileKind::Fast));
}
