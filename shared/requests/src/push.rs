//! A push request as written by a person (command line or schedule) → a validated
//! [`Disturbance`] sample.

use core::fmt;
use std::str::FromStr;

use aerobot_model::Model;
use aerobot_model::aerobot::HIP_FRAME;
use aerobot_msgs::{
    Disturbance, DisturbanceError, DisturbanceProfile, IMPULSE_MAX_DURATION_NS, MsgError, StartMode,
};
use serde::{Deserialize, Serialize};

/// Default force interlock: the largest accepted peak force magnitude `|F|`, N.
pub const DEFAULT_INTERLOCK_N: f64 = 1000.0;
/// Largest accepted duration, delay or start time, s (about 11.6 days; keeps the conversion to
/// `u64` nanoseconds exact enough and far from overflow).
pub const MAX_TIME_S: f64 = 1.0e6;

/// How the fields of a request are spelled in error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Command-line arguments: `--fx`.
    Cli,
    /// Schedule (TOML) fields: `` field `fx` ``.
    Toml,
}

/// A request field, named the way the user wrote it (see [`Style`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arg {
    /// The field / argument name without dashes, e.g. `fx`, `interlock-n`.
    pub name: &'static str,
    /// How to spell it.
    pub style: Style,
}

impl fmt::Display for Arg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.style {
            Style::Cli => write!(f, "--{}", self.name),
            Style::Toml => write!(f, "field `{}`", self.name),
        }
    }
}

/// Time shape of the force, as named on the command line and in schedules.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Constant force for the whole duration.
    #[default]
    Step,
    /// Rising linearly from 0 to the peak over the duration.
    Ramp,
    /// `F sin(2π f t)` over the duration (needs a frequency).
    Sine,
    /// Constant force over a short duration (≤ 50 ms).
    Impulse,
}

impl Profile {
    /// The wire enum.
    pub fn wire(self) -> DisturbanceProfile {
        match self {
            Profile::Step => DisturbanceProfile::Step,
            Profile::Ramp => DisturbanceProfile::Ramp,
            Profile::Sine => DisturbanceProfile::Sine,
            Profile::Impulse => DisturbanceProfile::Impulse,
        }
    }

    /// Lower-case name, as accepted by `--profile`.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Step => "step",
            Profile::Ramp => "ramp",
            Profile::Sine => "sine",
            Profile::Impulse => "impulse",
        }
    }
}

/// Where on the link the force acts, as written by the user.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointSpec {
    /// The hip: the origin of the [`HIP_FRAME`] (torso) link frame.
    Hip,
    /// The origin of the link frame.
    Origin,
    /// The link's own centre of mass (from the URDF inertial).
    Com,
    /// `x,z` in the link frame, m.
    Xz([f64; 2]),
}

/// Why a `--point` text is not a point.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{text:?} is not a point: {reason}; expected hip, origin, com or x,z in metres (e.g. 0.05,0.3)"
)]
pub struct PointParseError {
    /// The text given.
    pub text: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl FromStr for PointSpec {
    type Err = PointParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason| PointParseError {
            text: s.to_owned(),
            reason,
        };
        match s.trim() {
            "hip" => return Ok(PointSpec::Hip),
            "origin" => return Ok(PointSpec::Origin),
            "com" => return Ok(PointSpec::Com),
            _ => {}
        }
        let mut parts = s.split(',');
        let (Some(x), Some(z), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(err("not a known name and not two comma-separated numbers"));
        };
        let x: f64 = x.trim().parse().map_err(|_| err("x is not a number"))?;
        let z: f64 = z.trim().parse().map_err(|_| err("z is not a number"))?;
        if !x.is_finite() || !z.is_finite() {
            return Err(err("coordinates must be finite"));
        }
        Ok(PointSpec::Xz([x, z]))
    }
}

