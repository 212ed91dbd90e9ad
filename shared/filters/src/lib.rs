//! First-order low-pass filters, as the paper's state estimator uses them.
//!
//! Every filter is the one-pole recursion `y_k = y_{k−1} + α (x_k − y_{k−1})`, the discrete
//! counterpart of `ẏ = ω_c (x − y)`, `ω_c = 2π f_c`. What differs is how the corner `f_c`
//! gives `α` ([`Discretisation`]):
//!
//! * [`Discretisation::CornerMatched`] (the default): `α` is chosen so that the discrete
//!   filter's gain equals the continuous filter's at `min(f_c, f_N)` (`f_N` = Nyquist, half the
//!   sample rate). Below Nyquist the −3 dB point is therefore exactly `f_c`:
//!   `β = c − √(c² − 1)`, `c = 2 − cos(ω_c Δt)`, `α = 1 − β` (from
//!   `|H(e^{jω_cΔt})|² = α² / (1 − 2β cos ω_cΔt + β²) = ½`).
//!   A corner at or above Nyquist has no −3 dB point inside the band; the filter then gives the
//!   band edge the continuous filter's attenuation there, `g = 1/√(1 + (f_N/f_c)²)`,
//!   `α = 2g/(1 + g)` (the one-pole's gain at Nyquist is `α/(2 − α)`). Both rules agree at
//!   `f_c = f_N` (`α = 2√2 − 2 ≈ 0.828`, −3 dB at Nyquist).
//! * [`Discretisation::BackwardEuler`] (the stack's filters before 2026-12-17, kept so old
//!   results stay reproducible): `α = ω_c Δt / (1 + ω_c Δt)`. Its −3 dB point lies well below
//!   the nominal corner: at 1 kHz the "100 Hz" filter has it at 79 Hz, the "500 Hz" one at
//!   281 Hz, and the "980 Hz" one (`α = 0.860`) attenuates the band edge by 2.4 dB.
//!
//! What the paper's settings do at 1 kHz (measured by this crate's tests from the response to
//! sines):
//!
//! | setting | corner-matched α | its −3 dB point | backward-Euler α | its −3 dB point |
//! |---|---|---|---|---|
//! | `q`, 980 Hz | 0.942 | none (−1.0 dB at 500 Hz) | 0.860 | none (−2.4 dB at 500 Hz) |
//! | `v`, 500 Hz | 0.828 | 500 Hz (Nyquist) | 0.759 | 281 Hz |
//! | `a`, 100 Hz | 0.456 | 100 Hz | 0.386 | 79 Hz |
//!
//! 980 Hz is above the 500 Hz Nyquist frequency of a 1 kHz loop, so no discrete filter at that
//! rate can put its corner there: the `q` filter is a light smoothing of the band edge (the
//! attenuation a continuous 980 Hz filter gives a 500 Hz sine), not "no filtering".
//!
//! Pure: time enters only as the sample rate; no I/O, no clock.

use std::f64::consts::{PI, TAU};

/// Why a filter configuration was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FilterConfigError {
    /// A frequency is not finite and positive.
    #[error("{field} = {value} Hz: expected a finite frequency > 0 Hz")]
    NotPositive {
        /// The configuration field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
}

/// How a corner frequency becomes the smoothing factor α (see the crate documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretisation {
    /// The discrete gain equals the continuous filter's at `min(f_c, f_N)`: the −3 dB point is
    /// the corner wherever the corner is at or below Nyquist. The default.
    #[default]
    CornerMatched,
    /// `α = ω_c Δt / (1 + ω_c Δt)`: the stack's filters before 2026-12-17 (their −3 dB points
    /// lie below the nominal corners), kept so old results stay reproducible.
    BackwardEuler,
}

impl Discretisation {
    /// Both discretisations, the default first.
    pub const ALL: [Discretisation; 2] =
        [Discretisation::CornerMatched, Discretisation::BackwardEuler];

