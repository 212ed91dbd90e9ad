//! Typed subscriber with blocking, spinning and busy-polling waits.

use core::fmt;
use std::time::{Duration, Instant};

use aerobot_msgs::WireMessage;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::{FileDescriptorBased, PortFactory, ipc};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::signal::{stop_latched, stop_requested};
use crate::{ReceiveError, STOP_POLL_PERIOD, WaitError, WaitStrategy};

/// How often a spinning wait consults the signal handler (between checks it only reads the
/// latched flag).
const SPIN_SIGNAL_POLL: Duration = Duration::from_millis(1);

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
    pub(crate) listener: Listener<ipc::Service>,
    /// The listener's socket, polled by blocking waits.
    pub(crate) listener_fd: i32,
    pub(crate) service: PubSubFactory<ipc::Service, T, ()>,
    pub(crate) received: u64,
    pub(crate) dropped: u64,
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
                Ok(Some(*sample.payload()))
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
        let spin = match strategy {
            WaitStrategy::Block => Duration::ZERO,
            WaitStrategy::SpinThenBlock { spin } => spin.min(timeout),
            WaitStrategy::BusyPoll => timeout,
        };

        if !spin.is_zero() {
            let mut last_signal_poll = start;
            loop {
                if let Some(s) = recv(self)? {
                    return Ok(Some(s));
                }
                let now = Instant::now();
                let elapsed = now.saturating_duration_since(start);
                if elapsed >= timeout {
                    return Ok(None);
                }
                if elapsed >= spin {
                    break;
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

        let topic = self.topic;
        loop {
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Ok(None);
            }
            let slice = (timeout - elapsed).min(STOP_POLL_PERIOD);
            match poll_readable(self.listener_fd, slice) {
                Ok(Poll::Ready) => {
                    // Consume the notification so the next ppoll blocks again.
                    self.listener
                        .try_wait(|_| {})
                        .map_err(|source| WaitError::Listener { topic, source })?;
                }
                Ok(Poll::TimedOut | Poll::Interrupted) => {}
                Err(errno) => return Err(WaitError::Poll { topic, errno }),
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
