//! Thousands of seeded random TSID-shaped problems with known optimum: the active-set
//! solver against the construction and against Clarabel (tight tolerances), including
//! degenerate constraint sets and slowly drifting sequences that exercise the warm start.

#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_control::solvers::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpDims, QpError, QpProblem, QpSolution,
    QpStatus,
};
use common::{
    Degeneracy, Known, drift_sequence, kkt_scale, known_problem, rel_err, tsid_dims,
    tsid_structured,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Clarabel with its tolerances tightened as far as it reliably converges.
fn tight_clarabel(d: QpDims) -> ClarabelSolver {
    let mut s = ClarabelSolver::default_settings();
    s.tol_gap_abs = 1e-12;
    s.tol_gap_rel = 1e-12;
    s.tol_feas = 1e-12;
    s.tol_ktratio = 1e-10;
    s.max_iter = 400;
    ClarabelSolver::with_settings(d, s).unwrap()
}

/// KKT residuals relative to the data scale.
fn rel_kkt(p: &QpProblem, sol: &QpSolution) -> f64 {
    p.kkt_residuals(sol).unwrap().max() / kkt_scale(p, &sol.x)
}

struct Stats {
    max_as_vs_known: f64,
    max_cl_vs_known: f64,
    max_as_vs_cl: f64,
    max_as_kkt: f64,
    /// Clarabel stopped at reduced accuracy (`AlmostSolved`): not compared.
    cl_almost: usize,
}

impl Stats {
    fn new() -> Self {
        Self {
            max_as_vs_known: 0.0,
            max_cl_vs_known: 0.0,
            max_as_vs_cl: 0.0,
            max_as_kkt: 0.0,
            cl_almost: 0,
        }
    }
}

fn check_known(
    k: &Known,
    asolver: &mut ActiveSetSolver,
    clarabel: &mut ClarabelSolver,
    tol_cl: f64,
    stats: &mut Stats,
    label: &str,
) {
    let p = &k.problem;
    let sa = asolver
        .solve(p)
        .unwrap_or_else(|e| panic!("{label}: active-set failed: {e}"))
        .clone();
    let e_known = rel_err(&sa.x, &k.x);
    let kkt = rel_kkt(p, &sa);
    assert!(
        e_known <= 1e-6,
        "{label}: active-set vs known x*: {e_known:e}"
    );
    assert!(kkt <= 1e-9, "{label}: active-set KKT residual {kkt:e}");
    stats.max_as_vs_known = stats.max_as_vs_known.max(e_known);
    stats.max_as_kkt = stats.max_as_kkt.max(kkt);
    let sc = clarabel
        .solve(p)
        .unwrap_or_else(|e| panic!("{label}: clarabel failed: {e}"));
    if sc.status == QpStatus::AlmostSolved {
        stats.cl_almost += 1;
        return;
    }
    let e_cl = rel_err(&sa.x, &sc.x);
    let e_cl_known = rel_err(&sc.x, &k.x);
    assert!(e_cl <= tol_cl, "{label}: active-set vs clarabel: {e_cl:e}");
    assert!(
        (sa.objective - sc.objective).abs() <= tol_cl * (1.0 + sa.objective.abs()),
        "{label}: objective {} vs {}",
        sa.objective,
        sc.objective
    );
    stats.max_cl_vs_known = stats.max_cl_vs_known.max(e_cl_known);
    stats.max_as_vs_cl = stats.max_as_vs_cl.max(e_cl);
}

fn report(what: &str, s: &Stats, n: usize) {
    eprintln!(
        "{what}: max rel err AS-known {:.2e}, CL-known {:.2e}, AS-CL {:.2e}, AS KKT {:.2e}, \
         clarabel AlmostSolved {}/{n}",
        s.max_as_vs_known, s.max_cl_vs_known, s.max_as_vs_cl, s.max_as_kkt, s.cl_almost
    );
    assert!(
        s.cl_almost * 100 <= n,
        "{what}: clarabel AlmostSolved too often"
    );
}

#[test]
fn random_tsid_problems_match_known_optimum_and_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let dims = tsid_dims();
    let mut asolver = ActiveSetSolver::new(dims);
    let mut clarabel = tight_clarabel(dims);
    let mut stats = Stats::new();
    let mut exact_active = 0;
    const N: usize = 400;
    for t in 0..N {
        let k = known_problem(&mut rng, dims, Degeneracy::default());
        // Re-equilibrate Clarabel for half of the problems; the other half goes through
        // the in-place update path with the scaling of an unrelated earlier problem.
        if t % 2 == 0 {
            clarabel.rebuild();
        }
        check_known(
            &k,
            &mut asolver,
            &mut clarabel,
            1e-6,
            &mut stats,
            &format!("problem {t}"),
        );
        // Strictly complementary by construction: the working set is the constructed one.
        if asolver.solution().active_set == k.active {
            exact_active += 1;
        }
    }
    report("nondegenerate", &stats, N);
    // Strict complementarity holds by construction, so the working set is the constructed
    // active set, except for a rare ill-conditioned vertex where a row is already
    // satisfied within the feasibility tolerance without being added (x* and the KKT
    // residuals are still checked above).
    assert!(
        exact_active * 100 >= N * 99,
        "active set matched only {exact_active}/{N}"
    );
}

