//! Criterion benchmarks of both QP solvers on the TSID shape n = 18, m_eq = 12, m_in = 24.
//!
//! * `cold`: each solve on a different random problem, warm start disabled.
//! * `warm_seq`: a slowly drifting sequence (the 1 kHz situation), warm start enabled.
//!
//! Run: `cargo bench -p aerobot-control --bench qp -- --measurement-time 3`.

#![allow(clippy::unwrap_used)] // tests may unwrap

#[path = "../tests/common/mod.rs"]
mod common;

use aerobot_control::solvers::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpProblem, QpSolver,
};
use common::{Degeneracy, drift_sequence, known_problem, tsid_dims};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn cold_problems() -> Vec<QpProblem> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..64)
        .map(|_| known_problem(&mut rng, tsid_dims(), Degeneracy::default()).problem)
        .collect()
}

fn bench(c: &mut Criterion) {
    let dims = tsid_dims();
    let cold = cold_problems();
    let seq: Vec<QpProblem> = drift_sequence(11, 1000)
        .into_iter()
        .map(|k| k.problem)
        .collect();

    let mut g = c.benchmark_group("qp_n18_meq12_min24");
    {
        let settings = ActiveSetSettings {
            warm_start: false,
            ..ActiveSetSettings::default()
        };
        let mut s = ActiveSetSolver::with_settings(dims, settings).unwrap();
        let mut i = 0;
        g.bench_function("active_set/cold", |b| {
            b.iter(|| {
                i = (i + 1) % cold.len();
                black_box(s.solve(black_box(&cold[i])).map(|r| r.objective).ok())
            })
        });
    }
    {
        let mut s = ActiveSetSolver::new(dims);
        let mut i = 0;
        g.bench_function("active_set/warm_seq", |b| {
            b.iter(|| {
                i = (i + 1) % seq.len();
                black_box(s.solve(black_box(&seq[i])).map(|r| r.objective).ok())
            })
        });
    }
    {
        let mut s = ClarabelSolver::new(dims);
        let mut i = 0;
        g.bench_function("clarabel/cold", |b| {
            b.iter(|| {
                i = (i + 1) % cold.len();
                black_box(
                    QpSolver::solve(&mut s, black_box(&cold[i]))
                        .map(|r| r.objective)
                        .ok(),
                )
            })
        });
    }
    {
        let mut s = ClarabelSolver::new(dims);
        let mut i = 0;
        g.bench_function("clarabel/seq", |b| {
            b.iter(|| {
                i = (i + 1) % seq.len();
                black_box(
                    QpSolver::solve(&mut s, black_box(&seq[i]))
                        .map(|r| r.objective)
                        .ok(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
