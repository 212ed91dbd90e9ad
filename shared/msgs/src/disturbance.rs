use core::f64::consts::TAU;

use iceoryx2::prelude::ZeroCopySend;

use crate::{DisturbanceError, EnumValueError, Header, MsgError};

/// Capacity of [`Disturbance::link`], bytes (NUL-padded URDF link name).
pub const LINK_NAME_LEN: usize = 32;

/// Longest allowed duration of an [`DisturbanceProfile::Impulse`], ns (50 ms): an impulse is
/// meant to be short compared with the robot's dynamics.
pub const IMPULSE_MAX_DURATION_NS: u64 = 50_000_000;

/// Time shape of a disturbance force; travels as `u32` in [`Disturbance::profile`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum DisturbanceProfile {
    /// Constant peak force for the whole duration.
    #[default]
    Step = 0,
    /// Force rising linearly from 0 to peak over the duration, then off.
    Ramp = 1,
    /// `peak · sin(2π f t)` over the duration.
    Sine = 2,
    /// Constant peak force over a short duration (≤ [`IMPULSE_MAX_DURATION_NS`]); it transfers
    /// the impulse `peak · duration` (N·s).
    Impulse = 3,
}

impl From<DisturbanceProfile> for u32 {
    fn from(p: DisturbanceProfile) -> u32 {
        p as u32
    }
}

impl TryFrom<u32> for DisturbanceProfile {
    type Error = EnumValueError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Self::Step),
            1 => Ok(Self::Ramp),
            2 => Ok(Self::Sine),
            3 => Ok(Self::Impulse),
            _ => Err(EnumValueError {
                enum_name: "DisturbanceProfile",
                value,
                max: 3,
            }),
        }
    }
}

/// When a disturbance starts; travels as `u32` in [`Disturbance::start`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum StartMode {
    /// `start_ns` is an absolute simulation time, ns.
    #[default]
    AtSimTime = 0,
    /// `start_ns` is a delay after physics receives the request, ns.
    AfterReceipt = 1,
}

impl From<StartMode> for u32 {
    fn from(s: StartMode) -> u32 {
        s as u32
    }
}

impl TryFrom<u32> for StartMode {
    type Error = EnumValueError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Self::AtSimTime),
            1 => Ok(Self::AfterReceipt),
            _ => Err(EnumValueError {
                enum_name: "StartMode",
                value,
                max: 1,
            }),
        }
    }
}

/// A request to push the robot: a force on a point of a link. 136 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::Disturbance")]
pub struct Disturbance {
    /// Common header.
    pub header: Header,
    /// Request id, echoed in [`crate::AppliedDisturbance::id`] (0 is reserved for "none").
    pub id: u32,
    /// [`DisturbanceProfile`] as `u32`.
    pub profile: u32,
    /// NUL-padded URDF link name the force acts on; use [`Self::link_name`] /
    /// [`Self::set_link_name`].
    pub link: [u8; LINK_NAME_LEN],
    /// Application point in the link frame `[x, z]`, m.
    pub point: [f64; 2],
    /// Peak force in the world frame `[f_x, f_z]`, N.
    pub force: [f64; 2],
    /// [`StartMode`] as `u32`.
    pub start: u32,
    /// Explicit padding (keep zero).
    pub _pad: u32,
    /// Start time: absolute sim time (`AtSimTime`) or delay after receipt (`AfterReceipt`), ns.
    pub start_ns: u64,
    /// How long the force acts, ns.
    pub duration_ns: u64,
    /// Frequency of the `Sine` profile, Hz (ignored by the other profiles).
    pub frequency_hz: f64,
}

