//! The physics node: what `aerobot-physics` does every tick, without any transport or clock —
//! accept commands and disturbances, step the simulator, build the sensor sample
//! ([`core::PhysicsCore`]), and the motor drivers' safe stop when the commands stop
//! ([`brake`], with the drive wheel's balance law of [`support`]). Disturbance requests are
//! scheduled and applied by [`disturbance`]; the realtime loop's rule for commands found once
//! per tick is [`deadline`]. Allocation-free after construction.

pub mod brake;
pub mod core;
pub mod deadline;
pub mod disturbance;
pub mod support;

/// The tick period `aerobot-physics` runs at by default (ns; 1 kHz). With
/// [`aerobot_sim::SimConfig::default`]'s substeps and [`SafeModeConfig::default`], the physics'
/// default command line (a test of `aerobot-physics` keeps them equal).
pub const DEFAULT_PERIOD_NS: u64 = 1_000_000;

pub use self::core::{CommandOutcome, CommandReject, PhysicsCore, SafeModeConfig, SafetyStats};
pub use brake::{BrakePlan, RampStop, SafeStop};
pub use deadline::DeadlineSort;
pub use disturbance::{DisturbanceReject, DisturbanceTable, MAX_DISTURBANCES};
