//! Optimal vertical centre-of-mass profile (the paper's "COM solver").
//!
//! Finds the COM height `z(t)` from `z0` to `z1` over `[0, T]` with zero velocity,
//! acceleration and jerk at both ends that minimises `integral_0^T zdd^2 dt` (plus a small
//! snap regulariser, [`ComProfileConfig::snap_weight`], which makes the problem well posed)
//! subject to
//!
//! - no lift-off: `zdd >= -g + liftoff_margin` (the contacts must stay loaded: the ground
//!   reaction `m (g + zdd)` stays above `m * liftoff_margin`),
//! - `|zdd| <= accel_max`.
//!
//! The horizontal COM is held at `x0` (`xd = xdd = 0`).
//!
//! # Parametrisation
//!
//! The snap `d^4 z/dt^4` is piecewise constant on `N` equal segments, so `z` is a C^3
//! piecewise quartic, exactly evaluable at any `t` and exactly satisfying the end conditions.
//! On each segment `zdd` is a quadratic; the acceleration bounds are imposed on its three
//! Bernstein coefficients, which by the convex-hull property bounds `zdd` on the **whole**
//! segment (slightly conservative, the gap vanishes as `N` grows), and `integral zdd^2` is an
//! exact quadratic form. The QP is posed in normalised time `s = t / T`, so its constraint
//! matrix depends only on `N`, and it is set up once per [`ComProfileSolver`]; each solve only
//! updates `b` and the snap-regulariser diagonal of `P` (which scales with `T^-4`). Its sparse
//! form has the knot accelerations and jerks and the segment snaps as variables, the exact
//! segment transitions as equalities and the height and velocity end conditions as two summed
//! rows (clarabel, [`ComQpMethod::Clarabel`]). By default ([`ComQpMethod::ActiveSet`]) it is
//! reduced to the `N` snaps, the knot states being linear in them, and solved densely by the
//! dual active-set method of the TO's SQP: the same optimum, several times faster (see the
//! README's planner-speed table). After the QP, the snaps are corrected by
//! a minimum-norm 4x4 solve so that the end state holds to rounding, and the result is checked
//! against the bounds exactly (per-segment extremum of the quadratic). The bounds are imposed
//! in the QP tightened by [`BOUND_BACKOFF`] to leave room for that correction.
//!
//! Two named profiles ([`ComProfileKind`]): `Fast` (accelerated, same horizon as the TO,
//! default 0.9 s) and `Slow` (decelerated: longer, lower acceleration bound, default 1.6 s).

use clarabel::solver::SolverStatus;
use thiserror::Error;

mod solver;

pub use aerobot_plan::com_profile::{
    ComEvalError, ComProfile, ComProfileError, ComProfileKind, ComRef, MAX_SEGMENTS, segment_state,
};
pub use solver::{ComProfileSolver, ComQpMethod};

/// Tightening of the acceleration bounds inside the QP, m/s^2 (covers the end-state correction
/// and the QP tolerance).
pub const BOUND_BACKOFF: f64 = 1e-6;
/// Default gravity, m/s^2.
pub const GRAVITY: f64 = 9.81;
/// Default snap-regulariser weight of [`ComProfileConfig::snap_weight`], s^4.
pub const SNAP_WEIGHT_DEFAULT: f64 = 1e-6;

/// Duration and acceleration bound of one named profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComProfileLimits {
    /// Duration `T` in s (> 0).
    pub duration: f64,
    /// Bound on `|zdd|` in m/s^2 (> 0).
    pub accel_max: f64,
}

