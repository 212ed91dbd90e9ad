//! The per-tick logic of the physics process without any transport: accept commands and
//! disturbances, step the simulator, build the sensor sample. Allocation-free after
//! construction, so the process loop around it is too.

use crate::disturbance::{DisturbanceReject, DisturbanceTable, MAX_DISTURBANCES};
use aerobot_msgs::{
    ActuatorCommand, AppliedDisturbance, Disturbance, EnumValueError, Header, SensorSample,
    contact_flags, sensor_status,
};
use aerobot_sim::{ExternalForce, NU, Simulator, StepError};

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
}

impl PhysicsCore {
    /// Wraps `sim`, whose `config().dt` is the tick period `dt_ns` (ns).
    pub fn new(sim: Simulator, dt_ns: u64) -> PhysicsCore {
        PhysicsCore {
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
        }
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
        if out.contact.wheel {
            flags |= contact_flags::WHEEL_IN_CONTACT;
        }
        if out.contact.castor {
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
        SensorSample {
            header: Header {
                seq: self.seq(),
                sim_time_ns: self.sim_time_ns(),
                source_seq: self.applied_seq,
                wall_ns: 0,
            },
            q: *self.sim.q(),
            v: *self.sim.v(),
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
        self.sim.step(&self.tau, &self.forces[..n])?;
        self.applied = applied;
        self.last_step_missed = !self.fresh;
        if !self.fresh {
            self.missed_commands += 1;
        }
        self.applied_seq = self.tau_seq;
        self.fresh = false;
        Ok(())
    }
}
