//! The controllers in closed loop with the physics (one process, lockstep): sit → stand → sit
//! with `track-to` and with `track-com` (improved TSID, slow profile): no contact lost, normal
//! forces ≥ 0, the standing height reached and the sitting height regained within 1 cm.
use aerobot_planner::com_profile::ComProfileKind;
use aerobot_tests::{Method, closed_loop};

fn check(method: Method) {
    let (ticks, hip_target) = closed_loop(method, 2.5, 4.5);
    let lost = ticks.iter().filter(|t| !t.in_contact).count();
    let min_fz = ticks
        .iter()
        .map(|t| t.lambda[0].min(t.lambda[2]))
        .fold(f64::INFINITY, f64::min);
    let standing = ticks
        .iter()
        .find(|t| (t.t - 2.4).abs() < 1e-6)
        .expect("tick at 2.4 s");
    let sitting_hip = ticks[0].hip;
    let end = ticks.last().expect("ticks");
    let faults = ticks.iter().filter(|t| t.fault).count();
    eprintln!(
        "{method:?}: contact lost {lost} ticks, min normal {min_fz:.1} N, standing hip {:.4} (target {hip_target:.4}), end hip {:.4} (sitting {sitting_hip:.4}), faults {faults}",
        standing.hip, end.hip
    );
    assert_eq!(lost, 0, "a contact was lost");
    assert!(min_fz >= 0.0);
    assert!(
        (standing.hip - hip_target).abs() < 0.01,
        "standing hip {} vs {hip_target}",
        standing.hip
    );
    assert!(
        (end.hip - sitting_hip).abs() < 0.01,
        "back to sitting: {} vs {sitting_hip}",
        end.hip
    );
}

#[test]
fn to_follower_stands_and_sits() {
    check(Method::To);
}

#[test]
fn tsid_improved_slow_stands_and_sits() {
    check(Method::TsidImproved(ComProfileKind::Slow));
}

// Known open problem (kept out of the suite, see the closing note of the controllers issue):
// the paper's TSID (COM tasks only) drifts in its unregulated directions and falls on the way
// down, and both TSIDs with the fast profile end the rise with the castor at its 30 N floor
// while the wheel rolls backward, then tip when `hold` brakes the wheel.
