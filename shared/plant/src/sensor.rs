//! The sensors of the plant: joint encoders with quantisation, seeded Gaussian noise on the
//! joint positions and velocities, and a delay of whole ticks. The truth stays with the
//! physics (the sensor sample's ground-truth fields); what the sensors return is what the
//! estimator gets. Default: ideal sensors (the truth, undelayed).
//!
//! The six actuated joints have encoders. Without an IMU the base coordinates (x, z, pitch)
//! pass unchanged (a perfect, delayed base state). With `[sensors.imu]` (an IMU on the shank)
//! the base is not measured: the sample's base pitch and pitch rate are the IMU's (truth +
//! bias + seeded noise), its base x, z and their rates are 0, and the sample's status has
//! `sensor_status::IMU_BASE`: the estimator finds the rest from the contact kinematics.

use aerobot_sim::{NQ, NU};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Longest accepted sensor delay (ticks).
pub const MAX_SENSOR_DELAY_TICKS: usize = 50;

/// Aerobot's base coordinates in `q`.
use aerobot_model::aerobot::{BASE_PITCH, BASE_X, BASE_Z};

/// Aerobot's actuated coordinates in `q`, actuated order.
const ACTUATED: [usize; NU] = aerobot_model::aerobot::ACTUATED;

/// One joint's encoder and noise (`[sensors]` for every joint, `[sensors.joints.<joint>]` for
/// one).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderSpec {
    /// Encoder counts per revolution: `q` is read in steps of `2π / counts_per_rev`. Default:
    /// none (continuous).
    #[serde(default)]
    pub counts_per_rev: Option<u32>,
    /// Standard deviation of the Gaussian noise on the joint position (rad), added before the
    /// quantisation. Default: none (0).
    #[serde(default)]
    pub q_noise: Option<f64>,
    /// Standard deviation of the Gaussian noise on the joint velocity (rad/s). Default: none.
    #[serde(default)]
    pub v_noise: Option<f64>,
}

/// `[sensors.imu]`: an IMU on the shank (the base link) measuring its pitch and pitch rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuSpec {
    /// Standard deviation of the white noise on the pitch (rad). Default 0.
    #[serde(default)]
    pub pitch_noise: f64,
    /// Standard deviation of the white noise on the pitch rate (rad/s). Default 0.
    #[serde(default)]
    pub rate_noise: f64,
    /// Constant bias of the pitch (rad, e.g. a mounting error). Default 0.
    #[serde(default)]
    pub pitch_bias: f64,
    /// Constant bias of the pitch rate (rad/s, the gyro's). Default 0.
    #[serde(default)]
    pub rate_bias: f64,
}

/// `[sensors]`: the joint sensors.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Seed of the noise generator (ChaCha8): a run is deterministic for a given seed.
    /// Default 0.
    #[serde(default)]
    pub seed: u64,
    /// The sample published at tick `k` holds the measurement of tick `k − delay_ticks` (the
    /// start state's before that). Default 0.
    #[serde(default)]
    pub delay_ticks: usize,
    /// Every actuated joint's encoder counts per revolution (see [`EncoderSpec`]).
    #[serde(default)]
    pub counts_per_rev: Option<u32>,
    /// Every actuated joint's position noise (rad, standard deviation).
    #[serde(default)]
    pub q_noise: Option<f64>,
    /// Every actuated joint's velocity noise (rad/s, standard deviation).
    #[serde(default)]
    pub v_noise: Option<f64>,
    /// Per actuated URDF joint, replacing the fields it sets. Default: none.
    #[serde(default)]
    pub joints: BTreeMap<String, EncoderSpec>,
    /// An IMU on the shank instead of a measured base state (see the module docs). Default:
    /// none.
    #[serde(default)]
    pub imu: Option<ImuSpec>,
}

impl SensorSpec {
    /// The settings of `[sensors]` itself, every joint's unless it has its own.
    pub fn all(&self) -> EncoderSpec {
        EncoderSpec {
            counts_per_rev: self.counts_per_rev,
            q_noise: self.q_noise,
            v_noise: self.v_noise,
        }
    }

    /// Ideal sensors.
    pub fn is_ideal(&self) -> bool {
        let ideal = |e: &EncoderSpec| {
            e.counts_per_rev.is_none()
                && e.q_noise.is_none_or(|x| x == 0.0)
                && e.v_noise.is_none_or(|x| x == 0.0)
        };
        self.delay_ticks == 0
            && ideal(&self.all())
            && self.joints.values().all(ideal)
            && self.imu.is_none()
    }

