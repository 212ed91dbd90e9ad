//! The controller's modes — `hold`, `track-to` (inverse dynamics + PD on a TO joint plan) and
//! `track-com` (TSID on a vertical COM profile) — with bumpless switching and a return to
//! `hold` at the end of a motion. Pure: the time `t` (s, controller clock) is an argument.
//!
//! With [`SupervisorSettings::balance`] on, every mode also answers pushes: the observer's
//! external-force estimate enters the controllers' dynamics, and the wheel yields and brakes
//! under the [`DisturbanceMonitor`]'s phases (see [`crate::balance`]).

use crate::balance::{BalanceSettings, BalanceSettingsError, DisturbanceMonitor, DisturbancePhase};
use crate::inverse_dynamics::PdGains;
use crate::joint_control::{ContactLimits, JointController, WheelCommand};
use crate::tsid::controller::{SolvePath, TsidController, TsidOutput};
use crate::tsid::formulation::{TsidReference, TsidSettings};
use crate::tsid::tasks::ComReference;
use aerobot_model::aerobot::{BASE_X, NQ, NU, WHEEL};
use aerobot_model::{ClosedChain, ContactModel, Model};
use aerobot_plan::com_profile::ComProfile;
use aerobot_plan::joint_plan::JointPlan;

/// The active mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Hold the current pose.
    Hold,
    /// Follow a TO joint plan with inverse dynamics + PD.
    TrackTo,
    /// Follow a COM profile with TSID.
    TrackCom,
}

#[derive(Debug, Clone, Copy)]
enum Motion {
    Joint {
        plan: JointPlan,
        t0: f64,
    },
    Com {
        profile: ComProfile,
        t0: f64,
        q_start: [f64; NQ],
        q_end: [f64; NQ],
        x_end: f64,
        improved: bool,
    },
}

/// Settings of the supervisor, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorSettings {
    /// Time the plan's end state keeps being tracked after the horizon before `hold` takes over
    /// (s). Default 0.3 s.
    pub settle: f64,
    /// Blend window of a mode switch: the command moves linearly from the old mode's to the
    /// new mode's over this time (s). Default 0.02 s.
    pub blend: f64,
    /// Joint PD gains (hold and track-to).
    pub gains: PdGains,
    /// TSID formulation of the paper's method.
    pub tsid_paper: TsidSettings,
    /// TSID formulation of the improved method (torso and posture tasks).
    pub tsid_improved: TsidSettings,
    /// Period of the TO follower's feed-forward (s): 0.002 is the paper's 500 Hz; 0 (the
    /// default) recomputes it every tick (see [`JointController::set_feedforward_period`]).
    pub to_feedforward_period: f64,
    /// The push response of every mode (beyond the paper). Default [`BalanceSettings::OFF`]:
    /// the paper's controllers; the controller service turns it on unless told otherwise.
    pub balance: BalanceSettings,
}

impl Default for SupervisorSettings {
    fn default() -> Self {
        SupervisorSettings {
            settle: 0.3,
            blend: 0.02,
            gains: PdGains::PAPER,
            tsid_paper: TsidSettings::paper(),
            tsid_improved: TsidSettings::improved(),
            to_feedforward_period: 0.0,
            balance: BalanceSettings::OFF,
        }
    }
}

/// One tick's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorOutput {
    /// Torque command (N m), actuator order; finite and within the efforts.
    pub tau: [f64; NU],
    /// Mode that produced it.
    pub mode: Mode,
    /// The TSID result on `track-com` ticks.
    pub tsid: Option<TsidOutput>,
    /// The mode's controller failed this tick and the last good command was sent.
    pub fault: bool,
    /// Progress of the current motion in [0, 1] (1 when holding).
    pub progress: f64,
    /// Desired configuration this tick (hold pose, plan state, or posture reference), with
    /// the shift of the push response.
    pub q_d: [f64; NQ],
    /// Desired velocity this tick (zero when holding).
    pub v_d: [f64; NQ],
    /// The COM reference TSID tracked this tick (`track-com` ticks only).
    pub com_d: Option<ComReference>,
    /// Phase of the push response.
    pub disturbance: DisturbancePhase,
    /// How far the references have been shifted along the ground by pushes since the motion
    /// (or hold) started (m: the wheel-angle shift × the wheel radius).
    pub shift_x: f64,
    /// Set on the tick the push response ends after it interrupted a TSID motion: the caller
    /// should re-plan that motion from the measured state (and start it as usual).
    pub replan: bool,
}

