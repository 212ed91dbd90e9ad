//! The per-tick logic of the physics process without any transport: accept commands and
//! disturbances, step the simulator, build the sensor sample. Allocation-free after
//! construction, so the process loop around it is too.

use super::brake::{BrakeGains, BrakePlan, LowPass, RampStop, SafeStop};
use super::disturbance::{DisturbanceReject, DisturbanceTable, MAX_DISTURBANCES};
use super::support::{Measured, SupportModel};
use aerobot_msgs::{
    ActuatorCommand, AppliedDisturbance, Disturbance, EnumValueError, Header, SensorSample,
    contact_flags, sensor_status,
};
use aerobot_plant::{ActuatorSpec, Actuators, SensorSpec, Sensors};
use aerobot_sim::{ExternalForce, NU, Simulator, StepError};

/// Joint index (in `q`, and in the model's joint list) of each actuator, actuated order.
const ACTUATED_Q: [usize; NU] = aerobot_model::aerobot::ACTUATED;
/// Index of the base pitch in `q`.
const PITCH: usize = aerobot_msgs::idx::BASE_PITCH;

/// Safe mode of the physics process, which stands in for the robot's motor drivers: what
/// happens to the torques when no valid command arrives.
///
/// A tick stepped without a *fresh* valid command (none arrived in time, or it was rejected)
/// is a missed tick. For the first [`Self::timeout_ticks`] consecutive missed ticks the last
/// valid command's torques `τ_held` are held. From the next one on the drivers are in safe
/// mode and stop the robot with the law of [`Self::stop`] (see [`super::brake`]): by default
/// ([`SafeStop::Ramp`]) every joint, the drive wheel included, decelerates from its current
/// velocity along one smooth braking reference and is then held at rest, tracked with
/// `τ_held` as preload plus the brake's spring and damper, never beyond the joint's effort
/// limit; [`SafeStop::Lock`] brakes every joint at the position it has when safe mode starts
/// (the brake before 2026-12-17, which locks a moving robot at speed). Before the first
/// command `τ_held` is zero. A ramp stop runs to its end (the reference at rest, and the balancing
/// wheel at rest) before the first fresh valid command ends safe mode; the lock brake ends at
/// that command at once. The drivers read the sensors (`q`, `v`, the last step's contact
/// forces), never the simulated truth.
/// While in safe mode the controller holds the pose the robot is in (the estimate's
/// `PHYSICS_SAFE_MODE` flag), so that it takes over at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeModeConfig {
    /// Consecutive missed ticks during which the last command is held. Default 5 (5 ms at
    /// 1 kHz).
    pub timeout_ticks: u64,
    /// [`SafeStop::Lock`]: ticks over which the brake's spring and damper engage (≥ 1).
    /// Default 20.
    pub ramp_ticks: u64,
    /// Brake stiffness `K`, actuated order (N m / rad).
    pub stiffness: [f64; NU],
    /// [`SafeStop::Ramp`]: brake damping `D` on the measured velocity, actuated order
    /// (N m s / rad).
    pub damping: [f64; NU],
    /// [`SafeStop::Lock`]: brake damping `D`, actuated order (N m s / rad). Default
    /// [`Self::LOCK_DAMPING`], the lock brake's own, unchanged since it was the default.
    pub lock_damping: [f64; NU],
    /// [`SafeStop::Ramp`]: brake damping `D_slow` on the velocity low-passed at
    /// [`Self::slow_damping_hz`], actuated order (N m s / rad; see [`BrakePlan::torque`]).
    pub slow_damping: [f64; NU],
    /// The corner of [`Self::slow_damping`]'s low-pass (Hz).
    pub slow_damping_hz: f64,
    /// The braking law. Default [`SafeStop::Ramp`].
    pub stop: SafeStop,
    /// The ramp stop's deceleration bounds and stop times.
    pub ramp: RampStop,
}

