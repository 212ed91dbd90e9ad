//! Per-solve latency distribution (p50 / p90 / p99 / max) of both QP solvers on the TSID
//! shape n = 18, m_eq = 12, m_in = 24, from our own timing loop into an HdrHistogram.
//!
//! `cargo run --release -p aerobot-control --example qp_timing [-- SOLVES [active-only]]`
//!
//! Scenarios: `cold` = unrelated random problems with warm start disabled; `cold seq` /
//! `warm seq` = a slowly drifting 1 kHz-like sequence without / with warm start (the
//! controller's situation). `[hot]`: the problem data is in cache (copied into one reused
//! problem before each timed solve, as the controller rewrites the same buffers);
//! `[cache-cold]`: read from a 2000-problem set larger than L2.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use aerobot_control::solvers::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpProblem, QpSolver,
};
use common::{Degeneracy, drift_sequence, known_problem, tsid_dims, tsid_structured};
use hdrhistogram::Histogram;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Copies `src` into `dst` in place (same dimensions), as the formulation layer does when
/// it rewrites the problem buffers every tick.
fn copy_into(dst: &mut QpProblem, src: &QpProblem) {
    dst.h.copy_from(&src.h);
    dst.g.copy_from(&src.g);
    dst.a_eq.copy_from(&src.a_eq);
    dst.b_eq.copy_from(&src.b_eq);
    dst.c_ineq.copy_from(&src.c_ineq);
    dst.d_ineq.copy_from(&src.d_ineq);
}

/// Times `solves` solves cycling through `problems`. With `hot`, each problem is first
/// copied (untimed) into one reused `QpProblem`, so its data is in cache as in the
/// controller; otherwise the solver reads each stored problem directly (the set is larger
/// than the L2 cache, so this includes cache misses on the problem data).
fn run(name: &str, solver: &mut dyn QpSolver, problems: &[QpProblem], solves: usize, hot: bool) {
    let mut hist =
        Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).expect("histogram bounds");
    let mut failures = 0;
    let mut iterations = 0u64;
    let mut work = problems[0].clone();
    // Warm-up pass (first Clarabel solve builds the solver).
    for p in problems.iter().take(problems.len().min(100)) {
        let _ = solver.solve(p);
    }
    for k in 0..solves {
        let src = &problems[k % problems.len()];
        let p = if hot {
            copy_into(&mut work, src);
            &work
        } else {
            src
        };
        let t0 = Instant::now();
        let r = solver.solve(p);
        let ns = t0.elapsed().as_nanos() as u64;
        match r {
            Ok(s) => iterations += u64::from(s.iterations),
            Err(_) => failures += 1,
        }
        hist.record(ns.max(1))
            .expect("value within histogram bounds");
    }
    println!(
        "{name:<30} p50 {:>8.2} us  p90 {:>8.2} us  p99 {:>8.2} us  max {:>9.2} us  \
         mean iters {:>5.2}  failures {failures}",
        hist.value_at_quantile(0.50) as f64 / 1e3,
        hist.value_at_quantile(0.90) as f64 / 1e3,
        hist.value_at_quantile(0.99) as f64 / 1e3,
        hist.max() as f64 / 1e3,
        iterations as f64 / solves as f64,
    );
}

fn main() {
    let solves: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let dims = tsid_dims();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cold: Vec<QpProblem> = (0..256)
        .map(|_| known_problem(&mut rng, dims, Degeneracy::default()).problem)
        .collect();
    let seq: Vec<QpProblem> = drift_sequence(11, 2000)
        .into_iter()
        .map(|k| k.problem)
        .collect();
    let cold_settings = ActiveSetSettings {
        warm_start: false,
        ..ActiveSetSettings::default()
    };
    println!("n = 18, m_eq = 12, m_in = 24, {solves} timed solves per line");
    for hot in [true, false] {
        let tag = if hot { "hot" } else { "cache-cold" };
        let mut s = ActiveSetSolver::with_settings(dims, cold_settings).expect("valid settings");
        run(
            &format!("active_set cold [{tag}]"),
            &mut s,
            &cold,
            solves,
            hot,
        );
        let mut s = ActiveSetSolver::with_settings(dims, cold_settings).expect("valid settings");
        run(
            &format!("active_set cold seq [{tag}]"),
            &mut s,
            &seq,
            solves,
            hot,
        );
        let mut s = ActiveSetSolver::new(dims);
        run(
            &format!("active_set warm seq [{tag}]"),
            &mut s,
            &seq,
            solves,
            hot,
        );
    }
    // The controller-like sparse rows (m_in = 28), a drifting sequence.
    let structured: Vec<QpProblem> = (0..2000)
        .map(|t| tsid_structured(4242, t as f64 / 2000.0))
        .collect();
    let sdims = structured[0].dims();
    let mut s = ActiveSetSolver::with_settings(sdims, cold_settings).expect("valid settings");
    run(
        "structured m_in=28 cold [hot]",
        &mut s,
        &structured,
        solves,
        true,
    );
    let mut s = ActiveSetSolver::new(sdims);
    run(
        "structured m_in=28 warm [hot]",
        &mut s,
        &structured,
        solves,
        true,
    );
    if std::env::args().nth(2).as_deref() == Some("active-only") {
        return;
    }
    let n_cl = (solves / 10).max(100);
    let mut s = ClarabelSolver::new(dims);
    run("clarabel cold [hot]", &mut s, &cold, n_cl, true);
    let mut s = ClarabelSolver::new(dims);
    run("clarabel seq [hot]", &mut s, &seq, n_cl, true);
}
