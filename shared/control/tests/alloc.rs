//! Counting global allocator: `ActiveSetSolver::solve` must not touch the heap, for
//! thousands of solves on changing data, warm and cold, including degenerate problems and
//! every error path.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;
mod fixture;

use aerobot_control::solvers::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpError, QpProblem, QpSolver,
};
use aerobot_test_support::alloc::{Counting, allocations as allocs};
use common::{Degeneracy, drift_sequence, known_problem, tsid_dims};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Problems with changing data: a drifting sequence, unrelated random (also degenerate)
/// problems, and problems that fail (infeasible, rank deficient, NaN, not convex).
fn workload() -> (Vec<QpProblem>, usize) {
    let dims = tsid_dims();
    let mut v: Vec<QpProblem> = drift_sequence(3, 300)
        .into_iter()
        .map(|k| k.problem)
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for i in 0..60 {
        let deg = Degeneracy {
            duplicate: i % 2 == 0,
            parallel: i % 3 == 0,
            zero_rows: i % 4 == 0,
            eq_space_rows: i % 5 == 0,
            weakly_active: i % 6 == 0,
            over_active: i % 7 == 0,
        };
        v.push(known_problem(&mut rng, dims, deg).problem);
    }
    let good = v.len();
    let base = v[0].clone();
    let mut infeasible = base.clone();
    let row = infeasible.c_ineq.row(0).clone_owned();
    infeasible.c_ineq.set_row(1, &(-row));
    infeasible.d_ineq[1] = -infeasible.d_ineq[0] + 0.5;
    let mut rank = base.clone();
    let row = rank.a_eq.row(0).clone_owned();
    rank.a_eq.set_row(5, &(row * 2.0));
    let mut nan = base.clone();
    nan.c_ineq[(3, 4)] = f64::NAN;
    let mut nonconvex = base.clone();
    nonconvex.h *= -1.0;
    v.extend([infeasible, rank, nan, nonconvex]);
    (v, good)
}

#[test]
fn active_set_solve_allocates_nothing() {
    let dims = tsid_dims();
    let (problems, good) = workload();
    let cold_settings = ActiveSetSettings {
        warm_start: false,
        ..ActiveSetSettings::default()
    };
    let mut warm = ActiveSetSolver::new(dims);
    let mut cold = ActiveSetSolver::with_settings(dims, cold_settings).unwrap();
    let mut checksum = 0.0;
    let (mut ok, mut warm_hits, mut errors) = (0u32, 0u32, 0u32);

    let before = allocs();
    for round in 0..5 {
        for (i, p) in problems.iter().enumerate() {
            let solver: &mut dyn QpSolver = if (i + round) % 4 == 0 {
                &mut cold
            } else {
                &mut warm
            };
            match solver.solve(p) {
                Ok(sol) => {
                    assert!(i < good, "problem {i} should fail");
                    checksum += sol.objective;
                    ok += 1;
                    if sol.warm_started {
                        warm_hits += 1;
                    }
                }
                Err(e) => {
                    assert!(i >= good, "problem {i} failed: {e}");
                    assert!(matches!(
                        e,
                        QpError::Infeasible
                            | QpError::RankDeficientEqualities { .. }
                            | QpError::NonFinite { .. }
                            | QpError::NotPositiveDefinite { .. }
                    ));
                    errors += 1;
                }
            }
        }
        warm.set_warm_start(&[0, 3, 5]).unwrap();
        warm.clear_warm_start();
        assert!(problems[0].validate().is_ok());
        checksum += problems[0].kkt_residuals(warm.solution()).unwrap().max();
    }
    let after = allocs();

    assert!(checksum.is_finite());
    assert_eq!(ok as usize, 5 * good);
    assert_eq!(errors, 5 * 4);
    assert!(
        warm_hits > 1000,
        "warm path exercised only {warm_hits} times"
    );
    assert_eq!(
        after - before,
        0,
        "ActiveSetSolver::solve allocated {} times",
        after - before
    );
}

#[test]
fn counter_sees_allocations() {
    // The measurement itself works: a Vec allocation is counted.
    let before = allocs();
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    let after = allocs();
    drop(v);
    assert_eq!(after - before, 1);
}

#[test]
fn clarabel_allocations_per_solve_are_measured() {
    // Clarabel is the fallback: record what it allocates per re-solve after the build.
    let dims = tsid_dims();
    let seq: Vec<QpProblem> = drift_sequence(5, 60)
        .into_iter()
        .map(|k| k.problem)
        .collect();
    let mut s = ClarabelSolver::new(dims);
    let before_build = allocs();
    s.solve(&seq[0]).unwrap();
    let build = allocs() - before_build;
    let mut per_solve = Vec::with_capacity(seq.len());
    for p in &seq[1..] {
        let b = allocs();
        s.solve(p).unwrap();
        per_solve.push(allocs() - b);
    }
    let max = per_solve.iter().copied().max().unwrap_or(0);
    let total: u64 = per_solve.iter().sum();
    eprintln!(
        "clarabel: {build} allocations in the first solve (build), then per re-solve max {max}, \
         mean {:.1}",
        total as f64 / per_solve.len() as f64
    );
    assert!(build > 0, "the first solve builds the Clarabel solver");
    // Clarabel 0.11.1 allocates exactly one block (~400 bytes) per re-solve: its internal
    // timers (`clarabel::timers`, a HashMap per nested timer) are reset by
    // `DefaultInfo::reset` -> `Timers::reset_timer("solve")`, which drops the nested
    // "IP iteration" map, re-created by the first `timeit!` of the next solve. Not
    // configurable. Everything this wrapper does per solve (copy + update_P/q/A/b) is
    // allocation-free, so more than one allocation would be a regression here.
    assert!(max <= 1, "clarabel re-solve allocated {max} times");
}

