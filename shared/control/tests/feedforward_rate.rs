//! The TO follower's feed-forward at the paper's 500 Hz (`set_feedforward_period(0.002)`): held
//! for one tick out of two while the PD still acts every tick; every tick by default.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod fixture;

use aerobot_control::inverse_dynamics::PdGains;
use aerobot_control::joint_control::{FeedForwardPeriodError, JointController};
use aerobot_control::tsid::formulation::TsidSettings;
use aerobot_model::aerobot::NQ;
use aerobot_planner::com_profile::ComProfileKind;

#[test]
fn the_feed_forward_is_held_between_500_hz_updates_and_the_pd_is_not() {
    let m = fixture::sit_to_stand(ComProfileKind::Fast);
    let mut every = JointController::new(&m.model, &m.contacts, &m.q0, PdGains::PAPER).unwrap();
    let mut paper = every.clone();
    paper.set_feedforward_period(0.002).unwrap();
    every.start_plan(&m.plan);
    paper.start_plan(&m.plan);
    // Mid-motion, where the plan's acceleration changes from tick to tick; a measured state a
    // little off the plan so that the PD acts.
    let (mut q, v) = (m.q0, [0.0; NQ]);
    q[5] += 0.01;
    let t0 = 0.3;
    let mut ff = Vec::new();
    for k in 0..6 {
        let t = t0 + k as f64 * 1e-3;
        let a = every.track(&m.plan, t, &q, &v).unwrap();
        let b = paper.track(&m.plan, t, &q, &v).unwrap();
        ff.push((a.feed_forward.tau, b.feed_forward.tau, a.tau, b.tau, a.q_d));
    }
    for k in 0..6 {
        let (every_ff, paper_ff, _, paper_tau, q_d) = ff[k];
        if k % 2 == 0 {
            // An update tick: both compute the same feed-forward.
            assert_eq!(every_ff, paper_ff, "tick {k}");
        } else {
            // Held: the previous tick's feed-forward, while the every-tick one moved on.
            assert_eq!(paper_ff, ff[k - 1].1, "tick {k}");
            assert_ne!(every_ff, ff[k - 1].0, "tick {k}");
            // The PD is not held: the desired state moved, so did the command.
            assert_ne!(q_d, ff[k - 1].4, "tick {k}");
            assert_ne!(paper_tau, ff[k - 1].3, "tick {k}");
        }
    }
    // A new plan starts with a fresh feed-forward.
    paper.start_plan(&m.plan);
    let b = paper.track(&m.plan, t0 + 1e-3, &q, &v).unwrap();
    let a = every.track(&m.plan, t0 + 1e-3, &q, &v).unwrap();
    assert_eq!(a.feed_forward.tau, b.feed_forward.tau);
}

#[test]
fn a_bad_feed_forward_period_is_rejected() {
    let m = fixture::sit_to_stand(ComProfileKind::Fast);
    let mut c = JointController::new(&m.model, &m.contacts, &m.q0, PdGains::PAPER).unwrap();
    for bad in [f64::NAN, -0.001, f64::INFINITY] {
        let e = c.set_feedforward_period(bad).unwrap_err();
        assert!(matches!(e, FeedForwardPeriodError(p) if p.is_nan() || p == bad));
        assert!(e.to_string().contains("feed-forward period"), "{e}");
    }
    assert!(c.set_feedforward_period(0.0).is_ok());
}

#[test]
fn strict_tsid_is_the_com_tasks_and_the_regularisation_only() {
    let strict = TsidSettings::strict();
    let paper = TsidSettings::paper();
    assert!(strict.torso.is_none() && strict.posture.is_none() && strict.wheel.is_none());
    // The paper's gains and everything else as in `paper`, which adds exactly the joint
    // damping and the wheel task.
    assert_eq!(strict.com, paper.com);
    assert_eq!(strict.com.kp, [200.0, 300.0]);
    assert_eq!(strict.com.kd, [120.0, 50.0]);
    assert_eq!(strict.reg, paper.reg);
    assert_eq!(strict.constraints, paper.constraints);
    assert!(paper.torso.is_none());
    assert!(matches!(paper.posture, Some(p) if p.kp == 0.0 && p.kd == 10.0 && p.weight == 0.03));
    assert!(paper.wheel.is_some());
    strict.validate().unwrap();
}
