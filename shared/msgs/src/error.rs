use thiserror::Error;

/// Failure of the link-name helpers [`crate::Disturbance::link_name`] and
/// [`crate::Disturbance::set_link_name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum MsgError {
    /// `link` is empty (first byte NUL / empty string given); expected a URDF link name.
    #[error("link name is empty; expected a URDF link name of 1..={max} bytes")]
    LinkNameEmpty {
        /// Capacity of the field, bytes.
        max: usize,
    },
    /// The name does not fit the fixed-size `link` field.
    #[error("link name is {len} bytes long; expected at most {max} bytes")]
    LinkNameTooLong {
        /// Length of the given name, bytes.
        len: usize,
        /// Capacity of the field, bytes.
        max: usize,
    },
    /// The stored bytes are not UTF-8.
    #[error("link name is not valid UTF-8 (valid up to byte {valid_up_to})")]
    LinkNameNotUtf8 {
        /// Number of leading bytes that are valid UTF-8.
        valid_up_to: usize,
    },
    /// The given name contains a NUL byte (it would be truncated on the wire).
    #[error("link name contains a NUL byte at {position}; expected no NUL bytes")]
    LinkNameContainsNul {
        /// Byte position of the first NUL.
        position: usize,
    },
    /// The stored field has non-NUL bytes after the terminating NUL (not NUL-padded).
    #[error("link field has a non-NUL byte at {position} after the terminating NUL")]
    LinkNameNotNulPadded {
        /// Byte position of the first non-NUL byte after the terminator.
        position: usize,
    },
}

/// A `u32` on the wire does not name a variant of the enum it encodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("{value} is not a valid {enum_name}; expected 0..={max}")]
pub struct EnumValueError {
    /// Name of the enum, e.g. `"ControlMode"`.
    pub enum_name: &'static str,
    /// The offending value.
    pub value: u32,
    /// Largest valid discriminant.
    pub max: u32,
}

/// Failure of [`crate::Disturbance::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum DisturbanceError {
    /// The `link` field is invalid.
    #[error("disturbance field `link`: {0}")]
    Link(MsgError),
    /// `profile` or `start` holds an unknown value.
    #[error("disturbance field `{field}`: {source}")]
    Enum {
        /// `"profile"` or `"start"`.
        field: &'static str,
        /// What is wrong with it.
        source: EnumValueError,
    },
    /// A float field is NaN or infinite.
    #[error("disturbance field `{field}` is {value}; expected a finite number")]
    NonFinite {
        /// Field name, e.g. `"force[0]"`.
        field: &'static str,
        /// The value found.
        value: f64,
    },
    /// `duration_ns` is zero: the disturbance would never act.
    #[error("disturbance field `duration_ns` is 0; expected > 0")]
    ZeroDuration,
    /// An `Impulse` lasts longer than [`crate::IMPULSE_MAX_DURATION_NS`].
    #[error(
        "disturbance field `duration_ns` is {duration_ns} for an Impulse; expected <= {max_ns}"
    )]
    ImpulseTooLong {
        /// Given duration, ns.
        duration_ns: u64,
        /// Limit, ns.
        max_ns: u64,
    },
    /// `frequency_hz` is not > 0 for a `Sine` (or negative for another profile).
    #[error(
        "disturbance field `frequency_hz` is {frequency_hz}; expected > 0 for Sine, >= 0 otherwise"
    )]
    BadFrequency {
        /// Given frequency, Hz.
        frequency_hz: f64,
    },
}
