//! The controller's modes — `hold`, `track-to` (inverse dynamics + PD on a TO joint plan) and
//! `track-com` (TSID on a vertical COM profile) — with bumpless switching and a return to
//! `hold` at the end of a motion. Pure: the time `t` (s, controller clock) is an argument.

use crate::inverse_dynamics::PdGains;
use crate::joint_control::JointController;
use crate::tsid::controller::{SolvePath, TsidController, TsidOutput};
use crate::tsid::formulation::{TsidReference, TsidSettings};
use crate::tsid::tasks::ComReference;
use aerobot_model::aerobot::{NQ, NU};
use aerobot_model::{ClosedChain, ContactModel, Model};
use aerobot_planner::com_profile::ComProfile;
use aerobot_planner::to::JointPlan;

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
}

impl Default for SupervisorSettings {
    fn default() -> Self {
        SupervisorSettings {
            settle: 0.3,
            blend: 0.02,
            gains: PdGains::PAPER,
            tsid_paper: TsidSettings::paper(),
            tsid_improved: TsidSettings::improved(),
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
    /// Desired configuration this tick (hold pose, plan state, or posture reference).
    pub q_d: [f64; NQ],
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
        Ok(Supervisor {
            model: model.clone(),
            contacts: contacts.clone(),
            joint: JointController::new(model, contacts, q_hold, settings.gains)?,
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
        })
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
        self.hold_pose = *q;
        self.switch(Mode::Hold, t);
    }

    /// Starts following `plan` at time `t` (its time 0). A plan replacing a running motion was
    /// planned from the moving state, so the switch is continuous.
    pub fn start_joint_plan(&mut self, plan: JointPlan, t: f64) {
        self.joint.start_plan(&plan);
        self.motion = Some(Motion::Joint { plan, t0: t });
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
        self.motion = Some(Motion::Com {
            profile,
            t0: t,
            q_start,
            q_end,
            x_end,
            improved,
        });
        self.switch(Mode::TrackCom, t);
    }

    /// One tick at time `t` for the estimated state `(q, v)`.
    pub fn update(&mut self, t: f64, q: &[f64; NQ], v: &[f64; NQ]) -> SupervisorOutput {
        let mut out = SupervisorOutput {
            tau: self.last_tau,
            mode: self.mode,
            tsid: None,
            fault: false,
            progress: 1.0,
            q_d: self.hold_pose,
        };
        match self.motion {
            Some(Motion::Joint { plan, t0 }) => {
                let tau_rel = t - t0;
                out.progress = (tau_rel / plan.duration).clamp(0.0, 1.0);
                if tau_rel > plan.duration + self.settings.settle {
                    // The end pose, closed, becomes the hold pose.
                    let mut q_end = plan.qn;
                    self.chain
                        .set_rolling_reference(&self.model, &self.contacts, &plan.q0);
                    if self
                        .chain
                        .solve_position(&self.model, &self.contacts, &mut q_end)
                        .is_err()
                    {
                        q_end = *q;
                    }
                    self.hold(&q_end, t);
                    return self.update(t, q, v);
                }
                match self.joint.track(&plan, tau_rel, q, v) {
                    Ok(c) => {
                        out.tau = c.tau;
                        out.q_d = c.q_d;
                    }
                    Err(_) => out.fault = true,
                }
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
                if tau_rel > profile.duration() + self.settings.settle {
                    self.hold(q, t);
                    return self.update(t, q, v);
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
                        let o = tsid.update(tau_rel, q, v, &reference);
                        out.fault = o.path == SolvePath::Fallback;
                        out.tau = o.tau;
                        out.tsid = Some(o);
                        out.q_d = posture;
                    }
                    Err(_) => out.fault = true,
                }
            }
            None => match self.joint.hold(&self.hold_pose, q, v) {
                Ok(c) => out.tau = c.tau,
                Err(_) => out.fault = true,
            },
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
