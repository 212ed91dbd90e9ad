//! COM profile solve (goal: <= 1 ms) for the default 64 segments and a 0.3 m height change.

#![allow(clippy::unwrap_used, missing_docs)]

use aerobot_planner::com_profile::{ComProfileConfig, ComProfileKind, ComProfileSolver};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("com_profile");
    for n in [64usize, 128] {
        let config = ComProfileConfig {
            n_segments: n,
            ..ComProfileConfig::default()
        };
        let mut solver = ComProfileSolver::new(config).unwrap();
        for (name, kind) in [
            ("fast", ComProfileKind::Fast),
            ("slow", ComProfileKind::Slow),
        ] {
            group.bench_function(format!("solve_{name}_n{n}"), |b| {
                b.iter(|| {
                    black_box(
                        solver
                            .solve(kind, 0.0, black_box(0.55), black_box(0.85))
                            .unwrap(),
                    )
                });
            });
        }
        group.bench_function(format!("setup_n{n}"), |b| {
            b.iter(|| black_box(ComProfileSolver::new(config).unwrap()));
        });
    }
    let p = ComProfileSolver::new(ComProfileConfig::default())
        .unwrap()
        .solve(ComProfileKind::Fast, 0.0, 0.55, 0.85)
        .unwrap();
    group.bench_function("eval", |b| {
        let mut t = 0.0;
        b.iter(|| {
            t = if t > 1.0 { 0.0 } else { t + 1e-3 };
            black_box(p.eval(black_box(t)).unwrap())
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
