//! The response to pushes (beyond the paper; every part is a named option of
//! [`BalanceSettings`]): the observer's external-force estimate fed into the dynamics, and a
//! wheel that yields to a push and then brakes within what the contacts allow.
//!
//! A braked wheel turns a horizontal push at the hip into a tipping moment about the wheel (or
//! castor) contact: 300 N at the hip's 0.87 m is 261 N m against the 26 N m of gravity with the
//! standing COM 5.6 cm behind the wheel. A wheel that yields does not: the base translates under
//! the push and is braked afterwards at the deceleration the ZMP allows.
//!
//! [`DisturbanceMonitor`] is the state machine shared by the controllers: `Nominal` →
//! `Pushed` when the estimated horizontal external force exceeds `detect_force`, → `Braking`
//! when it falls below `release_force`, → `Nominal` once the base has come to rest relative to
//! its reference (`settle_speed` for `settle_time`). While it is not `Nominal`, the motion's
//! horizontal references (wheel angle, COM x) are re-anchored on the measured state each tick,
//! so no position error builds up; at the return to `Nominal` they stay shifted by the distance
//! rolled, and the motion continues from where the robot came to rest. The planar dynamics are
//! invariant under a translation along the ground, so a plan shifted along x is still a plan.

use crate::noise_floor::NoiseFloor;
use aerobot_model::aerobot::BASE_X;

/// The disturbance response, with documented defaults (all off in [`BalanceSettings::OFF`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceSettings {
    /// Add the observer's external generalized force to the dynamics the controllers use (the
    /// TSID equality `M q̈ + h − τ_ext = Sᵀ τ + J_cᵀ λ`, the inverse dynamics of the TO follower),
    /// so that their contact constraints (normal forces ≥ 30 N, friction cone) hold for the
    /// pushed robot, not only for the model.
    pub feed_forward: bool,
    /// Let the wheel yield to a push and brake afterwards (see the module docs).
    pub compliance: bool,
    /// A push starts when `|f̂_x|` (the estimated external force along the ground, N) exceeds
    /// this (or the noise floor's multiple, [`BalanceSettings::noise_window`]). Default 10 N.
    pub detect_force: f64,
    /// The push has ended when `|f̂_x|` falls below this (N; or the noise floor's multiple).
    /// Default 5 N.
    pub release_force: f64,
    /// The thresholds from the noise (issue 19): the RMS of `f̂_x` over the first
    /// `noise_window` seconds of the run (the robot at rest, sitting; no push is detected
    /// inside the window) sets `detect = max(detect_force, detect_multiple × RMS)` and
    /// `release = max(release_force, release_multiple × RMS)` (see [`crate::noise_floor`]).
    /// 0 (the issue-13 response, `push_threshold = "fixed"`): the fixed thresholds. Default
    /// 0.3 s: the experiments' first motion starts at 0.5 s.
    pub noise_window: f64,
    /// Multiple of the noise RMS under which no push is detected. Default 8: the residual's
    /// noise is near Gaussian (white velocity noise through the momentum), so 8 RMS is not
    /// reached by noise in a run, and the larger residual of the model's mass errors during a
    /// motion stays below it (measured on the realistic plant, README); a 300 N push is still
    /// detected within ~2 ms.
    pub detect_multiple: f64,
    /// Multiple of the noise RMS under which a push has ended. Default 4.
    pub release_multiple: f64,
    /// When the noise floor has raised the thresholds (noisy sensors), the feed-forward of the
    /// observer's estimate outside a push is low-passed at this corner (Hz): the raw residual's
    /// noise, fed into the dynamics, put ±35 N of noise on the castor's load of the sitting
    /// robot on the realistic plant; its slow part (the model's mass errors, which the
    /// observer sees as an external force) is kept. While a push acts (`Pushed`) the raw
    /// estimate is fed forward (its 40 Hz low-pass instead lost the castor on every 300 N push
    /// toward it on the realistic plant); while braking after it, the 5 Hz one again (the raw
    /// one fed forward through the plant's delays re-triggered the detector 40-80 times after
    /// each push and the motions after it never started). Default 5 Hz.
    pub feed_forward_corner_hz: f64,
    /// With a noise window, the detector watches `f̂_x` low-passed at this corner (Hz), and
    /// the window measures the RMS of that: on the realistic plant it takes the observer's
    /// white noise (from the velocity and gyro noise) from 24 N to ~9 N RMS, so that the
    /// threshold (8 RMS) sits below a 100 N push, and a 300 N push reaches it sooner than the
    /// raw signal reaches 8 × its own RMS. Default 40 Hz. Without a window, or when the noise
    /// did not raise the thresholds (noiseless sensors): the raw `f̂_x`.
    pub detect_corner_hz: f64,
    /// Braking ends when the base speed relative to the reference stays below this (m/s)...
    pub settle_speed: f64,
    /// ... for this long (s). Default 0.05 s.
    pub settle_time: f64,
    /// Wanted base deceleration per unit of base speed while braking (1/s), before the contact
    /// limits cut it. Default 8 /s.
    pub brake_gain: f64,
    /// Time constant of the controlled stop of the posture joints when a push interrupts a
    /// TSID motion (s): their reference velocity decays as `e^{−t/stop_time}` from the
    /// measured one instead of being set to zero at once. Default 0.15 s.
    pub stop_time: f64,
    /// The normal force the yielding and braking wheel keeps at each contact in the model
    /// (N). Default 25 N: the braking deceleration is what the castor's load allows (the
    /// standing COM is 5.6 cm behind the wheel), and with the TSID's 30 N a 300 N × 0.1 s push
    /// takes 1.55 s to stop, with 25 N 1.25 s; the real castor load stays above 7 N in the
    /// push-recovery tests (the PD torques of the posture joints, which the model's clamp does
    /// not see, take the rest).
    pub min_normal_force: f64,
    /// The normal force the wheel keeps at each contact in the model when a push has been
    /// detected (N); `min_normal_force` applies after `push_margin_time` and while braking.
    /// Default 25 N, as `min_normal_force` (the response of issue 13); 60 N in
    /// [`BalanceSettings::MARGINS`] (issue 19): on the realistic plant (torso 8 % heavier, its
    /// COM 15 mm forward, 2–3 ms of sensor and actuator delay) the 300 N × 0.1 s push toward
    /// the wheel took the castor from ~75 N to 0 within 8 ms of its onset with 25 N; with 60 N
    /// it kept ≥ 10 N (`to-push-fwd`; README).
    pub push_min_normal_force: f64,
    /// ... for this long after the push's detection (s), then `min_normal_force` again: the
    /// margin is for the onset, where the plant's contact forces lag the model's; held through
    /// the whole push it cut the braking while pushed, and the base took longer to come to rest
    /// (measured: `to-push-fwd` on the ideal plant, not at rest within 1.5 s with 60 N throughout
    /// the push, 1.26 s with 25 N). Default 0.05 s.
    pub push_margin_time: f64,
    /// The fraction of the model's wheel friction coefficient the yielding and braking wheel
    /// uses for its friction cone. Default 1: the model's μ; 0.7 in [`BalanceSettings::MARGINS`]
    /// (issue 19): the ground's μ is not known (the realistic plant's 0.6 against the model's
    /// 0.8), and braking at the model's μ slipped the wheel and then lifted it in the 1 s push
    /// of `to-push-sustained`.
    pub friction_margin: f64,
}