impl SafeModeConfig {
    /// Brake gains for the shipped URDF: stiff (a 100 N m load change moves the thigh by
    /// 0.04 rad) yet stable with the torque held over a 1 ms tick (damping · dt / inertia well
    /// below 2 on every joint's load, the castor arm's when the castor is off the ground).
    pub const STIFFNESS: [f64; NU] = [600.0, 2500.0, 2500.0, 1200.0, 150.0, 150.0];
    /// Damping on the measured velocity (N m s / rad). Stabiliser and thigh: 80 and 50, with
    /// [`Self::SLOW_DAMPING`] below 3 Hz the 140 and 150 they had before 2026-12-17. The
    /// loop's crossover is about `D / J` on the lightest load (the castor arm's): with 150 on
    /// both, the realistic plant's 1-tick sensor and actuator delays and 200 Hz torque lag
    /// (about 3.3 ms in the loop) made the stop oscillate with a growing amplitude (period
    /// ~11 ms, docs/FAULTS.md); with these gains the stop holds a standing robot at rest with
    /// up to 5.3 ms of loop delay (`services/physics/tests/safe_stop_plant.rs`; 6.3 ms
    /// oscillates).
    pub const DAMPING: [f64; NU] = [30.0, 80.0, 50.0, 70.0, 6.0, 6.0];
    /// The lock brake's damping (N m s / rad): the single-band damping every stop had before
    /// 2026-12-17, kept so that `--safe-stop lock` is the brake it was.
    pub const LOCK_DAMPING: [f64; NU] = [30.0, 150.0, 150.0, 70.0, 6.0, 6.0];
    /// Damping on the velocity low-passed at [`Self::SLOW_DAMPING_HZ`] (N m s / rad): it
    /// damps the stop's slow motion (the torso's swing on the thigh, 0.2–0.5 s stops) as the
    /// joints' 150 did, while above the corner it acts as a spring (`D_slow · 2π f_c`, 1130
    /// and 1880 N m / rad) that adds little phase lag at the crossover (see
    /// [`BrakePlan::torque`]). Measured on the ideal plant with the fast damping alone (50 on
    /// both): the sit-down's castor peaked at 1.56× its static load and the robot pushed toward
    /// the wheel was still moving at the end (docs/FAULTS.md).
    pub const SLOW_DAMPING: [f64; NU] = [0.0, 60.0, 100.0, 0.0, 0.0, 0.0];
    /// The corner of [`Self::SLOW_DAMPING`]'s low-pass (Hz).
    pub const SLOW_DAMPING_HZ: f64 = 3.0;

    /// The timeout and ramp as ticks of `period_ns` (rounded up, ramp at least 1).
    pub fn from_ms(timeout_ms: f64, ramp_ms: f64, period_ns: u64) -> SafeModeConfig {
        let ticks = |ms: f64| (ms * 1e6 / period_ns.max(1) as f64).ceil().max(0.0) as u64;
        SafeModeConfig {
            timeout_ticks: ticks(timeout_ms),
            ramp_ticks: ticks(ramp_ms).max(1),
            ..SafeModeConfig::default()
        }
    }
}

impl Default for SafeModeConfig {
    fn default() -> Self {
        SafeModeConfig {
            timeout_ticks: 5,
            ramp_ticks: 20,
            stiffness: Self::STIFFNESS,
            damping: Self::DAMPING,
            lock_damping: Self::LOCK_DAMPING,
            slow_damping: Self::SLOW_DAMPING,
            slow_damping_hz: Self::SLOW_DAMPING_HZ,
            stop: SafeStop::default(),
            ramp: RampStop::default(),
        }
    }
}

/// Safety numbers of a run, kept by [`PhysicsCore`] over every step (allocation-free): what a
/// fault did to the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyStats {
    /// Smallest wheel normal force of any step (N); `+inf` before the first step.
    pub min_wheel_normal: f64,
    /// Smallest castor normal force of any step (N).
    pub min_castor_normal: f64,
    /// Largest `|base_pitch − base_pitch(start)|` (rad).
    pub max_pitch_change: f64,
    /// Times a contact (wheel or castor) opened.
    pub lift_offs: u64,
    /// Longest run of steps with a contact open (steps).
    pub longest_lift_off_steps: u64,
    /// Steps with a contact open at the end (0 when both are closed).
    pub open_steps_now: u64,
    /// Steps stepped in safe mode.
    pub safe_mode_steps: u64,
    /// Times safe mode was entered.
    pub safe_mode_entries: u64,
    /// Step count at the last safe-mode exit (0: never left).
    pub last_safe_mode_exit_step: u64,
}