/// Why the supervisor could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SupervisorError {
    /// Invalid gains.
    #[error(transparent)]
    Gains(#[from] crate::inverse_dynamics::GainError),
    /// Invalid TSID settings.
    #[error(transparent)]
    Tsid(#[from] crate::tsid::constraints::ConstraintSettingsError),
    /// Invalid timing setting.
    #[error("supervisor setting `{0}` must be a finite time >= 0 s")]
    Timing(&'static str),
    /// Invalid feed-forward period.
    #[error(transparent)]
    FeedForward(#[from] crate::joint_control::FeedForwardPeriodError),
    /// Invalid balance setting.
    #[error(transparent)]
    Balance(#[from] BalanceSettingsError),
}

/// The mode manager.
#[derive(Debug)]
pub struct Supervisor {
    model: Model,
    contacts: ContactModel,
    joint: JointController,
    tsid_paper: TsidController,
    tsid_improved: TsidController,
    chain: ClosedChain,
    data: aerobot_model::Data,
    settings: SupervisorSettings,
    mode: Mode,
    motion: Option<Motion>,
    hold_pose: [f64; NQ],
    last_tau: [f64; NU],
    blend_from: [f64; NU],
    blend_start: f64,
    monitor: DisturbanceMonitor,
    limits: ContactLimits,
    /// Shift of the wheel-angle reference (rad): how far pushes rolled the robot.
    wheel_shift: f64,
    /// A TSID motion was interrupted by a push: re-plan it once the push response is over.
    interrupted: bool,
    /// The velocity and time at which an interrupted motion's joints started to be stopped.
    stop: Option<([f64; NQ], f64)>,
    /// Base-x velocity of the last tick's reference (m/s).
    ref_vx: f64,
}

impl Supervisor {
    /// A supervisor holding `q_hold`.
    pub fn new(
        model: &Model,
        contacts: &ContactModel,
        q_hold: &[f64; NQ],
        settings: SupervisorSettings,
    ) -> Result<Self, SupervisorError> {
        for (name, v) in [("settle", settings.settle), ("blend", settings.blend)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SupervisorError::Timing(name));
            }
        }
        settings.balance.validate()?;
        let mut joint = JointController::new(model, contacts, q_hold, settings.gains)?;
        joint.set_feedforward_period(settings.to_feedforward_period)?;
        Ok(Supervisor {
            model: model.clone(),
            contacts: contacts.clone(),
            joint,
            tsid_paper: TsidController::new(model, contacts, q_hold, settings.tsid_paper)?,
            tsid_improved: TsidController::new(model, contacts, q_hold, settings.tsid_improved)?,
            chain: ClosedChain::new(model, contacts, q_hold),
            data: aerobot_model::Data::new(model),
            settings,
            mode: Mode::Hold,
            motion: None,
            hold_pose: *q_hold,
            last_tau: [0.0; NU],
            blend_from: [0.0; NU],
            blend_start: f64::NEG_INFINITY,
            monitor: DisturbanceMonitor::new(settings.balance),
            limits: ContactLimits {
                min_normal_force: settings.balance.min_normal_force,
                mu: settings.balance.friction_margin * contacts.mu,
            },
            wheel_shift: 0.0,
            interrupted: false,
            stop: None,
            ref_vx: 0.0,
        })
    }

    /// The phase of the push response.
    pub fn disturbance(&self) -> DisturbancePhase {
        self.monitor.phase()
    }

    /// Pushes detected since start.
    pub fn pushes(&self) -> u32 {
        self.monitor.pushes
    }

    /// Takes `other`'s measured noise floor of the push detector
    /// ([`DisturbanceMonitor::inherit_noise_floor`]): for a supervisor that replaces `other`
    /// on the same robot.
    pub fn inherit_noise_floor(&mut self, other: &Supervisor) {
        self.monitor.inherit_noise_floor(&other.monitor);
    }

    /// The push detector's detection and release thresholds in force (N) and the noise RMS
    /// they were raised from (N; 0 until measured), see [`crate::noise_floor`].
    pub fn push_thresholds(&self) -> (f64, f64, f64) {
        let (d, r) = self.monitor.thresholds();
        (d, r, self.monitor.noise_rms())
    }

    /// The wheel command of a joint mode in the current phase, and the wheel-angle shift that
    /// re-anchors the reference `q_d_wheel` (rad) on the measured wheel angle while pushed.
    fn wheel_command(
        &mut self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        q_d_wheel: f64,
        v_d_wheel: f64,
    ) -> WheelCommand {
        let b = self.settings.balance;
        let phase = self.monitor.phase();
        if phase != DisturbancePhase::Nominal {
            self.wheel_shift = q[WHEEL] - q_d_wheel;
        }
        // While the push acts, the larger margin on both contacts: the plant's contact forces
        // lag the model's by the sensor and actuator delays (issue 19).
        let mut limits = self.limits;
        if self.monitor.at_push_onset() {
            limits.min_normal_force = b.push_min_normal_force;
        }
        let brake = WheelCommand::Accel {
            accel: b.brake_gain * (v_d_wheel - v[WHEEL]),
            limits,
        };
        match phase {
            DisturbancePhase::Nominal => WheelCommand::Pd {
                shift: self.wheel_shift,
            },
            DisturbancePhase::Pushed if !b.feed_forward => WheelCommand::Yield,
            DisturbancePhase::Pushed | DisturbancePhase::Braking => brake,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The pose `hold` keeps.
    pub fn hold_pose(&self) -> &[f64; NQ] {
        &self.hold_pose
    }

    fn switch(&mut self, mode: Mode, t: f64) {
        if mode != self.mode {
            self.blend_from = self.last_tau;
            self.blend_start = t;
        }
        self.mode = mode;
    }

    /// Holds `q` from now on (and drops any motion).
    pub fn hold(&mut self, q: &[f64; NQ], t: f64) {
        self.motion = None;
        self.stop = None;
        self.hold_pose = *q;
        self.wheel_shift = 0.0;
        self.switch(Mode::Hold, t);
    }

    /// Starts following `plan` at time `t` (its time 0). A plan replacing a running motion was
    /// planned from the moving state, so the switch is continuous.
    pub fn start_joint_plan(&mut self, plan: JointPlan, t: f64) {
        self.joint.start_plan(&plan);
        self.interrupted = false;
        self.motion = Some(Motion::Joint { plan, t0: t });
        self.wheel_shift = 0.0;
        self.switch(Mode::TrackTo, t);
    }

    /// Starts following `profile` at time `t`; the posture reference moves from `q_start` to
    /// `q_end` with the profile's height progress. `improved` selects the TSID with the torso
    /// and posture tasks.
    pub fn start_com_profile(
        &mut self,
        profile: ComProfile,
        q_start: [f64; NQ],
        q_end: [f64; NQ],
        improved: bool,
        t: f64,
    ) {
        // A motion changes the posture, not where the robot stands: the end pose's wheel angle
        // is the start's (a robot that a push rolled away sits down where it is, instead of
        // rolling back to where the target pose was recorded).
        let mut q_end = q_end;
        q_end[WHEEL] = q_start[WHEEL];
        // The end pose's COM x, on the closed chain anchored at the start.
        let mut q_closed = q_end;
        self.chain
            .set_rolling_reference(&self.model, &self.contacts, &q_start);
        let x_end = match self
            .chain
            .solve_position(&self.model, &self.contacts, &mut q_closed)
        {
            Ok(()) => {
                aerobot_model::center_of_mass_position(&self.model, &mut self.data, &q_closed).x
            }
            Err(_) => profile.x0(),
        };
        self.interrupted = false;
        self.motion = Some(Motion::Com {
            profile,
            t0: t,
            q_start,
            q_end,
            x_end,
            improved,
        });
        self.wheel_shift = 0.0;
        self.switch(Mode::TrackCom, t);
    }

    /// One tick at time `t` for the estimated state `(q, v)`, without an external-force
    /// estimate (the paper's setting).
    pub fn update(&mut self, t: f64, q: &[f64; NQ], v: &[f64; NQ]) -> SupervisorOutput {
        self.update_with(t, q, v, &[0.0; NQ])
    }

    /// One tick at time `t` for the estimated state `(q, v)` and the observer's external
    /// generalized force `external` (N, N m; used as [`SupervisorSettings::balance`] says).
    pub fn update_with(
        &mut self,
        t: f64,
        q: &[f64; NQ],
        v: &[f64; NQ],
        external: &[f64; NQ],
    ) -> SupervisorOutput {
        let b = self.settings.balance;
        let external_ok = external.iter().all(|x| x.is_finite());
        if external_ok {
            self.monitor.update(t, external, v[BASE_X] - self.ref_vx);
        }
        let ext = if b.feed_forward && external_ok {
            self.monitor.feed_forward(t, external)
        } else {
            [0.0; NQ]
        };
        let phase = self.monitor.phase();
        let mut out = SupervisorOutput {
            tau: self.last_tau,
            mode: self.mode,
            tsid: None,
            fault: false,
            progress: 1.0,
            q_d: self.hold_pose,
            v_d: [0.0; NQ],
            com_d: None,
            disturbance: phase,
            shift_x: 0.0,
            replan: false,
        };
        if self.interrupted && phase == DisturbancePhase::Nominal {
            self.interrupted = false;
            out.replan = true;
        }
        match self.motion {
            Some(Motion::Joint { plan, t0 }) => {
                let tau_rel = t - t0;
                out.progress = (tau_rel / plan.duration).clamp(0.0, 1.0);
                if tau_rel > plan.duration + self.settings.settle {
                    // The end pose, closed, becomes the hold pose (shifted by the pushes).
                    let mut q_end = plan.qn;
                    self.chain
                        .set_rolling_reference(&self.model, &self.contacts, &plan.q0);
                    // The wheel rolled by the shift: the chain places the base accordingly.
                    q_end[WHEEL] += self.wheel_shift;
                    if self
                        .chain
                        .solve_position(&self.model, &self.contacts, &mut q_end)
                        .is_err()
                    {
                        q_end = *q;
                    }
                    self.hold(&q_end, t);
                    return self.update_with(t, q, v, external);
                }
                let (q_dw, v_dw) = plan_wheel(&plan, tau_rel);
                let wheel = self.wheel_command(q, v, q_dw, v_dw);
                match self.joint.track_with(&plan, tau_rel, q, v, &ext, wheel) {
                    Ok(c) => {
                        out.tau = c.tau;
                        out.q_d = c.q_d;
                        out.q_d[WHEEL] += self.wheel_shift;
                        out.v_d = c.v_d;
                        self.ref_vx = c.v_d[BASE_X];
                    }
                    Err(_) => out.fault = true,
                }
                out.shift_x = self.wheel_shift * self.contacts.wheel_radius;
            }
            Some(Motion::Com {
                profile,
                t0,
                q_start,
                q_end,
                x_end,
                improved,
            }) => {
                let tau_rel = t - t0;
                out.progress = (tau_rel / profile.duration()).clamp(0.0, 1.0);
                if phase != DisturbancePhase::Nominal {
                    // A push during a TSID motion: the joint-space push response takes over
                    // (the QP's COM tasks would resist the push by folding the posture), and
                    // the motion is re-planned from the measured state once it is over.
                    self.hold(q, t);
                    self.interrupted = true;
                    self.stop = Some((*v, t));
                    // No blend: the last TSID command does not know of the push, and 20 ms of
                    // it tip the robot before the wheel yields.
                    self.blend_start = f64::NEG_INFINITY;
                    return self.update_with(t, q, v, external);
                }
                if tau_rel > profile.duration() + self.settings.settle {
                    self.hold(q, t);
                    return self.update_with(t, q, v, external);
                }
                match profile.eval(tau_rel) {
                    Ok(r) => {
                        let dz = profile.end_height() - profile.start_height();
                        let s = if dz.abs() > 1e-9 {
                            ((r.z - profile.start_height()) / dz).clamp(0.0, 1.0)
                        } else {
                            out.progress
                        };
                        let mut posture = [0.0; NQ];
                        for i in 0..NQ {
                            posture[i] = q_start[i] + s * (q_end[i] - q_start[i]);
                        }
                        // The paper holds the horizontal COM at its start (eq. 2c). The improved
                        // method moves it to the end pose's COM x with the same time scaling as
                        // the height, so that the wheel is not driven to keep a COM x that the
                        // end posture does not have.
                        let (x, xd, xdd) = match (improved, dz.abs() > 1e-9) {
                            (true, true) => {
                                let dx = x_end - r.x;
                                (r.x + s * dx, r.zd / dz * dx, r.zdd / dz * dx)
                            }
                            _ => (r.x, r.xd, r.xdd),
                        };
                        let reference = TsidReference {
                            com: ComReference {
                                pos: [x, r.z],
                                vel: [xd, r.zd],
                                acc: [xdd, r.zdd],
                            },
                            torso_angle: 0.0,
                            posture,
                        };
                        let tsid = if improved {
                            &mut self.tsid_improved
                        } else {
                            &mut self.tsid_paper
                        };
                        let o = tsid.update_with(tau_rel, q, v, &reference, &ext);
                        out.fault = o.path == SolvePath::Fallback;
                        out.tau = o.tau;
                        out.tsid = Some(o);
                        out.q_d = posture;
                        out.com_d = Some(reference.com);
                    }
                    Err(_) => out.fault = true,
                }
            }
            None => {
                let hold_pose = self.hold_pose;
                let wheel = self.wheel_command(q, v, hold_pose[WHEEL], 0.0);
                self.ref_vx = 0.0;
                let command = match self.stop {
                    // An interrupted TSID motion: the posture joints are brought to rest along
                    // `q_d = q_i + v_i τ (1 − e^{−s/τ})` instead of being locked at speed.
                    Some((v_i, t_i)) => {
                        let tc = self.settings.balance.stop_time;
                        let e = (-(t - t_i).max(0.0) / tc).exp();
                        let (mut q_d, mut v_d, mut a_d) = (hold_pose, [0.0; NQ], [0.0; NQ]);
                        for j in WHEEL + 1..NQ {
                            q_d[j] += v_i[j] * tc * (1.0 - e);
                            v_d[j] = v_i[j] * e;
                            a_d[j] = -v_i[j] / tc * e;
                        }
                        out.q_d = q_d;
                        out.v_d = v_d;
                        self.joint.follow(&q_d, &v_d, &a_d, q, v, &ext, wheel)
                    }
                    None => self.joint.hold_with(&hold_pose, q, v, &ext, wheel),
                };
                match command {
                    Ok(c) => out.tau = c.tau,
                    Err(_) => out.fault = true,
                }
                out.q_d[WHEEL] += self.wheel_shift;
                out.shift_x = self.wheel_shift * self.contacts.wheel_radius;
            }
        }
        // Bumpless switching: blend from the previous mode's last command.
        let w = if self.settings.blend > 0.0 {
            ((t - self.blend_start) / self.settings.blend).clamp(0.0, 1.0)
        } else {
            1.0
        };
        if w < 1.0 {
            for k in 0..NU {
                out.tau[k] = (1.0 - w) * self.blend_from[k] + w * out.tau[k];
            }
        }
        if out.tau.iter().all(|x| x.is_finite()) {
            self.last_tau = out.tau;
        } else {
            out.tau = self.last_tau;
            out.fault = true;
        }
        out.mode = self.mode;
        out
    }
}

/// The plan's wheel angle and rate: the TO plans the posture joints, and the wheel stays at
/// its start angle (the base follows from the closed chain).
fn plan_wheel(plan: &JointPlan, _t: f64) -> (f64, f64) {
    (plan.q0[WHEEL], 0.0)
}
