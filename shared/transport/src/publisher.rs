//! Typed publisher: publish-subscribe sample + event notification.

use core::fmt;

use aerobot_msgs::WireMessage;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::prelude::{PortFactory, ipc};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::{PublishError, monotonic_ns};

/// Publishes samples of `T` on one topic and wakes the topic's waiting subscribers.
///
/// Created by [`crate::Transport::publisher`]. `publish`/`publish_with` do not allocate
/// (checked by the crate's counting-allocator test).
pub struct Publisher<T: WireMessage> {
    pub(crate) topic: &'static str,
    pub(crate) port: IoxPublisher<ipc::Service, T, ()>,
    pub(crate) notifier: Notifier<ipc::Service>,
    pub(crate) service: PubSubFactory<ipc::Service, T, ()>,
    pub(crate) published: u64,
}

impl<T: WireMessage> fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Publisher")
            .field("topic", &self.topic)
            .field("type", &T::TYPE_NAME)
            .field("published", &self.published)
            .finish_non_exhaustive()
    }
}

impl<T: WireMessage> Publisher<T> {
    /// Copies `value` into a shared-memory sample, stamps `header.wall_ns` with
    /// [`monotonic_ns`], sends it to every subscriber and notifies their listeners.
    /// All other header fields (`seq`, `sim_time_ns`, `source_seq`) are the caller's.
    ///
    /// Errors: [`PublishError::Loan`] / [`PublishError::Send`] (nothing or not everything was
    /// delivered), [`PublishError::Notify`] (delivered, wake-up failed).
    pub fn publish(&mut self, value: &T) -> Result<(), PublishError> {
        let topic = self.topic;
        let sample = self
            .port
            .loan_uninit()
            .map_err(|source| PublishError::Loan { topic, source })?;
        let mut sample = sample.write_payload(*value);
        sample.payload_mut().header_mut().wall_ns = monotonic_ns();
        sample
            .send()
            .map_err(|source| PublishError::Send { topic, source })?;
        self.finish()
    }

    /// Loans a shared-memory sample, zero-initialises it ([`Default`]), lets `fill` write it in
    /// place, stamps `header.wall_ns` and sends + notifies as [`Self::publish`]. Avoids the
    /// extra copy of a caller-side sample.
    pub fn publish_with<F: FnOnce(&mut T)>(&mut self, fill: F) -> Result<(), PublishError> {
        let topic = self.topic;
        let sample = self
            .port
            .loan_uninit()
            .map_err(|source| PublishError::Loan { topic, source })?;
        let mut sample = sample.write_payload(T::default());
        fill(sample.payload_mut());
        sample.payload_mut().header_mut().wall_ns = monotonic_ns();
        sample
            .send()
            .map_err(|source| PublishError::Send { topic, source })?;
        self.finish()
    }

    fn finish(&mut self) -> Result<(), PublishError> {
        self.published += 1;
        let topic = self.topic;
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| PublishError::Notify { topic, source })
    }

    /// The topic name.
    pub fn topic(&self) -> &'static str {
        self.topic
    }

    /// Number of samples published successfully (sent, whether or not the notify succeeded).
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Number of subscribers currently registered on the topic (all processes). A subscriber
    /// of a process killed with SIGKILL stays counted until its node is cleaned up
    /// ([`crate::Transport::cleanup_stale`]).
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }
}
