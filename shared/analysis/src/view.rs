//! [`RecordingView`]: borrowed slices of a recording's samples.

use aerobot_msgs::{
    ControllerStatus, MotionCommand, Plan, PlanRequest, SensorSample, StateEstimate,
};

/// The samples of one run that the analysis reads, per topic, each in publication order (the
/// order a recording holds them in). Only `sensor` and `estimate` must be non-empty; a run
/// without motions has empty `motion`, `plan_request` and `plan`.
#[derive(Debug, Clone, Copy, Default)]
pub struct RecordingView<'a> {
    /// `aerobot/sensor`: physics, one per 1 ms tick.
    pub sensor: &'a [SensorSample],
    /// `aerobot/estimate`: estimator, one per sensor sample.
    pub estimate: &'a [StateEstimate],
    /// `aerobot/controller_status`: one per controller tick.
    pub controller_status: &'a [ControllerStatus],
    /// `aerobot/motion`: the motions asked for (`aerobot-ctl`).
    pub motion: &'a [MotionCommand],
    /// `aerobot/plan_request`: controller → planner.
    pub plan_request: &'a [PlanRequest],
    /// `aerobot/plan`: planner → controller.
    pub plan: &'a [Plan],
}
