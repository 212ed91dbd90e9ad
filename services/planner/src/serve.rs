//! The iceoryx2 adapter: plan requests in, plans out, one at a time.

use aerobot_msgs::{Plan, PlanRequest, PlanStatus, WireMessage};
use aerobot_nodes::planner::{PlanDetails, Planner};
use aerobot_process::monotonic_ns;
use aerobot_transport::{PubSubQos, PublishError, Publisher, Subscriber, WaitError, WaitStrategy};
use std::time::Duration;

/// The QoS of every topic of the stack (all processes must agree on it).
pub fn qos() -> PubSubQos {
    PubSubQos::stack()
}

/// Why serving stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// Waiting for a request failed (not a stop request: that is [`ServeOutcome::Stopped`]).
    #[error(transparent)]
    Receive(WaitError),
    /// Publishing a plan failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
}

/// What one [`PlanServer::serve_one`] call did.
#[derive(Debug, Clone, PartialEq)]
pub enum ServeOutcome {
    /// A request was answered with this plan (as published, before the transport's
    /// `wall_ns` stamp).
    Answered(Box<(Plan, PlanDetails)>),
    /// No request within the timeout.
    Idle,
    /// SIGINT/SIGTERM: leave the loop and exit 0.
    Stopped,
}

/// The planner with the plan topic's sequence counter.
#[derive(Debug)]
pub struct PlanServer {
    planner: Planner,
    seq: u64,
    failed: u64,
}

impl PlanServer {
    /// Wraps `planner`; the first plan published gets `header.seq = 1`.
    pub fn new(planner: Planner) -> Self {
        PlanServer {
            planner,
            seq: 0,
            failed: 0,
        }
    }

    /// The planner.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// Plans answered so far.
    pub fn answered(&self) -> u64 {
        self.seq
    }

    /// Answers whose status was not `Ok`.
    pub fn failed(&self) -> u64 {
        self.failed
    }

    /// Plans `request` and stamps the reply: `header.seq` (own counter), `sim_time_ns` (the
    /// request's), `source_seq` (the request's seq), `wall_ns` (now) and `solve_time_ns`
    /// (wall time of the planning call).
    pub fn answer(&mut self, request: &PlanRequest) -> (Plan, PlanDetails) {
        let (mut plan, details) = crate::plan_timed(&mut self.planner, request);
        self.seq += 1;
        let h = plan.header_mut();
        h.seq = self.seq;
        h.sim_time_ns = request.header.sim_time_ns;
        h.wall_ns = monotonic_ns();
        if plan.status != u32::from(PlanStatus::Ok) {
            self.failed += 1;
        }
        (plan, details)
    }

    /// Waits up to `timeout` for one request, plans it, publishes the plan (whatever its
    /// status: a failed request gets its typed reply) and logs request and result.
    pub fn serve_one(
        &mut self,
        requests: &mut Subscriber<PlanRequest>,
        plans: &mut Publisher<Plan>,
        timeout: Duration,
        strategy: WaitStrategy,
    ) -> Result<ServeOutcome, ServeError> {
        let request = match requests.wait_for(timeout, strategy) {
            Ok(Some(r)) => r,
            Ok(None) => return Ok(ServeOutcome::Idle),
            Err(WaitError::Interrupted) => return Ok(ServeOutcome::Stopped),
            Err(e) => return Err(ServeError::Receive(e)),
        };
        tracing::info!(
            "plan request id {} (seq {}, sim {} ns): {}",
            request.id,
            request.header.seq,
            request.header.sim_time_ns,
            describe_request(&request)
        );
        let (plan, details) = self.answer(&request);
        plans.publish(&plan)?;
        let line = summary(&plan, &details);
        if plan.status == u32::from(PlanStatus::Ok) {
            tracing::info!("plan id {}: {line}", plan.id);
        } else {
            tracing::warn!("plan id {}: {line}", plan.id);
        }
        Ok(ServeOutcome::Answered(Box::new((plan, details))))
    }
}

/// `method target [height] [profile]` of a request, with unknown enum values shown as numbers.
pub fn describe_request(r: &PlanRequest) -> String {
    use aerobot_msgs::{MotionMethod, MotionTarget, ProfileName};
    let target = match MotionTarget::try_from(r.target) {
        Ok(MotionTarget::Height) => format!("height {} m", r.height),
        Ok(t) => format!("{t:?}").to_lowercase(),
        Err(_) => format!("target #{}", r.target),
    };
    let method = match MotionMethod::try_from(r.method) {
        Ok(MotionMethod::To) => "to".to_string(),
        Ok(MotionMethod::Tsid) => "tsid".to_string(),
        Ok(MotionMethod::TsidImproved) => "tsid-improved".to_string(),
        Err(_) => format!("method #{}", r.method),
    };
    let profile = match MotionMethod::try_from(r.method) {
        Ok(MotionMethod::To) => String::new(),
        _ => match ProfileName::try_from(r.profile) {
            Ok(p) => format!(", {} profile", format!("{p:?}").to_lowercase()),
            Err(_) => format!(", profile #{}", r.profile),
        },
    };
    format!("{method} to {target}{profile}")
}

/// One line: status, solve time, iterations, objective, worst ratio and its parts, or the
/// failure message.
pub fn summary(plan: &Plan, details: &PlanDetails) -> String {
    let status = PlanStatus::try_from(plan.status)
        .map(|s| format!("{s:?}"))
        .unwrap_or_else(|_| format!("status #{}", plan.status));
    let ms = plan.solve_time_ns as f64 * 1e-6;
    if plan.status != u32::from(PlanStatus::Ok) {
        return format!("{status} after {ms:.1} ms: {}", plan.message());
    }
    let kind = aerobot_msgs::PlanKind::try_from(plan.kind)
        .map(|k| format!("{k:?}").to_lowercase())
        .unwrap_or_else(|_| format!("kind #{}", plan.kind));
    let hip = details
        .target_hip_height
        .map(|h| format!(", target hip {h:.3} m"))
        .unwrap_or_default();
    let ratios: Vec<String> = details
        .ratios
        .iter()
        .map(|(name, v)| format!("{name} {v:.3}"))
        .collect();
    format!(
        "{status}: {kind} plan of {:.2} s in {ms:.1} ms, {} iterations (final pose {}), \
         objective {:.4e}, worst ratio {:.3} ({}){hip}",
        plan.duration,
        plan.iterations,
        details.final_pose_iterations,
        plan.objective,
        plan.worst_ratio,
        ratios.join(", ")
    )
}