/// One push as given on the command line (`aerobot-disturb push ...`) or as one `[[push]]`
/// table of a schedule: the same fields, the same names. Times in seconds, forces in newtons,
/// in the world frame.
#[derive(Debug, Clone, PartialEq, clap::Args, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// URDF link the force acts on.
    #[arg(long)]
    pub link: String,
    /// Application point: hip, origin, com, or x,z in the link frame (m).
    #[arg(long)]
    pub point: String,
    /// Peak force along world x, N.
    #[arg(long, allow_negative_numbers = true)]
    pub fx: f64,
    /// Peak force along world z, N.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    #[serde(default)]
    pub fz: f64,
    /// How long the force acts, s (> 0; ≤ 0.05 for an impulse).
    #[arg(long)]
    pub duration: f64,
    /// Start this long after physics receives the request, s (default 0).
    #[arg(long, conflicts_with = "at", allow_negative_numbers = true)]
    #[serde(default)]
    pub delay: Option<f64>,
    /// Start at this absolute simulated time, s (deterministic runs).
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default)]
    pub at: Option<f64>,
    /// Time shape of the force.
    #[arg(long, value_enum, default_value_t = Profile::Step)]
    #[serde(default)]
    pub profile: Profile,
    /// Frequency of the sine profile, Hz (> 0; only with --profile sine).
    #[arg(long, allow_negative_numbers = true)]
    #[serde(default)]
    pub frequency: Option<f64>,
    /// Request id echoed by physics in the sensor samples (≥ 1; default: the push's position
    /// in the schedule, 1 on the command line).
    #[arg(long)]
    #[serde(default)]
    pub id: Option<u32>,
}

/// Safety limits applied to every push.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest accepted peak force magnitude `|F| = hypot(fx, fz)`, N.
    pub interlock_n: f64,
}

impl Limits {
    /// Checks `interlock_n` (finite, > 0), named `--interlock-n`.
    pub fn new(interlock_n: f64) -> Result<Limits, PushError> {
        let arg = Arg {
            name: "interlock-n",
            style: Style::Cli,
        };
        if !interlock_n.is_finite() {
            return Err(PushError::NonFinite {
                arg,
                value: interlock_n,
            });
        }
        if interlock_n <= 0.0 {
            return Err(PushError::NotPositive {
                arg,
                value: interlock_n,
                unit: "N",
            });
        }
        Ok(Limits { interlock_n })
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            interlock_n: DEFAULT_INTERLOCK_N,
        }
    }
}