/// The controller's 1 kHz path — `Supervisor::update` in `hold`, `track-to` (model terms +
/// projected inverse dynamics + PD) and `track-com` (model terms + TSID assembly + active-set
/// solve), mode switches and blends included — allocates nothing once the motion has started
/// (plans are built before, as the controller process receives them).
#[test]
fn controller_ticks_allocate_nothing() {
    use aerobot_control::inverse_dynamics::PdGains;
    use aerobot_control::joint_control::JointController;
    use aerobot_control::supervisor::{Mode, Supervisor, SupervisorSettings};
    use aerobot_model::aerobot::NQ;
    use aerobot_planner::com_profile::ComProfileKind;

    let fixture::Motion {
        model,
        contacts,
        q0,
        stand,
        plan,
        profile,
    } = fixture::sit_to_stand(ComProfileKind::Fast);
    // The states the controller sees: the plan's own, sampled at 1 kHz (built up front).
    let mut reference = JointController::new(&model, &contacts, &q0, PdGains::PAPER).unwrap();
    reference.start_plan(&plan);
    let n = (plan.duration * 1000.0) as usize;
    let states: Vec<([f64; NQ], [f64; NQ])> = (0..n)
        .map(|k| {
            let c = reference
                .track(&plan, k as f64 * 1e-3, &q0, &[0.0; NQ])
                .unwrap();
            (c.q_d, c.v_d)
        })
        .collect();
    let mut sup = Supervisor::new(&model, &contacts, &q0, SupervisorSettings::default()).unwrap();

    let mut modes = [0usize; 3];
    let mut checksum = 0.0;
    let mut tick = |sup: &mut Supervisor, t: f64, q: &[f64; NQ], v: &[f64; NQ]| {
        let o = sup.update(t, q, v);
        assert!(!o.fault, "controller fault at t = {t}");
        modes[o.mode as usize] += 1;
        checksum += o.tau.iter().sum::<f64>();
    };
    let before = allocs();
    let mut t = 0.0;
    for _ in 0..50 {
        tick(&mut sup, t, &q0, &[0.0; NQ]);
        t += 1e-3;
    }
    sup.start_joint_plan(plan, t);
    for (q, v) in &states {
        tick(&mut sup, t, q, v);
        t += 1e-3;
    }
    sup.start_com_profile(profile, q0, stand, true, t);
    for (q, v) in &states {
        tick(&mut sup, t, q, v);
        t += 1e-3;
    }
    sup.start_com_profile(profile, q0, stand, false, t);
    for (q, v) in &states {
        tick(&mut sup, t, q, v);
        t += 1e-3;
    }
    let after = allocs();
    assert!(checksum.is_finite());
    assert!(modes[Mode::Hold as usize] >= 50);
    assert!(modes[Mode::TrackTo as usize] >= n - 1);
    assert!(modes[Mode::TrackCom as usize] >= 2 * n - 2);
    assert_eq!(
        after - before,
        0,
        "the controller tick allocated {} times over {} ticks",
        after - before,
        50 + 3 * n
    );
}

/// The same with the push response on and an external force that drives it through `Pushed`
/// and `Braking` in `hold`, `track-to` and `track-com` (the interruption of a TSID motion, the
/// controlled stop and the feasible-wheel clamp included): still no allocation.
#[test]
fn push_response_ticks_allocate_nothing() {
    use aerobot_control::balance::{BalanceSettings, DisturbancePhase};
    use aerobot_control::supervisor::{Supervisor, SupervisorSettings};
    use aerobot_model::aerobot::{BASE_X, NQ};
    use aerobot_planner::com_profile::ComProfileKind;

    let fixture::Motion {
        model,
        contacts,
        q0,
        stand,
        plan,
        profile,
    } = fixture::sit_to_stand(ComProfileKind::Fast);
    let settings = SupervisorSettings {
        balance: BalanceSettings::ON,
        ..SupervisorSettings::default()
    };
    let mut sup = Supervisor::new(&model, &contacts, &q0, settings).unwrap();
    let mut push = [0.0; NQ];
    push[BASE_X] = 300.0;
    let mut phases = [0usize; 3];
    let mut checksum = 0.0;
    let mut t = 0.0;
    let mut v = [0.0; NQ];
    // The detector's noise window (0.3 s at rest) first: no push is detected inside it.
    for _ in 0..400 {
        sup.update_with(t, &q0, &v, &[0.0; NQ]);
        t += 1e-3;
    }
    let before = allocs();
    for start in 0..3 {
        match start {
            1 => sup.start_joint_plan(plan, t),
            2 => sup.start_com_profile(profile, q0, stand, true, t),
            _ => {}
        }
        for k in 0..300 {
            let external = if k < 100 { push } else { [0.0; NQ] };
            // A base that rolls while pushed and stops afterwards.
            v[BASE_X] = if k < 250 { 0.3 } else { 0.0 };
            let o = sup.update_with(t, &q0, &v, &external);
            phases[o.disturbance as usize] += 1;
            checksum += o.tau.iter().sum::<f64>();
            t += 1e-3;
        }
    }
    let after = allocs();
    assert!(checksum.is_finite());
    assert!(phases[DisturbancePhase::Pushed as usize] >= 200);
    assert!(phases[DisturbancePhase::Braking as usize] >= 200);
    assert_eq!(
        after - before,
        0,
        "the push response allocated {} times",
        after - before
    );
}
