//! One controller tick at 1 kHz, as the controller process runs it, at the sitting pose and in
//! the middle of a sit → stand motion:
//!
//! * `tsid_tick/*` — model terms (`compute_all_terms`) + QP assembly + solve, with the
//!   allocation-free active-set solver (the default) and with clarabel on the same problem
//!   (assembly outside the clarabel timing is not subtracted: both include it);
//! * `id_step/*` — the TO follower: model terms + QR-projected inverse dynamics + PD
//!   (`JointController::track`), and the projection alone (`projected_inverse_dynamics`).
//!
//! Criterion reports means/medians; after it, every case is timed call by call (20 000 calls,
//! hdrhistogram) and p50 / p99 / p99.9 / max are printed, since a 1 kHz loop is judged by its
//! tail. Run: `cargo bench -p aerobot-control --bench tick`.
#![allow(clippy::unwrap_used, missing_docs)] // benchmark set-up

use aerobot_control::inverse_dynamics::{PdGains, projected_inverse_dynamics};
use aerobot_control::joint_control::{ContactLimits, JointController, WheelCommand};
use aerobot_control::solvers::ClarabelSolver;
use aerobot_control::tsid::controller::TsidController;
use aerobot_control::tsid::formulation::{TsidReference, TsidSettings, dims};
use aerobot_control::tsid::tasks::ComReference;
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ContactModel, Data, Model, compute_all_terms};
use aerobot_planner::com_profile::ComProfileKind;
use aerobot_planner::to::JointPlan;
use criterion::Criterion;
use nalgebra::{SMatrix, SVector};
use std::hint::black_box;
use std::time::Instant;

#[path = "../tests/fixture/mod.rs"]
mod fixture;

struct Case {
    name: &'static str,
    t: f64,
    q: [f64; NQ],
    v: [f64; NQ],
    reference: TsidReference,
}

struct Setup {
    model: Model,
    contacts: ContactModel,
    q0: [f64; NQ],
    plan: JointPlan,
    cases: Vec<Case>,
}

fn setup() -> Setup {
    let fixture::Motion {
        model,
        contacts,
        q0,
        plan,
        profile,
        ..
    } = fixture::sit_to_stand(ComProfileKind::Slow);
    // Mid-motion: the plan's desired state half-way, as the state the controllers see.
    let mut joint = JointController::new(&model, &contacts, &q0, PdGains::PAPER).unwrap();
    joint.start_plan(&plan);
    let t_mid = 0.5 * plan.duration;
    let mid = joint.track(&plan, t_mid, &q0, &[0.0; NQ]).unwrap();
    let reference_at = |t: f64, q: &[f64; NQ]| {
        let r = profile.eval(t).unwrap();
        TsidReference {
            com: ComReference {
                pos: [r.x, r.z],
                vel: [r.xd, r.zd],
                acc: [r.xdd, r.zdd],
            },
            torso_angle: 0.0,
            posture: *q,
        }
    };
    let cases = vec![
        Case {
            name: "sitting",
            t: 0.0,
            q: q0,
            v: [0.0; NQ],
            reference: reference_at(0.0, &q0),
        },
        Case {
            name: "mid_motion",
            t: t_mid,
            q: mid.q_d,
            v: mid.v_d,
            reference: reference_at(0.5 * profile.duration(), &mid.q_d),
        },
    ];
    Setup {
        model,
        contacts,
        q0,
        plan,
        cases,
    }
}

/// Calls `f` `n` times after a warm-up and prints the percentiles of single calls.
fn percentiles(name: &str, n: usize, mut f: impl FnMut()) {
    let mut hist = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).unwrap();
    for _ in 0..1000 {
        f();
    }
    for _ in 0..n {
        let start = Instant::now();
        f();
        hist.record(start.elapsed().as_nanos().max(1) as u64)
            .unwrap();
    }
    println!(
        "{name:<40} n {n:>6}  p50 {:>7.2} µs  p99 {:>7.2} µs  p99.9 {:>7.2} µs  max {:>8.2} µs",
        hist.value_at_quantile(0.5) as f64 / 1e3,
        hist.value_at_quantile(0.99) as f64 / 1e3,
        hist.value_at_quantile(0.999) as f64 / 1e3,
        hist.max() as f64 / 1e3,
    );
}

type Bench<'a> = (String, Box<dyn FnMut() + 'a>);

