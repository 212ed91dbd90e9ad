//! `aerobot-physics`: the planar physics process of Aerobot, around [`aerobot_sim::Simulator`].
//!
//! # Protocol
//! Every tick `k` (period `1/--rate-hz`) the process publishes a [`aerobot_msgs::SensorSample`]
//! on `aerobot/sensor` with `header.seq = k` (the first sample, of the start state, has seq 1),
//! `header.sim_time_ns = (k − 1) · period` and `header.wall_ns` = `CLOCK_MONOTONIC`, then
//! steps the simulator once with the torques of the newest valid
//! [`aerobot_msgs::ActuatorCommand`] (`aerobot/command`). A command *answers* sample `k` when
//! its `header.source_seq == k`; the sample after the step reports the command's `header.seq`
//! as its `source_seq`, the torques after saturation, the mean contact forces and flags of the
//! step and the disturbance applied in it.
//!
//! - `--clock lockstep`: after publishing sample `k` physics blocks on the command topic's
//!   event until the answer to `k` arrives (older answers are ignored), then steps — fully
//!   deterministic. Until the first answer it republishes sample `k` every
//!   [`run::RESEND_PERIOD`] (a peer that subscribed late still gets it). No answer within
//!   `--lockstep-timeout-ms` ends the run with [`RunError::PeerTimeout`] (exit code 1).
//! - `--clock realtime`: ticks on absolute `CLOCK_MONOTONIC` deadlines; an answer that is not
//!   there `--command-timeout-ms` after the tick started is replaced by the last command's
//!   torques (zero before the first command) and counted in `missed_commands` (status bit
//!   `COMMAND_MISSING`).
//! - [`aerobot_msgs::Disturbance`] requests (`aerobot/disturbance`) are checked, their link
//!   resolved to a model frame (unknown → rejected, logged, counted) and scheduled at an
//!   absolute sim time or after receipt; up to [`disturbance::MAX_DISTURBANCES`] act at once,
//!   each `force_at(t − start)` held over the step at its link point.
//! - Commands with non-finite torques or an unknown mode are rejected (counted in
//!   `rejected_commands`, status bit `COMMAND_REJECTED`); the previous torques stay.
//! - `--duration`: after that much simulated time the final state is published and the
//!   process exits 0; SIGINT/SIGTERM also end it with exit code 0.
//!
//! `--plant FILE` (an [`aerobot_plant::Plant`]) makes the simulated robot differ from the URDF
//! the other processes use: link masses, COMs and inertias, joint friction, rolling
//! resistance, ground friction, castor radius ([`plant`]). Without it the plant is ideal.
//!
//! The URDF is checked against the sample layout at start-up
//! ([`aerobot_process::load_aerobot`]). After start-up the loop allocates nothing (the
//! simulator, the disturbance table and the transport ports are sized once); only the
//! throttled warnings about rejected inputs format a log line.

pub mod config;
pub mod plant;
pub mod pose;
pub mod run;

pub use self::core::{CommandOutcome, CommandReject, PhysicsCore, SafeModeConfig, SafetyStats};
pub use aerobot_nodes::physics::{brake, core, disturbance, support};
pub use brake::{BrakePlan, RampStop, SafeStop};
pub use config::{Args, ClockMode, ConfigError, NODE_NAME, RunConfig};
pub use disturbance::{DisturbanceReject, DisturbanceTable, MAX_DISTURBANCES};
pub use plant::{PlantLoadError, build_plant, load_plant, plant_sensors};
pub use pose::{StartPose, StartPoseError, load_start_pose};
pub use run::{RunEnd, RunError, RunSummary, run, settings};
