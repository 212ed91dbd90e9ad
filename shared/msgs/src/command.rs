use iceoryx2::prelude::ZeroCopySend;

use crate::{EnumValueError, Header, NU};

/// What the controller is doing; travels as `u32` in [`ActuatorCommand::mode`] and
/// [`crate::ControllerStatus::mode`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControlMode {
    /// Hold the current posture.
    #[default]
    Hold = 0,
    /// Track a target posture / trajectory.
    TrackTo = 1,
    /// Track a centre-of-mass reference.
    TrackCom = 2,
    /// Fallback (safe) controller, e.g. after a QP failure.
    Fallback = 3,
}

impl ControlMode {
    /// All modes, in discriminant order.
    pub const ALL: [ControlMode; 4] = [Self::Hold, Self::TrackTo, Self::TrackCom, Self::Fallback];
}

impl From<ControlMode> for u32 {
    fn from(m: ControlMode) -> u32 {
        m as u32
    }
}

impl TryFrom<u32> for ControlMode {
    type Error = EnumValueError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Self::Hold),
            1 => Ok(Self::TrackTo),
            2 => Ok(Self::TrackCom),
            3 => Ok(Self::Fallback),
            _ => Err(EnumValueError {
                enum_name: "ControlMode",
                value,
                max: 3,
            }),
        }
    }
}

/// Published by the controller in answer to each [`crate::StateEstimate`]. 88 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::ActuatorCommand")]
pub struct ActuatorCommand {
    /// Common header; `source_seq` = seq of the *sensor sample* the command ultimately answers
    /// (the estimator forwards it), so physics can match command to tick.
    pub header: Header,
    /// Desired joint torques, `[NU]` in actuated order, N·m (physics saturates them).
    pub tau: [f64; NU],
    /// [`ControlMode`] as `u32`.
    pub mode: u32,
    /// Reserved command flags (keep zero).
    pub flags: u32,
}

impl ActuatorCommand {
    /// Decoded [`ActuatorCommand::mode`].
    pub fn control_mode(&self) -> Result<ControlMode, EnumValueError> {
        ControlMode::try_from(self.mode)
    }
}