impl Default for SafetyStats {
    fn default() -> Self {
        SafetyStats {
            min_wheel_normal: f64::INFINITY,
            min_castor_normal: f64::INFINITY,
            max_pitch_change: 0.0,
            lift_offs: 0,
            longest_lift_off_steps: 0,
            open_steps_now: 0,
            safe_mode_steps: 0,
            safe_mode_entries: 0,
            last_safe_mode_exit_step: 0,
        }
    }
}

/// Safe-mode state: the stop latched at entry.
#[derive(Debug, Clone, Copy)]
struct SafeState {
    /// Steps taken in safe mode so far.
    steps: u64,
    /// The stop: entry state, the held torques (the preload), the stop time.
    plan: BrakePlan,
    /// The measured joint velocities, low-passed for the slow damping.
    v_slow: LowPass,
    /// The last static-equilibrium torques of the drivers' model at the measured pose
    /// ([`super::brake::RampStop::static_preload`]; kept when a tick has none).
    tau_static: Option<[f64; NU]>,
}

/// Why a command was refused (the previous torques stay in force; counted in
/// [`SensorSample::rejected_commands`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandReject {
    /// A torque is NaN or infinite.
    #[error("command seq {seq}: tau[{index}] = {value}, expected a finite torque (N m)")]
    NonFiniteTorque {
        /// `header.seq` of the command.
        seq: u64,
        /// Actuated index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// `mode` is not a [`aerobot_msgs::ControlMode`].
    #[error("command seq {seq}: field `mode`: {source}")]
    Mode {
        /// `header.seq` of the command.
        seq: u64,
        /// The decoding error.
        source: EnumValueError,
    },
    /// A torque beyond the joint's effort limit (URDF `<limit effort>`).
    #[error(
        "command seq {seq}: tau[{index}] = {value} N m: expected |tau| <= {limit} N m (the joint's effort limit)"
    )]
    OutOfRange {
        /// `header.seq` of the command.
        seq: u64,
        /// Actuated index.
        index: usize,
        /// The value.
        value: f64,
        /// The effort limit (N m).
        limit: f64,
    },
    /// The command answers a sensor sample that was not published yet.
    #[error(
        "command seq {seq}: header.source_seq = {source_seq}, but the newest sensor sample is seq {newest}"
    )]
    FutureSource {
        /// `header.seq` of the command.
        seq: u64,
        /// Its `source_seq`.
        source_seq: u64,
        /// The newest sensor seq.
        newest: u64,
    },
}

/// What became of a valid command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandOutcome {
    /// It answers the current sensor sample: it drives the next step.
    Fresh,
    /// It answers an earlier sample (late or duplicate): its torques are kept as the latest
    /// known ones if it is newer than those, but it does not count as this tick's answer.
    Stale,
}

/// State of the physics process between ticks.
#[derive(Debug)]
pub struct PhysicsCore {
    sim: Simulator,
    dt_ns: u64,
    disturbances: DisturbanceTable,
    forces: [ExternalForce; MAX_DISTURBANCES],
    /// Torques applied at the next step: the latest valid command's (zero before any).
    tau: [f64; NU],
    /// `header.seq` and `header.source_seq` of the command `tau` comes from (0: none).
    tau_seq: u64,
    tau_source_seq: u64,
    /// A command answering the current sensor sample was accepted.
    fresh: bool,
    /// A command was rejected since the last sample.
    rejected_since_sample: bool,
    /// The last step used the previous torques (no fresh command).
    last_step_missed: bool,
    /// Command seq applied during the last step.
    applied_seq: u64,
    applied: AppliedDisturbance,
    missed_commands: u64,
    rejected_commands: u64,
    rejected_disturbances: u64,
    /// Effort limits, actuated order (N m).
    effort: [f64; NU],
    safe_config: SafeModeConfig,
    /// Consecutive ticks stepped without a fresh valid command.
    missed_in_a_row: u64,
    safe: Option<SafeState>,
    /// The last step ran in safe mode.
    last_step_safe: bool,
    pitch0: f64,
    stats: SafetyStats,
    /// The plant's actuators between the drivers' torques and the joints (ideal by default).
    actuators: Actuators,
    /// The plant's sensors: what the sample's `q`, `v` show (ideal by default).
    sensors: Sensors,
    /// The truth of the current state: COM `[x, z]` and centre of pressure (x).
    truth_com: [f64; 2],
    truth_cop: f64,
    /// The drivers' model (the URDF's) for the balancing wheel of the safe stop.
    support: SupportModel,
}