    /// `(field, value, expected)` of the first value out of range.
    pub(crate) fn invalid(&self) -> Option<(String, f64, &'static str)> {
        if self.delay_ticks > MAX_SENSOR_DELAY_TICKS {
            return Some((
                "sensors.delay_ticks".into(),
                self.delay_ticks as f64,
                "0..=50 ticks",
            ));
        }
        if let Some(imu) = &self.imu {
            for (key, x, max) in [
                ("pitch_noise", imu.pitch_noise, 1.0),
                ("rate_noise", imu.rate_noise, 1.0),
                ("pitch_bias", imu.pitch_bias, 0.5),
                ("rate_bias", imu.rate_bias, 1.0),
            ] {
                let ok = if key.ends_with("noise") {
                    (0.0..=max).contains(&x)
                } else {
                    (-max..=max).contains(&x)
                };
                if !(x.is_finite() && ok) {
                    return Some((
                        format!("sensors.imu.{key}"),
                        x,
                        "a noise σ in [0, 1], a pitch bias in [-0.5, 0.5] rad, a rate bias in [-1, 1] rad/s",
                    ));
                }
            }
        }
        let all = self.all();
        let encoders = std::iter::once(("sensors".to_string(), &all)).chain(
            self.joints
                .iter()
                .map(|(name, e)| (format!("sensors.joints.{name}"), e)),
        );
        for (at, e) in encoders {
            if let Some(c) = e.counts_per_rev
                && !(4..=1 << 30).contains(&c)
            {
                return Some((
                    format!("{at}.counts_per_rev"),
                    c as f64,
                    "4..=2^30 counts per revolution",
                ));
            }
            for (key, x) in [("q_noise", e.q_noise), ("v_noise", e.v_noise)] {
                if let Some(x) = x
                    && !(x.is_finite() && (0.0..=1.0).contains(&x))
                {
                    return Some((format!("{at}.{key}"), x, "a standard deviation in [0, 1]"));
                }
            }
        }
        None
    }

    /// The encoder of actuated joint `name`: its `[sensors.joints.<name>]` over `[sensors]`.
    pub fn encoder(&self, name: &str) -> EncoderSpec {
        let j = self.joints.get(name).copied().unwrap_or_default();
        EncoderSpec {
            counts_per_rev: j.counts_per_rev.or(self.counts_per_rev),
            q_noise: j.q_noise.or(self.q_noise),
            v_noise: j.v_noise.or(self.v_noise),
        }
    }
}

/// Why the sensors do not fit the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorsError {
    /// `[sensors.joints.<name>]` names no actuated joint.
    #[error("plant: sensors.joints.{name}: not an actuated joint (actuated: {known})")]
    UnknownJoint {
        /// The name.
        name: String,
        /// The actuated joints, comma-separated.
        known: String,
    },
}

/// The sensors' state: per-joint settings, the noise generator, the delay line. Sized at
/// construction; [`Sensors::measure`] does not allocate.
#[derive(Debug, Clone)]
pub struct Sensors {
    ideal: bool,
    delay: usize,
    /// Quantum of each actuated joint (rad; 0: continuous).
    quantum: [f64; NU],
    q_sigma: [f64; NU],
    v_sigma: [f64; NU],
    imu: Option<ImuSpec>,
    rng: ChaCha8Rng,
    /// The last `delay` measurements `(q, v)`, oldest at `head`.
    line: [([f64; NQ], [f64; NQ]); MAX_SENSOR_DELAY_TICKS],
    head: usize,
    /// The measurement the sample publishes now.
    q: [f64; NQ],
    v: [f64; NQ],
}

impl Sensors {
    /// Sensors of `spec` for the actuated joints named `joints` (actuated order), measuring the
    /// start state `(q0, v0)` (which fills the delay line). `spec` must be valid.
    pub fn new(
        spec: &SensorSpec,
        joints: [&str; NU],
        q0: &[f64; NQ],
        v0: &[f64; NQ],
    ) -> Result<Sensors, SensorsError> {
        if let Some(name) = spec.joints.keys().find(|n| !joints.contains(&n.as_str())) {
            return Err(SensorsError::UnknownJoint {
                name: name.clone(),
                known: joints.join(", "),
            });
        }
        let mut s = Sensors {
            ideal: spec.is_ideal(),
            delay: spec.delay_ticks,
            quantum: [0.0; NU],
            q_sigma: [0.0; NU],
            v_sigma: [0.0; NU],
            imu: spec.imu,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            line: [([0.0; NQ], [0.0; NQ]); MAX_SENSOR_DELAY_TICKS],
            head: 0,
            q: *q0,
            v: *v0,
        };
        for (k, name) in joints.iter().enumerate() {
            let e = spec.encoder(name);
            s.quantum[k] = e
                .counts_per_rev
                .map_or(0.0, |c| std::f64::consts::TAU / c as f64);
            s.q_sigma[k] = e.q_noise.unwrap_or(0.0);
            s.v_sigma[k] = e.v_noise.unwrap_or(0.0);
        }
        let first = s.read(q0, v0);
        for slot in s.line.iter_mut().take(s.delay) {
            *slot = first;
        }
        (s.q, s.v) = first;
        Ok(s)
    }

