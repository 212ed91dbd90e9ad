//! Typed subscriber with blocking, spinning, busy-polling and pre-waking waits.

use core::fmt;
use std::time::{Duration, Instant};

use aerobot_msgs::WireMessage;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::{FileDescriptorBased, PortFactory, ipc};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::signal::{stop_latched, stop_requested};
use crate::{
    ReceiveError, STOP_POLL_PERIOD, TIMED_IDLE_AFTER, TIMED_RETRY, WaitError, WaitStrategy,
};

/// How often a spinning wait consults the signal handler (between checks it only reads the
/// latched flag).
const SPIN_SIGNAL_POLL: Duration = Duration::from_millis(1);

/// How long a blocking wait of a polled subscriber ([`crate::Transport::polled_subscriber`])
/// sleeps between looks at its queue.
pub const POLLED_SLEEP: Duration = Duration::from_millis(1);

/// Upper bound of samples [`Subscriber::receive_latest`] drains in one call (a subscriber
/// queue holds at most `subscriber_max_buffer_size` samples per publisher).
pub const MAX_DRAIN: usize = 1024;

/// Receives samples of `T` from one topic. Samples are copied out of shared memory and
/// released at once, so a `Subscriber` never holds a loan between calls.
///
/// Created by [`crate::Transport::subscriber`]. Receiving and waiting do not allocate (checked
/// by the crate's counting-allocator test).
pub struct Subscriber<T: WireMessage> {
    pub(crate) topic: &'static str,
    pub(crate) port: IoxSubscriber<ipc::Service, T, ()>,
    /// The topic's event listener and its socket (polled by blocking waits); `None` for a
    /// polled subscriber ([`crate::Transport::polled_subscriber`]), which no publisher wakes.
    pub(crate) listener: Option<(Listener<ipc::Service>, i32)>,
    pub(crate) service: PubSubFactory<ipc::Service, T, ()>,
    pub(crate) received: u64,
    pub(crate) dropped: u64,
    /// Publication time ([`aerobot_msgs::Header::wall_ns`]) of the newest sample received;
    /// 0 before the first. [`WaitStrategy::PreWake`] predicts the next one from it.
    pub(crate) last_publish_ns: u64,
    /// [`WaitStrategy::Timed`]: the predicted publication time of the next sample (0: none
    /// yet) and the `last_publish_ns` it was predicted from (see [`Schedule`]).
    pub(crate) schedule: Schedule,
}

/// [`WaitStrategy::Timed`]'s prediction of the next publication. A periodic producer
/// publishes on its schedule plus a lateness that jitters (its own wake-up, its compute, a
/// stall of the host); the next sample is expected one period after the *schedule*, not after
/// the last sample, so one late sample does not make the consumer sleep past the next, on-time
/// one (waking early costs a short poll; waking late costs the loop's latency). A sample
/// earlier than predicted moves the prediction to it; one later by at most [`LATE_AFTER`] of a
/// period (jitter) moves it by a sixteenth of its lateness; one later than that keeps the
/// schedule's phase (the next due time is the first tick of the old schedule after it, or the
/// next period for a lateness under a quarter period). [`RESTART_AFTER`] of those in a row,
/// published a whole number of periods apart (within [`LATE_AFTER`]: on one schedule, not the
/// old one), re-anchor the schedule at the last: the producer restarted its own (a physics
/// more than a period behind restarts at now, in any phase). A late sample off both schedules
/// (a stall's) is the first of a new count.
///
/// Until 2026-12-18 it took three in a row, each more than a quarter period late, and a
/// lateness under a quarter period never re-anchored. A consumer does not see every sample's
/// time (after a stall it finds two queued and predicts from the newest), so after the physics
/// restarted its schedule in a phase under a quarter period later, the prediction crept
/// towards it by a sixteenth per tick; for ~10 ticks the samples came after the poll window
/// and waited for the next retry (measured with `aerobot-bench loop --inject-stall-ms 3`:
/// sensor → estimate p99 92.7 µs in the 50 ms after a stall against 46.0 µs elsewhere). The
/// same day's first fix took any two late samples in a row for a restart; a soak's kernel
/// trace showed it re-anchoring on a stall's late sample after a jittered one, 0.7 ms off the
/// physics' schedule, and the chain missing the next two ticks: hence the whole periods.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Schedule {
    pub(crate) due_ns: u64,
    pub(crate) from_ns: u64,
    pub(crate) late_in_a_row: u32,
    /// Publication of the last late sample counted in `late_in_a_row`.
    pub(crate) late_from_ns: u64,
}

