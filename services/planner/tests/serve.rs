//! The iceoryx2 adapter over the real transport (a unique prefix per test): requests in,
//! stamped plans out, failures answered too.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_msgs::{
    MotionMethod, MotionTarget, Plan, PlanKind, PlanRequest, PlanStatus, ProfileName, topics,
};
use aerobot_planner_service::{PlanServer, ServeOutcome, qos};
use aerobot_transport::{Transport, TransportConfig, WaitStrategy};
use common::{planner, request};
use std::time::Duration;

#[test]
fn serve_one_answers_each_request_with_a_stamped_plan() {
    let prefix = format!("aplan{}x_", std::process::id());
    let server_cfg = TransportConfig::new("planner").with_prefix(prefix.clone());
    let client_cfg = TransportConfig::new("controller").with_prefix(prefix.clone());
    {
        let server_t = Transport::open(&server_cfg).unwrap();
        let client_t = Transport::open(&client_cfg).unwrap();
        let mut requests = server_t
            .subscriber::<PlanRequest>(topics::PLAN_REQUEST, &qos())
            .unwrap();
        let mut plans = server_t.publisher::<Plan>(topics::PLAN, &qos()).unwrap();
        let mut send = client_t
            .publisher::<PlanRequest>(topics::PLAN_REQUEST, &qos())
            .unwrap();
        let mut receive = client_t.subscriber::<Plan>(topics::PLAN, &qos()).unwrap();

        let mut server = PlanServer::new(planner());
        let sit = server.planner().sitting_pose();
        let strategy = WaitStrategy::Block;

        // Nothing sent yet: idle.
        let idle = server
            .serve_one(
                &mut requests,
                &mut plans,
                Duration::from_millis(20),
                strategy,
            )
            .unwrap();
        assert_eq!(idle, ServeOutcome::Idle);

        // A good request and a bad one, queued together.
        let good = request(
            sit,
            MotionTarget::Stand,
            MotionMethod::Tsid,
            ProfileName::Fast,
        );
        let mut bad = request(
            sit,
            MotionTarget::Stand,
            MotionMethod::To,
            ProfileName::Fast,
        );
        bad.id = 43;
        bad.header.seq = 18;
        bad.q0[2] = f64::NAN;
        send.publish(&good).unwrap();
        send.publish(&bad).unwrap();

        let answered = server
            .serve_one(&mut requests, &mut plans, Duration::from_secs(5), strategy)
            .unwrap();
        let ServeOutcome::Answered(served) = answered else {
            panic!("expected an answer, got {answered:?}");
        };
        let got = receive
            .wait_for(Duration::from_secs(1), strategy)
            .unwrap()
            .unwrap();
        assert_eq!(got.id, 42);
        assert_eq!(
            PlanStatus::try_from(got.status),
            Ok(PlanStatus::Ok),
            "{}",
            got.message()
        );
        assert_eq!(got.kind, u32::from(PlanKind::Com));
        assert_eq!(got.header.seq, 1);
        assert_eq!(got.header.source_seq, 17);
        assert_eq!(got.header.sim_time_ns, 2_500_000_000);
        assert!(got.header.wall_ns > 0);
        assert!(got.solve_time_ns > 0);
        let mut expected = served.0;
        expected.header.wall_ns = got.header.wall_ns;
        assert_eq!(got, expected);

        // The bad request gets its typed reply and the server keeps serving.
        server
            .serve_one(&mut requests, &mut plans, Duration::from_secs(5), strategy)
            .unwrap();
        let got = receive.try_receive().unwrap().unwrap();
        assert_eq!(got.id, 43);
        assert_eq!(
            PlanStatus::try_from(got.status),
            Ok(PlanStatus::InvalidRequest)
        );
        assert!(got.message().contains("q0[2]"), "{}", got.message());
        assert_eq!((got.header.seq, got.header.source_seq), (2, 18));
        assert_eq!((server.answered(), server.failed()), (2, 1));
        assert_eq!(receive.try_receive().unwrap(), None);
    }
    Transport::remove_instance_segment(&server_cfg).unwrap();
}