/// Failure of [`build_disturbance`] (and of [`Limits::new`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PushError {
    /// A number is NaN or infinite.
    #[error("{arg} is {value}; expected a finite number")]
    NonFinite {
        /// The field.
        arg: Arg,
        /// The value given.
        value: f64,
    },
    /// A number that must be > 0 is not.
    #[error("{arg} is {value} {unit}; expected > 0")]
    NotPositive {
        /// The field.
        arg: Arg,
        /// The value given.
        value: f64,
        /// Its unit.
        unit: &'static str,
    },
    /// A time that must be >= 0 is negative.
    #[error("{arg} is {value} s; expected >= 0")]
    Negative {
        /// The field.
        arg: Arg,
        /// The value given.
        value: f64,
    },
    /// A time exceeds [`MAX_TIME_S`].
    #[error("{arg} is {value} s; expected at most {max} s")]
    TooLong {
        /// The field.
        arg: Arg,
        /// The value given.
        value: f64,
        /// The limit.
        max: f64,
    },
    /// The duration is positive but shorter than 1 ns.
    #[error("{arg} is {value} s, which rounds to 0 ns; expected at least 1e-9 s")]
    RoundsToZero {
        /// The field.
        arg: Arg,
        /// The value given.
        value: f64,
    },
    /// Both start fields were given.
    #[error("{delay} and {at} are mutually exclusive; give one (or neither: start on receipt)")]
    StartConflict {
        /// The delay field.
        delay: Arg,
        /// The absolute-time field.
        at: Arg,
    },
    /// A sine profile without frequency.
    #[error("{arg} is missing; the sine profile needs a frequency > 0 Hz")]
    FrequencyMissing {
        /// The frequency field.
        arg: Arg,
    },
    /// A frequency for a profile that has none.
    #[error("{arg} is given but the {profile} profile has no frequency; use it only with sine")]
    FrequencyUnused {
        /// The frequency field.
        arg: Arg,
        /// The profile given.
        profile: &'static str,
    },
    /// An impulse longer than [`IMPULSE_MAX_DURATION_NS`].
    #[error("{arg} is {value} s for an impulse; expected at most {max_s} s")]
    ImpulseTooLong {
        /// The duration field.
        arg: Arg,
        /// The value given, s.
        value: f64,
        /// The limit, s.
        max_s: f64,
    },
    /// Both force components are zero.
    #[error("{fx} and {fz} are both 0; expected a non-zero force")]
    ZeroForce {
        /// The x-force field.
        fx: Arg,
        /// The z-force field.
        fz: Arg,
    },
    /// `|F|` above the interlock.
    #[error(
        "force magnitude |F| = {magnitude:.1} N ({fx} {fx_value}, {fz} {fz_value}) exceeds the \
         interlock limit of {limit} N (--interlock-n)"
    )]
    Interlock {
        /// `hypot(fx, fz)`, N.
        magnitude: f64,
        /// The limit, N.
        limit: f64,
        /// The x-force field.
        fx: Arg,
        /// Its value, N.
        fx_value: f64,
        /// The z-force field.
        fz: Arg,
        /// Its value, N.
        fz_value: f64,
    },
    /// The link is not in the URDF.
    #[error("{arg} is {link:?}, which is not a link of the URDF; valid links: {valid}")]
    UnknownLink {
        /// The link field.
        arg: Arg,
        /// The name given.
        link: String,
        /// The model's links, comma-separated.
        valid: String,
    },
    /// The link name does not fit the wire field.
    #[error("{arg}: {source}")]
    LinkName {
        /// The link field.
        arg: Arg,
        /// Why it does not fit.
        source: MsgError,
    },
    /// The point text does not parse.
    #[error("{arg}: {source}")]
    BadPoint {
        /// The point field.
        arg: Arg,
        /// What is wrong.
        source: PointParseError,
    },
    /// `hip` on a link that does not move with the torso.
    #[error(
        "{arg} is hip, the origin of link `{hip}`, which does not move rigidly with link \
         `{link}`; use {link_arg} {hip}, or origin, com or x,z"
    )]
    HipNotOnLink {
        /// The point field.
        arg: Arg,
        /// The link field.
        link_arg: Arg,
        /// The link given.
        link: String,
        /// The hip frame ([`HIP_FRAME`]).
        hip: &'static str,
    },
    /// `com` on a link without mass.
    #[error("{arg} is com, but link `{link}` has no mass in the URDF; use origin or x,z")]
    NoCom {
        /// The point field.
        arg: Arg,
        /// The link given.
        link: String,
    },
    /// Id 0 is reserved for "no disturbance".
    #[error("{arg} is 0; expected >= 1 (0 means \"no disturbance\" on the wire)")]
    ZeroId {
        /// The id field.
        arg: Arg,
    },
    /// The finished sample failed the wire crate's own check (a bug here if it happens).
    #[error("the disturbance sample is invalid: {0}")]
    Invalid(DisturbanceError),
}

fn finite(arg: Arg, value: f64) -> Result<f64, PushError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PushError::NonFinite { arg, value })
    }
}

/// `seconds` (finite, ≥ 0, ≤ [`MAX_TIME_S`]) → ns, rounded to the nearest.
fn time_ns(arg: Arg, seconds: f64) -> Result<u64, PushError> {
    let s = finite(arg, seconds)?;
    if s < 0.0 {
        return Err(PushError::Negative { arg, value: s });
    }
    if s > MAX_TIME_S {
        return Err(PushError::TooLong {
            arg,
            value: s,
            max: MAX_TIME_S,
        });
    }
    // In range: 0 ..= 1e15, exactly representable after rounding.
    Ok((s * 1e9).round() as u64)
}

