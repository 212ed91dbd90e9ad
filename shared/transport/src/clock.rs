//! `CLOCK_MONOTONIC` for header time stamps.

use iceoryx2_bb_posix::clock::{ClockType, Time};

/// `CLOCK_MONOTONIC` now, ns (the clock of [`aerobot_msgs::Header::wall_ns`]; comparable
/// between processes on one machine). Returns 0 if the clock cannot be read (never observed on
/// Linux).
pub fn monotonic_ns() -> u64 {
    match Time::now_with_clock(ClockType::Monotonic) {
        Ok(t) => t
            .seconds()
            .saturating_mul(1_000_000_000)
            .saturating_add(u64::from(t.nanoseconds())),
        Err(_) => 0,
    }
}