/// Samples in a row, each late by more than [`LATE_AFTER`] of a period and published a whole
/// number of periods after the one before (within [`LATE_AFTER`]), after which [`Schedule`]
/// re-anchors.
const RESTART_AFTER: u32 = 2;

/// A sample later than its prediction by more than this fraction of the period (1/16: 62.5 µs
/// at 1 kHz, above the producers' wake-up and compute jitter, under the poll window) counts as
/// late, not jitter.
const LATE_AFTER: u64 = 16;

impl Schedule {
    /// Takes the publication time `published_ns` of the newest sample (once per sample) and
    /// returns the predicted next one.
    pub(crate) fn next_due(&mut self, published_ns: u64, period_ns: u64) -> u64 {
        if published_ns == self.from_ns {
            return self.due_ns;
        }
        self.from_ns = published_ns;
        let expected = self.due_ns;
        let period_ns = period_ns.max(1);
        if expected == 0 || published_ns <= expected {
            self.late_in_a_row = 0;
            self.due_ns = published_ns.saturating_add(period_ns);
            return self.due_ns;
        }
        let late = published_ns - expected;
        if late <= period_ns / LATE_AFTER {
            self.late_in_a_row = 0;
            self.due_ns = expected + period_ns + late / 16;
            return self.due_ns;
        }
        // On one schedule with the last late sample: a whole number of periods after it.
        let gap = published_ns.saturating_sub(self.late_from_ns);
        let off = (gap % period_ns).min(period_ns - gap % period_ns);
        let on_one =
            self.late_in_a_row > 0 && gap >= period_ns / 2 && off <= period_ns / LATE_AFTER;
        self.late_in_a_row = if on_one { self.late_in_a_row + 1 } else { 1 };
        self.late_from_ns = published_ns;
        self.due_ns = if self.late_in_a_row >= RESTART_AFTER {
            self.late_in_a_row = 0;
            published_ns.saturating_add(period_ns)
        } else if late <= period_ns / 4 {
            expected + period_ns + late / 16
        } else {
            expected + (late / period_ns + 1) * period_ns
        };
        self.due_ns
    }
}

impl<T: WireMessage> fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Subscriber")
            .field("topic", &self.topic)
            .field("type", &T::TYPE_NAME)
            .field("received", &self.received)
            .field("dropped", &self.dropped)
            .finish_non_exhaustive()
    }
}

/// Outcome of one [`poll_readable`] call.
enum Poll {
    Ready,
    TimedOut,
    Interrupted,
}

/// Blocks until `fd` is readable, `timeout` passed or a signal hit this thread. `ppoll`
/// sleeps on an hrtimer, so short timeouts are honoured (unlike `SO_RCVTIMEO`).
fn poll_readable(fd: i32, timeout: Duration) -> Result<Poll, i32> {
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `pfd` and `ts` are valid for the duration of the call, nfds = 1 matches the
    // single pollfd, and a null sigmask keeps the thread's signal mask.
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, core::ptr::null()) };
    match r {
        0 => Ok(Poll::TimedOut),
        n if n > 0 => Ok(Poll::Ready),
        _ => {
            let errno = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
            if errno == libc::EINTR {
                Ok(Poll::Interrupted)
            } else {
                Err(errno)
            }
        }
    }
}