/// Resolves `point` on `link` (frame index `frame`) to link-frame coordinates `[x, z]` (m).
pub fn resolve_point(
    model: &Model,
    frame: usize,
    point: PointSpec,
    point_arg: Arg,
    link_arg: Arg,
) -> Result<[f64; 2], PushError> {
    let f = &model.frames[frame];
    match point {
        PointSpec::Origin => Ok([0.0, 0.0]),
        PointSpec::Xz(p) => Ok(p),
        PointSpec::Com => {
            if f.inertia.mass > 0.0 {
                Ok([f.inertia.com.x, f.inertia.com.y])
            } else {
                Err(PushError::NoCom {
                    arg: point_arg,
                    link: f.name.clone(),
                })
            }
        }
        PointSpec::Hip => {
            let hip_not_on_link = || PushError::HipNotOnLink {
                arg: point_arg,
                link_arg,
                link: f.name.clone(),
                hip: HIP_FRAME,
            };
            let hip = model
                .frame_id(HIP_FRAME)
                .map(|i| &model.frames[i])
                .ok_or_else(hip_not_on_link)?;
            // Both frames are placed in the body frame of the rigid body they belong to; the
            // hip is expressible in the link frame iff they share the body.
            if hip.body != f.body {
                return Err(hip_not_on_link());
            }
            // p_link = R_link^T (t_hip - t_link), with Se2::rotate(r) = [c r.x + s r.z,
            // -s r.x + c r.z] mapping link → body.
            let d = hip.placement.translation - f.placement.translation;
            let (c, s) = (f.placement.cos, f.placement.sin);
            Ok([c * d.x - s * d.y, s * d.x + c * d.y])
        }
    }
}

