//! First-order low-pass filters, as the paper's state estimator uses them.
//!
//! The discrete filter is the backward-Euler discretisation of `ẏ = ω_c (x − y)`:
//! `y_k = y_{k−1} + α (x_k − y_{k−1})` with `α = ω_c Δt / (1 + ω_c Δt)`, `ω_c = 2π f_c`.
//! It is well defined for every positive corner frequency, including corners above the Nyquist
//! frequency (the paper filters `q` at 980 Hz while sampling at 1 kHz, Nyquist 500 Hz): there
//! it simply approaches `α → 1` (no filtering) instead of becoming unstable, which is why this
//! first-order form is the one that makes sense for those corners.
//!
//! Pure: time enters only as the sample period; no I/O, no clock.

use std::f64::consts::TAU;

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

/// `α = ω_c Δt / (1 + ω_c Δt)` for corner `corner_hz` at sample rate `rate_hz`.
pub fn alpha(corner_hz: f64, rate_hz: f64) -> f64 {
    let wdt = TAU * corner_hz / rate_hz;
    wdt / (1.0 + wdt)
}

/// A first-order low-pass filter over `N` channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<const N: usize> {
    alpha: f64,
    y: [f64; N],
    initialised: bool,
}

impl<const N: usize> LowPass<N> {
    /// A filter with corner `corner_hz` sampled at `rate_hz`.
    pub fn new(corner_hz: f64, rate_hz: f64) -> Result<Self, FilterConfigError> {
        positive("corner_hz", corner_hz)?;
        positive("rate_hz", rate_hz)?;
        Ok(LowPass {
            alpha: alpha(corner_hz, rate_hz),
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
}

impl Default for StateFilterConfig {
    fn default() -> Self {
        StateFilterConfig {
            rate_hz: 1000.0,
            q_corner_hz: 980.0,
            v_corner_hz: 500.0,
            a_corner_hz: 100.0,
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
        Ok(StateFilter {
            q: LowPass::new(config.q_corner_hz, config.rate_hz)?,
            v: LowPass::new(config.v_corner_hz, config.rate_hz)?,
            a: LowPass::new(config.a_corner_hz, config.rate_hz)?,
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
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_alpha() {
        // After initialising at 0, a unit step gives y_k = 1 − (1 − α)^k.
        for corner in [980.0, 500.0, 100.0, 5.0] {
            let mut f = LowPass::<1>::new(corner, 1000.0).unwrap();
            let a = f.alpha();
            assert!((a - alpha(corner, 1000.0)).abs() < 1e-15);
            f.update(&[0.0]);
            for k in 1..=20 {
                let y = f.update(&[1.0])[0];
                let expected = 1.0 - (1.0 - a).powi(k);
                assert!((y - expected).abs() < 1e-14, "corner {corner}, step {k}");
            }
        }
    }

    #[test]
    fn paper_corners_give_the_expected_alphas() {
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
