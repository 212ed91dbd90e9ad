//! A vertical centre-of-mass profile as the TSID controller plays it back: the COM height
//! `z(t)` as a C^3 piecewise quartic (piecewise-constant snap on `N` equal segments), exactly
//! evaluable at any `t`, rebuilt from its defining data ([`ComProfile::from_snap`]: what the
//! planner sends). The optimiser that finds the snaps (the "COM solver") is
//! `aerobot_planner::com_profile`.

use thiserror::Error;

/// Capacity of [`ComProfile`] in segments.
pub const MAX_SEGMENTS: usize = 256;

/// Which named profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ComProfileKind {
    /// Decelerated height change: longer duration, lower acceleration bound.
    Slow,
    /// Accelerated height change over the TO horizon.
    Fast,
}

/// Why [`ComProfile::from_snap`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ComProfileError {
    /// An input was NaN or infinite.
    #[error("`{what}` must be finite, got {value}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// `snap` has an unsupported length.
    #[error("snap has {0} segments, expected 1..=256")]
    SegmentCount(usize),
    /// The duration was not finite and > 0.
    #[error("duration must be finite and > 0 s, got {0}")]
    InvalidDuration(f64),
}

/// Why [`ComProfile::eval`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ComEvalError {
    /// The time argument was NaN or infinite.
    #[error("time `t` must be finite, got {0}")]
    NonFiniteTime(f64),
}

/// COM reference at one instant (m, m/s, m/s^2; world frame, x forward, z up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComRef {
    /// Horizontal position, m.
    pub x: f64,
    /// Height, m.
    pub z: f64,
    /// Horizontal velocity, m/s.
    pub xd: f64,
    /// Vertical velocity, m/s.
    pub zd: f64,
    /// Horizontal acceleration, m/s^2.
    pub xdd: f64,
    /// Vertical acceleration, m/s^2.
    pub zdd: f64,
}

/// A solved COM profile: fixed capacity ([`MAX_SEGMENTS`]), `Copy`, evaluation
/// allocation-free. The defining data are `kind, x0, z0, duration` and the per-segment snaps
/// ([`ComProfile::snap`]); the knot states are derived from them (see
/// [`ComProfile::from_snap`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComProfile {
    kind: ComProfileKind,
    x0: f64,
    z0: f64,
    z1: f64,
    duration: f64,
    n_segments: usize,
    /// Physical snap per segment, m/s^4.
    snap: [f64; MAX_SEGMENTS],
    /// State `[z, zd, zdd, zddd]` at each knot `t_k = k T / N`.
    knots: [[f64; 4]; MAX_SEGMENTS + 1],
}

impl ComProfile {
    /// Rebuilds a profile from its defining data (e.g. received over the wire): integrates the
    /// snaps exactly from rest at `z0`. `z1` is the integrated end height.
    ///
    /// # Errors
    /// [`ComProfileError::NonFinite`], [`ComProfileError::InvalidDuration`],
    /// [`ComProfileError::SegmentCount`].
    pub fn from_snap(
        kind: ComProfileKind,
        x0: f64,
        z0: f64,
        duration: f64,
        snap: &[f64],
    ) -> Result<Self, ComProfileError> {
        check_finite("x0", x0)?;
        check_finite("z0", z0)?;
        if !(duration > 0.0 && duration.is_finite()) {
            return Err(ComProfileError::InvalidDuration(duration));
        }
        if snap.is_empty() || snap.len() > MAX_SEGMENTS {
            return Err(ComProfileError::SegmentCount(snap.len()));
        }
        for &s in snap {
            check_finite("snap", s)?;
        }
        let mut out = Self {
            kind,
            x0,
            z0,
            z1: z0,
            duration,
            n_segments: snap.len(),
            snap: [0.0; MAX_SEGMENTS],
            knots: [[0.0; 4]; MAX_SEGMENTS + 1],
        };
        out.snap[..snap.len()].copy_from_slice(snap);
        out.integrate();
        out.z1 = out.knots[out.n_segments][0];
        Ok(out)
    }

    fn integrate(&mut self) {
        let h = self.segment_duration();
        self.knots[0] = [self.z0, 0.0, 0.0, 0.0];
        for k in 0..self.n_segments {
            self.knots[k + 1] = segment_state(self.knots[k], self.snap[k], h);
        }
    }