/// Configuration of the COM solver; validated by [`ComProfileSolver::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComProfileConfig {
    /// `Slow`: default 1.6 s and 3 m/s^2 (a 0.3 m change needs about 1.1 m/s^2 peak).
    pub slow: ComProfileLimits,
    /// `Fast`: default 0.9 s (the TO horizon, 10 waypoints at 0.1 s) and 8 m/s^2 (a 0.3 m
    /// change needs about 3.6 m/s^2 peak).
    pub fast: ComProfileLimits,
    /// No-lift-off margin: `zdd >= -gravity + liftoff_margin`, m/s^2, in `[0, gravity)`.
    /// Default 2 m/s^2, i.e. the contacts keep at least ~20 % of the static load.
    pub liftoff_margin: f64,
    /// Gravity, m/s^2 (> 0). Default [`GRAVITY`].
    pub gravity: f64,
    /// Number of constant-snap segments `N`, in `8..=MAX_SEGMENTS`. Default 64 (14 ms segments
    /// for the fast profile).
    pub n_segments: usize,
    /// Weight `w` (s^4) of a snap regulariser: the objective is
    /// `integral zdd^2 dt + w integral (d^4 z/dt^4)^2 dt`, finite and `>= 0`.
    ///
    /// Why: `integral zdd^2` alone only "sees" position and velocity boundary conditions; its
    /// infimum under the full zero-acceleration/zero-jerk ends is the cubic with acceleration
    /// jumps at the ends, which the piecewise-constant-snap profile approaches with one-segment
    /// boundary layers (jerk spikes of ~70 m/s^3 for 0.3 m in 0.9 s). The snap term makes all
    /// eight boundary conditions part of a well-posed problem (Euler-Lagrange of 8th order) and
    /// widens the boundary layers to about `w^(1/4)` (30 ms for the default): with it the
    /// profile converges as `N` grows (without it the acceleration does not). Cost for a
    /// 0.3 m rise in 0.9 s: `integral zdd^2` +19 % over `w = 0`, peak jerk 38 instead of
    /// 240 m/s^3. Default [`SNAP_WEIGHT_DEFAULT`].
    pub snap_weight: f64,
}

impl Default for ComProfileConfig {
    fn default() -> Self {
        Self {
            slow: ComProfileLimits {
                duration: 1.6,
                accel_max: 3.0,
            },
            fast: ComProfileLimits {
                duration: 0.9,
                accel_max: 8.0,
            },
            liftoff_margin: 2.0,
            gravity: GRAVITY,
            n_segments: 64,
            snap_weight: SNAP_WEIGHT_DEFAULT,
        }
    }
}

impl ComProfileConfig {
    /// Limits of a named profile.
    #[must_use]
    pub fn limits(&self, kind: ComProfileKind) -> ComProfileLimits {
        match kind {
            ComProfileKind::Slow => self.slow,
            ComProfileKind::Fast => self.fast,
        }
    }

    /// Checks every field (comparisons written so that NaN fails).
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), ComConfigError> {
        let check = |ok: bool, field: &'static str, value: f64, expected: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(ComConfigError {
                    field,
                    value,
                    expected,
                })
            }
        };
        check(
            (8..=MAX_SEGMENTS).contains(&self.n_segments),
            "n_segments",
            self.n_segments as f64,
            "in 8..=256",
        )?;
        check(
            self.gravity > 0.0 && self.gravity.is_finite(),
            "gravity",
            self.gravity,
            "finite > 0",
        )?;
        check(
            self.liftoff_margin >= 0.0 && self.liftoff_margin < self.gravity,
            "liftoff_margin",
            self.liftoff_margin,
            "in [0, gravity)",
        )?;
        check(
            self.snap_weight >= 0.0 && self.snap_weight.is_finite(),
            "snap_weight",
            self.snap_weight,
            "finite >= 0 s^4",
        )?;
        for (limits, duration, accel) in [
            (self.slow, "slow.duration", "slow.accel_max"),
            (self.fast, "fast.duration", "fast.accel_max"),
        ] {
            check(
                limits.duration > 0.0 && limits.duration.is_finite(),
                duration,
                limits.duration,
                "finite > 0 s",
            )?;
            check(
                limits.accel_max > 10.0 * BOUND_BACKOFF && limits.accel_max.is_finite(),
                accel,
                limits.accel_max,
                "finite > 1e-5 m/s^2",
            )?;
        }
        Ok(())
    }
}