#[test]
fn random_degenerate_problems() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let dims = tsid_dims();
    let mut asolver = ActiveSetSolver::new(dims);
    let mut clarabel = tight_clarabel(dims);
    let mut stats = Stats::new();
    let mut stats_weak = Stats::new();
    const N: usize = 400;
    for t in 0..N {
        let deg = Degeneracy {
            duplicate: rng.random_bool(0.5),
            parallel: rng.random_bool(0.5),
            zero_rows: rng.random_bool(0.5),
            eq_space_rows: rng.random_bool(0.5),
            weakly_active: rng.random_bool(0.3),
            over_active: rng.random_bool(0.3),
        };
        let k = known_problem(&mut rng, dims, deg);
        clarabel.rebuild();
        // An interior-point method converges to a weakly active row (zero slack, zero
        // multiplier) only like sqrt(duality gap): there Clarabel's x is ~1e-6..1e-5 off.
        let (tol, st) = if deg.weakly_active {
            (1e-4, &mut stats_weak)
        } else {
            (1e-6, &mut stats)
        };
        check_known(
            &k,
            &mut asolver,
            &mut clarabel,
            tol,
            st,
            &format!("problem {t} {deg:?}"),
        );
    }
    report("degenerate", &stats, N);
    report("weakly active", &stats_weak, N);
}

#[test]
fn random_small_shapes() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut stats = Stats::new();
    const N: usize = 200;
    for t in 0..N {
        let n = rng.random_range(1..=10);
        let me = rng.random_range(0..=n);
        let mi = rng.random_range(0..=14);
        let dims = QpDims::new(n, me, mi).unwrap();
        let k = known_problem(&mut rng, dims, Degeneracy::default());
        let mut asolver = ActiveSetSolver::new(dims);
        let mut clarabel = tight_clarabel(dims);
        check_known(
            &k,
            &mut asolver,
            &mut clarabel,
            1e-6,
            &mut stats,
            &format!("problem {t} {dims:?}"),
        );
    }
    report("small shapes", &stats, N);
}

#[test]
fn drifting_sequences_exercise_warm_start() {
    let dims = tsid_dims();
    const LEN: usize = 160;
    for seed in [1_u64, 2, 3] {
        let seq = drift_sequence(seed, LEN);
        let mut warm = ActiveSetSolver::new(dims);
        let cold_settings = ActiveSetSettings {
            warm_start: false,
            ..ActiveSetSettings::default()
        };
        let mut cold = ActiveSetSolver::with_settings(dims, cold_settings).unwrap();
        let mut clarabel = tight_clarabel(dims);
        let mut stats = Stats::new();
        let (mut warm_iters, mut cold_iters, mut warm_count, mut changes) = (0u64, 0u64, 0, 0);
        let mut zero_iter = 0;
        let mut prev: Option<Vec<usize>> = None;
        for (t, k) in seq.iter().enumerate() {
            let label = format!("seed {seed} tick {t}");
            check_known(k, &mut warm, &mut clarabel, 1e-6, &mut stats, &label);
            let sw = warm.solution().clone();
            let sc = cold.solve(&k.problem).unwrap();
            assert!(!sc.warm_started);
            assert!(
                rel_err(&sw.x, &sc.x) <= 1e-9,
                "{label}: warm and cold differ"
            );
            warm_iters += u64::from(sw.iterations);
            cold_iters += u64::from(sc.iterations);
            if sw.warm_started {
                warm_count += 1;
            }
            // Whenever a previous active set exists, the warm path must succeed (a cold
            // restart would show as warm_started == false).
            let prev_nonempty = prev.as_ref().is_some_and(|p| !p.is_empty());
            assert_eq!(
                sw.warm_started, prev_nonempty,
                "{label}: warm start not used"
            );
            if sw.iterations == 0 {
                zero_iter += 1;
            }
            if let Some(prev) = &prev
                && *prev != sw.active_set
            {
                changes += 1;
            }
            prev = Some(sw.active_set.clone());
        }
        eprintln!(
            "seed {seed}: warm iters {warm_iters}, cold iters {cold_iters}, warm-started \
             {warm_count}/{LEN}, zero-iteration solves {zero_iter}, active-set changes {changes}"
        );
        report(&format!("drift seed {seed}"), &stats, LEN);
        assert!(
            changes >= 5,
            "seed {seed}: the active set should change along the sequence"
        );
        assert!(
            warm_count >= LEN / 2,
            "seed {seed}: warm start used only {warm_count} times"
        );
        assert!(
            warm_iters * 5 < cold_iters,
            "seed {seed}: warm start should cut the iterations at least five-fold"
        );
    }
}