    /// Which named profile.
    #[must_use]
    pub fn kind(&self) -> ComProfileKind {
        self.kind
    }

    /// Duration `T`, s.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Held horizontal COM position, m.
    #[must_use]
    pub fn x0(&self) -> f64 {
        self.x0
    }

    /// Start height, m.
    #[must_use]
    pub fn start_height(&self) -> f64 {
        self.z0
    }

    /// End height, m.
    #[must_use]
    pub fn end_height(&self) -> f64 {
        self.z1
    }

    /// Number of segments `N`.
    #[must_use]
    pub fn n_segments(&self) -> usize {
        self.n_segments
    }

    /// Segment duration `T / N`, s.
    #[must_use]
    pub fn segment_duration(&self) -> f64 {
        self.duration / self.n_segments as f64
    }

    /// Snap per segment (length `N`), m/s^4.
    #[must_use]
    pub fn snap(&self) -> &[f64] {
        &self.snap[..self.n_segments]
    }

    /// State `[z, zd, zdd, zddd]` at knot `k` (`t_k = k T / N`, `k` in `0..=N`; clamped to `N`).
    #[must_use]
    pub fn knot(&self, k: usize) -> [f64; 4] {
        self.knots[k.min(self.n_segments)]
    }

    /// State `[z, zd, zdd, zddd]` at `T`, integrated from the snaps (the end height is
    /// [`Self::end_height`]).
    #[must_use]
    pub fn end_state(&self) -> [f64; 4] {
        self.knots[self.n_segments]
    }

    /// COM reference at `t` (s): the profile on `[0, T]`, the start state at rest for
    /// `t < 0`, the end state at rest for `t > T`. Allocation-free.
    ///
    /// # Errors
    /// [`ComEvalError::NonFiniteTime`] if `t` is not finite.
    pub fn eval(&self, t: f64) -> Result<ComRef, ComEvalError> {
        if !t.is_finite() {
            return Err(ComEvalError::NonFiniteTime(t));
        }
        let mut out = ComRef {
            x: self.x0,
            ..ComRef::default()
        };
        if t <= 0.0 {
            out.z = self.z0;
            return Ok(out);
        }
        if t >= self.duration {
            out.z = self.z1;
            return Ok(out);
        }
        let h = self.segment_duration();
        let k = ((t / h) as usize).min(self.n_segments - 1);
        let tau = t - k as f64 * h;
        let [z, zd, zdd, _] = segment_state(self.knots[k], self.snap[k], tau);
        out.z = z;
        out.zd = zd;
        out.zdd = zdd;
        Ok(out)
    }

    /// Exact `(min, max)` of `zdd` over the profile, m/s^2.
    #[must_use]
    pub fn accel_range(&self) -> (f64, f64) {
        let h = self.segment_duration();
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for k in 0..self.n_segments {
            let [_, _, a, j] = self.knots[k];
            let s = self.snap[k];
            let mut visit = |v: f64| {
                lo = lo.min(v);
                hi = hi.max(v);
            };
            visit(a);
            visit(self.knots[k + 1][2]);
            if s != 0.0 {
                let tau = -j / s;
                if tau > 0.0 && tau < h {
                    visit(a + j * tau + 0.5 * s * tau * tau);
                }
            }
        }
        (lo, hi)
    }

    /// Peak `|zdd|`, m/s^2.
    #[must_use]
    pub fn peak_abs_accel(&self) -> f64 {
        let (lo, hi) = self.accel_range();
        lo.abs().max(hi.abs())
    }
}

/// State `[z, zd, zdd, zddd]` after `tau` seconds of constant `snap` from `x`.
pub fn segment_state(x: [f64; 4], snap: f64, tau: f64) -> [f64; 4] {
    let [z, v, a, j] = x;
    let t2 = tau * tau;
    let t3 = t2 * tau;
    [
        z + v * tau + a * t2 / 2.0 + j * t3 / 6.0 + snap * t3 * tau / 24.0,
        v + a * tau + j * t2 / 2.0 + snap * t3 / 6.0,
        a + j * tau + snap * t2 / 2.0,
        j + snap * tau,
    ]
}

fn check_finite(what: &'static str, value: f64) -> Result<(), ComProfileError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ComProfileError::NonFinite { what, value })
    }
}
