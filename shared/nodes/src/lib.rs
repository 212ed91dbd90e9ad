//! The Aerobot processes' pure nodes: each process's per-sample work on the wire samples of
//! [`aerobot_msgs`], with time taken from the samples, no transport, no clock and no file I/O.
//! The service crates (`services/*`) run them in the service shell over iceoryx2; tests and
//! the latency floor (`aerobot-bench floor-node`) call them directly.
//!
//! | node | process | in → out |
//! |---|---|---|
//! | [`physics::PhysicsCore`] | `aerobot-physics` | actuator command, disturbance → sensor sample |
//! | [`estimator::Estimator`] | `aerobot-estimator` | sensor sample → state estimate |
//! | [`controller::ControllerNode`] | `aerobot-controller` | state estimate, motion command, plan → actuator command, controller status, plan request |
//! | [`planner::Planner`] | `aerobot-planner serve` | plan request → plan |
//!
//! They sit between the algorithm crates (model, filters, observer, simulator, plant, control,
//! planner), which know nothing of samples, and the services, which know nothing of the
//! algorithms beyond these nodes and their settings.

#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod controller;
pub mod estimator;
pub mod physics;
pub mod planner;
