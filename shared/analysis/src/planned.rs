//! [`PlannedCom`]: the COM the controller was asked to follow at each tick, for the figure's
//! overlay of the planned COM on the measured one.
//!
//! * TSID ticks (`track-com`): the COM task's reference, `ControllerStatus::com_desired`.
//! * TO ticks (`track-to`): the COM of the joint plan's contact-consistent configuration at the
//!   plan time `progress × duration` (`ControllerStatus::progress`), the base from the closed
//!   chain anchored at the plan's start, shifted along the ground by the push response's
//!   `shift_x`.
//! * Other ticks (`hold`, a push response inside a motion): none (NaN).

use aerobot_model::aerobot::NQ;
use aerobot_model::{ClosedChain, ContactModel, Data, Model, center_of_mass};
use aerobot_msgs::{ControlMode, ControllerStatus, Plan, PlanKind, StateEstimate};
use aerobot_plan::joint_plan::JointPlan;

/// Evaluates the planned COM of one controller tick.
pub(crate) struct PlannedCom<'a> {
    model: &'a Model,
    contacts: &'a ContactModel,
    data: Data,
    /// The joint plans of the run, in publication order.
    plans: Vec<&'a Plan>,
    /// Index into `plans` of the plan the chain is anchored at.
    anchored: Option<usize>,
    chain: ClosedChain,
    q: [f64; NQ],
}

impl<'a> PlannedCom<'a> {
    pub(crate) fn new(model: &'a Model, contacts: &'a ContactModel, plans: &'a [Plan]) -> Self {
        let plans: Vec<&Plan> = plans
            .iter()
            .filter(|p| p.kind == PlanKind::Joint as u32 && p.duration > 0.0)
            .collect();
        let q = [0.0; NQ];
        PlannedCom {
            model,
            contacts,
            data: Data::new(model),
            plans,
            anchored: None,
            chain: ClosedChain::new(model, contacts, &q),
            q,
        }
    }

    /// `[x, z]` of the planned COM at the tick `status` answered with estimate `e`; NaN when
    /// the tick follows no plan (or the plan cannot be evaluated).
    pub(crate) fn at(&mut self, e: &StateEstimate, status: Option<&ControllerStatus>) -> [f64; 2] {
        const NONE: [f64; 2] = [f64::NAN; 2];
        let Some(s) = status else { return NONE };
        if s.mode == ControlMode::TrackCom as u32 {
            return s.com_desired;
        }
        if s.mode != ControlMode::TrackTo as u32 {
            return NONE;
        }
        // The latest joint plan published before this tick.
        let t = e.header.sim_time_ns;
        let Some(k) = self.plans.iter().rposition(|p| p.header.sim_time_ns <= t) else {
            return NONE;
        };
        let p = self.plans[k];
        if self.anchored != Some(k) {
            self.chain = ClosedChain::new(self.model, self.contacts, &p.q0);
            self.chain
                .set_rolling_reference(self.model, self.contacts, &p.q0);
            self.q = p.q0;
            self.anchored = Some(k);
        }
        let plan = JointPlan {
            duration: p.duration,
            coeffs: p.coeffs,
            q0: p.q0,
            qn: p.qn,
        };
        let tau = s.progress.clamp(0.0, 1.0) * p.duration;
        let (mut v, mut a) = ([0.0; NQ], [0.0; NQ]);
        let mut q = self.q;
        if plan
            .full_state(
                &mut self.chain,
                self.model,
                self.contacts,
                tau,
                &mut q,
                &mut v,
                &mut a,
            )
            .is_err()
        {
            return NONE;
        }
        self.q = q;
        let c = center_of_mass(self.model, &mut self.data, &q, &v, &a);
        [c[0] + s.shift_x, c[1]]
    }
}
