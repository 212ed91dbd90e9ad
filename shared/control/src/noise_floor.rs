//! The observer's noise floor, measured by the push detector itself (issue 19; beyond the paper).
//!
//! The external-force observer's residual is a first-order filter of the unmodelled force with
//! gain `K` (250 /s) on the raw joint velocities: white velocity noise `σ_v` enters it as
//! `K · |M_{x,·}| · σ_v` (the base-x row of the mass matrix, ~15 kg m for Aerobot), about 19 N
//! for the realistic plant's 5 mrad/s. A fixed 10 N detection threshold then fires on noise
//! every few ticks. [`NoiseFloor`] measures the RMS of the residual along the ground over a
//! quiet window at the start of the run (the robot sitting, before any motion), and the push
//! detector's thresholds become `max(fixed, multiple × RMS)`. On noiseless sensors the RMS is
//! ~0 and the fixed thresholds stay: the ideal plant's runs are unchanged.
//!
//! Pure: time is an argument; no allocation.

/// A running RMS of a signal over a window of time after its first sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseFloor {
    window: f64,
    start: f64,
    sum_sq: f64,
    n: u32,
    done: bool,
}

impl NoiseFloor {
    /// A floor measured over the first `window` seconds of samples (`window` = 0: measured
    /// over nothing, the RMS stays 0).
    pub fn new(window: f64) -> Self {
        NoiseFloor {
            window,
            start: f64::NAN,
            sum_sq: 0.0,
            n: 0,
            done: window <= 0.0,
        }
    }

    /// Adds the sample `x` taken at time `t` (s) while the window is open. Returns `true`
    /// while the window is still open (the measurement is not yet usable).
    pub fn add(&mut self, t: f64, x: f64) -> bool {
        if self.done {
            return false;
        }
        if self.start.is_nan() {
            self.start = t;
        }
        if t - self.start >= self.window {
            self.done = true;
            return false;
        }
        if x.is_finite() {
            self.sum_sq += x * x;
            self.n += 1;
        }
        true
    }

    /// Whether the window has closed.
    pub fn is_measured(&self) -> bool {
        self.done
    }