impl BalanceSettings {
    /// No disturbance response: the paper's controllers as they are.
    pub const OFF: BalanceSettings = BalanceSettings {
        feed_forward: false,
        compliance: false,
        detect_force: 10.0,
        release_force: 5.0,
        noise_window: 0.0,
        detect_multiple: 8.0,
        release_multiple: 4.0,
        feed_forward_corner_hz: 5.0,
        detect_corner_hz: 40.0,
        settle_speed: 0.02,
        settle_time: 0.05,
        brake_gain: 8.0,
        stop_time: 0.15,
        min_normal_force: 25.0,
        push_min_normal_force: 25.0,
        push_margin_time: 0.05,
        friction_margin: 1.0,
    };

    /// Observer feed-forward and wheel compliance, the detection thresholds raised to the
    /// measured noise floor, the model's contact limits (25 N on each contact, its μ): the
    /// default.
    pub const ON: BalanceSettings = BalanceSettings {
        feed_forward: true,
        compliance: true,
        noise_window: 0.3,
        ..BalanceSettings::OFF
    };

    /// [`BalanceSettings::ON`] with margins for a plant that is not the model (issue 19;
    /// `aerobot-controller --push-limits margin`): 60 N on each contact over a push's first
    /// 50 ms, and 0.7 of the model's μ for the braking wheel. Not the default: on the ideal
    /// plant it rolls a sitting robot pushed with 100 N × 0.2 s 7.6 mm instead of 4.1 mm, which
    /// then ends 10.85 mm from its start (`tests/tests/stack.rs` allows 10 mm), and the paper's
    /// TSID pushed forward mid sit-down sits 1.4 cm above its unpushed run (`push_recovery.rs`
    /// allows 1 cm); see the README's "Results on the realistic plant".
    pub const MARGINS: BalanceSettings = BalanceSettings {
        push_min_normal_force: 60.0,
        friction_margin: 0.7,
        ..BalanceSettings::ON
    };