impl PhysicsCore {
    /// Wraps `sim`, whose `config().dt` is the tick period `dt_ns` (ns), with the default
    /// [`SafeModeConfig`].
    pub fn new(sim: Simulator, dt_ns: u64) -> PhysicsCore {
        Self::with_safe_mode(sim, dt_ns, SafeModeConfig::default())
    }

    /// Wraps `sim` with the given safe-mode settings.
    pub fn with_safe_mode(
        mut sim: Simulator,
        dt_ns: u64,
        safe_config: SafeModeConfig,
    ) -> PhysicsCore {
        let mut effort = [0.0; NU];
        for (k, &j) in ACTUATED_Q.iter().enumerate() {
            effort[k] = sim.model().joints[j].limits.effort;
        }
        let pitch0 = sim.q()[PITCH];
        let sensors = ideal_sensors(&sim);
        let (truth_com, truth_cop) = sim.com_and_cop();
        let support = SupportModel::new(sim.model().clone(), sim.contact_model().clone());
        PhysicsCore {
            support,
            sensors,
            truth_com,
            truth_cop,
            effort,
            safe_config: SafeModeConfig {
                ramp_ticks: safe_config.ramp_ticks.max(1),
                ..safe_config
            },
            missed_in_a_row: 0,
            safe: None,
            last_step_safe: false,
            pitch0,
            stats: SafetyStats::default(),
            sim,
            dt_ns,
            disturbances: DisturbanceTable::default(),
            forces: [ExternalForce::default(); MAX_DISTURBANCES],
            tau: [0.0; NU],
            tau_seq: 0,
            tau_source_seq: 0,
            fresh: false,
            rejected_since_sample: false,
            last_step_missed: false,
            applied_seq: 0,
            applied: AppliedDisturbance::default(),
            missed_commands: 0,
            rejected_commands: 0,
            rejected_disturbances: 0,
            actuators: Actuators::new(ActuatorSpec::default(), dt_ns as f64 * 1e-9),
        }
    }

    /// Puts the plant's actuators (delay, bandwidth, rate limit; `aerobot-plant`) between the
    /// drivers' torques (command or safe mode) and the simulator.
    pub fn set_actuators(&mut self, actuators: Actuators) {
        self.actuators = actuators;
    }

    /// The drivers' model of the robot, which the safe stop's balancing wheel evaluates at the
    /// measured pose ([`super::support`]): the URDF's model and contacts, not the plant's
    /// (default: the simulated model, the URDF's on the ideal plant).
    pub fn set_drivers_model(
        &mut self,
        model: aerobot_model::Model,
        contacts: aerobot_model::ContactModel,
    ) {
        self.support = SupportModel::new(model, contacts);
    }

    /// Makes the sample's `q`, `v` the plant's sensor readings (encoders, noise, delay;
    /// `aerobot-plant`) instead of the truth, which stays in its `*_true` fields.
    pub fn set_sensors(&mut self, sensors: Sensors) {
        self.sensors = sensors;
    }

    /// `header.seq` of the current sensor sample: steps taken + 1 (the first sample, of the
    /// start state, has seq 1).
    pub fn seq(&self) -> u64 {
        self.sim.step_count() + 1
    }

    /// Simulated time of the current state, `steps · dt` (ns).
    pub fn sim_time_ns(&self) -> u64 {
        self.sim.step_count() * self.dt_ns
    }

    /// Tick period (ns).
    pub fn dt_ns(&self) -> u64 {
        self.dt_ns
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.sim.step_count()
    }

    /// The simulator.
    pub fn sim(&self) -> &Simulator {
        &self.sim
    }

    /// Ticks stepped without a fresh command.
    pub fn missed_commands(&self) -> u64 {
        self.missed_commands
    }

