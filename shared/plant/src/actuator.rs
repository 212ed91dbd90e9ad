//! The actuators of the plant: a transport delay of whole ticks, a first-order torque
//! bandwidth and a torque rate limit between the drivers' torque command and the torque at the
//! joint. Each defaults to the ideal actuator (no delay, infinite bandwidth, no rate limit).

use aerobot_sim::NU;
use serde::Deserialize;

/// Longest accepted transport delay (ticks).
pub const MAX_DELAY_TICKS: usize = 50;

/// `[actuators]`: how the torque at the joint follows the command.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Transport delay: the torque commanded for tick `k` acts at tick `k + delay_ticks`
    /// (whole ticks; zero torque before). Default 0.
    #[serde(default)]
    pub delay_ticks: usize,
    /// −3 dB bandwidth of the first-order torque response (Hz): `τ̇ = 2π f (τ_cmd − τ)`,
    /// discretised exactly for a command held over the tick. Default: none (ideal).
    #[serde(default)]
    pub bandwidth_hz: Option<f64>,
    /// Largest torque change per second of every actuator (N m/s). Default: none.
    #[serde(default)]
    pub rate_limit: Option<f64>,
}

impl ActuatorSpec {
    /// The ideal actuator.
    pub fn is_ideal(&self) -> bool {
        *self == ActuatorSpec::default()
    }

    /// `(field, value, expected)` of the first value out of range.
    pub(crate) fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        if self.delay_ticks > MAX_DELAY_TICKS {
            return Some((
                "actuators.delay_ticks",
                self.delay_ticks as f64,
                "0..=50 ticks",
            ));
        }
        if let Some(f) = self.bandwidth_hz
            && !(f.is_finite() && f > 0.0 && f <= 1e5)
        {
            return Some(("actuators.bandwidth_hz", f, "a bandwidth in (0, 100000] Hz"));
        }
        if let Some(r) = self.rate_limit
            && !(r.is_finite() && r > 0.0)
        {
            return Some(("actuators.rate_limit", r, "a finite rate > 0 N m/s"));
        }
        None
    }
}

/// The actuators' state: the delay line and the joint torques. Sized at construction;
/// [`Actuators::apply`] does not allocate.
#[derive(Debug, Clone)]
pub struct Actuators {
    spec: ActuatorSpec,
    /// Smoothing factor of the first-order response per tick (1: ideal).
    alpha: f64,
    /// Largest change per tick (N m; infinite: none).
    max_step: f64,
    /// Commands of the last `delay_ticks` ticks, oldest at `head`.
    line: [[f64; NU]; MAX_DELAY_TICKS],
    head: usize,
    /// The torque at the joints now.
    tau: [f64; NU],
}

impl Actuators {
    /// Actuators of `spec` stepped every `dt` s, at zero torque with an empty (zero) delay
    /// line. `spec` must be valid ([`crate::Plant::validate`]).
    pub fn new(spec: ActuatorSpec, dt: f64) -> Actuators {
        let alpha = match spec.bandwidth_hz {
            None => 1.0,
            Some(f) => 1.0 - (-2.0 * std::f64::consts::PI * f * dt).exp(),
        };
        Actuators {
            spec,
            alpha,
            max_step: spec.rate_limit.map_or(f64::INFINITY, |r| r * dt),
            line: [[0.0; NU]; MAX_DELAY_TICKS],
            head: 0,
            tau: [0.0; NU],
        }
    }

    /// The settings.
    pub fn spec(&self) -> &ActuatorSpec {
        &self.spec
    }

    /// One tick: takes this tick's torque command and returns the torque at the joints during
    /// the tick. Ideal actuators return `command` itself.
    pub fn apply(&mut self, command: &[f64; NU]) -> [f64; NU] {
        if self.spec.is_ideal() {
            return *command;
        }
        let n = self.spec.delay_ticks;
        let delayed = if n == 0 {
            *command
        } else {
            let out = self.line[self.head];
            self.line[self.head] = *command;
            self.head = (self.head + 1) % n;
            out
        };
        for (t, u) in self.tau.iter_mut().zip(delayed) {
            let step = (self.alpha * (u - *t)).clamp(-self.max_step, self.max_step);
            *t = if self.alpha == 1.0 && self.max_step.is_infinite() {
                u
            } else {
                *t + step
            };
        }
        self.tau
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn response(spec: ActuatorSpec, ticks: usize) -> Vec<f64> {
        let mut a = Actuators::new(spec, 1e-3);
        (0..ticks)
            .map(|k| {
                let cmd = if k >= 3 { [10.0; NU] } else { [0.0; NU] };
                a.apply(&cmd)[2]
            })
            .collect()
    }

    #[test]
    fn ideal_actuators_pass_the_command_through() {
        let r = response(ActuatorSpec::default(), 10);
        assert_eq!(r, [0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]);
    }

    #[test]
    fn the_delay_shifts_the_response_by_exactly_n_ticks() {
        let lagged = ActuatorSpec {
            bandwidth_hz: Some(200.0),
            rate_limit: Some(5000.0),
            ..ActuatorSpec::default()
        };
        let base = response(lagged, 60);
        for n in [1, 2, 7] {
            let r = response(
                ActuatorSpec {
                    delay_ticks: n,
                    ..lagged
                },
                60,
            );
            assert!(r[..n].iter().all(|&x| x == 0.0));
            assert_eq!(r[n..], base[..60 - n], "delay {n}");
        }
    }

    #[test]
    fn the_bandwidth_is_a_first_order_lag_and_the_rate_is_limited() {
        // 200 Hz: after one time constant (1/(2π 200) s = 0.796 ms) 63 % of the step.
        let r = response(
            ActuatorSpec {
                bandwidth_hz: Some(200.0),
                ..ActuatorSpec::default()
            },
            10,
        );
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 200.0 * 1e-3f64).exp();
        assert!((r[3] - 10.0 * alpha).abs() < 1e-12, "{r:?}");
        assert!((r[4] - 10.0 * (1.0 - (1.0 - alpha).powi(2))).abs() < 1e-12);
        assert!(r.windows(2).all(|w| w[1] >= w[0]) && r[9] < 10.0 && r[9] > 9.99);
        // 2000 N m/s at 1 kHz: 2 N m per tick, 10 N m after 5 ticks.
        let r = response(
            ActuatorSpec {
                rate_limit: Some(2000.0),
                ..ActuatorSpec::default()
            },
            10,
        );
        assert_eq!(r[3..9], [2.0, 4.0, 6.0, 8.0, 10.0, 10.0]);
    }
}