    /// [`BalanceSettings::ON`] with the fixed 10 N / 5 N thresholds of issue 13 (no noise
    /// window): what the push response was before the realistic plant.
    pub const FIXED_THRESHOLD: BalanceSettings = BalanceSettings {
        noise_window: 0.0,
        ..BalanceSettings::ON
    };

    /// Checks the fields (NaN fails), naming the first bad one.
    pub fn validate(&self) -> Result<(), BalanceSettingsError> {
        for (field, v, ok) in [
            ("detect_force", self.detect_force, self.detect_force > 0.0),
            (
                "release_force",
                self.release_force,
                self.release_force > 0.0 && self.release_force <= self.detect_force,
            ),
            ("settle_speed", self.settle_speed, self.settle_speed > 0.0),
            ("settle_time", self.settle_time, self.settle_time >= 0.0),
            ("brake_gain", self.brake_gain, self.brake_gain > 0.0),
            ("stop_time", self.stop_time, self.stop_time > 0.0),
            ("noise_window", self.noise_window, self.noise_window >= 0.0),
            (
                "detect_multiple",
                self.detect_multiple,
                self.detect_multiple > 0.0,
            ),
            (
                "detect_corner_hz",
                self.detect_corner_hz,
                self.detect_corner_hz > 0.0,
            ),
            (
                "feed_forward_corner_hz",
                self.feed_forward_corner_hz,
                self.feed_forward_corner_hz > 0.0,
            ),
            (
                "release_multiple",
                self.release_multiple,
                self.release_multiple > 0.0 && self.release_multiple <= self.detect_multiple,
            ),
            (
                "min_normal_force",
                self.min_normal_force,
                self.min_normal_force >= 0.0,
            ),
            (
                "push_min_normal_force",
                self.push_min_normal_force,
                self.push_min_normal_force >= 0.0,
            ),
            (
                "push_margin_time",
                self.push_margin_time,
                self.push_margin_time >= 0.0,
            ),
            (
                "friction_margin",
                self.friction_margin,
                self.friction_margin > 0.0 && self.friction_margin <= 1.0,
            ),
        ] {
            if !(v.is_finite() && ok) {
                return Err(BalanceSettingsError { field, value: v });
            }
        }
        Ok(())
    }
}

impl Default for BalanceSettings {
    fn default() -> Self {
        BalanceSettings::ON
    }
}

/// An invalid balance setting.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "balance setting `{field}` = {value}: expected a finite value > 0 (release_force <= detect_force, release_multiple <= detect_multiple, friction_margin <= 1, settle_time, noise_window and the normal forces >= 0)"
)]
pub struct BalanceSettingsError {
    /// The field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
}

/// Phase of the disturbance response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisturbancePhase {
    /// No push: the motion's references as planned (shifted by earlier pushes).
    #[default]
    Nominal = 0,
    /// A push is acting: the wheel yields.
    Pushed = 1,
    /// The push has ended: the base is braked to rest.
    Braking = 2,
}

/// The disturbance state machine (see the module docs). Pure: time is an argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceMonitor {
    settings: BalanceSettings,
    phase: DisturbancePhase,
    calm_since: f64,
    noise: NoiseFloor,
    detect: f64,
    release: f64,
    /// The low-passed external force and its last time (see `feed_forward_corner_hz`).
    slow: [f64; 9],
    slow_t: f64,
    /// The low-passed `f̂_x` the detector watches with a noise window, and its last time.
    watched: f64,
    watched_t: f64,
    /// When the current push was detected, and the time of the last update (s).
    pushed_at: f64,
    last_t: f64,
    /// Pushes detected since construction.
    pub pushes: u32,
}

