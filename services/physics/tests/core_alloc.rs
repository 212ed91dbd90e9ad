//! The per-tick logic (`PhysicsCore`: commands, disturbances, step, sensor sample) allocates
//! nothing after construction — checked with a counting global allocator — and follows the
//! seq / missed / rejected bookkeeping of the protocol.
#![allow(clippy::unwrap_used)] // tests may unwrap

mod common;

use aerobot_msgs::{Disturbance, DisturbanceProfile, StartMode, sensor_status};
use aerobot_physics::{CommandOutcome, CommandReject, RampStop, SafeModeConfig, SafeStop};
use aerobot_test_support::alloc::{Counting, allocations};
use common::*;

#[global_allocator]
static GLOBAL: Counting = Counting;

fn push(id: u32, link: &str) -> Disturbance {
    let mut d = Disturbance {
        id,
        profile: DisturbanceProfile::Sine.into(),
        force: [40.0, 0.0],
        frequency_hz: 5.0,
        start: StartMode::AfterReceipt.into(),
        start_ns: 2_000_000,
        duration_ns: 100_000_000,
        ..Disturbance::default()
    };
    d.set_link_name(link).unwrap();
    d
}

#[test]
fn ticks_do_not_allocate() {
    let (_, tau) = sitting();
    let mut core = core();
    let good = push(1, "torso");
    let bad = push(2, "tail");
    let before = allocations();
    for k in 0..300u64 {
        let sample = core.sensor_sample();
        core.sample_published();
        assert_eq!(sample.header.seq, k + 1);
        if k == 10 {
            core.offer_disturbance(&good).unwrap();
            assert!(core.offer_disturbance(&bad).is_err());
        }
        if k % 7 == 3 {
            let mut nan = tau;
            nan[1] = f64::NAN;
            assert!(core.offer_command(&command(1000 + k, k + 1, nan)).is_err());
        }
        // Every 5th tick the answer is missing.
        if k % 5 != 4 {
            assert_eq!(
                core.offer_command(&command(k + 1, k + 1, tau)),
                Ok(CommandOutcome::Fresh)
            );
        }
        core.step().unwrap();
    }
    let allocated = allocations() - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 300 ticks");
    assert_eq!(core.missed_commands(), 60);
    assert_eq!(core.rejected_commands(), 43);
    assert_eq!(core.rejected_disturbances(), 1);
    let probe: Vec<u8> = Vec::with_capacity(4);
    drop(std::hint::black_box(probe));
    assert_eq!(allocations() - before, 1, "the counter sees allocations");
}

#[test]
fn safe_mode_ticks_do_not_allocate() {
    let (_, tau) = sitting();
    // The ramp also with the static preload on whatever the held torques (a sitting robot's
    // are the statics): its per-tick static equilibrium runs too.
    let always = RampStop {
        static_preload_min_bend: 0.0,
        ..RampStop::default()
    };
    for (stop, ramp) in [
        (SafeStop::Ramp, RampStop::default()),
        (SafeStop::Ramp, always),
        (SafeStop::Lock, RampStop::default()),
    ] {
        let mut core = core_with(SafeModeConfig {
            stop,
            ramp,
            ..SafeModeConfig::default()
        });
        for k in 0..50u64 {
            core.sensor_sample();
            core.sample_published();
            core.offer_command(&command(k + 1, k + 1, tau)).unwrap();
            core.step().unwrap();
        }
        let before = allocations();
        // The commands stop: hold, then the stop (entry, deceleration, hold); then they
        // return, and stop again.
        for round in 0..2 {
            for _ in 0..200 {
                let s = core.sensor_sample();
                core.sample_published();
                std::hint::black_box(s);
                core.step().unwrap();
            }
            assert!(core.in_safe_mode(), "{stop:?} round {round}");
            let seq = core.seq();
            core.offer_command(&command(seq, seq, tau)).unwrap();
            core.step().unwrap();
            assert!(!core.in_safe_mode());
        }
        assert_eq!(allocations() - before, 0, "safe mode ({stop:?}) allocated");
    }
}

#[test]
fn sample_bookkeeping_follows_the_protocol() {
    let (q0, tau) = sitting();
    let mut core = core();
    let s = core.sensor_sample();
    assert_eq!(
        (s.header.seq, s.header.sim_time_ns, s.header.source_seq),
        (1, 0, 0)
    );
    assert_eq!(s.q, q0);
    // No answer: the step runs with zero torque and is counted as missed.
    core.step().unwrap();
    let s = core.sensor_sample();
    assert_eq!((s.header.seq, s.header.sim_time_ns), (2, 1_000_000));
    assert_eq!(s.tau_applied, [0.0; 6]);
    assert_eq!(s.missed_commands, 1);
    assert_ne!(s.status_flags & sensor_status::COMMAND_MISSING, 0);
    // A stale answer (to sample 1) updates the torques but is not this tick's answer.
    assert_eq!(
        core.offer_command(&command(1, 1, tau)),
        Ok(CommandOutcome::Stale)
    );
    assert!(!core.has_fresh_command());
    core.step().unwrap();
    let s = core.sensor_sample();
    assert_eq!(s.tau_applied, tau);
    assert_eq!(s.header.source_seq, 1);
    assert_eq!(s.missed_commands, 2);
    // A command for a future sample, and one with an unknown mode, are rejected.
    assert!(matches!(
        core.offer_command(&command(2, 9, tau)),
        Err(CommandReject::FutureSource {
            source_seq: 9,
            newest: 3,
            ..
        })
    ));
    let mut bad_mode = command(3, 3, tau);
    bad_mode.mode = 17;
    let err = core.offer_command(&bad_mode).unwrap_err();
    assert!(err.to_string().contains("`mode`"), "{err}");
    assert_ne!(
        core.sensor_sample().status_flags & sensor_status::COMMAND_REJECTED,
        0
    );
    core.sample_published();
    assert_eq!(
        core.sensor_sample().status_flags & sensor_status::COMMAND_REJECTED,
        0
    );
    // The fresh answer drives the step; the sample after it names it.
    assert_eq!(
        core.offer_command(&command(4, 3, tau)),
        Ok(CommandOutcome::Fresh)
    );
    core.step().unwrap();
    let s = core.sensor_sample();
    assert_eq!(
        (
            s.header.seq,
            s.header.source_seq,
            s.missed_commands,
            s.rejected_commands
        ),
        (4, 4, 2, 2)
    );
    assert_eq!(s.status_flags & sensor_status::COMMAND_MISSING, 0);
}
