use iceoryx2::prelude::ZeroCopySend;

use crate::{EnumValueError, Header};

/// Which Aerobot process sent a [`Heartbeat`]; travels as `u32`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ProcessId {
    /// Physics simulation.
    Physics = 0,
    /// State estimator.
    Estimator = 1,
    /// Whole-body controller.
    Controller = 2,
    /// Motion planner.
    Planner = 3,
    /// Recorder.
    Recorder = 4,
    /// Disturbance injector.
    Disturb = 5,
}

impl ProcessId {
    /// All process ids, in discriminant order.
    pub const ALL: [ProcessId; 6] = [
        Self::Physics,
        Self::Estimator,
        Self::Controller,
        Self::Planner,
        Self::Recorder,
        Self::Disturb,
    ];
}

impl From<ProcessId> for u32 {
    fn from(p: ProcessId) -> u32 {
        p as u32
    }
}

impl TryFrom<u32> for ProcessId {
    type Error = EnumValueError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        Self::ALL
            .get(value as usize)
            .copied()
            .ok_or(EnumValueError {
                enum_name: "ProcessId",
                value,
                max: 5,
            })
    }
}

/// Life-cycle state carried in [`Heartbeat::state`]; travels as `u32`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ProcessState {
    /// Started, not yet in its main loop.
    #[default]
    Starting = 0,
    /// In its main loop, healthy.
    Running = 1,
    /// In its main loop but degraded (e.g. fallback, missing inputs).
    Degraded = 2,
    /// Leaving its main loop (stop requested).
    Stopping = 3,
}

impl From<ProcessState> for u32 {
    fn from(s: ProcessState) -> u32 {
        s as u32
    }
}

impl TryFrom<u32> for ProcessState {
    type Error = EnumValueError;
    fn try_from(value: u32) -> Result<Self, Self::Error> {
        match value {
            0 => Ok(Self::Starting),
            1 => Ok(Self::Running),
            2 => Ok(Self::Degraded),
            3 => Ok(Self::Stopping),
            _ => Err(EnumValueError {
                enum_name: "ProcessState",
                value,
                max: 3,
            }),
        }
    }
}

/// Periodic liveness message for the watchdog. 40 bytes (two `u32` fill the 8-byte alignment,
/// so no padding field is needed). `header.source_seq` is 0, except in the recorder's: the
/// number of drain requests (`SIGUSR1` from the launcher) it has answered.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::Heartbeat")]
pub struct Heartbeat {
    /// Common header (`seq` counts heartbeats).
    pub header: Header,
    /// [`ProcessId`] as `u32`.
    pub process: u32,
    /// [`ProcessState`] as `u32`.
    pub state: u32,
}