    /// The name used on command lines and in scenarios (`corner-matched`, `backward-euler`).
    pub fn name(self) -> &'static str {
        match self {
            Discretisation::CornerMatched => "corner-matched",
            Discretisation::BackwardEuler => "backward-euler",
        }
    }
}

/// α of the discretisation `d` for corner `corner_hz` at sample rate `rate_hz` (both > 0).
pub fn alpha_of(d: Discretisation, corner_hz: f64, rate_hz: f64) -> f64 {
    match d {
        Discretisation::BackwardEuler => {
            let wdt = TAU * corner_hz / rate_hz;
            wdt / (1.0 + wdt)
        }
        Discretisation::CornerMatched => {
            let nyquist = 0.5 * rate_hz;
            if corner_hz < nyquist {
                let c = 2.0 - (TAU * corner_hz / rate_hz).cos();
                let beta = c - (c * c - 1.0).sqrt();
                1.0 - beta
            } else {
                let r = nyquist / corner_hz;
                let g = 1.0 / (1.0 + r * r).sqrt();
                2.0 * g / (1.0 + g)
            }
        }
    }
}

/// `α = ω_c Δt / (1 + ω_c Δt)`: the backward-Euler α ([`Discretisation::BackwardEuler`]).
pub fn alpha(corner_hz: f64, rate_hz: f64) -> f64 {
    alpha_of(Discretisation::BackwardEuler, corner_hz, rate_hz)
}

/// The gain `|H(e^{j2πf/f_s})|` of the one-pole filter with smoothing factor `alpha` at
/// frequency `f_hz`, sampled at `rate_hz`.
pub fn gain(alpha: f64, f_hz: f64, rate_hz: f64) -> f64 {
    let beta = 1.0 - alpha;
    let w = TAU * f_hz / rate_hz;
    alpha / (1.0 - 2.0 * beta * w.cos() + beta * beta).sqrt()
}

/// The −3 dB frequency (Hz) of the one-pole filter with smoothing factor `alpha` at
/// `rate_hz`, from its analytic gain; `None` if the gain stays above `1/√2` up to Nyquist.
pub fn cutoff_hz(alpha: f64, rate_hz: f64) -> Option<f64> {
    let beta = 1.0 - alpha;
    if beta <= 0.0 {
        return None;
    }
    // α² / (1 − 2β cos w + β²) = ½  ⇔  cos w = (1 + β² − 2α²) / (2β).
    let cos_w = (1.0 + beta * beta - 2.0 * alpha * alpha) / (2.0 * beta);
    (-1.0..=1.0)
        .contains(&cos_w)
        .then(|| cos_w.acos() / PI * 0.5 * rate_hz)
}

/// A first-order low-pass filter over `N` channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<const N: usize> {
    alpha: f64,
    y: [f64; N],
    initialised: bool,
}

impl<const N: usize> LowPass<N> {
    /// A filter with corner `corner_hz` sampled at `rate_hz`, corner-matched
    /// ([`Discretisation::CornerMatched`]: its −3 dB point is `corner_hz` below Nyquist).
    pub fn new(corner_hz: f64, rate_hz: f64) -> Result<Self, FilterConfigError> {
        Self::with_discretisation(corner_hz, rate_hz, Discretisation::CornerMatched)
    }

    /// A filter with corner `corner_hz` sampled at `rate_hz`, discretised by `d`.
    pub fn with_discretisation(
        corner_hz: f64,
        rate_hz: f64,
        d: Discretisation,
    ) -> Result<Self, FilterConfigError> {
        positive("corner_hz", corner_hz)?;
        positive("rate_hz", rate_hz)?;
        Ok(LowPass {
            alpha: alpha_of(d, corner_hz, rate_hz),
            y: [0.0; N],
            initialised: false,
        })
    }

    /// The smoothing factor α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Filters one sample and returns the output. The first sample initialises the state (no
    /// start-up transient from zero).
    pub fn update(&mut self, x: &[f64; N]) -> &[f64; N] {
        if !self.initialised {
            self.y = *x;
            self.initialised = true;
        } else {
            for (y, x) in self.y.iter_mut().zip(x) {
                *y += self.alpha * (x - *y);
            }
        }
        &self.y
    }