#[test]
fn infeasible_random_problems_agree() {
    // Push a constraint beyond a parallel opposite one: x-space slab with negative width.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let dims = tsid_dims();
    let mut asolver = ActiveSetSolver::new(dims);
    let mut clarabel = tight_clarabel(dims);
    for _ in 0..100 {
        let mut k = known_problem(&mut rng, dims, Degeneracy::default());
        let p = &mut k.problem;
        let (i, j) = (0, 1);
        let row = p.c_ineq.row(i).clone_owned();
        p.c_ineq.set_row(j, &(-&row));
        let width = rng.random_range(1e-3..1.0);
        p.d_ineq[j] = -p.d_ineq[i] + width; // c x >= d_i and c x <= d_i - width
        assert_eq!(asolver.solve(p).err(), Some(QpError::Infeasible));
        clarabel.rebuild();
        assert_eq!(clarabel.solve(p).err(), Some(QpError::Infeasible));
    }
}

#[test]
fn tsid_structured_problems_match_clarabel() {
    // Sparse controller-like rows (two-sided bounds = pairs of opposite normals, friction
    // cone, normal-force floors): the active-set solver against Clarabel and the KKT
    // conditions; then a drifting sequence of the same structure for the warm start.
    let dims = QpDims::new(18, 12, 28).unwrap();
    let mut asolver = ActiveSetSolver::new(dims);
    let mut clarabel = tight_clarabel(dims);
    let (mut max_err, mut max_kkt, mut active_total, mut almost) = (0.0_f64, 0.0_f64, 0, 0);
    const N: u64 = 100;
    for seed in 0..N {
        let p = tsid_structured(seed, 0.0);
        let sa = asolver
            .solve(&p)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"))
            .clone();
        max_kkt = max_kkt.max(rel_kkt(&p, &sa));
        active_total += sa.active_set.len();
        clarabel.rebuild();
        let sc = clarabel.solve(&p).unwrap();
        if sc.status == QpStatus::AlmostSolved {
            almost += 1;
            continue;
        }
        let e = rel_err(&sa.x, &sc.x);
        max_err = max_err.max(e);
        assert!(e <= 1e-6, "seed {seed}: vs clarabel {e:e}");
    }
    eprintln!(
        "structured: max rel err AS-CL {max_err:.2e}, AS KKT {max_kkt:.2e}, mean active \
         {:.2}, clarabel AlmostSolved {almost}/{N}",
        active_total as f64 / N as f64
    );
    assert!(max_kkt <= 1e-9);
    assert!(almost * 100 <= N);
    assert!(
        active_total as u64 >= N,
        "the bounds should bind in most instances"
    );

    let mut warm = ActiveSetSolver::new(dims);
    let (mut changes, mut iters) = (0, 0u32);
    let mut prev: Vec<usize> = Vec::new();
    for t in 0..150 {
        let p = tsid_structured(4242, t as f64 / 150.0);
        let sw = warm.solve(&p).unwrap().clone();
        let sc = clarabel.solve(&p).unwrap();
        assert!(rel_err(&sw.x, &sc.x) <= 1e-6, "tick {t}");
        assert!(rel_kkt(&p, &sw) <= 1e-9, "tick {t}");
        if t > 0 && sw.active_set != prev {
            changes += 1;
        }
        iters += sw.iterations;
        prev = sw.active_set.clone();
    }
    eprintln!("structured drift: {changes} active-set changes, {iters} iterations in 150 ticks");
    assert!(
        changes >= 2,
        "the active set should change along the structured sequence"
    );
}
