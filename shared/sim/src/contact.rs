//! The velocity-level contact problem of one substep, solved exactly by enumerating the
//! contact modes.
//!
//! Unknowns: the contact impulses `p = [wheel p_z, wheel p_x, castor p_z]` (N s) over the
//! substep. With the Delassus matrix `A = J M⁻¹ Jᵀ` (3 × 3) and the contact-space velocity the
//! robot would have without contact impulses, `b = J v_free`, the post-impulse contact
//! velocities are `u = b + A p`. The conditions (Signorini–Coulomb at velocity level, with the
//! gap folded into the normal targets `t`):
//!
//! - normals `k ∈ {wheel, castor}`: `p_k ≥ 0`, `u_k ≥ t_k`, `p_k (u_k − t_k) = 0`;
//! - wheel friction: stick `u_x = t_x`, `|p_x| ≤ μ p_z`; or slip in direction `s = ±1`:
//!   `p_x = −s μ p_z`, `s u_x ≥ 0` (the friction impulse opposes the sliding, maximal dissipation);
//! - a contact outside the margin (not a candidate) has `p = 0`.
//!
//! Every mode (each normal active or not × the wheel sticking, slipping forward or backward)
//! turns the conditions into a 3 × 3 linear system; the solver tries the previous substep's mode
//! first (persistent contacts resolve in one solve, and the choice is continuous in time), then
//! the others in a fixed order, and returns the first one whose solution satisfies every
//! inequality. With only 8 modes this is exact and cheaper than an iterative LCP solver.

use nalgebra::{Matrix3, Vector3};

/// Row of the wheel normal in the contact vectors.
pub const WHEEL_NORMAL: usize = 0;
/// Row of the wheel tangential (rolling) direction.
pub const WHEEL_TANGENT: usize = 1;
/// Row of the castor normal.
pub const CASTOR_NORMAL: usize = 2;

/// What the drive wheel does in a contact mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WheelMode {
    /// Not in contact (no impulse).
    #[default]
    Off,
    /// In contact, rolling without slip.
    Stick,
    /// In contact, the contact point slides toward +x (friction toward −x).
    SlipForward,
    /// In contact, the contact point slides toward −x (friction toward +x).
    SlipBackward,
    /// In contact without friction (friction switched off).
    Frictionless,
}

impl WheelMode {
    /// In contact (any mode but [`WheelMode::Off`]).
    pub fn in_contact(self) -> bool {
        self != WheelMode::Off
    }

    /// Sliding on the friction-cone boundary.
    pub fn slipping(self) -> bool {
        matches!(self, WheelMode::SlipForward | WheelMode::SlipBackward)
    }
}

/// A contact mode: the wheel's mode and whether the castor normal is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ContactMode {
    /// Drive wheel.
    pub wheel: WheelMode,
    /// Castor normal active.
    pub castor: bool,
}

/// The contact problem of one substep (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactProblem {
    /// Delassus matrix `J M⁻¹ Jᵀ` (3 × 3, 1/kg or 1/(kg m²) mixed).
    pub a: Matrix3<f64>,
    /// Free contact velocities `J v_free` (m/s).
    pub b: Vector3<f64>,
    /// Velocity targets (m/s): lower bounds of the normal velocities, the stick velocity of the
    /// tangent row.
    pub target: Vector3<f64>,
    /// The wheel is near enough to the ground to take part.
    pub wheel_candidate: bool,
    /// The castor is near enough to the ground to take part.
    pub castor_candidate: bool,
    /// Coulomb coefficient at the wheel, `None` for a frictionless wheel.
    pub mu: Option<f64>,
}

/// The solution of a [`ContactProblem`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactSolution {
    /// Contact impulses `[wheel p_z, wheel p_x, castor p_z]` over the substep (N s).
    pub impulse: Vector3<f64>,
    /// Post-impulse contact velocities `u = b + A p` (m/s).
    pub velocity: Vector3<f64>,
    /// The mode the solution was found in.
    pub mode: ContactMode,
    /// No mode satisfied every condition within tolerance and the least-violating one was
    /// taken (degenerate, nearly singular problems only).
    pub fallback: bool,
}

/// Absolute tolerance of the velocity conditions (m/s).
const TOL_VELOCITY: f64 = 1e-10;
/// Absolute tolerance of the impulse conditions (N s).
const TOL_IMPULSE: f64 = 1e-12;

const WHEEL_MODES: [WheelMode; 4] = [
    WheelMode::Stick,
    WheelMode::SlipForward,
    WheelMode::SlipBackward,
    WheelMode::Off,
];