    /// Sets the state (and marks the filter initialised).
    pub fn reset_to(&mut self, y: &[f64; N]) {
        self.y = *y;
        self.initialised = true;
    }

    /// The current output.
    pub fn output(&self) -> &[f64; N] {
        &self.y
    }
}

fn positive(field: &'static str, value: f64) -> Result<f64, FilterConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FilterConfigError::NotPositive { field, value })
    }
}

/// Corner frequencies and rate of the estimator's filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFilterConfig {
    /// Sample rate (Hz). Default 1000 Hz.
    pub rate_hz: f64,
    /// Corner of the position filter (Hz). Default 980 Hz (the paper).
    pub q_corner_hz: f64,
    /// Corner of the velocity filter (Hz). Default 500 Hz (the paper).
    pub v_corner_hz: f64,
    /// Corner of the acceleration filter (Hz), applied to the derivative of the filtered
    /// velocity. Default 100 Hz (the paper).
    pub a_corner_hz: f64,
    /// How the corners become the filters' α. Default [`Discretisation::CornerMatched`] (the
    /// corners are the −3 dB points); [`Discretisation::BackwardEuler`] reproduces results
    /// before 2026-12-17.
    pub discretisation: Discretisation,
}

impl Default for StateFilterConfig {
    fn default() -> Self {
        StateFilterConfig {
            rate_hz: 1000.0,
            q_corner_hz: 980.0,
            v_corner_hz: 500.0,
            a_corner_hz: 100.0,
            discretisation: Discretisation::CornerMatched,
        }
    }
}

impl StateFilterConfig {
    /// Checks every field (finite, > 0), naming the first bad one.
    pub fn validate(&self) -> Result<(), FilterConfigError> {
        positive("rate_hz", self.rate_hz)?;
        positive("q_corner_hz", self.q_corner_hz)?;
        positive("v_corner_hz", self.v_corner_hz)?;
        positive("a_corner_hz", self.a_corner_hz)?;
        Ok(())
    }
}

/// Filtered position, velocity and acceleration of `N` coordinates: `q` and `v` low-passed,
/// `a` the low-passed finite difference of the filtered `v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFilter<const N: usize> {
    q: LowPass<N>,
    v: LowPass<N>,
    a: LowPass<N>,
    prev_v: [f64; N],
    dt: f64,
    samples: u64,
}

impl<const N: usize> StateFilter<N> {
    /// Builds the three filters from `config`.
    pub fn new(config: &StateFilterConfig) -> Result<Self, FilterConfigError> {
        config.validate()?;
        let d = config.discretisation;
        Ok(StateFilter {
            q: LowPass::with_discretisation(config.q_corner_hz, config.rate_hz, d)?,
            v: LowPass::with_discretisation(config.v_corner_hz, config.rate_hz, d)?,
            a: LowPass::with_discretisation(config.a_corner_hz, config.rate_hz, d)?,
            prev_v: [0.0; N],
            dt: 1.0 / config.rate_hz,
            samples: 0,
        })
    }

    /// Filters one measurement; returns `(q, v, a)`. The first call initialises `q`, `v` to the
    /// measurement and `a` to zero.
    pub fn update(&mut self, q: &[f64; N], v: &[f64; N]) -> (&[f64; N], &[f64; N], &[f64; N]) {
        self.q.update(q);
        let vf = *self.v.update(v);
        let mut raw_a = [0.0; N];
        if self.samples > 0 {
            for ((ra, v), pv) in raw_a.iter_mut().zip(&vf).zip(&self.prev_v) {
                *ra = (v - pv) / self.dt;
            }
        }
        self.a.update(&raw_a);
        self.prev_v = vf;
        self.samples += 1;
        (self.q.output(), self.v.output(), self.a.output())
    }

