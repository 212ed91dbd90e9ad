//! Opening a topic: the publish-subscribe service plus its paired event service.

use aerobot_msgs::WireMessage;
use aerobot_msgs::topics::EVENT_SUFFIX;
use iceoryx2::node::Node;
use iceoryx2::prelude::{AttributeVerifier, ServiceName, ipc};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::service::service_name::ServiceNameError;

use crate::PubSubQos;

/// Attribute key under which every Aerobot service stores [`aerobot_msgs::layout_hash`].
pub const LAYOUT_ATTRIBUTE_KEY: &str = "aerobot.layout_hash";

/// Value stored under [`LAYOUT_ATTRIBUTE_KEY`]: the layout hash as 16 hex digits.
pub fn layout_attribute_value() -> String {
    format!("{:016x}", aerobot_msgs::layout_hash())
}

/// Why a topic could not be opened; mapped into `PublisherError` / `SubscriberError`.
pub(crate) enum TopicFailure {
    Qos(&'static str, usize, &'static str),
    Name(ServiceNameError),
    PubSub(PublishSubscribeOpenOrCreateError),
    Event(EventOpenOrCreateError),
}

pub(crate) struct Topic<T: WireMessage> {
    pub(crate) pubsub: PubSubFactory<ipc::Service, T, ()>,
    pub(crate) event: EventFactory<ipc::Service>,
}

pub(crate) fn open_topic<T: WireMessage>(
    node: &Node<ipc::Service>,
    layout: &AttributeVerifier,
    topic: &'static str,
    qos: &PubSubQos,
) -> Result<Topic<T>, TopicFailure> {
    qos.check()
        .map_err(|(field, value, expected)| TopicFailure::Qos(field, value, expected))?;
    let name = ServiceName::new(topic).map_err(TopicFailure::Name)?;
    let event_name =
        ServiceName::new(&format!("{topic}{EVENT_SUFFIX}")).map_err(TopicFailure::Name)?;

    let pubsub = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .subscriber_max_buffer_size(qos.subscriber_max_buffer_size)
        .history_size(qos.history_size)
        .enable_safe_overflow(qos.enable_safe_overflow)
        .max_nodes(qos.max_nodes)
        .open_or_create_with_attributes(layout)
        .map_err(TopicFailure::PubSub)?;

    let event = node
        .service_builder(&event_name)
        .event()
        .max_notifiers(qos.max_publishers)
        .max_listeners(qos.max_subscribers)
        .max_nodes(qos.max_nodes)
        .open_or_create_with_attributes(layout)
        .map_err(TopicFailure::Event)?;

    Ok(Topic { pubsub, event })
}