    /// Commands refused.
    pub fn rejected_commands(&self) -> u64 {
        self.rejected_commands
    }

    /// Disturbance requests refused.
    pub fn rejected_disturbances(&self) -> u64 {
        self.rejected_disturbances
    }

    /// The safe-mode settings.
    pub fn safe_mode_config(&self) -> &SafeModeConfig {
        &self.safe_config
    }

    /// The last step ran in safe mode (brake ramp or brake).
    pub fn in_safe_mode(&self) -> bool {
        self.last_step_safe
    }

    /// Consecutive ticks stepped without a fresh valid command so far.
    pub fn missed_in_a_row(&self) -> u64 {
        self.missed_in_a_row
    }

    /// Safety numbers of the run so far.
    pub fn safety_stats(&self) -> &SafetyStats {
        &self.stats
    }

    /// A command answering the current sample has been accepted.
    pub fn has_fresh_command(&self) -> bool {
        self.fresh
    }

    /// The sensor sample of the current state (`header.wall_ns` is left to the publisher):
    /// `q`, `v` now; torques, contact forces and flags, disturbance of the step that led here
    /// (zeros before the first step); `header.source_seq` = seq of the command applied in it.
    pub fn sensor_sample(&self) -> SensorSample {
        let out = self.sim.last_output();
        let mut flags = 0;
        // Before the first step no contact problem was solved yet: the start state's contacts
        // are those within the simulator's contact margin of the ground.
        let margin = self.sim.config().contact_margin;
        let (wheel, castor) = if self.sim.step_count() == 0 {
            (out.wheel_gap <= margin, out.castor_gap <= margin)
        } else {
            (out.contact.wheel, out.contact.castor)
        };
        if wheel {
            flags |= contact_flags::WHEEL_IN_CONTACT;
        }
        if castor {
            flags |= contact_flags::CASTOR_IN_CONTACT;
        }
        if out.contact.wheel_slipping {
            flags |= contact_flags::WHEEL_SLIPPING;
        }
        let mut status = 0;
        if self.last_step_missed {
            status |= sensor_status::COMMAND_MISSING;
        }
        if self.rejected_since_sample {
            status |= sensor_status::COMMAND_REJECTED;
        }
        if self.last_step_safe {
            status |= sensor_status::SAFE_MODE;
        }
        if self.sensors.has_imu() {
            status |= sensor_status::IMU_BASE;
        }
        SensorSample {
            header: Header {
                seq: self.seq(),
                sim_time_ns: self.sim_time_ns(),
                source_seq: self.applied_seq,
                wall_ns: 0,
            },
            q: *self.sensors.q(),
            v: *self.sensors.v(),
            q_true: *self.sim.q(),
            v_true: *self.sim.v(),
            com_true: self.truth_com,
            zmp_true: self.truth_cop,
            tau_applied: out.tau_applied,
            contact_force: out.contact_force,
            contact_flags: flags,
            disturbance: self.applied,
            status_flags: status,
            missed_commands: self.missed_commands,
            rejected_commands: self.rejected_commands,
            ..SensorSample::default()
        }
    }

    /// Marks the current sample as published (clears the per-sample rejection flag).
    pub fn sample_published(&mut self) {
        self.rejected_since_sample = false;
    }

    /// Takes a command: valid ones update the torques if newer than the current ones, and
    /// count as this tick's answer when `header.source_seq` is the current sample's seq.
    pub fn offer_command(
        &mut self,
        cmd: &ActuatorCommand,
    ) -> Result<CommandOutcome, CommandReject> {
        let result = self.check_command(cmd);
        if result.is_err() {
            self.rejected_commands += 1;
            self.rejected_since_sample = true;
        }
        result
    }

