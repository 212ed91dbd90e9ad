//! The plant is not the model: what the simulated robot has that the control model
//! (`launch/aerobot.urdf`, used as is by the planner, estimator and controllers) does not.
//!
//! A [`Plant`] is the `[plant]` table of a scenario or a plant file (`launch/plants/*.toml`);
//! only the physics process applies it ([`Plant::apply`]) to build its simulator. Every field
//! defaults to the ideal plant (no perturbation): [`Plant::default`] applied to the URDF gives
//! the URDF's model, contacts and a frictionless [`aerobot_sim::Dissipation`], and the
//! simulator steps bit-identically to one built without a plant.
//!
//! ```toml
//! name = "realistic"              # optional label (summaries, logs)
//! ground_mu = 0.6                 # Coulomb coefficient wheel-ground (default: the model's, 0.8)
//! castor_radius = 0.05            # m (default: the URDF's collision cylinder)
//! wheel_rolling_resistance = 0.01 # c_rr: moment c_rr N r against the wheel's rolling (default 0)
//!
//! [links.torso]                   # any URDF link
//! mass_scale = 1.1                # mass × 1.1 (default 1); the inertia scales with it
//! com_offset = [0.01, -0.02]      # m, added to the link's COM in its frame (x, z) (default 0)
//! inertia_scale = 1.0             # rotational inertia about the COM × this, on top (default 1)
//!
//! [joints.thigh_joint]            # any actuated URDF joint
//! viscous = 0.5                   # N m s/rad (default 0)
//! coulomb = 1.0                   # N m (default 0)
//!
//! [actuators]                     # between the drivers' torque command and the joint
//! delay_ticks = 1                 # transport delay, whole ticks (default 0)
//! bandwidth_hz = 200              # first-order torque response (default: none, ideal)
//! rate_limit = 20000              # N m/s (default: none)
//!
//! [sensors]                       # the actuated joints' encoders (the base state is exact)
//! seed = 1                        # the noise generator's (default 0): deterministic runs
//! delay_ticks = 1                 # the sample shows the state of 1 tick before (default 0)
//! counts_per_rev = 16384          # every joint: q in steps of 2π/16384 (default: continuous)
//! q_noise = 2e-4                  # rad, Gaussian σ, before the quantisation (default 0)
//! v_noise = 0.01                  # rad/s, Gaussian σ (default 0)
//! [sensors.joints.wheel_joint]    # one joint's own values
//! counts_per_rev = 4096
//! ```
//!
//! Pure: parses text handed to it ([`Plant::parse`]); the caller reads files.

mod actuator;
mod apply;
mod sensor;
mod spec;

pub use actuator::{ActuatorSpec, Actuators, MAX_DELAY_TICKS};
pub use apply::{ApplyError, PlantModel};
pub use sensor::{EncoderSpec, MAX_SENSOR_DELAY_TICKS, SensorSpec, Sensors, SensorsError};
pub use spec::{JointFriction, LinkPerturbation, Plant, PlantError};