fn cases(s: &Setup) -> Vec<Bench<'_>> {
    let mut out: Vec<Bench<'_>> = Vec::new();
    for case in &s.cases {
        let mut tsid =
            TsidController::new(&s.model, &s.contacts, &s.q0, TsidSettings::improved()).unwrap();
        out.push((
            format!("tsid_tick/{}/active_set", case.name),
            Box::new(move || {
                black_box(tsid.update(case.t, &case.q, &case.v, &case.reference));
            }),
        ));
        // The same tick with the observer's estimate of a 300 N hip push in the dynamics (the
        // push response's feed-forward): issue 13's budget is 1.5× the tick above.
        let mut tsid =
            TsidController::new(&s.model, &s.contacts, &s.q0, TsidSettings::improved()).unwrap();
        let mut pushed = [0.0; NQ];
        pushed[0] = 300.0;
        pushed[2] = 260.0;
        out.push((
            format!("tsid_tick/{}/active_set_feed_forward", case.name),
            Box::new(move || {
                black_box(tsid.update_with(case.t, &case.q, &case.v, &case.reference, &pushed));
            }),
        ));
        let mut tsid =
            TsidController::new(&s.model, &s.contacts, &s.q0, TsidSettings::improved()).unwrap();
        let mut clarabel = ClarabelSolver::new(dims());
        out.push((
            format!("tsid_tick/{}/clarabel", case.name),
            Box::new(move || {
                tsid.assemble(case.t, &case.q, &case.v, &case.reference);
                black_box(clarabel.solve(&tsid.formulation().problem).unwrap().x[0]);
            }),
        ));
        let mut joint = JointController::new(&s.model, &s.contacts, &s.q0, PdGains::PAPER).unwrap();
        joint.start_plan(&s.plan);
        let plan = s.plan;
        out.push((
            format!("id_step/{}/track", case.name),
            Box::new(move || {
                black_box(joint.track(&plan, case.t, &case.q, &case.v).unwrap().tau);
            }),
        ));
        // The TO follower's step with the braking wheel: the wheel acceleration clamped to the
        // contact limits (two more projections) and the external force in the dynamics.
        let mut joint = JointController::new(&s.model, &s.contacts, &s.q0, PdGains::PAPER).unwrap();
        joint.start_plan(&s.plan);
        let plan = s.plan;
        let mut pushed = [0.0; NQ];
        pushed[0] = 300.0;
        let wheel = WheelCommand::Accel {
            accel: -5.0,
            limits: ContactLimits {
                min_normal_force: 25.0,
                mu: s.contacts.mu,
            },
        };
        out.push((
            format!("id_step/{}/track_braking_wheel", case.name),
            Box::new(move || {
                black_box(
                    joint
                        .track_with(&plan, case.t, &case.q, &case.v, &pushed, wheel)
                        .unwrap()
                        .tau,
                );
            }),
        ));
        let mut data = Data::new(&s.model);
        compute_all_terms(&s.model, &s.contacts, &mut data, &case.q, &case.v);
        let m = SMatrix::<f64, NQ, NQ>::from_fn(|r, c| data.m[(r, c)]);
        let h = SVector::<f64, NQ>::from_fn(|r, _| data.nle[r]);
        let jc = SMatrix::<f64, 3, NQ>::from_fn(|r, c| data.jc[(r, c)]);
        let mut actuated = [0; NU];
        actuated.copy_from_slice(&s.model.actuated[..NU]);
        let qdd = SVector::<f64, NQ>::repeat(0.1);
        out.push((
            format!("id_step/{}/projection_only", case.name),
            Box::new(move || {
                black_box(projected_inverse_dynamics(&m, &h, &jc, &qdd, &actuated).unwrap());
            }),
        ));
    }
    out
}

fn main() {
    let s = setup();
    let mut c = Criterion::default().configure_from_args();
    {
        let mut g = c.benchmark_group("controller_tick");
        for (name, mut f) in cases(&s) {
            g.bench_function(&name, |b| b.iter(&mut f));
        }
        g.finish();
    }
    c.final_summary();
    // `cargo test --benches` runs this binary in test mode: keep that quick.
    let n = if std::env::args().any(|a| a == "--bench") {
        20_000
    } else {
        100
    };
    println!("\nsingle-call percentiles:");
    for (name, f) in cases(&s) {
        percentiles(&name, n, f);
    }
}