    /// The RMS of the samples of the window (0 before any).
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / f64::from(self.n)).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::balance::{BalanceSettings, DisturbanceMonitor, DisturbancePhase};

    #[test]
    fn the_rms_is_of_the_window_only() {
        let mut f = NoiseFloor::new(0.1);
        for k in 0..100 {
            assert!(f.add(k as f64 * 1e-3, if k % 2 == 0 { 3.0 } else { -3.0 }));
        }
        assert!(!f.is_measured());
        // The window closes at 0.1 s: later samples do not count.
        assert!(!f.add(0.1, 1000.0));
        assert!(f.is_measured());
        assert!(!f.add(0.2, 1000.0));
        assert!((f.rms() - 3.0).abs() < 1e-12, "{}", f.rms());
    }

    #[test]
    fn no_window_measures_nothing() {
        let mut f = NoiseFloor::new(0.0);
        assert!(f.is_measured());
        assert!(!f.add(0.0, 5.0));
        assert_eq!(f.rms(), 0.0);
    }

    #[test]
    fn the_window_starts_at_the_first_sample() {
        let mut f = NoiseFloor::new(0.05);
        assert!(f.add(10.0, 2.0));
        assert!(f.add(10.049, f64::NAN), "a non-finite sample is skipped");
        assert!(!f.add(10.05, 2.0));
        assert_eq!(f.rms(), 2.0);
    }

    /// A deterministic stand-in for the observer's noise: a sum of uniform draws (near
    /// Gaussian) of a small LCG, `rms` N.
    fn noise(state: &mut u64, rms: f64) -> f64 {
        let mut sum = 0.0;
        for _ in 0..12 {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            sum += (*state >> 11) as f64 / (1u64 << 53) as f64;
        }
        (sum - 6.0) * rms
    }

    fn run(settings: BalanceSettings, rms: f64, push: Option<(f64, f64)>) -> (u32, Option<f64>) {
        let mut m = DisturbanceMonitor::new(settings);
        let mut state = 7;
        let mut detected = None;
        for k in 0..6500 {
            let t = k as f64 * 1e-3;
            let mut fx = noise(&mut state, rms);
            if let Some((at, force)) = push
                && t >= at
                && t < at + 0.1
            {
                // The observer's first-order response to the push (K = 250 /s).
                fx += force * (1.0 - (-250.0 * (t - at)).exp());
            }
            let mut ext = [0.0; 9];
            ext[0] = fx;
            if m.update(t, &ext, 0.0) == DisturbancePhase::Pushed && detected.is_none() {
                detected = Some(t);
            }
        }
        (m.pushes, detected)
    }

    #[test]
    fn the_fixed_threshold_fires_on_noise_and_the_measured_one_does_not() {
        // The realistic plant's residual noise along the ground is ~20 N RMS.
        let (fixed, _) = run(BalanceSettings::FIXED_THRESHOLD, 20.0, None);
        assert!(
            fixed > 100,
            "the 10 N threshold on 20 N noise: {fixed} detections"
        );
        let (noise, _) = run(BalanceSettings::ON, 20.0, None);
        assert_eq!(noise, 0, "no push, none detected");
    }

    #[test]
    fn a_300_n_push_is_still_detected_within_5_ms_both_ways() {
        for force in [300.0, -300.0] {
            let (pushes, at) = run(BalanceSettings::ON, 20.0, Some((2.5, force)));
            let at = at.unwrap_or(f64::NAN);
            assert!(
                pushes >= 1 && (2.5..=2.505).contains(&at),
                "{force} N: detected at {at}"
            );
        }
    }

    /// A monitor that replaces another on the same robot (the controller's resynchronisation
    /// after an estimator restart) keeps the measured floor: it detects a push at once and
    /// feeds the low-passed estimate forward, where a fresh one would measure for 0.3 s,
    /// detecting nothing and feeding the raw, noisy estimate forward.
    #[test]
    fn a_replacing_monitor_inherits_the_measured_floor() {
        let mut old = DisturbanceMonitor::new(BalanceSettings::ON);
        let mut state = 7;
        for k in 0..400 {
            let mut ext = [0.0; 9];
            ext[0] = noise(&mut state, 20.0);
            old.update(k as f64 * 1e-3, &ext, 0.0);
        }
        assert!(old.thresholds().0 > 20.0, "raised: {:?}", old.thresholds());
        let (mut fresh, mut heir) = (
            DisturbanceMonitor::new(BalanceSettings::ON),
            DisturbanceMonitor::new(BalanceSettings::ON),
        );
        heir.inherit_noise_floor(&old);
        assert_eq!(heir.thresholds(), old.thresholds());
        assert_eq!(heir.noise_rms(), old.noise_rms());
        // 5 s later a 300 N push: the heir detects it, the fresh one is still measuring.
        let mut ext = [0.0; 9];
        ext[0] = 300.0;
        for k in 0..20 {
            let t = 5.0 + k as f64 * 1e-3;
            assert_eq!(fresh.update(t, &ext, 0.0), DisturbancePhase::Nominal);
            heir.update(t, &ext, 0.0);
        }
        assert_eq!(heir.phase(), DisturbancePhase::Pushed);
        assert_eq!(heir.pushes, 1);
        // Outside a push the heir feeds the estimate forward low-passed from its first tick;
        // a fresh one feeds the raw estimate until its running RMS shows the noise.
        let (mut fresh, mut heir) = (
            DisturbanceMonitor::new(BalanceSettings::ON),
            DisturbanceMonitor::new(BalanceSettings::ON),
        );
        heir.inherit_noise_floor(&old);
        let quiet = [0.0; 9];
        fresh.update(5.0, &quiet, 0.0);
        heir.update(5.0, &quiet, 0.0);
        assert_eq!(fresh.feed_forward(5.0, &quiet), quiet);
        assert_eq!(heir.feed_forward(5.0, &quiet), quiet);
        let mut noisy = [0.0; 9];
        noisy[0] = 40.0;
        fresh.update(5.001, &noisy, 0.0);
        heir.update(5.001, &noisy, 0.0);
        let fed = heir.feed_forward(5.001, &noisy)[0];
        assert!(fed > 0.0 && fed < 2.0, "low-passed at 5 Hz: {fed}");
        assert_eq!(
            fresh.feed_forward(5.001, &noisy)[0],
            fed,
            "its RMS shows the noise"
        );
        // A monitor that has measured its own floor keeps it.
        let mut own = old;
        own.inherit_noise_floor(&DisturbanceMonitor::new(BalanceSettings::ON));
        assert_eq!(own.thresholds(), old.thresholds());
    }

    /// While the window measures, the estimate is fed forward raw on noiseless sensors and
    /// low-passed as soon as the running RMS would raise the thresholds: the raw, noisy
    /// estimate swung the torques of the sitting robot and opened the castor for 1-3 ticks in
    /// the first 0.3 s on 8 of 50 Monte-Carlo plants (2026-12-17).
    #[test]
    fn a_measuring_monitor_feeds_noise_forward_low_passed_and_clean_signals_raw() {
        let (mut clean, mut noisy) = (
            DisturbanceMonitor::new(BalanceSettings::ON),
            DisturbanceMonitor::new(BalanceSettings::ON),
        );
        let mut state = 7;
        let (mut raw_fed, mut swing) = (0, 0.0_f64);
        for k in 0..290 {
            let t = k as f64 * 1e-3;
            let c = [1e-3; 9];
            clean.update(t, &c, 0.0);
            assert_eq!(clean.feed_forward(t, &c), c, "noiseless: the raw estimate");
            let mut n = [0.0; 9];
            n[0] = noise(&mut state, 20.0);
            noisy.update(t, &n, 0.0);
            let fed = noisy.feed_forward(t, &n)[0];
            if fed == n[0] {
                raw_fed += 1;
            }
            if k >= 10 {
                swing = swing.max(fed.abs());
            }
        }
        assert!(!noisy.noise_rms().is_nan() && noisy.thresholds() == (10.0, 5.0));
        assert!(raw_fed <= 2, "the raw estimate fed {raw_fed} times");
        assert!(
            swing < 20.0,
            "the fed estimate swung to {swing} N (noise RMS 20 N)"
        );
    }

    #[test]
    fn on_noiseless_signals_the_fixed_thresholds_stay() {
        let mut m = DisturbanceMonitor::new(BalanceSettings::ON);
        for k in 0..400 {
            m.update(k as f64 * 1e-3, &[1e-3; 9], 0.0);
        }
        assert_eq!(m.thresholds(), (10.0, 5.0));
        assert!(m.noise_rms() < 2e-3);
    }
}
