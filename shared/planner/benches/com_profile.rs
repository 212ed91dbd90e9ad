//! COM profile solve (goal: <= 0.2 ms, issue 15) for 64 and 128 segments and a 0.3 m height
//! change, by the default active-set method and by clarabel (the reference) in the same run.

#![allow(clippy::unwrap_used, missing_docs)]

use aerobot_planner::com_profile::{
    ComProfileConfig, ComProfileKind, ComProfileSolver, ComQpMethod,
};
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
            for (method_name, method) in [
                ("", ComQpMethod::ActiveSet),
                ("_clarabel", ComQpMethod::Clarabel),
            ] {
                group.bench_function(format!("solve_{name}_n{n}{method_name}"), |b| {
                    b.iter(|| {
                        black_box(
                            solver
                                .solve_with(kind, 0.0, black_box(0.55), black_box(0.85), method)
                                .unwrap(),
                        )
                    });
                });
            }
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