impl ContactProblem {
    /// Solves the problem, trying `previous` first. Never allocates.
    pub fn solve(&self, previous: ContactMode) -> ContactSolution {
        let mut best: Option<(f64, ContactSolution)> = None;
        if let Some(s) = self.try_mode(previous, &mut best) {
            return s;
        }
        let wheel_modes: &[WheelMode] = if self.mu.is_some() {
            &WHEEL_MODES
        } else {
            &[WheelMode::Frictionless, WheelMode::Off]
        };
        for &wheel in wheel_modes {
            for castor in [true, false] {
                let mode = ContactMode { wheel, castor };
                if mode == previous {
                    continue;
                }
                if let Some(s) = self.try_mode(mode, &mut best) {
                    return s;
                }
            }
        }
        match best {
            Some((_, mut s)) => {
                s.fallback = true;
                s
            }
            // Every admissible system was singular: no impulse at all.
            None => ContactSolution {
                impulse: Vector3::zeros(),
                velocity: self.b,
                mode: ContactMode::default(),
                fallback: true,
            },
        }
    }

    /// Is `mode` admissible for this problem (candidates, friction switch)?
    fn admissible(&self, mode: ContactMode) -> bool {
        if mode.wheel.in_contact() && !self.wheel_candidate {
            return false;
        }
        if mode.castor && !self.castor_candidate {
            return false;
        }
        !matches!(
            (self.mu, mode.wheel),
            (
                None,
                WheelMode::Stick | WheelMode::SlipForward | WheelMode::SlipBackward
            ) | (Some(_), WheelMode::Frictionless)
        )
    }