impl DisturbanceMonitor {
    /// A monitor in `Nominal`.
    pub fn new(settings: BalanceSettings) -> Self {
        DisturbanceMonitor {
            settings,
            phase: DisturbancePhase::Nominal,
            calm_since: f64::INFINITY,
            noise: NoiseFloor::new(settings.noise_window),
            detect: settings.detect_force,
            release: settings.release_force,
            slow: [0.0; 9],
            slow_t: f64::NAN,
            watched: 0.0,
            watched_t: f64::NAN,
            pushed_at: f64::NEG_INFINITY,
            last_t: f64::NEG_INFINITY,
            pushes: 0,
        }
    }

    /// Takes `other`'s noise floor if it has measured one: its RMS and the thresholds raised
    /// from it, so that this monitor neither measures again (no detection inside its window)
    /// nor feeds the raw estimate forward meanwhile. The floor is the sensors' (the
    /// observer's noise through the momentum), not the monitor's: a controller that starts
    /// afresh on the same robot (a resynchronisation after an estimator restart) keeps it.
    /// Nothing else is taken: the phase is `other`'s neither.
    pub fn inherit_noise_floor(&mut self, other: &DisturbanceMonitor) {
        if other.noise.is_measured() && !self.noise.is_measured() {
            self.noise = other.noise;
            self.detect = other.detect;
            self.release = other.release;
        }
    }

    /// The detection and release thresholds in force (N): the fixed ones until the noise
    /// window has closed, then raised to the noise floor's multiples.
    pub fn thresholds(&self) -> (f64, f64) {
        (self.detect, self.release)
    }

    /// The low-pass of `f̂_x` at `detect_corner_hz` (a repeated `t` leaves it as it is).
    fn watch(&mut self, t: f64, raw: f64) -> f64 {
        if self.watched_t.is_nan() {
            self.watched = raw;
            self.watched_t = t;
        } else if t > self.watched_t {
            let dt = t - self.watched_t;
            let a = 1.0 - (-std::f64::consts::TAU * self.settings.detect_corner_hz * dt).exp();
            self.watched += a * (raw - self.watched);
            self.watched_t = t;
        }
        self.watched
    }

    /// The external force to feed into the dynamics at time `t` for the estimate `external`
    /// (after [`DisturbanceMonitor::update`]): `external` itself, unless the noise floor has
    /// raised the thresholds (or, while its window measures, would raise them at the RMS so
    /// far) and no push is acting (`Nominal`, `Braking`), then its low-pass (see
    /// [`BalanceSettings::feed_forward_corner_hz`]).
    pub fn feed_forward(&mut self, t: f64, external: &[f64; 9]) -> [f64; 9] {
        let dt = t - self.slow_t;
        if self.slow_t.is_nan() {
            self.slow = *external;
        } else if dt > 0.0 {
            let a =
                1.0 - (-std::f64::consts::TAU * self.settings.feed_forward_corner_hz * dt).exp();
            for (y, x) in self.slow.iter_mut().zip(external) {
                *y += a * (x - *y);
            }
        }
        if dt > 0.0 || self.slow_t.is_nan() {
            self.slow_t = t;
        }
        // While the window measures the floor, its running RMS already shows noisy sensors:
        // feeding the raw estimate forward there swung the joints' torques and opened the
        // castor for 1-3 ticks in the first 0.3 s of the sitting robot on 8 of 50 plants of
        // `launch/mc.sh` (measured 2026-12-17). On noiseless sensors the running RMS stays
        // below `detect_force / detect_multiple` and the raw estimate is fed forward as before.
        let s = &self.settings;
        let measuring_noisy =
            !self.noise.is_measured() && s.detect_multiple * self.noise.rms() > s.detect_force;
        let noisy = self.detect > s.detect_force || measuring_noisy;
        match (noisy, self.phase) {
            (false, _) => *external,
            (true, DisturbancePhase::Pushed) => *external,
            (true, _) => self.slow,
        }
    }

    /// The RMS of `f̂_x` over the noise window (N; 0 without one or before it).
    pub fn noise_rms(&self) -> f64 {
        self.noise.rms()
    }

    /// The settings.
    pub fn settings(&self) -> &BalanceSettings {
        &self.settings
    }

    /// The current phase.
    pub fn phase(&self) -> DisturbancePhase {
        self.phase
    }

    /// Whether a push acts and was detected less than `push_margin_time` before the last
    /// update: the contact limits are `push_min_normal_force`.
    pub fn at_push_onset(&self) -> bool {
        self.phase == DisturbancePhase::Pushed
            && self.last_t - self.pushed_at < self.settings.push_margin_time
    }

