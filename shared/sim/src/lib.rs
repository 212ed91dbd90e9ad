//! Pure planar physics of Aerobot: rigid-body dynamics on flat ground with unilateral,
//! frictional contacts, actuator saturation and joint-limit stops.
//!
//! No I/O and no clock: time advances by [`SimConfig::dt`] per [`Simulator::step`]; the
//! simulated time is `step_count · dt`. After [`Simulator::new`], `step` allocates nothing.
//!
//! # Model
//! State `(q, v)` with Aerobot's layout (nq = nv = 9, see [`aerobot_model::aerobot`]), `q̇ = v`.
//! Dynamics `M(q) v̇ + h(q, v) = Sᵀ (τ + τ_limit) + Σ J_eᵀ f_e + J_cᵀ λ`, with
//! - `τ` (nu = 6, actuated order) the commanded torques clipped at the URDF efforts
//!   ([`StepOutput::tau_applied`]), held constant over a step (zero-order hold);
//! - `τ_limit` spring-damper stops past the URDF position limits of the actuated joints
//!   (stiffness [`SimConfig::limit_stiffness`], damping [`SimConfig::limit_damping`] while past
//!   the limit, never pulling toward the limit);
//! - joint friction and the wheel's rolling resistance of [`SimConfig::dissipation`] (none by
//!   default: see [`Dissipation`]; the plant's, not the control model's);
//! - `f_e` [`ExternalForce`]s: world forces on points fixed to links;
//! - `λ = [wheel f_z, wheel f_x, castor f_z]` the ground reactions at the drive wheel (normal
//!   and Coulomb friction, coefficient [`aerobot_model::ContactModel::mu`]) and the castor
//!   (normal only), with the rows of `J_c` of [`aerobot_model::contact_jacobian`].
//!
//! # Scheme, and why
//! Each step is split into [`SimConfig::substeps`] substeps of `h = dt / substeps`. A substep
//! first looks at the two contacts (gap, and gap extrapolated by one substep with the current
//! normal velocity):
//!
//! - **No contact within [`SimConfig::contact_margin`]**: free flight, integrated with classical
//!   RK4 on `q̈ = ABA(q, v, τ, f_e)`. The smooth dynamics needs a high-order integrator:
//!   for the free robot spinning at ~2 rad/s per joint, the semi-implicit Euler substep below
//!   errs by 9·10⁻⁴ in relative energy over 10 s, RK4 at the same h = 0.25 ms by 3·10⁻¹¹
//!   (measured; test `energy` requires < 10⁻⁴).
//! - **A contact near**: one semi-implicit (symplectic) Euler substep with impulses,
//!   `v⁺ = v + h M⁻¹ (Sᵀτ + … − h) + M⁻¹ J_cᵀ p`, `q⁺ = q + h v⁺`, the impulses `p` solving the
//!   velocity-level Signorini–Coulomb problem of [`contact`] on the Delassus matrix
//!   `A = J_c M⁻¹ J_cᵀ` exactly, by enumerating the 8 contact modes (each normal
//!   active/inactive × wheel stick/slip forward/slip backward). Working with impulses treats
//!   persistent contact and impacts (perfectly inelastic) with one formula, never needs an
//!   event location, and always has a consistent mode, unlike the acceleration-level problem
//!   with Coulomb friction (Painlevé). At rest the impulse divided by `h` is the exact static
//!   contact force (test `statics`).
//! - **Drift**: the normal targets are `u ≥ −gap/h` for an open contact (it may close exactly
//!   within the substep, no penetration from approach velocity) and `u ≥ −β gap/h` for a
//!   penetrating one (β = [`SimConfig::stabilisation`], velocity-level Baumgarte). Rolling is
//!   holonomic in the plane: while the wheel sticks, `x_axle − r θ_wheel` is held to its value
//!   at the moment the wheel started sticking by the same β term on the tangent row.
//!
//! Reported contact forces are the step's impulses divided by `dt` (N), so they match the
//! statics at rest and show impacts as large means.

pub mod config;
pub mod contact;
pub mod dissipation;
mod linalg;
pub mod output;
pub mod simulator;

pub use config::{MAX_SUBSTEPS, SimConfig, SimConfigError};
pub use contact::{ContactMode, WheelMode};
pub use dissipation::{Dissipation, FRICTION_SPEED};
pub use output::{ContactFlags, Energy, ExternalForce, StateError, StepError, StepOutput};
pub use simulator::Simulator;

/// Configuration / velocity dimension (nq = nv).
pub const NQ: usize = aerobot_model::aerobot::NQ;
/// Number of actuated joints.
pub const NU: usize = aerobot_model::aerobot::NU;
/// Number of contact force components `[wheel f_z, wheel f_x, castor f_z]`.
pub const NC: usize = aerobot_model::CONTACT_ROWS;
