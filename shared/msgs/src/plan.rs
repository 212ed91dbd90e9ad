//! Motion commands and plans: what `aerobot-ctl` asks for, what the controller requests from
//! the planner, and the plans the planner answers with. Fixed size like every sample.

use iceoryx2::prelude::ZeroCopySend;

use crate::{EnumValueError, Header, NQ};

/// Number of TO joints (stabiliser, thigh, torso, left, right shoulder).
pub const PLAN_JOINTS: usize = 5;
/// Polynomial coefficients per joint (7th order).
pub const PLAN_COEFFS: usize = 8;
/// Capacity of a COM profile in constant-snap segments.
pub const PLAN_MAX_SEGMENTS: usize = 256;
/// Length of the human-readable message of a plan reply.
pub const PLAN_MESSAGE_LEN: usize = 160;

macro_rules! wire_enum {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $value:literal),* $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            #[default]
            $($(#[$vdoc])* $variant = $value),*
        }

        impl From<$name> for u32 {
            fn from(v: $name) -> u32 {
                v as u32
            }
        }

        impl TryFrom<u32> for $name {
            type Error = EnumValueError;
            fn try_from(value: u32) -> Result<Self, Self::Error> {
                $(if value == $value { return Ok(Self::$variant); })*
                let max = [$($value),*].into_iter().max().unwrap_or(0);
                Err(EnumValueError { enum_name: stringify!($name), value, max })
            }
        }
    };
}

wire_enum! {
    /// Where a motion goes.
    MotionTarget {
        /// The tallest static pose (final-pose optimiser).
        Stand = 0,
        /// Back to the sitting pose.
        Sit = 1,
        /// The most stable pose with the hip at `height`.
        Height = 2,
        /// The posture of the request's `qn` (its TO joints; the base closes the contacts from
        /// `q0`): a motion re-planned to the end pose it was already going to, e.g. after a
        /// push interrupted it.
        Pose = 3,
    }
}

wire_enum! {
    /// How a motion is executed.
    MotionMethod {
        /// TO joint plan, inverse dynamics + PD.
        To = 0,
        /// COM profile, TSID with the paper's tasks.
        Tsid = 1,
        /// COM profile, TSID with the torso and posture tasks added.
        TsidImproved = 2,
    }
}

wire_enum! {
    /// Which COM profile TSID follows.
    ProfileName {
        /// Decelerated.
        Slow = 0,
        /// Accelerated.
        Fast = 1,
    }
}

wire_enum! {
    /// The planner's answer.
    PlanStatus {
        /// A valid plan.
        Ok = 0,
        /// The request is malformed (non-finite state, unknown enum value, height <= 0).
        InvalidRequest = 1,
        /// No plan meets every constraint (e.g. a height out of reach).
        Infeasible = 2,
        /// The solver failed otherwise (iteration limit, QP failure).
        SolverFailure = 3,
    }
}

wire_enum! {
    /// What a plan carries.
    PlanKind {
        /// `coeffs`: a TO joint plan.
        Joint = 0,
        /// `snap`: a vertical COM profile.
        Com = 1,
    }
}

/// `aerobot-ctl` → controller: start a motion (at a simulated time, for deterministic runs).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::MotionCommand")]
pub struct MotionCommand {
    /// Common header.
    pub header: Header,
    /// Caller's id of the motion.
    pub id: u32,
    /// [`MotionTarget`].
    pub target: u32,
    /// [`MotionMethod`].
    pub method: u32,
    /// [`ProfileName`] (TSID methods).
    pub profile: u32,
    /// Hip height for [`MotionTarget::Height`] (m).
    pub height: f64,
    /// Start at this simulated time (ns); 0 = as soon as received.
    pub at_sim_ns: u64,
}

/// Controller → planner: plan a motion from this state.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::PlanRequest")]
pub struct PlanRequest {
    /// Common header (`source_seq`: the estimate the state comes from).
    pub header: Header,
    /// Request id, echoed by the plan.
    pub id: u32,
    /// [`MotionTarget`].
    pub target: u32,
    /// [`MotionMethod`].
    pub method: u32,
    /// [`ProfileName`].
    pub profile: u32,
    /// Hip height for [`MotionTarget::Height`] (m).
    pub height: f64,
    /// Start configuration.
    pub q0: [f64; NQ],
    /// Start velocity.
    pub v0: [f64; NQ],
    /// Start acceleration.
    pub a0: [f64; NQ],
    /// End pose for [`MotionTarget::Pose`] (ignored otherwise).
    pub qn: [f64; NQ],
}