impl Disturbance {
    /// The link name stored in [`Self::link`] (bytes up to the first NUL).
    ///
    /// Errors: [`MsgError::LinkNameEmpty`], [`MsgError::LinkNameNotUtf8`],
    /// [`MsgError::LinkNameNotNulPadded`] (garbage after the terminator).
    pub fn link_name(&self) -> Result<&str, MsgError> {
        let len = self
            .link
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(LINK_NAME_LEN);
        if len == 0 {
            return Err(MsgError::LinkNameEmpty { max: LINK_NAME_LEN });
        }
        if let Some(off) = self.link[len..].iter().position(|&b| b != 0) {
            return Err(MsgError::LinkNameNotNulPadded {
                position: len + off,
            });
        }
        core::str::from_utf8(&self.link[..len]).map_err(|e| MsgError::LinkNameNotUtf8 {
            valid_up_to: e.valid_up_to(),
        })
    }

    /// Stores `name` NUL-padded in [`Self::link`]. On error the field is left unchanged.
    ///
    /// Errors: [`MsgError::LinkNameEmpty`], [`MsgError::LinkNameTooLong`] (more than
    /// [`LINK_NAME_LEN`] bytes), [`MsgError::LinkNameContainsNul`].
    pub fn set_link_name(&mut self, name: &str) -> Result<(), MsgError> {
        let bytes = name.as_bytes();
        if bytes.is_empty() {
            return Err(MsgError::LinkNameEmpty { max: LINK_NAME_LEN });
        }
        if bytes.len() > LINK_NAME_LEN {
            return Err(MsgError::LinkNameTooLong {
                len: bytes.len(),
                max: LINK_NAME_LEN,
            });
        }
        if let Some(position) = bytes.iter().position(|&b| b == 0) {
            return Err(MsgError::LinkNameContainsNul { position });
        }
        self.link = [0; LINK_NAME_LEN];
        self.link[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// Decoded [`Self::profile`].
    pub fn profile_kind(&self) -> Result<DisturbanceProfile, EnumValueError> {
        DisturbanceProfile::try_from(self.profile)
    }

    /// Decoded [`Self::start`].
    pub fn start_mode(&self) -> Result<StartMode, EnumValueError> {
        StartMode::try_from(self.start)
    }

    /// Duration as seconds.
    pub fn duration_s(&self) -> f64 {
        self.duration_ns as f64 * 1e-9
    }

    /// Checks that the request can be applied: valid link name, known `profile` and `start`,
    /// finite `point`/`force`/`frequency_hz`, `duration_ns > 0`, `frequency_hz > 0` for `Sine`
    /// (`>= 0` otherwise) and an `Impulse` no longer than [`IMPULSE_MAX_DURATION_NS`].
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        self.link_name().map_err(DisturbanceError::Link)?;
        let profile = self
            .profile_kind()
            .map_err(|source| DisturbanceError::Enum {
                field: "profile",
                source,
            })?;
        self.start_mode().map_err(|source| DisturbanceError::Enum {
            field: "start",
            source,
        })?;
        let floats = [
            ("point[0]", self.point[0]),
            ("point[1]", self.point[1]),
            ("force[0]", self.force[0]),
            ("force[1]", self.force[1]),
            ("frequency_hz", self.frequency_hz),
        ];
        for (field, value) in floats {
            if !value.is_finite() {
                return Err(DisturbanceError::NonFinite { field, value });
            }
        }
        if self.duration_ns == 0 {
            return Err(DisturbanceError::ZeroDuration);
        }
        let freq_ok = match profile {
            DisturbanceProfile::Sine => self.frequency_hz > 0.0,
            _ => self.frequency_hz >= 0.0,
        };
        if !freq_ok {
            return Err(DisturbanceError::BadFrequency {
                frequency_hz: self.frequency_hz,
            });
        }
        if profile == DisturbanceProfile::Impulse && self.duration_ns > IMPULSE_MAX_DURATION_NS {
            return Err(DisturbanceError::ImpulseTooLong {
                duration_ns: self.duration_ns,
                max_ns: IMPULSE_MAX_DURATION_NS,
            });
        }
        Ok(())
    }

    /// World force `[f_x, f_z]` (N) at `t_since_start_s` seconds after the disturbance started.
    ///
    /// The force acts on the half-open window `0 <= t < duration`; outside it (and for a NaN
    /// `t`, an unknown `profile` or a non-finite result) the force is `[0, 0]`. With `F` the
    /// peak [`Self::force`] and `T` the duration:
    /// * `Step`: `F`;
    /// * `Ramp`: `F · t / T` (rises linearly from 0 towards `F`, then switches off);
    /// * `Sine`: `F · sin(2π f t)`;
    /// * `Impulse`: `F`, constant over the (short) window, so its integral, the transferred
    ///   impulse, is `F · T` (N·s) — see [`Self::impulse`].
    pub fn force_at(&self, t_since_start_s: f64) -> [f64; 2] {
        let t = t_since_start_s;
        let duration = self.duration_s();
        // Written so that NaN fails the test.
        if !(t >= 0.0 && t < duration) {
            return [0.0; 2];
        }
        let scale = match DisturbanceProfile::try_from(self.profile) {
            Ok(DisturbanceProfile::Step | DisturbanceProfile::Impulse) => 1.0,
            Ok(DisturbanceProfile::Ramp) => t / duration,
            Ok(DisturbanceProfile::Sine) => (TAU * self.frequency_hz * t).sin(),
            Err(_) => return [0.0; 2],
        };
        let f = [self.force[0] * scale, self.force[1] * scale];
        if f[0].is_finite() && f[1].is_finite() {
            f
        } else {
            [0.0; 2]
        }
    }

    /// Analytic integral of [`Self::force_at`] over the whole window, `[J_x, J_z]` in N·s:
    /// `F·T` (Step, Impulse), `F·T/2` (Ramp), `F·(1 − cos 2πfT)/(2πf)` (Sine; 0 for `f = 0`).
    /// `[0, 0]` for an unknown profile or a non-finite result.
    pub fn impulse(&self) -> [f64; 2] {
        let duration = self.duration_s();
        let scale = match DisturbanceProfile::try_from(self.profile) {
            Ok(DisturbanceProfile::Step | DisturbanceProfile::Impulse) => duration,
            Ok(DisturbanceProfile::Ramp) => 0.5 * duration,
            Ok(DisturbanceProfile::Sine) => {
                let w = TAU * self.frequency_hz;
                if w == 0.0 {
                    0.0
                } else {
                    (1.0 - (w * duration).cos()) / w
                }
            }
            Err(_) => return [0.0; 2],
        };
        let j = [self.force[0] * scale, self.force[1] * scale];
        if j[0].is_finite() && j[1].is_finite() {
            j
        } else {
            [0.0; 2]
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    fn dist(profile: DisturbanceProfile, duration_ns: u64, force: [f64; 2]) -> Disturbance {
        let mut d = Disturbance {
            id: 1,
            profile: profile.into(),
            force,
            duration_ns,
            ..Default::default()
        };
        d.set_link_name("torso").unwrap();
        d
    }

    fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
    }

    /// Midpoint-rule integral of `force_at` over the window.
    fn integrate(d: &Disturbance, n: usize) -> [f64; 2] {
        let t_end = d.duration_s();
        let dt = t_end / n as f64;
        let mut j = [0.0; 2];
        for k in 0..n {
            let f = d.force_at((k as f64 + 0.5) * dt);
            j[0] += f[0] * dt;
            j[1] += f[1] * dt;
        }
        j
    }

    #[test]
    fn step_is_constant_inside_the_window_and_zero_outside() {
        let d = dist(DisturbanceProfile::Step, 200_000_000, [30.0, -5.0]);
        assert_eq!(d.force_at(0.0), [30.0, -5.0]);
        assert_eq!(d.force_at(0.1), [30.0, -5.0]);
        assert_eq!(d.force_at(0.199_999), [30.0, -5.0]);
        assert_eq!(d.force_at(0.2), [0.0, 0.0], "window is half-open");
        assert_eq!(d.force_at(-1e-9), [0.0, 0.0]);
        assert_eq!(d.force_at(f64::NAN), [0.0, 0.0]);
        assert_eq!(d.force_at(f64::INFINITY), [0.0, 0.0]);
    }

    #[test]
    fn ramp_rises_linearly_then_switches_off() {
        let d = dist(DisturbanceProfile::Ramp, 1_000_000_000, [40.0, 8.0]);
        assert!(close(d.force_at(0.0), [0.0, 0.0], EPS));
        assert!(close(d.force_at(0.25), [10.0, 2.0], EPS));
        assert!(close(d.force_at(0.5), [20.0, 4.0], EPS));
        assert!(close(d.force_at(0.999), [39.96, 7.992], 1e-9));
        assert_eq!(d.force_at(1.0), [0.0, 0.0]);
    }

    #[test]
    fn sine_follows_sin_2pi_f_t() {
        let mut d = dist(DisturbanceProfile::Sine, 2_000_000_000, [10.0, -4.0]);
        d.frequency_hz = 2.0;
        // quarter period = 0.125 s: peak; half period: zero; three quarters: -peak.
        assert!(close(d.force_at(0.125), [10.0, -4.0], 1e-9));
        assert!(close(d.force_at(0.25), [0.0, 0.0], 1e-9));
        assert!(close(d.force_at(0.375), [-10.0, 4.0], 1e-9));
        let t = 0.3;
        let s = (TAU * 2.0 * t).sin();
        assert!(close(d.force_at(t), [10.0 * s, -4.0 * s], EPS));
        assert_eq!(d.force_at(2.0), [0.0, 0.0]);
    }

    #[test]
    fn impulse_transfers_peak_times_duration() {
        let d = dist(DisturbanceProfile::Impulse, 10_000_000, [200.0, 50.0]);
        assert_eq!(d.force_at(0.005), [200.0, 50.0]);
        assert_eq!(d.force_at(0.010), [0.0, 0.0]);
        let j = integrate(&d, 1000);
        assert!(close(j, [2.0, 0.5], 1e-9), "{j:?}");
        assert!(close(d.impulse(), [2.0, 0.5], EPS));
    }

    #[test]
    fn analytic_impulse_matches_numeric_integral_for_every_profile() {
        let mut sine = dist(DisturbanceProfile::Sine, 700_000_000, [12.0, 3.0]);
        sine.frequency_hz = 1.3;
        let cases = [
            dist(DisturbanceProfile::Step, 300_000_000, [5.0, 1.0]),
            dist(DisturbanceProfile::Ramp, 400_000_000, [-8.0, 2.0]),
            sine,
            dist(DisturbanceProfile::Impulse, 20_000_000, [100.0, 0.0]),
        ];
        for d in cases {
            let numeric = integrate(&d, 20_000);
            assert!(
                close(numeric, d.impulse(), 1e-6),
                "profile {}: numeric {numeric:?} vs analytic {:?}",
                d.profile,
                d.impulse()
            );
        }
    }

    #[test]
    fn degenerate_inputs_give_zero_force() {
        let mut d = dist(DisturbanceProfile::Step, 0, [5.0, 5.0]);
        assert_eq!(d.force_at(0.0), [0.0, 0.0], "zero duration never acts");
        d.duration_ns = 1_000_000_000;
        d.profile = 17;
        assert_eq!(d.force_at(0.5), [0.0, 0.0], "unknown profile");
        assert_eq!(d.impulse(), [0.0, 0.0]);
        d.profile = DisturbanceProfile::Step.into();
        d.force = [f64::NAN, 1.0];
        assert_eq!(d.force_at(0.5), [0.0, 0.0], "non-finite result");
    }

    #[test]
    fn link_name_round_trip() {
        let mut d = Disturbance::default();
        assert_eq!(
            d.link_name(),
            Err(MsgError::LinkNameEmpty { max: LINK_NAME_LEN })
        );
        d.set_link_name("left_upper_arm").unwrap();
        assert_eq!(d.link_name(), Ok("left_upper_arm"));
        assert!(d.link[14..].iter().all(|&b| b == 0));
        // Shorter name overwrites the tail with NULs.
        d.set_link_name("arm").unwrap();
        assert_eq!(d.link_name(), Ok("arm"));
        let exact = "x".repeat(LINK_NAME_LEN);
        d.set_link_name(&exact).unwrap();
        assert_eq!(d.link_name(), Ok(exact.as_str()));
    }

    #[test]
    fn link_name_errors_are_typed_and_leave_the_field_unchanged() {
        let mut d = Disturbance::default();
        d.set_link_name("torso").unwrap();
        let before = d.link;
        assert_eq!(
            d.set_link_name(&"y".repeat(33)),
            Err(MsgError::LinkNameTooLong { len: 33, max: 32 })
        );
        assert_eq!(
            d.set_link_name(""),
            Err(MsgError::LinkNameEmpty { max: 32 })
        );
        assert_eq!(
            d.set_link_name("to\0rso"),
            Err(MsgError::LinkNameContainsNul { position: 2 })
        );
        assert_eq!(d.link, before);
        // Multi-byte UTF-8 counts bytes, not chars.
        assert!(matches!(
            d.set_link_name(&"é".repeat(17)),
            Err(MsgError::LinkNameTooLong { len: 34, .. })
        ));
    }

    #[test]
    fn link_name_rejects_corrupt_wire_bytes() {
        let mut d = Disturbance::default();
        d.link[..3].copy_from_slice(&[b'a', 0xff, b'b']);
        assert_eq!(
            d.link_name(),
            Err(MsgError::LinkNameNotUtf8 { valid_up_to: 1 })
        );
        let mut d = Disturbance::default();
        d.link[0] = b'a';
        d.link[5] = b'z';
        assert_eq!(
            d.link_name(),
            Err(MsgError::LinkNameNotNulPadded { position: 5 })
        );
    }

    #[test]
    fn validate_accepts_good_requests_and_names_bad_fields() {
        let mut d = dist(DisturbanceProfile::Sine, 1_000_000_000, [1.0, 2.0]);
        d.frequency_hz = 3.0;
        assert_eq!(d.validate(), Ok(()));

        let mut bad = d;
        bad.frequency_hz = 0.0;
        assert!(matches!(
            bad.validate(),
            Err(DisturbanceError::BadFrequency { .. })
        ));
        let mut bad = d;
        bad.force[1] = f64::INFINITY;
        assert!(matches!(
            bad.validate(),
            Err(DisturbanceError::NonFinite {
                field: "force[1]",
                ..
            })
        ));
        let mut bad = d;
        bad.point[0] = f64::NAN;
        let err = bad.validate().unwrap_err();
        assert!(err.to_string().contains("point[0]"), "{err}");
        let mut bad = d;
        bad.duration_ns = 0;
        assert_eq!(bad.validate(), Err(DisturbanceError::ZeroDuration));
        let mut bad = d;
        bad.start = 5;
        assert!(matches!(
            bad.validate(),
            Err(DisturbanceError::Enum { field: "start", .. })
        ));
        let mut bad = d;
        bad.profile = 5;
        assert!(matches!(
            bad.validate(),
            Err(DisturbanceError::Enum {
                field: "profile",
                ..
            })
        ));
        let mut bad = d;
        bad.link = [0; LINK_NAME_LEN];
        assert!(matches!(bad.validate(), Err(DisturbanceError::Link(_))));

        let long = dist(
            DisturbanceProfile::Impulse,
            IMPULSE_MAX_DURATION_NS + 1,
            [1.0, 0.0],
        );
        assert!(matches!(
            long.validate(),
            Err(DisturbanceError::ImpulseTooLong { .. })
        ));
        let ok = dist(
            DisturbanceProfile::Impulse,
            IMPULSE_MAX_DURATION_NS,
            [1.0, 0.0],
        );
        assert_eq!(ok.validate(), Ok(()));
    }
}
