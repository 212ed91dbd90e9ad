//! SQP on a random smooth problem of the TO's size (40 variables, 60 residuals,
//! 10 equalities, 400 inequalities), from a cold start.

#![allow(clippy::unwrap_used, missing_docs)]

#[path = "../tests/common/random_nlp.rs"]
mod random_nlp;

use aerobot_planner::sqp::{HessianApprox, SqpSettings, SqpSolver};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DVector;
use random_nlp::RandomNlp;
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("sqp");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    let mut problem = RandomNlp::new(42, 40, 60, 10, 400);
    let x0 = DVector::zeros(40);
    let variants = [
        ("gn_reuse_qp", HessianApprox::GaussNewton, true),
        ("gn_rebuild_qp", HessianApprox::GaussNewton, false),
        ("bfgs_reuse_qp", HessianApprox::DampedBfgs, true),
    ];
    for (name, hessian, reuse) in variants {
        let mut solver = SqpSolver::new(SqpSettings {
            hessian,
            reuse_qp_solver: reuse,
            ..SqpSettings::default()
        })
        .unwrap();
        let report = solver.solve(&mut problem, &x0).unwrap().report;
        println!("sqp/{name}: {report:?}");
        group.bench_function(format!("random_n40_eq10_ineq400_{name}"), |b| {
            b.iter(|| black_box(solver.solve(&mut problem, black_box(&x0)).unwrap()));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
