//! The evaluations meant for playback at 1 kHz (`ComProfile::eval`, `JointSplines::eval`)
//! and the COM solver's re-solve (`ComProfileSolver::solve`, the active-set method; clarabel's
//! re-solve allocates a few buffers, so its reference path is not claimed) allocate nothing: counted by a global allocator (per thread, so parallel tests do not
//! interfere).

#![allow(clippy::unwrap_used)]

use aerobot_planner::com_profile::{
    ComProfileConfig, ComProfileKind, ComProfileSolver, ComQpMethod,
};
use aerobot_planner::poly::{BoundaryState, FitKind, JointSplines, PolyBasis};
use aerobot_test_support::alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn com_profile_resolve_does_not_allocate() {
    let mut solver = ComProfileSolver::new(ComProfileConfig::default()).unwrap();
    solver
        .solve_with(
            ComProfileKind::Fast,
            0.0,
            0.55,
            0.85,
            ComQpMethod::ActiveSet,
        )
        .unwrap();
    let before = allocations();
    let mut acc = 0.0;
    for (kind, z0, z1) in [
        (ComProfileKind::Fast, 0.55, 0.85),
        (ComProfileKind::Slow, 0.85, 0.6),
        (ComProfileKind::Fast, 0.7, 0.7),
    ] {
        acc += solver.solve(kind, 0.0, z0, z1).unwrap().end_height();
    }
    assert_eq!(allocations() - before, 0, "the COM re-solve allocated");
    assert!(acc.is_finite());
    assert_eq!(solver.clarabel_fallbacks, 0);
}

#[test]
fn com_profile_eval_does_not_allocate() {
    let profile = ComProfileSolver::new(ComProfileConfig::default())
        .unwrap()
        .solve(ComProfileKind::Fast, 0.0, 0.55, 0.85)
        .unwrap();
    let before = allocations();
    let mut acc = 0.0;
    for i in 0..2000 {
        let r = profile.eval(i as f64 * 1e-3 - 0.5).unwrap();
        acc += r.z + r.zdd;
    }
    let copy = profile; // Copy, on the stack
    acc += copy.eval(0.3).unwrap().z;
    assert_eq!(allocations() - before, 0);
    assert!(acc.is_finite());
}

#[test]
fn joint_spline_eval_does_not_allocate() {
    let basis = PolyBasis::new(0.9).unwrap();
    let start = [BoundaryState::at_rest(0.1); 5];
    let end = [BoundaryState::at_rest(-0.4); 5];
    let splines = JointSplines::fit(basis, &start, &end, FitKind::MinJerk).unwrap();
    let (mut q, mut qd, mut qdd) = ([0.0; 5], [0.0; 5], [0.0; 5]);
    let before = allocations();
    for i in 0..1000 {
        splines
            .eval_clamped(i as f64 * 1e-3, &mut q, &mut qd, &mut qdd)
            .unwrap();
    }
    assert_eq!(allocations() - before, 0);
    assert!((q[0] + 0.4).abs() < 1e-12);
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v: Vec<f64> = std::hint::black_box(Vec::with_capacity(16));
    assert!(
        allocations() > before,
        "counting allocator is not installed"
    );
    assert_eq!(v.capacity(), 16);
}