    /// Number of measurements filtered so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_alpha() {
        // After initialising at 0, a unit step gives y_k = 1 − (1 − α)^k.
        for corner in [980.0, 500.0, 100.0, 5.0] {
            let mut f = LowPass::<1>::new(corner, 1000.0).unwrap();
            let a = f.alpha();
            assert!((a - alpha_of(Discretisation::CornerMatched, corner, 1000.0)).abs() < 1e-15);
            f.update(&[0.0]);
            for k in 1..=20 {
                let y = f.update(&[1.0])[0];
                let expected = 1.0 - (1.0 - a).powi(k);
                assert!((y - expected).abs() < 1e-14, "corner {corner}, step {k}");
            }
        }
    }

    #[test]
    fn backward_euler_alphas_of_the_paper_corners() {
        // 2π·980/1000 = 6.158 → α = 0.8603; 500 Hz → 0.7585; 100 Hz → 0.3859.
        assert!((alpha(980.0, 1000.0) - 0.860_3).abs() < 1e-4);
        assert!((alpha(500.0, 1000.0) - 0.758_5).abs() < 1e-4);
        assert!((alpha(100.0, 1000.0) - 0.385_9).abs() < 1e-4);
    }

    #[test]
    fn invalid_corners_are_named() {
        let bad = StateFilterConfig {
            v_corner_hz: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            StateFilter::<2>::new(&bad),
            Err(FilterConfigError::NotPositive { field: "v_corner_hz", value }) if value.is_nan()
        ));
        let msg = StateFilter::<2>::new(&bad).unwrap_err().to_string();
        assert!(msg.contains("v_corner_hz") && msg.contains("NaN"), "{msg}");
        let zero = StateFilterConfig {
            rate_hz: 0.0,
            ..Default::default()
        };
        assert!(
            StateFilter::<2>::new(&zero)
                .unwrap_err()
                .to_string()
                .contains("rate_hz")
        );
        assert!(LowPass::<1>::new(-1.0, 1000.0).is_err());
    }

    #[test]
    fn acceleration_of_a_constant_acceleration_ramp_converges() {
        let mut f = StateFilter::<1>::new(&StateFilterConfig::default()).unwrap();
        let acc = 2.0;
        let mut last = 0.0;
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let (_, _, a) = f.update(&[0.5 * acc * t * t], &[acc * t]);
            last = a[0];
        }
        assert!((last - acc).abs() < 1e-9, "{last}");
    }
}