    /// The measured positions the sample publishes now (nq).
    pub fn q(&self) -> &[f64; NQ] {
        &self.q
    }

    /// The measured velocities the sample publishes now (nv).
    pub fn v(&self) -> &[f64; NQ] {
        &self.v
    }

    /// Whether the base is measured by an IMU (the sample's `sensor_status::IMU_BASE`): the
    /// base pitch and rate are the IMU's, base x, z and their rates 0.
    pub fn has_imu(&self) -> bool {
        self.imu.is_some()
    }

    /// One tick: measures the true state `(q, v)` after a step; [`Sensors::q`] and
    /// [`Sensors::v`] then hold what the sample publishes (`delay_ticks` old).
    pub fn measure(&mut self, q: &[f64; NQ], v: &[f64; NQ]) {
        if self.ideal {
            (self.q, self.v) = (*q, *v);
            return;
        }
        let now = self.read(q, v);
        (self.q, self.v) = if self.delay == 0 {
            now
        } else {
            let out = self.line[self.head];
            self.line[self.head] = now;
            self.head = (self.head + 1) % self.delay;
            out
        };
    }

    /// One reading of the encoders (noise, then quantisation) of the state `(q, v)`.
    fn read(&mut self, q: &[f64; NQ], v: &[f64; NQ]) -> ([f64; NQ], [f64; NQ]) {
        let (mut qm, mut vm) = (*q, *v);
        if self.ideal {
            return (qm, vm);
        }
        for (k, &i) in ACTUATED.iter().enumerate() {
            if self.q_sigma[k] > 0.0 {
                qm[i] += self.q_sigma[k] * gaussian(&mut self.rng);
            }
            if self.quantum[k] > 0.0 {
                qm[i] = (qm[i] / self.quantum[k]).round() * self.quantum[k];
            }
            if self.v_sigma[k] > 0.0 {
                vm[i] += self.v_sigma[k] * gaussian(&mut self.rng);
            }
        }
        if let Some(imu) = self.imu {
            // Base x, z and their rates: not measured. Pitch, rate: the IMU's.
            for i in [BASE_X, BASE_Z] {
                qm[i] = 0.0;
                vm[i] = 0.0;
            }
            qm[BASE_PITCH] += imu.pitch_bias + imu.pitch_noise * gaussian(&mut self.rng);
            vm[BASE_PITCH] += imu.rate_bias + imu.rate_noise * gaussian(&mut self.rng);
        }
        (qm, vm)
    }
}

