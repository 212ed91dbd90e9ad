//! Heap use of the steady-state hot path (publish / receive / wait).
//!
//! Receiving and every kind of wait allocate nothing. Publishing allocates exactly one small
//! block per sample *inside iceoryx2 0.10*, freed again when the sample is sent:
//! `Publisher::loan_uninit` → `SampleMutUninit::new` (iceoryx2 `src/sample_mut_uninit.rs`
//! l. 327) → `ChunkMutSharedState::new` (`src/port/details/chunk_mut_shared_state.rs` l. 102)
//! → `SingleThreaded::new` = `Rc::new` (iceoryx2-cal `src/arc_sync_policy/single_threaded.rs`
//! l. 69). There is no loan path without it in 0.10. The test pins that exact count so an
//! iceoryx2 upgrade that removes it (or adds more) is noticed.
//!
//! One test only in this binary: the counting allocator is global, so no other test may run
//! concurrently.
#![allow(clippy::unwrap_used)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use aerobot_msgs::*;
use aerobot_transport::*;
use common::TestEnv;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
static FREES: AtomicU64 = AtomicU64::new(0);
static MAX_SIZE: AtomicU64 = AtomicU64::new(0);

fn count_alloc(layout: Layout) {
    if COUNTING.load(Ordering::Relaxed) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        MAX_SIZE.fetch_max(layout.size() as u64, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_alloc(layout);
        // SAFETY: caller upholds GlobalAlloc's contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.load(Ordering::Relaxed) {
            FREES.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: caller upholds GlobalAlloc's contract.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_alloc(layout);
        // SAFETY: caller upholds GlobalAlloc's contract.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_alloc(layout);
        // SAFETY: caller upholds GlobalAlloc's contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[derive(Debug, Default, PartialEq, Eq)]
struct Heap {
    allocs: u64,
    frees: u64,
    max_size: u64,
}

/// Runs `f` with counting on and returns what it did to the heap (accumulated over calls).
fn counted<R>(heap: &mut Heap, f: impl FnOnce() -> R) -> R {
    ALLOCS.store(0, Ordering::SeqCst);
    FREES.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let r = f();
    COUNTING.store(false, Ordering::SeqCst);
    heap.allocs += ALLOCS.load(Ordering::SeqCst);
    heap.frees += FREES.load(Ordering::SeqCst);
    heap.max_size = heap.max_size.max(MAX_SIZE.swap(0, Ordering::SeqCst));
    r
}

#[test]
fn hot_path_heap_use_in_steady_state() {
    let env = TestEnv::new("al");
    {
        let t = Transport::open(&env.config("alloc")).unwrap();
        let qos = PubSubQos::default();
        let mut sensor_pub = t.publisher::<SensorSample>(topics::SENSOR, &qos).unwrap();
        let mut sensor_sub = t.subscriber::<SensorSample>(topics::SENSOR, &qos).unwrap();
        let mut cmd_pub = t
            .publisher::<ActuatorCommand>(topics::COMMAND, &qos)
            .unwrap();
        let mut cmd_sub = t
            .subscriber::<ActuatorCommand>(topics::COMMAND, &qos)
            .unwrap();

        let mut polled = t
            .polled_subscriber::<SensorSample>(topics::SENSOR, &qos)
            .unwrap();
        let mut publish_heap = Heap::default();
        let mut receive_heap = Heap::default();
        let mut sample = SensorSample::default();
        let mut tick = |seq: u64, publish_heap: &mut Heap, receive_heap: &mut Heap| {
            sample.header.seq = seq;
            // 4 publishes per tick.
            counted(publish_heap, || {
                sensor_pub.publish(&sample).unwrap();
                cmd_pub.publish_with(|c| c.header.source_seq = seq).unwrap();
                sensor_pub.publish(&sample).unwrap();
                sensor_pub.publish(&sample).unwrap();
            });
            counted(receive_heap, || {
                let s = sensor_sub
                    .wait_for(Duration::from_millis(100), WaitStrategy::Block)
                    .unwrap()
                    .unwrap();
                assert_eq!(s.header.seq, seq);
                let c = cmd_sub.receive_latest().unwrap().unwrap();
                assert_eq!(c.header.source_seq, seq);
                let _ = sensor_sub
                    .wait_latest(Duration::from_millis(100), WaitStrategy::BusyPoll)
                    .unwrap()
                    .unwrap();
                assert_eq!(sensor_sub.try_receive().unwrap(), None);
                // Waits that time out: blocking, spinning then blocking, busy polling.
                for strategy in [
                    WaitStrategy::Block,
                    WaitStrategy::SpinThenBlock {
                        spin: Duration::from_micros(50),
                    },
                    WaitStrategy::BusyPoll,
                    WaitStrategy::PreWake {
                        period: Duration::from_micros(100),
                        lead: Duration::from_micros(30),
                        poll: Duration::from_micros(20),
                    },
                ] {
                    assert_eq!(
                        cmd_sub
                            .wait_for(Duration::from_micros(150), strategy)
                            .unwrap(),
                        None
                    );
                }
                t.wait(Duration::from_micros(100)).unwrap();
                let _ = stop_requested();
                let _ = monotonic_ns();
                assert!(polled.try_receive().unwrap().is_some());
                let _ = polled.receive_latest().unwrap();
                assert_eq!(
                    polled
                        .wait_for(Duration::from_micros(50), WaitStrategy::Block)
                        .unwrap(),
                    None
                );
                // A timed wait on the polled subscriber: sleeps to the predicted time, polls,
                // retries, times out.
                assert_eq!(
                    polled
                        .wait_for(
                            Duration::from_micros(300),
                            WaitStrategy::Timed {
                                period: Duration::from_micros(100),
                                lead: Duration::from_micros(30),
                                poll: Duration::from_micros(20),
                            },
                        )
                        .unwrap(),
                    None
                );
                let _ = sensor_sub.publisher_count();
                let _ = sensor_pub.subscriber_count();
            });
        };

        // Warm-up: connections between ports are established on first use.
        for seq in 1..=50 {
            tick(seq, &mut Heap::default(), &mut Heap::default());
        }
        const TICKS: u64 = 500;
        for seq in 51..51 + TICKS {
            tick(seq, &mut publish_heap, &mut receive_heap);
        }

        assert_eq!(
            receive_heap,
            Heap::default(),
            "receive/wait must not touch the heap"
        );
        let publishes = 4 * TICKS;
        assert_eq!(
            publish_heap.allocs, publishes,
            "expected exactly iceoryx2's one Rc per loan; if this is now 0, iceoryx2 fixed it: \
             tighten this test to zero"
        );
        assert_eq!(
            publish_heap.frees, publishes,
            "every per-loan block is freed again"
        );
        assert!(publish_heap.max_size <= 64, "{publish_heap:?}");
        println!(
            "{publishes} publishes: {} allocations of <= {} bytes (all freed); \
             receive/wait: {} allocations",
            publish_heap.allocs, publish_heap.max_size, receive_heap.allocs
        );
    }
    env.finish();
}
