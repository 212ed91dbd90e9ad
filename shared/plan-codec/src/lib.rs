//! The edge between the wire samples and the planner's types: a [`Plan`] sample to and from a
//! [`JointPlan`] or a [`ComProfile`]. Services convert here, so neither the pure planner nor the
//! pure controller depends on the wire format.

use aerobot_msgs::{PLAN_JOINTS, PLAN_MAX_SEGMENTS, Plan, PlanKind, ProfileName};
use aerobot_plan::com_profile::{ComProfile, ComProfileError, ComProfileKind};
use aerobot_plan::joint_plan::JointPlan;

/// Why a plan sample is not a usable plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanDecodeError {
    /// An enum field holds an unknown value.
    #[error("plan {field} = {value} is not a known value")]
    Enum {
        /// Field.
        field: &'static str,
        /// Value.
        value: u32,
    },
    /// The sample is of the other kind.
    #[error("plan is of kind {found:?}, expected {expected:?}")]
    Kind {
        /// Expected kind.
        expected: PlanKind,
        /// Found kind.
        found: PlanKind,
    },
    /// A number is NaN/inf or a duration is not positive.
    #[error("plan field {0} is not finite (or not positive)")]
    NonFinite(&'static str),
    /// The COM profile could not be rebuilt.
    #[error("COM profile: {0}")]
    Profile(#[from] ComProfileError),
}

fn kind(plan: &Plan) -> Result<PlanKind, PlanDecodeError> {
    PlanKind::try_from(plan.kind).map_err(|_| PlanDecodeError::Enum {
        field: "kind",
        value: plan.kind,
    })
}

/// Writes a joint plan into `out` (kind, duration, coefficients, q0, qn).
pub fn encode_joint_plan(plan: &JointPlan, out: &mut Plan) {
    out.kind = PlanKind::Joint.into();
    out.duration = plan.duration;
    out.coeffs = plan.coeffs;
    out.q0 = plan.q0;
    out.qn = plan.qn;
}

/// Reads a joint plan from a sample.
pub fn decode_joint_plan(plan: &Plan) -> Result<JointPlan, PlanDecodeError> {
    let k = kind(plan)?;
    if k != PlanKind::Joint {
        return Err(PlanDecodeError::Kind {
            expected: PlanKind::Joint,
            found: k,
        });
    }
    if !(plan.duration.is_finite() && plan.duration > 0.0) {
        return Err(PlanDecodeError::NonFinite("duration"));
    }
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    if !plan.coeffs.iter().all(|c| finite(c)) {
        return Err(PlanDecodeError::NonFinite("coeffs"));
    }
    if !finite(&plan.q0) || !finite(&plan.qn) {
        return Err(PlanDecodeError::NonFinite("q0/qn"));
    }
    debug_assert_eq!(plan.coeffs.len(), PLAN_JOINTS);
    Ok(JointPlan {
        duration: plan.duration,
        coeffs: plan.coeffs,
        q0: plan.q0,
        qn: plan.qn,
    })
}

/// The wire name of a profile kind.
pub fn profile_name(kind: ComProfileKind) -> ProfileName {
    match kind {
        ComProfileKind::Slow => ProfileName::Slow,
        ComProfileKind::Fast => ProfileName::Fast,
    }
}

/// The profile kind of a wire name.
pub fn profile_kind(name: ProfileName) -> ComProfileKind {
    match name {
        ProfileName::Slow => ComProfileKind::Slow,
        ProfileName::Fast => ComProfileKind::Fast,
    }
}

/// Writes a COM profile into `out` (kind, duration, profile, segments).
pub fn encode_com_profile(profile: &ComProfile, out: &mut Plan) {
    out.kind = PlanKind::Com.into();
    out.duration = profile.duration();
    out.profile = profile_name(profile.kind()).into();
    let snap = profile.snap();
    let n = snap.len().min(PLAN_MAX_SEGMENTS);
    out.n_segments = n as u32;
    out.snap = [0.0; PLAN_MAX_SEGMENTS];
    out.snap[..n].copy_from_slice(&snap[..n]);
    out.com_x0 = profile.x0();
    out.com_z0 = profile.start_height();
}

/// Rebuilds a COM profile from a sample.
pub fn decode_com_profile(plan: &Plan) -> Result<ComProfile, PlanDecodeError> {
    let k = kind(plan)?;
    if k != PlanKind::Com {
        return Err(PlanDecodeError::Kind {
            expected: PlanKind::Com,
            found: k,
        });
    }
    let name = ProfileName::try_from(plan.profile).map_err(|_| PlanDecodeError::Enum {
        field: "profile",
        value: plan.profile,
    })?;
    let n = (plan.n_segments as usize).min(PLAN_MAX_SEGMENTS);
    Ok(ComProfile::from_snap(
        profile_kind(name),
        plan.com_x0,
        plan.com_z0,
        plan.duration,
        &plan.snap[..n],
    )?)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_planner::com_profile::{ComProfileConfig, ComProfileSolver};

    #[test]
    fn joint_plan_round_trip() {
        let mut coeffs = [[0.0; 8]; 5];
        coeffs[1][3] = 0.25;
        let plan = JointPlan {
            duration: 0.9,
            coeffs,
            q0: [0.1; 9],
            qn: [0.2; 9],
        };
        let mut wire = Plan::default();
        encode_joint_plan(&plan, &mut wire);
        assert_eq!(decode_joint_plan(&wire), Ok(plan));
        assert!(matches!(
            decode_com_profile(&wire),
            Err(PlanDecodeError::Kind { .. })
        ));
        wire.duration = f64::NAN;
        assert_eq!(
            decode_joint_plan(&wire),
            Err(PlanDecodeError::NonFinite("duration"))
        );
    }

    #[test]
    fn com_profile_round_trip() {
        let mut solver = ComProfileSolver::new(ComProfileConfig::default()).unwrap();
        let profile = solver.solve(ComProfileKind::Fast, -0.1, 0.53, 0.8).unwrap();
        let mut wire = Plan::default();
        encode_com_profile(&profile, &mut wire);
        let back = decode_com_profile(&wire).unwrap();
        for i in 0..=90 {
            let t = i as f64 * 0.01;
            let (a, b) = (profile.eval(t).unwrap(), back.eval(t).unwrap());
            assert!((a.z - b.z).abs() < 1e-12 && (a.zdd - b.zdd).abs() < 1e-9);
        }
        wire.kind = 9;
        assert!(matches!(
            decode_com_profile(&wire),
            Err(PlanDecodeError::Enum { field: "kind", .. })
        ));
    }
}