/// A standard normal draw (Box–Muller; one of the pair).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // u1 in (0, 1]: ln is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const JOINTS: [&str; NU] = ["w", "s", "t", "o", "l", "r"];

    fn spec(text: &str) -> SensorSpec {
        toml::from_str(text).unwrap()
    }

    /// The measured thigh (q[5]) over a slow ramp of the truth.
    fn ramp(spec: &SensorSpec, ticks: usize) -> Vec<(f64, f64)> {
        let mut q = [0.0; NQ];
        let mut v = [0.0; NQ];
        v[5] = 0.1;
        let mut s = Sensors::new(spec, JOINTS, &q, &v).unwrap();
        let mut out = vec![(s.q()[5], s.v()[5])];
        for k in 1..ticks {
            q[5] = 1e-4 * k as f64;
            s.measure(&q, &v);
            out.push((s.q()[5], s.v()[5]));
        }
        out
    }

    #[test]
    fn ideal_sensors_are_the_truth() {
        let s = SensorSpec::default();
        assert!(s.is_ideal());
        let r = ramp(&s, 5);
        assert_eq!(r[3], (1e-4 * 3.0, 0.1));
    }

    #[test]
    fn quantisation_steps_appear_in_q() {
        // 14 bits: 2π / 16384 = 3.835e-4 rad per count; a 1e-4 rad/tick ramp moves one count
        // every ~3.8 ticks, and every reading is a whole number of counts.
        let r = ramp(&spec("counts_per_rev = 16384"), 40);
        let quantum = std::f64::consts::TAU / 16384.0;
        let mut steps = 0;
        for w in r.windows(2) {
            let counts = w[1].0 / quantum;
            assert!((counts - counts.round()).abs() < 1e-9, "{counts}");
            if w[1].0 != w[0].0 {
                steps += 1;
                assert!((w[1].0 - w[0].0 - quantum).abs() < 1e-12);
            }
        }
        assert_eq!(steps, 10, "{r:?}");
    }

    #[test]
    fn the_delay_shifts_the_measurement_by_exactly_n_ticks() {
        let base = ramp(&spec("counts_per_rev = 4096\nq_noise = 1e-4\nseed = 3"), 60);
        for n in [1, 4] {
            let r = ramp(
                &spec(&format!(
                    "counts_per_rev = 4096\nq_noise = 1e-4\nseed = 3\ndelay_ticks = {n}"
                )),
                60,
            );
            // The first reading fills the line: ticks 0..=n all show the start state's reading.
            assert!(r[..=n].iter().all(|x| *x == base[0]), "{:?}", &r[..=n]);
            assert_eq!(r[n..], base[..60 - n], "delay {n}");
        }
    }

    #[test]
    fn noise_is_seeded_and_has_its_standard_deviation() {
        let a = ramp(&spec("q_noise = 0.01\nv_noise = 0.02\nseed = 7"), 4000);
        let b = ramp(&spec("q_noise = 0.01\nv_noise = 0.02\nseed = 7"), 4000);
        let c = ramp(&spec("q_noise = 0.01\nv_noise = 0.02\nseed = 8"), 4000);
        assert_eq!(a, b);
        assert_ne!(a, c);
        let n = a.len() as f64;
        let var_q = a
            .iter()
            .enumerate()
            .map(|(k, x)| (x.0 - 1e-4 * k as f64).powi(2))
            .sum::<f64>()
            / n;
        let var_v = a.iter().map(|x| (x.1 - 0.1).powi(2)).sum::<f64>() / n;
        assert!((var_q.sqrt() - 0.01).abs() < 0.0005, "{}", var_q.sqrt());
        assert!((var_v.sqrt() - 0.02).abs() < 0.001, "{}", var_v.sqrt());
    }

    #[test]
    fn per_joint_settings_replace_the_common_ones() {
        let s = spec("counts_per_rev = 16384\nq_noise = 1e-4\n[joints.t]\ncounts_per_rev = 1024\n");
        assert_eq!(s.encoder("t").counts_per_rev, Some(1024));
        assert_eq!(s.encoder("t").q_noise, Some(1e-4));
        assert_eq!(s.encoder("w").counts_per_rev, Some(16384));
        let bad = spec("[joints.tail]\nq_noise = 0.1\n");
        let err = Sensors::new(&bad, JOINTS, &[0.0; NQ], &[0.0; NQ]).unwrap_err();
        assert!(err.to_string().contains("sensors.joints.tail"), "{err}");
    }

    #[test]
    fn the_imu_measures_the_pitch_with_its_bias_and_noise_and_not_the_base_position() {
        let spec = spec(
            "seed = 5\n[imu]\npitch_noise = 0.002\nrate_noise = 0.01\npitch_bias = 0.01\nrate_bias = -0.02\n",
        );
        assert!(!spec.is_ideal());
        assert!(spec.invalid().is_none());
        let (mut q, mut v) = ([0.0; NQ], [0.0; NQ]);
        (q[0], q[1], q[2]) = (1.0, 0.4, 0.3);
        (v[0], v[1], v[2]) = (0.5, 0.1, -0.2);
        let mut s = Sensors::new(&spec, JOINTS, &q, &v).unwrap();
        assert!(s.has_imu());
        let n = 4000;
        let (mut sum_p, mut sum_pp, mut sum_r, mut sum_rr) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            s.measure(&q, &v);
            assert_eq!([s.q()[0], s.q()[1], s.v()[0], s.v()[1]], [0.0; 4]);
            let (p, r) = (s.q()[2] - 0.3, s.v()[2] + 0.2);
            (sum_p, sum_pp, sum_r, sum_rr) = (sum_p + p, sum_pp + p * p, sum_r + r, sum_rr + r * r);
        }
        let n = n as f64;
        let (mp, mr) = (sum_p / n, sum_r / n);
        assert!((mp - 0.01).abs() < 2e-4, "pitch bias {mp}");
        assert!((mr + 0.02).abs() < 1e-3, "rate bias {mr}");
        assert!(((sum_pp / n - mp * mp).sqrt() - 0.002).abs() < 1e-4);
        assert!(((sum_rr / n - mr * mr).sqrt() - 0.01).abs() < 5e-4);
        let bad = self::spec("[imu]\nrate_noise = -1.0\n");
        assert_eq!(bad.invalid().unwrap().0, "sensors.imu.rate_noise");
    }
}
