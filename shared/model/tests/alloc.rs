//! After `Data::new`, the algorithms allocate nothing (counting global allocator).

#![allow(clippy::unwrap_used)]

mod common;
use aerobot_model::aerobot::sitting_pose;
use aerobot_model::spatial::Force;
use aerobot_model::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local!(static COUNTING: Cell<bool> = const { Cell::new(false) });

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn algorithms_do_not_allocate_after_data_is_built() {
    let (model, contacts) = common::aerobot();
    let mut data = Data::new(&model);
    let q = sitting_pose(&model, &contacts, &mut data).unwrap();
    let v = [0.1, -0.2, 0.3, 1.0, -0.5, 0.7, 0.2, -1.0, 0.4];
    let a = [0.5; 9];
    let tau = [1.0; 9];
    let fext = vec![Force::new(0.0, 300.0, 0.0); model.nv()];
    let mut jac = nalgebra::DMatrix::zeros(3, model.nv());

    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..100 {
        forward_kinematics(&model, &mut data, &q);
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        forward_kinematics_with_acceleration(&model, &mut data, &q, &v, &a);
        crba(&model, &mut data, &q);
        rnea(&model, &mut data, &q, &v, &a);
        nonlinear_effects(&model, &mut data, &q, &v);
        generalized_gravity(&model, &mut data, &q);
        aba(&model, &mut data, &q, &v, &tau, Some(&fext));
        center_of_mass(&model, &mut data, &q, &v, &a);
        let _ = zmp(&model, &data);
        jacobian_center_of_mass(&model, &mut data, &q);
        forward_kinematics_with_velocity(&model, &mut data, &q, &v);
        contact_jacobian(&model, &contacts, &mut data);
        let _ = contact_points(&contacts, &data).support_segment();
        frame_jacobian(
            &model,
            &data,
            contacts.castor_frame,
            nalgebra::Vector2::zeros(),
            &mut jac,
        );
        compute_all_terms(&model, &contacts, &mut data, &q, &v);
        let mut l = data.m.clone_owned();
        std::hint::black_box(&mut l);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(false));
    // The deliberate clone above allocates once per iteration: proves the counter works.
    assert_eq!(
        after - before,
        100,
        "the algorithms allocated {} times",
        after - before - 100
    );
}