    /// Solves the linear system of `mode`; returns the solution if it satisfies every
    /// condition, otherwise records it in `best` by its violation.
    fn try_mode(
        &self,
        mode: ContactMode,
        best: &mut Option<(f64, ContactSolution)>,
    ) -> Option<ContactSolution> {
        if !self.admissible(mode) {
            return None;
        }
        let mu = self.mu.unwrap_or(0.0);
        let mut k = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        let active_row = |k: &mut Matrix3<f64>, rhs: &mut Vector3<f64>, r: usize| {
            for c in 0..3 {
                k[(r, c)] = self.a[(r, c)];
            }
            rhs[r] = self.target[r] - self.b[r];
        };
        // Wheel normal.
        if mode.wheel.in_contact() {
            active_row(&mut k, &mut rhs, WHEEL_NORMAL);
        } else {
            k[(WHEEL_NORMAL, WHEEL_NORMAL)] = 1.0;
        }
        // Wheel tangent.
        match mode.wheel {
            WheelMode::Stick => active_row(&mut k, &mut rhs, WHEEL_TANGENT),
            WheelMode::SlipForward | WheelMode::SlipBackward => {
                let s = if mode.wheel == WheelMode::SlipForward {
                    1.0
                } else {
                    -1.0
                };
                k[(WHEEL_TANGENT, WHEEL_TANGENT)] = 1.0;
                k[(WHEEL_TANGENT, WHEEL_NORMAL)] = s * mu;
            }
            WheelMode::Off | WheelMode::Frictionless => k[(WHEEL_TANGENT, WHEEL_TANGENT)] = 1.0,
        }
        // Castor normal.
        if mode.castor {
            active_row(&mut k, &mut rhs, CASTOR_NORMAL);
        } else {
            k[(CASTOR_NORMAL, CASTOR_NORMAL)] = 1.0;
        }
        let p = k.lu().solve(&rhs)?;
        if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
            return None;
        }
        let u = self.b + self.a * p;
        let violation = self.violation(mode, &p, &u, mu);
        let solution = ContactSolution {
            impulse: p,
            velocity: u,
            mode,
            fallback: false,
        };
        if violation <= 0.0 {
            return Some(solution);
        }
        if best.as_ref().is_none_or(|(v, _)| violation < *v) {
            *best = Some((violation, solution));
        }
        None
    }

    /// Sum of the violations of the inequalities of `mode` beyond tolerance, each normalised by
    /// its tolerance (0 when the solution is consistent).
    fn violation(&self, mode: ContactMode, p: &Vector3<f64>, u: &Vector3<f64>, mu: f64) -> f64 {
        let mut v = 0.0;
        let mut excess = |amount: f64, tol: f64| {
            if amount > tol {
                v += amount / tol;
            }
        };
        let t = &self.target;
        if mode.wheel.in_contact() {
            excess(-p[WHEEL_NORMAL], TOL_IMPULSE);
        } else if self.wheel_candidate {
            excess(t[WHEEL_NORMAL] - u[WHEEL_NORMAL], TOL_VELOCITY);
        }
        if mode.castor {
            excess(-p[CASTOR_NORMAL], TOL_IMPULSE);
        } else if self.castor_candidate {
            excess(t[CASTOR_NORMAL] - u[CASTOR_NORMAL], TOL_VELOCITY);
        }
        match mode.wheel {
            WheelMode::Stick => excess(p[WHEEL_TANGENT].abs() - mu * p[WHEEL_NORMAL], TOL_IMPULSE),
            WheelMode::SlipForward => excess(-u[WHEEL_TANGENT], TOL_VELOCITY),
            WheelMode::SlipBackward => excess(u[WHEEL_TANGENT], TOL_VELOCITY),
            WheelMode::Off | WheelMode::Frictionless => {}
        }
        v
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A point mass `m` on the ground (wheel rows only): A = diag(1/m, 1/m), castor decoupled.
    fn block(m: f64, b: Vector3<f64>, mu: Option<f64>) -> ContactProblem {
        ContactProblem {
            a: Matrix3::from_diagonal(&Vector3::new(1.0 / m, 1.0 / m, 1.0 / m)),
            b,
            target: Vector3::zeros(),
            wheel_candidate: true,
            castor_candidate: true,
            mu,
        }
    }

    #[test]
    fn resting_block_sticks_with_the_weight_impulse() {
        // 10 kg, gravity over h = 1 ms gave -9.81e-3 m/s downward, a small sideways push.
        let p = block(10.0, Vector3::new(-9.81e-3, 1e-3, 0.0), Some(0.5));
        let s = p.solve(ContactMode::default());
        assert!(!s.fallback);
        assert_eq!(s.mode.wheel, WheelMode::Stick);
        assert!((s.impulse[0] - 0.0981).abs() < 1e-12);
        assert!((s.impulse[1] + 0.01).abs() < 1e-12);
        assert!(s.velocity.norm() < 1e-12);
    }

    #[test]
    fn block_pushed_past_the_cone_slips_forward() {
        let p = block(10.0, Vector3::new(-9.81e-3, 1e-2, 0.0), Some(0.5));
        let s = p.solve(ContactMode::default());
        assert_eq!(s.mode.wheel, WheelMode::SlipForward);
        assert!((s.impulse[1] + 0.5 * s.impulse[0]).abs() < 1e-15);
        // Remaining slide: 1e-2 - 0.5 * 9.81e-3.
        assert!((s.velocity[1] - (1e-2 - 0.5 * 9.81e-3)).abs() < 1e-12);
    }

    #[test]
    fn separating_contact_gets_no_impulse() {
        let p = block(10.0, Vector3::new(0.3, 0.1, 0.2), Some(0.5));
        let s = p.solve(ContactMode {
            wheel: WheelMode::Stick,
            castor: true,
        });
        assert_eq!(s.mode, ContactMode::default());
        assert_eq!(s.impulse, Vector3::zeros());
    }

    #[test]
    fn non_candidates_never_push_and_frictionless_has_no_tangent_impulse() {
        let mut p = block(2.0, Vector3::new(-1.0, 1.0, -1.0), None);
        p.castor_candidate = false;
        let s = p.solve(ContactMode::default());
        assert_eq!(s.mode.wheel, WheelMode::Frictionless);
        assert!(!s.mode.castor);
        assert!((s.impulse[0] - 2.0).abs() < 1e-12);
        assert_eq!(s.impulse[1], 0.0);
        assert_eq!(s.impulse[2], 0.0);
    }

    #[test]
    fn coupled_rows_satisfy_complementarity() {
        // A generic SPD coupling; check every condition on the returned solution.
        let a = Matrix3::new(0.08, 0.02, 0.03, 0.02, 0.11, -0.01, 0.03, -0.01, 0.09);
        for (b, target) in [
            (Vector3::new(-0.01, 0.004, -0.006), Vector3::zeros()),
            (
                Vector3::new(-0.01, 0.05, 0.002),
                Vector3::new(0.0, 0.0, -0.001),
            ),
            (
                Vector3::new(0.02, -0.03, -0.02),
                Vector3::new(-0.004, 0.0, 0.0),
            ),
        ] {
            let problem = ContactProblem {
                a,
                b,
                target,
                wheel_candidate: true,
                castor_candidate: true,
                mu: Some(0.8),
            };
            let s = problem.solve(ContactMode::default());
            assert!(!s.fallback, "{b:?}");
            let (p, u) = (s.impulse, s.velocity);
            for r in [WHEEL_NORMAL, CASTOR_NORMAL] {
                assert!(p[r] >= -1e-12 && u[r] >= target[r] - 1e-10);
                assert!((p[r] * (u[r] - target[r])).abs() < 1e-12);
            }
            assert!(p[1].abs() <= 0.8 * p[0] + 1e-12);
            if s.mode.wheel.slipping() {
                assert!(p[1] * u[1] <= 0.0);
            }
        }
    }
}
