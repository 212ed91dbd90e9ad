//! iceoryx2 service names of every Aerobot topic, in one place. The transport adds
//! [`EVENT_SUFFIX`] for the paired notification service.

/// [`crate::SensorSample`], physics → estimator/recorder.
pub const SENSOR: &str = "aerobot/sensor";
/// [`crate::StateEstimate`], estimator → controller/planner/recorder.
pub const ESTIMATE: &str = "aerobot/estimate";
/// [`crate::ActuatorCommand`], controller → physics.
pub const COMMAND: &str = "aerobot/command";
/// [`crate::Disturbance`], disturbance injector → physics.
pub const DISTURBANCE: &str = "aerobot/disturbance";
/// [`crate::ControllerStatus`], controller → recorder/monitor.
pub const CONTROLLER_STATUS: &str = "aerobot/controller_status";
/// [`crate::Heartbeat`], every process → watchdog.
pub const HEARTBEAT: &str = "aerobot/heartbeat";
/// Plan requests (sample type defined in a later issue).
pub const PLAN_REQUEST: &str = "aerobot/plan_request";
/// Plans (sample type defined in a later issue).
pub const PLAN: &str = "aerobot/plan";
/// `aerobot-ctl` → controller: [`crate::MotionCommand`].
pub const MOTION: &str = "aerobot/motion";

/// Suffix of the event service paired with every publish-subscribe topic.
pub const EVENT_SUFFIX: &str = "/event";

/// Every topic name, for tools that list or clean up services.
pub const ALL: [&str; 9] = [
    SENSOR,
    ESTIMATE,
    COMMAND,
    DISTURBANCE,
    CONTROLLER_STATUS,
    HEARTBEAT,
    PLAN_REQUEST,
    PLAN,
    MOTION,
];