/// Validates `spec` against `model` and `limits` and builds the [`Disturbance`] sample
/// (header left zero: the publisher stamps it). `default_id` is used when `spec.id` is `None`;
/// `style` chooses how fields are named in errors.
///
/// Checks, in order: every number finite; at most one of `delay`/`at`; `duration` > 0 (≥ 1 ns,
/// ≤ [`MAX_TIME_S`]); `delay`/`at` in `0..=MAX_TIME_S`; a frequency > 0 exactly for the sine
/// profile; an impulse at most [`IMPULSE_MAX_DURATION_NS`]; a non-zero force with `|F| <=
/// limits.interlock_n`; the link in the URDF (the error lists the valid ones) and fitting the
/// wire field; the point resolvable on the link; `id >= 1`.
pub fn build_disturbance(
    spec: &PushSpec,
    model: &Model,
    limits: &Limits,
    default_id: u32,
    style: Style,
) -> Result<Disturbance, PushError> {
    let arg = |name| Arg { name, style };
    let (fx_arg, fz_arg) = (arg("fx"), arg("fz"));
    let fx = finite(fx_arg, spec.fx)?;
    let fz = finite(fz_arg, spec.fz)?;
    let duration_s = finite(arg("duration"), spec.duration)?;
    if let Some(d) = spec.delay {
        finite(arg("delay"), d)?;
    }
    if let Some(t) = spec.at {
        finite(arg("at"), t)?;
    }
    if let Some(f) = spec.frequency {
        finite(arg("frequency"), f)?;
    }

    let (start, start_ns) = match (spec.delay, spec.at) {
        (Some(_), Some(_)) => {
            return Err(PushError::StartConflict {
                delay: arg("delay"),
                at: arg("at"),
            });
        }
        (None, Some(t)) => (StartMode::AtSimTime, time_ns(arg("at"), t)?),
        (Some(d), None) => (StartMode::AfterReceipt, time_ns(arg("delay"), d)?),
        (None, None) => (StartMode::AfterReceipt, 0),
    };

    if duration_s <= 0.0 {
        return Err(PushError::NotPositive {
            arg: arg("duration"),
            value: duration_s,
            unit: "s",
        });
    }
    let duration_ns = time_ns(arg("duration"), duration_s)?;
    if duration_ns == 0 {
        return Err(PushError::RoundsToZero {
            arg: arg("duration"),
            value: duration_s,
        });
    }

    let frequency_hz = match (spec.profile, spec.frequency) {
        (Profile::Sine, None) => {
            return Err(PushError::FrequencyMissing {
                arg: arg("frequency"),
            });
        }
        (Profile::Sine, Some(f)) if f <= 0.0 => {
            return Err(PushError::NotPositive {
                arg: arg("frequency"),
                value: f,
                unit: "Hz",
            });
        }
        (Profile::Sine, Some(f)) => f,
        (p, Some(_)) => {
            return Err(PushError::FrequencyUnused {
                arg: arg("frequency"),
                profile: p.name(),
            });
        }
        (_, None) => 0.0,
    };
    if spec.profile == Profile::Impulse && duration_ns > IMPULSE_MAX_DURATION_NS {
        return Err(PushError::ImpulseTooLong {
            arg: arg("duration"),
            value: duration_s,
            max_s: IMPULSE_MAX_DURATION_NS as f64 * 1e-9,
        });
    }

    if fx == 0.0 && fz == 0.0 {
        return Err(PushError::ZeroForce {
            fx: fx_arg,
            fz: fz_arg,
        });
    }
    let magnitude = fx.hypot(fz);
    if magnitude > limits.interlock_n {
        return Err(PushError::Interlock {
            magnitude,
            limit: limits.interlock_n,
            fx: fx_arg,
            fx_value: fx,
            fz: fz_arg,
            fz_value: fz,
        });
    }

    let link_arg = arg("link");
    let frame = model
        .frame_id(&spec.link)
        .ok_or_else(|| PushError::UnknownLink {
            arg: link_arg,
            link: spec.link.clone(),
            valid: model
                .frames
                .iter()
                .map(|f| f.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    let mut d = Disturbance::default();
    d.set_link_name(&spec.link)
        .map_err(|source| PushError::LinkName {
            arg: link_arg,
            source,
        })?;

    let point_arg = arg("point");
    let point_spec: PointSpec = spec.point.parse().map_err(|source| PushError::BadPoint {
        arg: point_arg,
        source,
    })?;
    let point = resolve_point(model, frame, point_spec, point_arg, link_arg)?;

    let id = spec.id.unwrap_or(default_id);
    if id == 0 {
        return Err(PushError::ZeroId { arg: arg("id") });
    }

    d.id = id;
    d.profile = spec.profile.wire().into();
    d.point = point;
    d.force = [fx, fz];
    d.start = start.into();
    d.start_ns = start_ns;
    d.duration_ns = duration_ns;
    d.frequency_hz = frequency_hz;
    d.validate().map_err(PushError::Invalid)?;
    Ok(d)
}

/// One JSON line describing a sent request: `{"seq", "sim_time_ns", "id", "link", "point",
/// "force", "profile", "start", "start_ns", "duration_ns", "frequency_hz"}`.
pub fn describe(d: &Disturbance) -> serde_json::Value {
    let profile = match d.profile_kind() {
        Ok(DisturbanceProfile::Step) => "step",
        Ok(DisturbanceProfile::Ramp) => "ramp",
        Ok(DisturbanceProfile::Sine) => "sine",
        Ok(DisturbanceProfile::Impulse) => "impulse",
        Err(_) => "unknown",
    };
    let start = match d.start_mode() {
        Ok(StartMode::AtSimTime) => "at_sim_time",
        Ok(StartMode::AfterReceipt) => "after_receipt",
        Err(_) => "unknown",
    };
    serde_json::json!({
        "seq": d.header.seq,
        "sim_time_ns": d.header.sim_time_ns,
        "id": d.id,
        "link": d.link_name().unwrap_or(""),
        "point": d.point,
        "force": d.force,
        "profile": profile,
        "start": start,
        "start_ns": d.start_ns,
        "duration_ns": d.duration_ns,
        "frequency_hz": d.frequency_hz,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use aerobot_model::{LoadOptions, model_from_str};

    fn model() -> Model {
        use aerobot_test_support::urdf;
        model_from_str(urdf::TEXT, urdf::PATH, &LoadOptions::default()).unwrap()
    }

    fn spec() -> PushSpec {
        PushSpec {
            link: "torso".to_owned(),
            point: "hip".to_owned(),
            fx: 300.0,
            fz: 0.0,
            duration: 0.2,
            delay: None,
            at: None,
            profile: Profile::Step,
            frequency: None,
            id: None,
        }
    }

    fn build(s: &PushSpec) -> Result<Disturbance, PushError> {
        build_disturbance(s, &model(), &Limits::default(), 1, Style::Cli)
    }

    /// The error message of building `s` (which must fail).
    fn err(s: &PushSpec) -> String {
        build(s).unwrap_err().to_string()
    }

    #[test]
    fn a_valid_push_becomes_the_expected_sample() {
        let d = build(&spec()).unwrap();
        assert_eq!(d.link_name(), Ok("torso"));
        assert_eq!(d.id, 1);
        assert_eq!(d.point, [0.0, 0.0]);
        assert_eq!(d.force, [300.0, 0.0]);
        assert_eq!(d.profile_kind(), Ok(DisturbanceProfile::Step));
        assert_eq!(d.start_mode(), Ok(StartMode::AfterReceipt));
        assert_eq!((d.start_ns, d.duration_ns), (0, 200_000_000));
        assert_eq!(d.frequency_hz, 0.0);
        assert_eq!(d.header, aerobot_msgs::Header::default());

        let mut s = spec();
        s.at = Some(2.5);
        s.fz = -40.0;
        s.profile = Profile::Sine;
        s.frequency = Some(2.0);
        s.id = Some(42);
        let d = build(&s).unwrap();
        assert_eq!(d.start_mode(), Ok(StartMode::AtSimTime));
        assert_eq!(d.start_ns, 2_500_000_000);
        assert_eq!(d.force, [300.0, -40.0]);
        assert_eq!((d.frequency_hz, d.id), (2.0, 42));

        let mut s = spec();
        s.delay = Some(1.0);
        s.profile = Profile::Impulse;
        s.duration = 0.05;
        let d = build(&s).unwrap();
        assert_eq!(d.start_mode(), Ok(StartMode::AfterReceipt));
        assert_eq!(
            (d.start_ns, d.duration_ns),
            (1_000_000_000, IMPULSE_MAX_DURATION_NS)
        );
    }

    #[test]
    fn non_finite_numbers_are_rejected_naming_the_argument() {
        type Mutation = fn(&mut PushSpec);
        let cases: [(Mutation, &str); 7] = [
            (|s| s.fx = f64::NAN, "--fx is NaN; expected a finite number"),
            (
                |s| s.fz = f64::INFINITY,
                "--fz is inf; expected a finite number",
            ),
            (
                |s| s.duration = f64::NAN,
                "--duration is NaN; expected a finite number",
            ),
            (
                |s| s.delay = Some(f64::INFINITY),
                "--delay is inf; expected a finite number",
            ),
            (
                |s| s.at = Some(f64::NEG_INFINITY),
                "--at is -inf; expected a finite number",
            ),
            (
                |s| {
                    s.profile = Profile::Sine;
                    s.frequency = Some(f64::NAN);
                },
                "--frequency is NaN; expected a finite number",
            ),
            (
                |s| s.id = Some(0),
                "--id is 0; expected >= 1 (0 means \"no disturbance\" on the wire)",
            ),
        ];
        for (mutate, expected) in cases {
            let mut s = spec();
            mutate(&mut s);
            assert_eq!(err(&s), expected);
        }
    }

    #[test]
    fn times_are_checked() {
        let mut s = spec();
        s.duration = 0.0;
        assert_eq!(err(&s), "--duration is 0 s; expected > 0");
        s.duration = -0.1;
        assert_eq!(err(&s), "--duration is -0.1 s; expected > 0");
        s.duration = 1e-12;
        assert_eq!(
            err(&s),
            "--duration is 0.000000000001 s, which rounds to 0 ns; expected at least 1e-9 s"
        );
        s.duration = 2e6;
        assert_eq!(
            err(&s),
            "--duration is 2000000 s; expected at most 1000000 s"
        );

        let mut s = spec();
        s.delay = Some(-1.0);
        assert_eq!(err(&s), "--delay is -1 s; expected >= 0");
        let mut s = spec();
        s.at = Some(1e7);
        assert_eq!(err(&s), "--at is 10000000 s; expected at most 1000000 s");
        let mut s = spec();
        s.delay = Some(1.0);
        s.at = Some(2.0);
        assert_eq!(
            err(&s),
            "--delay and --at are mutually exclusive; give one (or neither: start on receipt)"
        );
    }

    #[test]
    fn profile_rules_are_checked() {
        let mut s = spec();
        s.profile = Profile::Sine;
        assert_eq!(
            err(&s),
            "--frequency is missing; the sine profile needs a frequency > 0 Hz"
        );
        s.frequency = Some(0.0);
        assert_eq!(err(&s), "--frequency is 0 Hz; expected > 0");
        s.frequency = Some(-2.0);
        assert_eq!(err(&s), "--frequency is -2 Hz; expected > 0");

        let mut s = spec();
        s.frequency = Some(2.0);
        assert_eq!(
            err(&s),
            "--frequency is given but the step profile has no frequency; use it only with sine"
        );
        s.profile = Profile::Ramp;
        assert!(err(&s).contains("the ramp profile has no frequency"));

        let mut s = spec();
        s.profile = Profile::Impulse;
        s.duration = 0.06;
        assert_eq!(
            err(&s),
            "--duration is 0.06 s for an impulse; expected at most 0.05 s"
        );
    }

    #[test]
    fn force_is_checked_against_zero_and_the_interlock() {
        let mut s = spec();
        s.fx = 0.0;
        assert_eq!(
            err(&s),
            "--fx and --fz are both 0; expected a non-zero force"
        );
        s.fx = 800.0;
        s.fz = 600.0;
        // Exactly at the limit is accepted.
        assert!(build(&s).is_ok(), "|F| = 1000 N == limit");
        s.fz = 601.0;
        let msg = err(&s);
        assert!(
            msg.starts_with("force magnitude |F| = 1000.6")
                && msg.ends_with(
                    "N (--fx 800, --fz 601) exceeds the interlock limit of 1000 N (--interlock-n)"
                ),
            "{msg}"
        );
        let raised = Limits::new(2000.0).unwrap();
        assert!(build_disturbance(&s, &model(), &raised, 1, Style::Cli).is_ok());

        assert_eq!(
            Limits::new(f64::NAN).unwrap_err().to_string(),
            "--interlock-n is NaN; expected a finite number"
        );
        assert_eq!(
            Limits::new(0.0).unwrap_err().to_string(),
            "--interlock-n is 0 N; expected > 0"
        );
    }

    #[test]
    fn links_must_exist_in_the_urdf() {
        let mut s = spec();
        s.link = "tors".to_owned();
        assert_eq!(
            err(&s),
            "--link is \"tors\", which is not a link of the URDF; valid links: shank, \
             drive_wheel, stabiliser, castor, thigh, torso, head, left_arm, right_arm"
        );
        // A URDF link too long for the wire field.
        let mut m = model();
        let long = "l".repeat(40);
        m.frames[5].name.clone_from(&long);
        let mut s = spec();
        s.link = long;
        s.point = "origin".to_owned();
        assert_eq!(
            build_disturbance(&s, &m, &Limits::default(), 1, Style::Cli)
                .unwrap_err()
                .to_string(),
            "--link: link name is 40 bytes long; expected at most 32 bytes"
        );
    }

    #[test]
    fn points_are_parsed_and_resolved_on_the_link() {
        let m = model();
        let at = |link: &str, point: &str| {
            let mut s = spec();
            s.link = link.to_owned();
            s.point = point.to_owned();
            build_disturbance(&s, &m, &Limits::default(), 1, Style::Cli).map(|d| d.point)
        };
        assert_eq!(at("torso", "hip"), Ok([0.0, 0.0]));
        assert_eq!(at("thigh", "origin"), Ok([0.0, 0.0]));
        assert_eq!(at("torso", "0.05,-0.3"), Ok([0.05, -0.3]));
        assert_eq!(at("torso", " 0.1 , 2 "), Ok([0.1, 2.0]));
        // The torso's inertial origin in launch/aerobot.urdf is (0, 0, 0.22).
        let com = at("torso", "com").unwrap();
        assert!(
            (com[0]).abs() < 1e-12 && (com[1] - 0.22).abs() < 1e-12,
            "{com:?}"
        );

        // The head is welded to the torso (fixed joint `neck`): the hip is a fixed point of
        // the head frame, and mapping it back gives the torso origin.
        let p = at("head", "hip").unwrap();
        let head = &m.frames[m.frame_id("head").unwrap()];
        let torso = &m.frames[m.frame_id("torso").unwrap()];
        assert_eq!(head.body, torso.body);
        let back = head.placement.act(nalgebra::Vector2::new(p[0], p[1]));
        assert!((back - torso.placement.translation).norm() < 1e-12, "{p:?}");
        assert!(p[1] < 0.0, "the hip is below the head: {p:?}");

        assert_eq!(
            at("thigh", "hip").unwrap_err().to_string(),
            "--point is hip, the origin of link `torso`, which does not move rigidly with link \
             `thigh`; use --link torso, or origin, com or x,z"
        );
        for (bad, reason) in [
            (
                "abc",
                "not a known name and not two comma-separated numbers",
            ),
            (
                "1,2,3",
                "not a known name and not two comma-separated numbers",
            ),
            ("1,x", "z is not a number"),
            ("y,1", "x is not a number"),
            ("nan,0", "coordinates must be finite"),
            ("0,inf", "coordinates must be finite"),
            (
                "HIP",
                "not a known name and not two comma-separated numbers",
            ),
        ] {
            assert_eq!(
                at("torso", bad).unwrap_err().to_string(),
                format!(
                    "--point: {bad:?} is not a point: {reason}; expected hip, origin, com or \
                     x,z in metres (e.g. 0.05,0.3)"
                )
            );
        }

        let mut massless = model();
        let i = massless.frame_id("torso").unwrap();
        massless.frames[i].inertia.mass = 0.0;
        let mut s = spec();
        s.point = "com".to_owned();
        assert_eq!(
            build_disturbance(&s, &massless, &Limits::default(), 1, Style::Cli)
                .unwrap_err()
                .to_string(),
            "--point is com, but link `torso` has no mass in the URDF; use origin or x,z"
        );
    }

    #[test]
    fn schedule_style_names_fields() {
        let mut s = spec();
        s.fx = f64::NAN;
        assert_eq!(
            build_disturbance(&s, &model(), &Limits::default(), 3, Style::Toml)
                .unwrap_err()
                .to_string(),
            "field `fx` is NaN; expected a finite number"
        );
        let d = build_disturbance(&spec(), &model(), &Limits::default(), 3, Style::Toml).unwrap();
        assert_eq!(d.id, 3, "default id");
    }

    #[test]
    fn describe_prints_what_is_sent() {
        let mut d = build(&spec()).unwrap();
        d.header.seq = 4;
        let j = describe(&d);
        assert_eq!(j["link"], "torso");
        assert_eq!(j["force"], serde_json::json!([300.0, 0.0]));
        assert_eq!(j["profile"], "step");
        assert_eq!(j["start"], "after_receipt");
        assert_eq!(j["duration_ns"], 200_000_000u64);
        assert_eq!(j["seq"], 4);
    }
}