    /// One tick at time `t` (s) with the estimated external generalized force `external`
    /// (its base-x entry is the horizontal force, N) and the base speed relative to the
    /// reference `speed` (m/s). Always `Nominal` without compliance.
    pub fn update(&mut self, t: f64, external: &[f64], speed: f64) -> DisturbancePhase {
        if !self.settings.compliance {
            return DisturbancePhase::Nominal;
        }
        self.last_t = t;
        let raw = external.get(BASE_X).copied().unwrap_or(0.0);
        // The low-pass is measured in the window and watched after it only if the noise raised
        // the thresholds: on noiseless sensors the raw estimate, as in issue 13.
        let watched = if self.settings.noise_window > 0.0 {
            self.watch(t, raw)
        } else {
            raw
        };
        let noisy = self.detect > self.settings.detect_force;
        let fx = if !self.noise.is_measured() || noisy {
            watched
        } else {
            raw
        };
        let f = fx.abs();
        let s = &self.settings;
        if !self.noise.is_measured() {
            if self.noise.add(t, fx) {
                // Inside the window: measuring, no detection.
                return self.phase;
            }
            let rms = self.noise.rms();
            self.detect = s.detect_force.max(s.detect_multiple * rms);
            self.release = s.release_force.max(s.release_multiple * rms);
        }
        let (detect, release) = (self.detect, self.release);
        self.phase = match self.phase {
            DisturbancePhase::Nominal if f > detect => {
                self.pushes += 1;
                self.pushed_at = t;
                DisturbancePhase::Pushed
            }
            DisturbancePhase::Pushed if f < release => {
                self.calm_since = f64::INFINITY;
                DisturbancePhase::Braking
            }
            DisturbancePhase::Braking if f > detect => {
                self.pushes += 1;
                self.pushed_at = t;
                DisturbancePhase::Pushed
            }
            DisturbancePhase::Braking => {
                if speed.abs() < s.settle_speed {
                    if !self.calm_since.is_finite() {
                        self.calm_since = t;
                    }
                    if t - self.calm_since >= s.settle_time {
                        DisturbancePhase::Nominal
                    } else {
                        DisturbancePhase::Braking
                    }
                } else {
                    self.calm_since = f64::INFINITY;
                    DisturbancePhase::Braking
                }
            }
            p => p,
        };
        self.phase
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contact_margins_are_validated_by_name() {
        assert!(BalanceSettings::ON.validate().is_ok());
        assert!(BalanceSettings::MARGINS.validate().is_ok());
        for (field, bad) in [
            (
                "friction_margin",
                BalanceSettings {
                    friction_margin: 1.5,
                    ..BalanceSettings::ON
                },
            ),
            (
                "friction_margin",
                BalanceSettings {
                    friction_margin: 0.0,
                    ..BalanceSettings::ON
                },
            ),
            (
                "push_min_normal_force",
                BalanceSettings {
                    push_min_normal_force: f64::NAN,
                    ..BalanceSettings::ON
                },
            ),
        ] {
            assert_eq!(bad.validate().map_err(|e| e.field), Err(field));
        }
    }

    #[test]
    fn the_push_margin_holds_over_the_onset_only() {
        let mut m = DisturbanceMonitor::new(BalanceSettings::FIXED_THRESHOLD);
        let mut ext = [0.0; 9];
        assert!(!m.at_push_onset());
        ext[BASE_X] = 300.0;
        let mut onset = Vec::new();
        for k in 0..100 {
            let t = 1.0 + 1e-3 * f64::from(k);
            m.update(t, &ext, 0.5);
            onset.push(m.at_push_onset());
        }
        assert_eq!(m.phase(), DisturbancePhase::Pushed);
        // Detected at the first tick: the margin for 50 ticks (0.05 s), then not.
        assert!(onset[..50].iter().all(|&o| o), "{onset:?}");
        assert!(onset[51..].iter().all(|&o| !o), "{onset:?}");
    }

    #[test]
    fn the_margins_are_larger_than_the_models_limits_of_the_default() {
        let (on, margins) = (BalanceSettings::ON, BalanceSettings::MARGINS);
        assert!(margins.push_min_normal_force > on.push_min_normal_force);
        assert!(margins.friction_margin < on.friction_margin);
        assert_eq!(on.push_min_normal_force, on.min_normal_force);
        assert_eq!(on.friction_margin, 1.0);
        assert_eq!(BalanceSettings::default(), on);
    }
}