/// Sleeps until `until` on CLOCK_MONOTONIC (`clock_nanosleep(TIMER_ABSTIME)`, the clock of
/// `Instant`). `true`: SIGINT/SIGTERM arrived (the sleep may end early for it).
fn sleep_until(until: Instant) -> bool {
    let now = Instant::now();
    if until <= now {
        return stop_latched();
    }
    let target_ns = crate::monotonic_ns().saturating_add(duration_ns(until - now));
    let ts = libc::timespec {
        tv_sec: libc::time_t::try_from(target_ns / 1_000_000_000).unwrap_or(libc::time_t::MAX),
        tv_nsec: (target_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec for the call; the remainder pointer may be null
        // with TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return stop_latched();
        }
        if stop_requested() {
            return true;
        }
    }
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// The raw socket of an event listener (stable for the listener's lifetime).
pub(crate) fn listener_fd(listener: &Listener<ipc::Service>) -> i32 {
    // SAFETY: only the number is read; the descriptor stays owned by the listener, which
    // outlives every use (both live in the same `Subscriber`).
    unsafe { listener.file_descriptor().native_handle() }
}

impl<T: WireMessage> Subscriber<T> {
    /// The oldest queued sample, or `None` if the queue is empty. Never blocks.
    pub fn try_receive(&mut self) -> Result<Option<T>, ReceiveError> {
        let topic = self.topic;
        match self.port.receive() {
            Ok(Some(sample)) => {
                self.received += 1;
                let s = *sample.payload();
                self.last_publish_ns = s.header().wall_ns;
                Ok(Some(s))
            }
            Ok(None) => Ok(None),
            Err(source) => Err(ReceiveError::Receive { topic, source }),
        }
    }

    /// Drains the queue (at most [`MAX_DRAIN`] samples) and returns the newest sample, or
    /// `None` if it was empty. Older samples drained here are counted in [`Self::dropped`].
    pub fn receive_latest(&mut self) -> Result<Option<T>, ReceiveError> {
        let mut latest = None;
        for _ in 0..MAX_DRAIN {
            match self.try_receive()? {
                Some(s) => {
                    if latest.is_some() {
                        self.dropped += 1;
                    }
                    latest = Some(s);
                }
                None => break,
            }
        }
        Ok(latest)
    }

    /// Waits up to `timeout` for the next sample (FIFO: the oldest queued one) using
    /// `strategy`. `Ok(None)`: timeout. [`WaitError::Interrupted`]: SIGINT/SIGTERM — leave the
    /// loop and exit 0.
    ///
    /// A sample already queued is returned at once. [`WaitStrategy::Block`] sleeps in
    /// `ppoll(2)` on the topic's event-listener socket (never spins) in slices of at most
    /// [`STOP_POLL_PERIOD`]; timeouts are honoured to tens of µs.
    pub fn wait_for(
        &mut self,
        timeout: Duration,
        strategy: WaitStrategy,
    ) -> Result<Option<T>, WaitError> {
        self.wait_impl(timeout, strategy, Self::try_receive)
    }

    /// As [`Self::wait_for`] but returns the newest sample, dropping older queued ones (the
    /// usual choice of a control loop that must not fall behind).
    pub fn wait_latest(
        &mut self,
        timeout: Duration,
        strategy: WaitStrategy,
    ) -> Result<Option<T>, WaitError> {
        self.wait_impl(timeout, strategy, Self::receive_latest)
    }

    fn wait_impl(
        &mut self,
        timeout: Duration,
        strategy: WaitStrategy,
        recv: fn(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        if stop_requested() {
            return Err(WaitError::Interrupted);
        }
        if let Some(s) = recv(self)? {
            return Ok(Some(s));
        }
        let start = Instant::now();
        let deadline = start + timeout;
        match strategy {
            WaitStrategy::Block => {}
            WaitStrategy::SpinThenBlock { spin } => {
                if let Some(s) = self.spin_until(start, start + spin.min(timeout), recv)? {
                    return Ok(Some(s));
                }
            }
            WaitStrategy::BusyPoll => return self.spin_until(start, deadline, recv),
            WaitStrategy::PreWake { period, lead, poll } => {
                if let Some(s) = self.pre_wake(start, deadline, (period, lead, poll), recv)? {
                    return Ok(Some(s));
                }
            }
            WaitStrategy::Timed { period, lead, poll } => {
                if self.listener.is_some() {
                    if let Some(s) = self.pre_wake(start, deadline, (period, lead, poll), recv)? {
                        return Ok(Some(s));
                    }
                } else {
                    return self.timed(start, deadline, (period, lead, poll), recv);
                }
            }
        }
        self.block_until(deadline, recv)
    }

    /// [`WaitStrategy::Timed`] on a subscriber without a listener: sleep on the clock until
    /// `lead` before the next sample is due, poll until `poll` after, then look every
    /// [`TIMED_RETRY`] (every [`POLLED_SLEEP`] after [`TIMED_IDLE_AFTER`] of silence).
    fn timed(
        &mut self,
        start: Instant,
        deadline: Instant,
        (period, lead, poll): (Duration, Duration, Duration),
        recv: fn(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        // `Instant` is CLOCK_MONOTONIC, the clock of the header stamps (see `pre_wake`).
        let now_ns = crate::monotonic_ns();
        let at = |t_ns: u64| start + Duration::from_nanos(t_ns.saturating_sub(now_ns));
        if self.last_publish_ns != 0 {
            let due_ns = self
                .schedule
                .next_due(self.last_publish_ns, duration_ns(period));
            let wake_ns = due_ns.saturating_sub(duration_ns(lead));
            if wake_ns > now_ns {
                let wake = at(wake_ns).min(deadline);
                if sleep_until(wake) {
                    return Err(WaitError::Interrupted);
                }
                if let Some(s) = recv(self)? {
                    return Ok(Some(s));
                }
            }
            let end = at(due_ns.saturating_add(duration_ns(poll))).min(deadline);
            if let Some(s) = self.spin_until(Instant::now(), end, recv)? {
                return Ok(Some(s));
            }
        }
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let idle = self.last_publish_ns != 0
                && crate::monotonic_ns().saturating_sub(self.last_publish_ns)
                    > duration_ns(TIMED_IDLE_AFTER);
            let slice = if idle { POLLED_SLEEP } else { TIMED_RETRY };
            if sleep_until((now + slice).min(deadline)) || stop_requested() {
                return Err(WaitError::Interrupted);
            }
            if let Some(s) = recv(self)? {
                return Ok(Some(s));
            }
        }
    }

    /// The first two phases of [`WaitStrategy::PreWake`]: block until `lead` before the next
    /// sample is due, then poll until `poll` after it. `Ok(None)`: nothing yet (block on).
    fn pre_wake(
        &mut self,
        start: Instant,
        deadline: Instant,
        (period, lead, poll): (Duration, Duration, Duration),
        recv: fn(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        if self.last_publish_ns == 0 {
            return Ok(None);
        }
        // `Instant` is CLOCK_MONOTONIC, the clock of the header stamps: offsets from one
        // reading of each carry the due time over.
        let now_ns = crate::monotonic_ns();
        let due_ns = self.last_publish_ns.saturating_add(duration_ns(period));
        let at = |t_ns: u64| start + Duration::from_nanos(t_ns.saturating_sub(now_ns));
        let wake_ns = due_ns.saturating_sub(duration_ns(lead));
        if wake_ns > now_ns
            && let Some(s) = self.block_until(at(wake_ns).min(deadline), recv)?
        {
            return Ok(Some(s));
        }
        let end = at(due_ns.saturating_add(duration_ns(poll))).min(deadline);
        self.spin_until(Instant::now(), end, recv)
    }

    /// Polls the queue until `end` (checking for SIGINT/SIGTERM). `Ok(None)`: nothing came.
    fn spin_until(
        &mut self,
        start: Instant,
        end: Instant,
        recv: fn(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        let mut last_signal_poll = start;
        loop {
            if let Some(s) = recv(self)? {
                return Ok(Some(s));
            }
            let now = Instant::now();
            if now >= end {
                return Ok(None);
            }
            if stop_latched() {
                return Err(WaitError::Interrupted);
            }
            if now.saturating_duration_since(last_signal_poll) >= SPIN_SIGNAL_POLL {
                last_signal_poll = now;
                if stop_requested() {
                    return Err(WaitError::Interrupted);
                }
            }
            core::hint::spin_loop();
        }
    }

    /// Sleeps in `ppoll(2)` on the listener's socket until a sample is queued or `end`. A
    /// notification left by a sample that a poll picked up ends the first `ppoll` at once; it
    /// is consumed then and the sleep goes on. `Ok(None)`: `end` passed.
    fn block_until(
        &mut self,
        end: Instant,
        recv: fn(&mut Self) -> Result<Option<T>, ReceiveError>,
    ) -> Result<Option<T>, WaitError> {
        let topic = self.topic;
        loop {
            let now = Instant::now();
            if now >= end {
                return Ok(None);
            }
            let slice = (end - now).min(STOP_POLL_PERIOD);
            match &self.listener {
                Some((listener, fd)) => match poll_readable(*fd, slice) {
                    Ok(Poll::Ready) => {
                        // Consume the notification(s) so the next ppoll blocks again.
                        listener
                            .try_wait(|_| {})
                            .map_err(|source| WaitError::Listener { topic, source })?;
                    }
                    Ok(Poll::TimedOut | Poll::Interrupted) => {}
                    Err(errno) => return Err(WaitError::Poll { topic, errno }),
                },
                // Nobody wakes a polled subscriber: look again every POLLED_SLEEP.
                None => std::thread::sleep(slice.min(POLLED_SLEEP)),
            }
            if stop_requested() {
                return Err(WaitError::Interrupted);
            }
            if let Some(s) = recv(self)? {
                return Ok(Some(s));
            }
        }
    }

    /// The topic name.
    pub fn topic(&self) -> &'static str {
        self.topic
    }

    /// `true` for a subscriber without a listener ([`crate::Transport::polled_subscriber`], or
    /// [`crate::Transport::input_subscriber`] under [`WaitStrategy::Timed`]): no publisher
    /// notifies it.
    pub fn is_polled(&self) -> bool {
        self.listener.is_none()
    }

    /// Samples received (returned or dropped) so far.
    pub fn received(&self) -> u64 {
        self.received
    }

    /// Samples discarded by [`Self::receive_latest`] / [`Self::wait_latest`] because a newer
    /// one was queued behind them.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Number of publishers currently registered on the topic (all processes).
    ///
    /// A publisher of a process that exited or was stopped is removed at once; one of a process
    /// killed with SIGKILL stays counted until its node is cleaned up
    /// ([`crate::Transport::cleanup_stale`], also run by every [`crate::Transport::open`]).
    /// To notice such a death use [`crate::Transport::dead_nodes`].
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// `publisher_count() > 0`.
    pub fn has_publishers(&self) -> bool {
        self.publisher_count() > 0
    }
}

#[cfg(test)]
mod tests {
    use super::Schedule;

    const P: u64 = 1_000_000;

    #[test]
    fn the_schedule_follows_the_earliest_publication_not_the_last() {
        let mut s = Schedule::default();
        // On schedule (20 µs after each tick), then one sample 90 µs late.
        assert_eq!(s.next_due(20_000, P), P + 20_000);
        assert_eq!(s.next_due(P + 20_000, P), 2 * P + 20_000);
        assert_eq!(s.next_due(2 * P + 110_000, P), 3 * P + 20_000 + 90_000 / 16);
        // The same sample again changes nothing.
        assert_eq!(s.next_due(2 * P + 110_000, P), 3 * P + 20_000 + 90_000 / 16);
        // An earlier one moves the prediction to it.
        assert_eq!(s.next_due(3 * P + 15_000, P), 4 * P + 15_000);
        // Jitter (up to P/16 late) moves it by a sixteenth, and counts nothing.
        assert_eq!(s.next_due(4 * P + 75_000, P), 5 * P + 15_000 + 60_000 / 16);
        assert_eq!(s.next_due(5 * P + 15_000, P), 6 * P + 15_000);
        // One 800 µs late (a stall): the next one is still expected on the old schedule...
        assert_eq!(s.next_due(6 * P + 815_000, P), 7 * P + 15_000);
        // ... and the next on it resets the count: the producer kept its schedule.
        assert_eq!(s.next_due(7 * P + 15_000, P), 8 * P + 15_000);
        // One 1.3 periods late skips to the schedule's next tick after it.
        assert_eq!(s.next_due(9 * P + 315_000, P), 10 * P + 15_000);
        // The next one late too, but off both schedules (a stall): the old one is kept.
        assert_eq!(s.next_due(10 * P + 600_000, P), 11 * P + 15_000);
        // Late again, a whole period after the last late one: the producer restarted its
        // schedule at 0.6 ms; the prediction follows it.
        assert_eq!(s.next_due(11 * P + 590_000, P), 12 * P + 590_000);
        assert_eq!(
            s.next_due(12 * P + 600_000, P),
            13 * P + 590_000 + 10_000 / 16
        );
        // An on-time sample resets the count.
        let mut s = Schedule::default();
        s.next_due(20_000, P);
        s.next_due(P + 700_000, P);
        s.next_due(2 * P + 20_000, P);
        assert_eq!(s.next_due(3 * P + 700_000, P), 4 * P + 20_000);
    }

    /// A schedule that has seen samples 0–4, each 20 µs after its tick.
    fn on_schedule() -> Schedule {
        let mut s = Schedule::default();
        for k in 0..5 {
            s.next_due(k * P + 20_000, P);
        }
        s
    }

    /// As the soak's kernel trace showed it: a sample 80 µs late (jitter beyond a sixteenth),
    /// then one 724 µs late out of a stall. The second is no restart (it is not a whole period
    /// after the first): the next sample is still expected on the schedule, 0.7 ms before the
    /// late one's publication plus a period.
    #[test]
    fn a_stalls_late_sample_after_a_jittered_one_keeps_the_schedule() {
        let mut s = on_schedule();
        assert_eq!(s.next_due(5 * P + 100_000, P), 6 * P + 20_000 + 80_000 / 16);
        assert_eq!(s.next_due(6 * P + 750_000, P), 7 * P + 25_000);
        assert_eq!(s.next_due(7 * P + 20_000, P), 8 * P + 20_000);
    }

    /// As measured after a 3 ms stall: the consumer finds the physics' late sample and its
    /// restarted one queued, predicts from the newest (late, so on the old schedule), and the
    /// next sample comes 150 µs after the old phase, on the physics' new schedule. The one
    /// after it is expected on the new schedule, not crept towards it by a sixteenth per tick.
    #[test]
    fn a_restarted_schedule_under_a_quarter_period_later_is_taken_at_once() {
        let mut s = on_schedule();
        // The stall: samples 5 (late) and 6 (restarted at 8.17 ms) found together.
        assert_eq!(s.next_due(8 * P + 170_000, P), 9 * P + 20_000);
        assert_eq!(s.next_due(9 * P + 170_000, P), 10 * P + 170_000);
        assert_eq!(
            s.next_due(10 * P + 171_000, P),
            11 * P + 170_000 + 1_000 / 16
        );
    }
}
