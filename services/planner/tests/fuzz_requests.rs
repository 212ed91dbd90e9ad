//! Property-based fuzzing of plan requests as the planner receives them (issue 17): any
//! [`PlanRequest`] (unknown enums, NaN states, any height) is accepted or refused naming its
//! field, and described for the log, without panicking. The requests the controller derives
//! from motion commands arrive this way. `PROPTEST_CASES=100000 cargo test -p
//! aerobot-planner-service --release --test fuzz_requests` runs longer.
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use aerobot_msgs::PlanRequest;
use aerobot_planner_service::{describe_request, validate_request};
use aerobot_test_support::fuzz::{config, watchdog};
use proptest::prelude::*;

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![0.0, 0.75, -1.0, f64::NAN, f64::INFINITY, 1e308]),
        any::<f64>(),
    ]
}

fn request() -> impl Strategy<Value = PlanRequest> {
    (
        (any::<u32>(), 0u32..8, 0u32..5, 0u32..4, float()),
        prop::collection::vec(
            prop::sample::select(vec![0.0, 0.5, f64::NAN, f64::INFINITY]),
            36,
        ),
    )
        .prop_map(|((id, target, method, profile, height), states)| {
            let mut r = PlanRequest {
                id,
                target,
                method,
                profile,
                height,
                ..PlanRequest::default()
            };
            for (i, x) in states.into_iter().enumerate() {
                let (k, j) = (i / 9, i % 9);
                [&mut r.q0, &mut r.v0, &mut r.a0, &mut r.qn][k][j] = x;
            }
            r
        })
}

proptest! {
    #![proptest_config(config(4096))]

    #[test]
    fn any_request_is_accepted_or_refused_naming_the_field(r in request()) {
        let _w = watchdog("fuzz_requests", Duration::from_secs(10));
        let _ = describe_request(&r);
        if let Err(e) = validate_request(&r) {
            let msg = e.to_string();
            prop_assert!(msg.contains("field `"), "{}", msg);
        } else {
            let all = r.q0.iter().chain(&r.v0).chain(&r.a0).chain(&r.qn);
            prop_assert!(all.copied().all(f64::is_finite));
        }
    }
}