/// The −3 dB frequencies measured from the filters' responses to sines (not from the formula
/// they were designed with).
#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod measured_response {
    use super::*;

    const RATE: f64 = 1000.0;

    /// The steady-state gain of `alpha`'s filter at `f_hz`, measured: a unit sine is filtered
    /// for 2 s (the transient dies out in far fewer samples), then the gain is the ratio of the
    /// output's RMS to the input's over the next 20 s (which holds at Nyquist too, where a
    /// sampled sine is an alternating sequence).
    fn measured_gain(alpha: f64, f_hz: f64) -> f64 {
        let mut f = LowPass::<1> {
            alpha,
            y: [0.0],
            initialised: false,
        };
        let w = TAU * f_hz / RATE;
        let (settle, n) = (2000, 20_000);
        let (mut xx, mut yy) = (0.0, 0.0);
        for k in 0..settle + n {
            // A phase offset keeps a sine at Nyquist away from its zero crossings.
            let x = (w * k as f64 + 0.25 * PI).sin();
            let y = f.update(&[x])[0];
            if k >= settle {
                xx += x * x;
                yy += y * y;
            }
        }
        (yy / xx).sqrt()
    }

    /// The frequency (Hz) where the measured gain crosses 1/√2, by bisection over
    /// (1 Hz, Nyquist); `None` if the gain at Nyquist is still above it.
    fn measured_cutoff(alpha: f64) -> Option<f64> {
        let target = std::f64::consts::FRAC_1_SQRT_2;
        let (mut lo, mut hi) = (1.0, 0.5 * RATE);
        if measured_gain(alpha, hi) > target {
            return None;
        }
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if measured_gain(alpha, mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    #[test]
    fn corner_matched_cutoffs_are_the_nominal_corners_below_nyquist() {
        for corner in [5.0, 20.0, 100.0, 250.0, 400.0, 499.0] {
            let a = alpha_of(Discretisation::CornerMatched, corner, RATE);
            let fc = measured_cutoff(a).expect("a −3 dB point below Nyquist");
            assert!(
                (fc - corner).abs() < 0.005 * corner,
                "{corner} Hz: measured −3 dB at {fc:.2} Hz"
            );
        }
    }

    #[test]
    fn the_paper_settings_measured() {
        // a: 100 Hz → 100 Hz (backward Euler: 79 Hz).
        let cm = |c| alpha_of(Discretisation::CornerMatched, c, RATE);
        let be = |c| alpha_of(Discretisation::BackwardEuler, c, RATE);
        let a_cm = measured_cutoff(cm(100.0)).unwrap();
        let a_be = measured_cutoff(be(100.0)).unwrap();
        assert!((a_cm - 100.0).abs() < 0.5, "{a_cm}");
        assert!((a_be - 79.0).abs() < 0.5, "{a_be}");
        // v: 500 Hz (Nyquist) → −3 dB at Nyquist (backward Euler: 281 Hz).
        let g = measured_gain(cm(500.0), 500.0);
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 2e-3, "{g}");
        let v_be = measured_cutoff(be(500.0)).unwrap();
        assert!((v_be - 281.0).abs() < 1.0, "{v_be}");
        // q: 980 Hz is above Nyquist: no −3 dB point; the band edge gets the continuous
        // 980 Hz filter's attenuation, −1.0 dB (backward Euler: −2.4 dB).
        assert_eq!(measured_cutoff(cm(980.0)), None);
        assert_eq!(measured_cutoff(be(980.0)), None);
        let db = |g: f64| 20.0 * g.log10();
        let edge_cm = db(measured_gain(cm(980.0), 500.0));
        let edge_be = db(measured_gain(be(980.0), 500.0));
        let continuous = db(1.0 / (1.0 + (500.0f64 / 980.0).powi(2)).sqrt());
        assert!(
            (edge_cm - continuous).abs() < 0.02,
            "{edge_cm} vs {continuous}"
        );
        assert!((edge_cm + 1.0).abs() < 0.05, "{edge_cm}");
        assert!((edge_be + 2.4).abs() < 0.05, "{edge_be}");
        // The α of the documentation's table.
        for (a, want) in [
            (cm(980.0), 0.942),
            (cm(500.0), 0.828),
            (cm(100.0), 0.456),
            (be(980.0), 0.860),
            (be(500.0), 0.759),
            (be(100.0), 0.386),
        ] {
            assert!((a - want).abs() < 5e-4, "{a} vs {want}");
        }
    }

    #[test]
    fn the_analytic_cutoff_agrees_with_the_measured_one() {
        for d in Discretisation::ALL {
            for corner in [10.0, 100.0, 300.0, 500.0, 980.0] {
                let a = alpha_of(d, corner, RATE);
                match (cutoff_hz(a, RATE), measured_cutoff(a)) {
                    (Some(x), Some(y)) => assert!((x - y).abs() < 0.5, "{d:?} {corner}: {x} {y}"),
                    (None, None) => {}
                    // At exactly Nyquist either side may round.
                    (x, y) => assert!(corner >= 500.0, "{d:?} {corner}: {x:?} {y:?}"),
                }
                assert!((gain(a, 0.0, RATE) - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn corner_matched_alpha_is_continuous_at_nyquist() {
        let a = |c| alpha_of(Discretisation::CornerMatched, c, RATE);
        assert!((a(499.999) - a(500.0)).abs() < 1e-4);
        assert!((a(500.0) - (8f64.sqrt() - 2.0)).abs() < 1e-12);
        // α grows with the corner and stays below 1.
        let mut prev = 0.0;
        for c in [1.0, 10.0, 100.0, 400.0, 500.0, 980.0, 1e4] {
            assert!(a(c) > prev && a(c) < 1.0, "{c}");
            prev = a(c);
        }
    }
}