/// An invalid [`ComProfileConfig`] field.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("COM profile config `{field}` = {value}: expected {expected}")]
pub struct ComConfigError {
    /// The field name.
    pub field: &'static str,
    /// The rejected value.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

/// Why [`ComProfileSolver::solve`] failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ComSolveError {
    /// An input was NaN or infinite.
    #[error("`{what}` must be finite, got {value}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// The requested height change cannot be done within the duration and bounds.
    #[error(
        "{kind:?} COM profile infeasible: height change {delta_z:.3} m in {duration} s with \
         zdd in [{accel_min}, {accel_max}] m/s^2 (even bang-bang reaches only {reachable:.3} m; \
         the smooth zero-jerk profile needs more)"
    )]
    Infeasible {
        /// Requested profile.
        kind: ComProfileKind,
        /// `z1 - z0`, m.
        delta_z: f64,
        /// Duration, s.
        duration: f64,
        /// Lower acceleration bound, m/s^2.
        accel_min: f64,
        /// Upper acceleration bound, m/s^2.
        accel_max: f64,
        /// Largest height change of a bang-bang acceleration profile within the bounds, m.
        reachable: f64,
    },
    /// Clarabel ended without a solution.
    #[error("COM QP failed with clarabel status {0:?}")]
    Qp(SolverStatus),
    /// Clarabel rejected the QP data (indicates a bug).
    #[error("COM QP setup failed: {0}")]
    QpSetup(String),
    /// The corrected profile violates a bound (numerical failure; indicates a bug).
    #[error("COM profile violates the acceleration bounds after correction: zdd in [{min}, {max}]")]
    BoundViolation {
        /// Minimum zdd found, m/s^2.
        min: f64,
        /// Maximum zdd found, m/s^2.
        max: f64,
    },
    /// The solved snaps did not make a profile (indicates a bug).
    #[error(transparent)]
    Profile(#[from] ComProfileError),
}