/// Planner → controller: a plan, or why there is none.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::Plan")]
pub struct Plan {
    /// Common header.
    pub header: Header,
    /// Id of the request answered.
    pub id: u32,
    /// [`PlanStatus`].
    pub status: u32,
    /// [`PlanKind`].
    pub kind: u32,
    /// [`MotionMethod`] requested.
    pub method: u32,
    /// Horizon (s).
    pub duration: f64,
    /// Joint plan: 8 normalised-time coefficients per TO joint.
    pub coeffs: [[f64; PLAN_COEFFS]; PLAN_JOINTS],
    /// Start configuration.
    pub q0: [f64; NQ],
    /// End configuration (the final pose).
    pub qn: [f64; NQ],
    /// COM profile: [`ProfileName`].
    pub profile: u32,
    /// COM profile: number of segments used in `snap`.
    pub n_segments: u32,
    /// COM profile: horizontal COM held (m).
    pub com_x0: f64,
    /// COM profile: start height (m).
    pub com_z0: f64,
    /// COM profile: snap per segment (m/s⁴).
    pub snap: [f64; PLAN_MAX_SEGMENTS],
    /// Solver iterations.
    pub iterations: u32,
    /// Padding.
    pub _pad: u32,
    /// Wall time of the solve (ns).
    pub solve_time_ns: u64,
    /// Objective value.
    pub objective: f64,
    /// Worst relative bound use on the dense check (e.g. torque ratio).
    pub worst_ratio: f64,
    /// Human-readable detail (NUL-padded UTF-8), e.g. the error.
    pub message: [u8; PLAN_MESSAGE_LEN],
}

impl Default for Plan {
    fn default() -> Self {
        Plan {
            header: Header::default(),
            id: 0,
            status: 0,
            kind: 0,
            method: 0,
            duration: 0.0,
            coeffs: [[0.0; PLAN_COEFFS]; PLAN_JOINTS],
            q0: [0.0; NQ],
            qn: [0.0; NQ],
            profile: 0,
            n_segments: 0,
            com_x0: 0.0,
            com_z0: 0.0,
            snap: [0.0; PLAN_MAX_SEGMENTS],
            iterations: 0,
            _pad: 0,
            solve_time_ns: 0,
            objective: 0.0,
            worst_ratio: 0.0,
            message: [0; PLAN_MESSAGE_LEN],
        }
    }
}

impl Plan {
    /// Stores `text` in `message`, cut at a character boundary to fit.
    pub fn set_message(&mut self, text: &str) {
        self.message = [0; PLAN_MESSAGE_LEN];
        let mut end = text.len().min(PLAN_MESSAGE_LEN);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.message[..end].copy_from_slice(&text.as_bytes()[..end]);
    }

    /// The message as text (up to the first NUL; invalid UTF-8 yields "").
    pub fn message(&self) -> &str {
        let end = self
            .message
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(PLAN_MESSAGE_LEN);
        core::str::from_utf8(&self.message[..end]).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enums_round_trip_and_reject_unknown_values() {
        assert_eq!(MotionTarget::try_from(2), Ok(MotionTarget::Height));
        assert!(MotionTarget::try_from(7).is_err());
        assert_eq!(u32::from(MotionMethod::TsidImproved), 2);
        assert_eq!(PlanStatus::try_from(2), Ok(PlanStatus::Infeasible));
    }

    #[test]
    fn message_is_truncated_at_a_char_boundary() {
        let mut p = Plan::default();
        p.set_message("infeasible: é");
        assert_eq!(p.message(), "infeasible: é");
        let long = "é".repeat(200);
        p.set_message(&long);
        assert!(p.message().len() <= PLAN_MESSAGE_LEN && p.message().chars().all(|c| c == 'é'));
    }
}