    fn check_command(&mut self, cmd: &ActuatorCommand) -> Result<CommandOutcome, CommandReject> {
        let seq = cmd.header.seq;
        if let Some((index, &value)) = cmd.tau.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(CommandReject::NonFiniteTorque { seq, index, value });
        }
        // A little slack for a controller that clamps at the limit in another precision.
        if let Some((index, &value)) = cmd
            .tau
            .iter()
            .enumerate()
            .find(|(k, t)| t.abs() > self.effort[*k] * (1.0 + 1e-9))
        {
            return Err(CommandReject::OutOfRange {
                seq,
                index,
                value,
                limit: self.effort[index],
            });
        }
        cmd.control_mode()
            .map_err(|source| CommandReject::Mode { seq, source })?;
        let newest = self.seq();
        let source_seq = cmd.header.source_seq;
        if source_seq > newest {
            return Err(CommandReject::FutureSource {
                seq,
                source_seq,
                newest,
            });
        }
        if source_seq >= self.tau_source_seq {
            self.tau = cmd.tau;
            self.tau_seq = seq;
            self.tau_source_seq = source_seq;
        }
        if source_seq == newest {
            self.fresh = true;
            Ok(CommandOutcome::Fresh)
        } else {
            Ok(CommandOutcome::Stale)
        }
    }

    /// Takes a disturbance request received now (at the current sim time).
    pub fn offer_disturbance(&mut self, request: &Disturbance) -> Result<(), DisturbanceReject> {
        let now = self.sim_time_ns();
        let result = self.disturbances.accept(request, now, &self.sim);
        if result.is_err() {
            self.rejected_disturbances += 1;
        }
        result
    }

    /// Advances one tick with the latest torques (a tick without a fresh command is counted in
    /// `missed_commands`) and the disturbances acting now.
    pub fn step(&mut self) -> Result<(), StepError> {
        let now = self.sim_time_ns();
        let (n, id) = self.disturbances.forces_at(now, &mut self.forces);
        let forces = &self.forces[..n];
        let applied = match forces.first() {
            None => AppliedDisturbance::default(),
            Some(first) => {
                let mut total = [0.0; 2];
                for f in forces {
                    total[0] += f.force[0];
                    total[1] += f.force[1];
                }
                AppliedDisturbance {
                    force: total,
                    point: self
                        .sim
                        .frame_point(first.frame, first.point)
                        .unwrap_or_default(),
                    active: 1,
                    id,
                }
            }
        };
        let missed_in_a_row = if self.fresh {
            0
        } else {
            self.missed_in_a_row + 1
        };
        // A ramp stop, once begun, runs to rest before a command takes over again.
        let dt_s = self.dt_ns as f64 * 1e-9;
        let wheel_v = self.sensors.v()[ACTUATED_Q[0]];
        let stopping = self
            .safe
            .is_some_and(|s| !s.plan.finished(s.steps, dt_s, wheel_v));
        let safe = if missed_in_a_row > self.safe_config.timeout_ticks || stopping {
            Some(match self.safe {
                Some(s) => {
                    let mut v_slow = s.v_slow;
                    let v = self.sensors.v();
                    v_slow.update(
                        &ACTUATED_Q.map(|j| v[j]),
                        self.safe_config.slow_damping_hz,
                        dt_s,
                    );
                    SafeState {
                        steps: s.steps + 1,
                        v_slow,
                        ..s
                    }
                }
                None => {
                    let (q, v) = (self.sensors.q(), self.sensors.v());
                    let com_vz = self.support.com_velocity(q, v)[1];
                    let c = &self.safe_config;
                    let mut plan = BrakePlan::start(
                        c.stop,
                        &c.ramp,
                        ACTUATED_Q.map(|j| q[j]),
                        ACTUATED_Q.map(|j| v[j]),
                        self.tau,
                        com_vz,
                    );
                    if plan.static_preload_s.is_some() {
                        // Held torques that are the statics (up to the model's error) stay.
                        let bend = self
                            .support
                            .static_torques(q, 0.0)
                            .map(|st| plan.preload_bend(&st, &c.stiffness));
                        if !matches!(bend, Some(b) if b >= c.ramp.static_preload_min_bend) {
                            plan.static_preload_s = None;
                        }
                    }
                    SafeState {
                        steps: 1,
                        v_slow: LowPass::start(&ACTUATED_Q.map(|j| v[j])),
                        tau_static: None,
                        plan,
                    }
                }
            })
        } else {
            None
        };
        let mut safe = safe;
        let tau = match &mut safe {
            Some(s) => self.safe_torque(s),
            None => self.tau,
        };
        let tau = self.actuators.apply(&tau);
        self.sim.step(&tau, &self.forces[..n])?;
        // Committed only after a successful step (the state is unchanged after an error).
        match (&self.safe, &safe) {
            (None, Some(_)) => self.stats.safe_mode_entries += 1,
            (Some(_), None) => self.stats.last_safe_mode_exit_step = self.sim.step_count(),
            _ => {}
        }
        self.safe = safe;
        self.last_step_safe = safe.is_some();
        if self.last_step_safe {
            self.stats.safe_mode_steps += 1;
        }
        self.missed_in_a_row = missed_in_a_row;
        self.applied = applied;
        self.last_step_missed = !self.fresh;
        if !self.fresh {
            self.missed_commands += 1;
        }
        self.applied_seq = if self.last_step_safe { 0 } else { self.tau_seq };
        self.fresh = false;
        self.update_stats();
        self.sensors.measure(self.sim.q(), self.sim.v());
        (self.truth_com, self.truth_cop) = self.sim.com_and_cop();
        Ok(())
    }

    /// The safe-mode torque of the latched stop (see [`super::brake`]), from what the drivers
    /// measure: the sensors' `q`, `v` and the last step's contact forces (the sensor sample's),
    /// never the simulated truth.
    fn safe_torque(&mut self, s: &mut SafeState) -> [f64; NU] {
        let out = self.sim.last_output();
        let measured = Measured {
            q: self.sensors.q(),
            contact_force: out.contact_force,
            both_closed: self.sim.step_count() > 0 && out.contact.wheel && out.contact.castor,
        };
        let ramp = &self.safe_config.ramp;
        let wheel = self.support.wheel_bounds(
            &measured,
            ramp.min_normal_force,
            ramp.max_load_ratio,
            ramp.min_brake_decel,
        );
        if s.plan.static_preload_s.is_some() {
            // The base's horizontal acceleration from the measured wheel force (a push is not
            // measured; with a contact open, the statics at rest).
            let a_x = if measured.both_closed {
                out.contact_force[1] / self.support.mass()
            } else {
                0.0
            };
            if let Some(t) = self.support.static_torques(self.sensors.q(), a_x) {
                s.tau_static = Some(t);
            }
        }
        let c = &self.safe_config;
        let (q, v) = (self.sensors.q(), self.sensors.v());
        let gains = BrakeGains {
            stiffness: c.stiffness,
            damping: match c.stop {
                SafeStop::Ramp => c.damping,
                SafeStop::Lock => c.lock_damping,
            },
            slow_damping: c.slow_damping,
            ramp_ticks: c.ramp_ticks,
        };
        s.plan.torque_with_preload(
            s.steps,
            self.dt_ns as f64 * 1e-9,
            &gains,
            &self.effort,
            &ACTUATED_Q.map(|j| q[j]),
            &ACTUATED_Q.map(|j| v[j]),
            &s.v_slow.value,
            wheel,
            s.tau_static.as_ref(),
        )
    }

    fn update_stats(&mut self) {
        let out = self.sim.last_output();
        let st = &mut self.stats;
        st.min_wheel_normal = st.min_wheel_normal.min(out.contact_force[0]);
        st.min_castor_normal = st.min_castor_normal.min(out.contact_force[2]);
        st.max_pitch_change = st
            .max_pitch_change
            .max((self.sim.q()[PITCH] - self.pitch0).abs());
        if out.contact.wheel && out.contact.castor {
            st.open_steps_now = 0;
        } else {
            if st.open_steps_now == 0 {
                st.lift_offs += 1;
            }
            st.open_steps_now += 1;
            st.longest_lift_off_steps = st.longest_lift_off_steps.max(st.open_steps_now);
        }
    }
}

/// Ideal sensors of `sim`'s state (the sample shows the truth).
fn ideal_sensors(sim: &Simulator) -> Sensors {
    let names = ACTUATED_Q.map(|j| sim.model().joints[j].name.as_str());
    let ideal = SensorSpec::default();
    // An ideal spec names no joint: it fits every model.
    match Sensors::new(&ideal, names, sim.q(), sim.v()) {
        Ok(s) => s,
        Err(e) => unreachable!("ideal sensors: {e}"),
    }
}