fn check_finite(what: &'static str, value: f64) -> Result<(), ComSolveError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ComSolveError::NonFinite { what, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solver() -> ComProfileSolver {
        ComProfileSolver::new(ComProfileConfig::default()).unwrap()
    }

    #[test]
    fn boundary_conditions_hold_and_state_is_held_outside() {
        let mut s = solver();
        for (kind, z0, z1) in [
            (ComProfileKind::Fast, 0.55, 0.85),
            (ComProfileKind::Fast, 0.85, 0.55),
            (ComProfileKind::Slow, 0.6, 0.8),
            (ComProfileKind::Slow, 0.7, 0.7),
        ] {
            let p = s.solve(kind, 0.02, z0, z1).unwrap();
            let t = p.duration();
            assert_eq!(p.kind(), kind);
            let end = p.end_state();
            assert!((end[0] - z1).abs() < 1e-9, "z(T) {}", end[0]);
            for v in &end[1..] {
                assert!(v.abs() < 1e-9, "end derivative {v}");
            }
            // Continuity of the evaluation into the end state.
            let near = p.eval(t - 1e-9).unwrap();
            assert!((near.z - z1).abs() < 1e-9 && near.zd.abs() < 1e-8 && near.zdd.abs() < 1e-6);
            let start = p.eval(1e-9).unwrap();
            assert!((start.z - z0).abs() < 1e-12 && start.zdd.abs() < 1e-6);
            for tt in [-1.0, 0.0] {
                let r = p.eval(tt).unwrap();
                assert_eq!((r.x, r.z, r.zd, r.zdd), (0.02, z0, 0.0, 0.0));
            }
            // The end height is the snaps' integral (what the controller rebuilds from them),
            // equal to the request to rounding.
            assert!(
                (p.end_height() - z1).abs() < 1e-12,
                "end {}",
                p.end_height()
            );
            for tt in [t, t + 5.0] {
                let r = p.eval(tt).unwrap();
                assert_eq!((r.x, r.z, r.zd, r.zdd), (0.02, p.end_height(), 0.0, 0.0));
            }
            // Jerk is continuous and zero at both ends by construction: check at t = 0+, T-.
            assert_eq!(p.knot(0)[3], 0.0);
            assert!(p.end_state()[3].abs() < 1e-9);
        }
    }

    #[test]
    fn eval_matches_finite_differences_and_is_monotone_for_a_rise() {
        let mut s = solver();
        let p = s.solve(ComProfileKind::Fast, 0.0, 0.55, 0.85).unwrap();
        let eps = 1e-6;
        for i in 1..90 {
            let t = i as f64 * 0.01 + 0.0003;
            let (lo, mid, hi) = (
                p.eval(t - eps).unwrap(),
                p.eval(t).unwrap(),
                p.eval(t + eps).unwrap(),
            );
            assert!(((hi.z - lo.z) / (2.0 * eps) - mid.zd).abs() < 1e-6);
            assert!(((hi.zd - lo.zd) / (2.0 * eps) - mid.zdd).abs() < 1e-5);
            assert!(mid.zd >= -1e-9, "rise must not go down at t = {t}");
        }
    }

    #[test]
    fn bounds_hold_on_a_dense_1ms_grid() {
        let mut s = solver();
        let cfg = *s.config();
        for kind in [ComProfileKind::Fast, ComProfileKind::Slow] {
            let lim = cfg.limits(kind);
            let lower = (-cfg.gravity + cfg.liftoff_margin).max(-lim.accel_max);
            for (z0, z1) in [(0.5, 0.9), (0.9, 0.5)] {
                let p = s.solve(kind, 0.0, z0, z1).unwrap();
                let steps = (lim.duration * 1000.0).round() as usize;
                let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
                for i in 0..=steps {
                    let r = p.eval(i as f64 * 1e-3).unwrap();
                    min = min.min(r.zdd);
                    max = max.max(r.zdd);
                    assert!(
                        r.zdd <= lim.accel_max + 1e-9,
                        "{kind:?} zdd {} at {i} ms",
                        r.zdd
                    );
                    assert!(r.zdd >= lower - 1e-9, "{kind:?} zdd {} at {i} ms", r.zdd);
                }
                let (emin, emax) = p.accel_range();
                assert!(emin <= min + 1e-12 && emax >= max - 1e-12);
            }
        }
    }

    #[test]
    fn tight_bounds_become_active_and_hold() {
        // Unconstrained, a 0.4 m rise in 0.9 s decelerates at about FREE_MIN; a lift-off margin
        // of 7 m/s^2 (bound -2.81) must become active and hold.
        let free = solver().solve(ComProfileKind::Fast, 0.0, 0.5, 0.9).unwrap();
        let (free_min, free_max) = free.accel_range();
        assert!(free_min < -2.81 - 0.3, "unconstrained min {free_min}");
        let config = ComProfileConfig {
            liftoff_margin: 7.0,
            ..ComProfileConfig::default()
        };
        let mut s = ComProfileSolver::new(config).unwrap();
        let p = s.solve(ComProfileKind::Fast, 0.0, 0.5, 0.9).unwrap();
        let (min, max) = p.accel_range();
        assert!(min >= -2.81 - 1e-9 && max <= 8.0 + 1e-9);
        assert!(
            min < -2.81 + 1e-3,
            "lift-off bound should be active, min {min}"
        );
        assert!(
            max > free_max,
            "a limited deceleration needs a harder push, {max} vs {free_max}"
        );
    }

    #[test]
    fn active_set_and_clarabel_give_the_same_optimum() {
        // Free and bound-active requests (the lift-off margin of 7 m/s^2 makes the deceleration
        // bound active on a 0.4 m rise), both kinds, several segment counts.
        for (liftoff_margin, n_segments) in
            [(2.0, 64), (7.0, 64), (2.0, 16), (7.0, 128), (7.0, 256)]
        {
            let config = ComProfileConfig {
                liftoff_margin,
                n_segments,
                ..ComProfileConfig::default()
            };
            let mut s = ComProfileSolver::new(config).unwrap();
            for (kind, z0, z1) in [
                (ComProfileKind::Fast, 0.5, 0.9),
                (ComProfileKind::Fast, 0.85, 0.55),
                (ComProfileKind::Slow, 0.6, 0.8),
                (ComProfileKind::Slow, 0.7, 0.7),
            ] {
                let a = s
                    .solve_with(kind, 0.0, z0, z1, ComQpMethod::ActiveSet)
                    .unwrap();
                let c = s
                    .solve_with(kind, 0.0, z0, z1, ComQpMethod::Clarabel)
                    .unwrap();
                let w = config.snap_weight;
                let (ja, jc) = (objective(&a, w), objective(&c, w));
                // clarabel stops at a relative gap of 1e-8; the active set is exact, so it is
                // never worse beyond that, and the two agree to it.
                assert!(
                    (ja - jc).abs() <= 1e-6 * jc.max(1e-12),
                    "{kind:?} {z0}->{z1} margin {liftoff_margin} N {n_segments}: {ja} vs {jc}"
                );
                let worst = (0..=200)
                    .map(|i| {
                        let t = a.duration() * i as f64 / 200.0;
                        (a.eval(t).unwrap().zdd - c.eval(t).unwrap().zdd).abs()
                    })
                    .fold(0.0, f64::max);
                assert!(worst < 1e-3, "zdd differs by {worst} m/s^2");
            }
            assert_eq!(s.clarabel_fallbacks, 0, "the active set fell back");
        }
    }

    #[test]
    fn minimises_acceleration_energy() {
        // Against a C^3 competitor with the same boundary conditions (the degree-7 smoothstep,
        // zero derivatives up to jerk at both ends), the QP profile has lower integral zdd^2.
        let mut s = solver();
        let (z0, z1) = (0.6, 0.8);
        let p = s.solve(ComProfileKind::Fast, 0.0, z0, z1).unwrap();
        let t = p.duration();
        let energy = |f: &dyn Fn(f64) -> f64| {
            let n = 9000;
            let h = t / n as f64;
            (0..n)
                .map(|i| f((i as f64 + 0.5) * h).powi(2) * h)
                .sum::<f64>()
        };
        let e_qp = energy(&|tt| p.eval(tt).unwrap().zdd);
        // smoothstep7(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7; zdd = dz (420 s^2 - 1680 s^3 + 2100 s^4 - 840 s^5) / T^2
        let e_ss = energy(&|tt| {
            let s = tt / t;
            (z1 - z0)
                * (420.0 * s * s - 1680.0 * s.powi(3) + 2100.0 * s.powi(4) - 840.0 * s.powi(5))
                / (t * t)
        });
        assert!(e_qp < e_ss, "QP {e_qp} vs smoothstep {e_ss}");
    }

    #[test]
    fn mesh_refinement_converges_with_the_snap_weight() {
        // With the default snap weight the continuous problem is well posed: N = 64 is close
        // to N = 256. Without it the acceleration depends on the mesh (boundary layers of one
        // segment), which is why the weight exists.
        let solve = |n: usize, w: f64| {
            let cfg = ComProfileConfig {
                n_segments: n,
                snap_weight: w,
                ..ComProfileConfig::default()
            };
            ComProfileSolver::new(cfg)
                .unwrap()
                .solve(ComProfileKind::Fast, 0.0, 0.55, 0.85)
                .unwrap()
        };
        let max_diff = |p: &ComProfile, q: &ComProfile| {
            let (mut dz, mut da) = (0.0f64, 0.0f64);
            for i in 0..=900 {
                let (a, b) = (
                    p.eval(i as f64 * 1e-3).unwrap(),
                    q.eval(i as f64 * 1e-3).unwrap(),
                );
                dz = dz.max((a.z - b.z).abs());
                da = da.max((a.zdd - b.zdd).abs());
            }
            (dz, da)
        };
        let (dz, da) = max_diff(
            &solve(64, SNAP_WEIGHT_DEFAULT),
            &solve(256, SNAP_WEIGHT_DEFAULT),
        );
        assert!(dz < 3e-4 && da < 0.05, "default weight: dz {dz}, dzdd {da}");
        let (_, da0) = max_diff(&solve(64, 0.0), &solve(256, 0.0));
        assert!(
            da0 > 1.0,
            "without the weight the acceleration is mesh dependent: {da0}"
        );
    }

    /// The objective the QP minimises, evaluated on a profile: integral zdd^2 (exact per
    /// segment by 3-point Gauss, exact for the quartic integrand) + w integral snap^2.
    fn objective(p: &ComProfile, w: f64) -> f64 {
        let h = p.segment_duration();
        let nodes = [
            (0.5 - 0.5 * (0.6f64).sqrt(), 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.5 + 0.5 * (0.6f64).sqrt(), 5.0 / 18.0),
        ];
        let mut acc = 0.0;
        for k in 0..p.n_segments() {
            for (x, wt) in nodes {
                let a = segment_state(p.knot(k), p.snap()[k], x * h)[2];
                acc += wt * h * a * a;
            }
            acc += w * h * p.snap()[k].powi(2);
        }
        acc
    }

    #[test]
    fn perturbations_keeping_the_constraints_increase_the_objective() {
        let mut s = solver();
        let p = s.solve(ComProfileKind::Slow, 0.0, 0.6, 0.8).unwrap();
        let j0 = objective(&p, SNAP_WEIGHT_DEFAULT);
        let n = p.n_segments();
        let (t, h) = (p.duration(), p.segment_duration());
        // End-state sensitivity rows (see `solve`) and a projector onto their null space.
        let mut e = nalgebra::DMatrix::zeros(4, n);
        for k in 0..n {
            let (r0, r1) = (t - k as f64 * h, t - (k + 1) as f64 * h);
            e[(0, k)] = (r0.powi(4) - r1.powi(4)) / 24.0;
            e[(1, k)] = (r0.powi(3) - r1.powi(3)) / 6.0;
            e[(2, k)] = (r0 * r0 - r1 * r1) / 2.0;
            e[(3, k)] = h;
        }
        let gram_inv = (&e * e.transpose()).try_inverse().unwrap();
        for seed in 0..6 {
            let dir = nalgebra::DVector::from_fn(n, |i, _| ((i * 7 + seed * 13) as f64).sin());
            let null = &dir - e.transpose() * (&gram_inv * (&e * &dir));
            let size = 1e-3 * p.snap().iter().map(|v| v.abs()).fold(0.0, f64::max) / null.amax();
            for scale in [size, -size] {
                let snap: Vec<f64> = p
                    .snap()
                    .iter()
                    .zip(null.iter())
                    .map(|(a, d)| a + scale * d)
                    .collect();
                let q = ComProfile::from_snap(p.kind(), 0.0, 0.6, t, &snap).unwrap();
                assert!((q.end_height() - 0.8).abs() < 1e-9);
                let (lo, hi) = q.accel_range();
                assert!(
                    lo >= -3.0 && hi <= 3.0,
                    "perturbation left the feasible set"
                );
                assert!(
                    objective(&q, SNAP_WEIGHT_DEFAULT) > j0,
                    "seed {seed} scale {scale}"
                );
            }
        }
    }

    #[test]
    fn slow_has_smaller_peak_than_fast() {
        let mut s = solver();
        let fast = s.solve(ComProfileKind::Fast, 0.0, 0.55, 0.85).unwrap();
        let slow = s.solve(ComProfileKind::Slow, 0.0, 0.55, 0.85).unwrap();
        assert!(slow.duration() > fast.duration());
        assert!(
            slow.peak_abs_accel() < 0.5 * fast.peak_abs_accel(),
            "slow {} fast {}",
            slow.peak_abs_accel(),
            fast.peak_abs_accel()
        );
    }

    #[test]
    fn infeasible_requests_are_typed_errors() {
        let mut s = solver();
        // Bang-bang check: 3 m in 0.9 s is beyond any profile with |zdd| <= 8.
        match s.solve(ComProfileKind::Fast, 0.0, 0.5, 3.5) {
            Err(ComSolveError::Infeasible {
                kind, reachable, ..
            }) => {
                assert_eq!(kind, ComProfileKind::Fast);
                assert!(reachable < 3.0);
            }
            other => panic!("expected Infeasible, got {other:?}"),
        }
        // Within the bang-bang limit but not for a smooth zero-jerk profile: the QP decides.
        let config = ComProfileConfig {
            fast: ComProfileLimits {
                duration: 0.9,
                accel_max: 1.0,
            },
            ..ComProfileConfig::default()
        };
        let mut tight = ComProfileSolver::new(config).unwrap();
        // Bang-bang with +-1 m/s^2 over 0.9 s reaches 0.2025 m; the jerk-free ends cost about
        // 1 m/s^2 * 2 segments * T / 2 ~ 0.013 m, so ask for 0.2 m.
        let err = tight
            .solve(ComProfileKind::Fast, 0.0, 0.5, 0.7)
            .unwrap_err();
        assert!(matches!(err, ComSolveError::Infeasible { reachable, .. } if reachable > 0.2));
        // 0.18 m is feasible with these bounds.
        let ok = tight.solve(ComProfileKind::Fast, 0.0, 0.5, 0.68).unwrap();
        assert!(ok.peak_abs_accel() <= 1.0 + 1e-9);
    }

    #[test]
    fn invalid_config_and_inputs_are_rejected() {
        let base = ComProfileConfig::default();
        let cases = [
            (
                ComProfileConfig {
                    n_segments: 300,
                    ..base
                },
                "n_segments",
            ),
            (
                ComProfileConfig {
                    liftoff_margin: f64::NAN,
                    ..base
                },
                "liftoff_margin",
            ),
            (
                ComProfileConfig {
                    liftoff_margin: 9.81,
                    ..base
                },
                "liftoff_margin",
            ),
            (
                ComProfileConfig {
                    gravity: -1.0,
                    ..base
                },
                "gravity",
            ),
            (
                ComProfileConfig {
                    slow: ComProfileLimits {
                        duration: f64::NAN,
                        accel_max: 3.0,
                    },
                    ..base
                },
                "slow.duration",
            ),
            (
                ComProfileConfig {
                    fast: ComProfileLimits {
                        duration: 0.9,
                        accel_max: 0.0,
                    },
                    ..base
                },
                "fast.accel_max",
            ),
        ];
        for (cfg, field) in cases {
            let err = ComProfileSolver::new(cfg).unwrap_err();
            assert_eq!(err.field, field);
        }
        let mut s = solver();
        assert!(matches!(
            s.solve(ComProfileKind::Fast, 0.0, f64::NAN, 0.7),
            Err(ComSolveError::NonFinite { what: "z0", .. })
        ));
        let p = s.solve(ComProfileKind::Fast, 0.0, 0.6, 0.7).unwrap();
        assert!(matches!(p.eval(f64::NAN), Err(ComEvalError::NonFiniteTime(v)) if v.is_nan()));
        assert!(p.eval(f64::INFINITY).is_err());
    }

    #[test]
    fn from_snap_reproduces_a_solved_profile() {
        let mut s = solver();
        let p = s.solve(ComProfileKind::Slow, 0.1, 0.6, 0.75).unwrap();
        let q = ComProfile::from_snap(p.kind(), p.x0(), p.start_height(), p.duration(), p.snap())
            .unwrap();
        assert!((q.end_height() - 0.75).abs() < 1e-9);
        for i in 0..=160 {
            let t = i as f64 * 0.01;
            let (a, b) = (p.eval(t).unwrap(), q.eval(t).unwrap());
            assert!((a.z - b.z).abs() < 1e-9 && (a.zdd - b.zdd).abs() < 1e-9);
        }
        assert_eq!(
            ComProfile::from_snap(ComProfileKind::Slow, 0.0, 0.6, 1.0, &[]),
            Err(ComProfileError::SegmentCount(0))
        );
        assert!(matches!(
            ComProfile::from_snap(ComProfileKind::Slow, 0.0, 0.6, 1.0, &[f64::INFINITY]),
            Err(ComProfileError::NonFinite { what: "snap", .. })
        ));
    }
}
