//! `aerobot-bridge`: the stack seen and commanded from other hosts, over Zenoh.
//!
//! * Out: chosen topics ([`forward::FORWARDABLE`]; default estimate, controller status,
//!   heartbeat; `aerobot-launch` adds the run's events) to `aerobot/<instance>/<topic>` at
//!   `--rate-hz` (default 100; ≥ 1000 forwards every sample), from polled subscribers: the
//!   bridge is its own process, and the 1 kHz loop's publishers do not notify it.
//! * In: remote requests, as Zenoh queries on `aerobot/<instance>/cmd/disturbance` and
//!   `…/cmd/motion` (the JSON of `aerobot_requests::remote::Envelope`, sent by `aerobot-disturb
//!   --remote` / `aerobot-ctl --remote`), checked by the [`gate::Gate`] (the local tools'
//!   validation, the type enabled, a rate limit, once per `(origin, seq)`, the lockstep rule),
//!   published into the stack, logged with their origin and answered `accepted: …` or
//!   `rejected: …`.
//! * At the end (SIGINT/SIGTERM), one JSON summary line: per key the puts, the accepted
//!   requests and the rejections per reason; also written to `--summary FILE`.

pub mod forward;
pub mod gate;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use aerobot_msgs::{Disturbance, MotionCommand, topics};
use aerobot_remote::ZenohSettings;
use aerobot_requests::Limits;
use aerobot_requests::remote::{MOTION_KEY, PUSH_KEY};
use aerobot_transport::{PubSubQos, Transport, TransportConfig};
use clap::Parser;
use zenoh::Wait;

use forward::Forward;
use gate::{Accepted, Clock, Gate, GateSettings, Kind};

/// iceoryx2 node name of the bridge.
pub const NODE_NAME: &str = "bridge";
/// Most queries handled per cycle (the rest wait for the next cycle; a flood is bounded).
pub const MAX_QUERIES_PER_CYCLE: usize = 64;

/// Forward stack topics to Zenoh and remote requests into the stack.
#[derive(Debug, Parser)]
#[command(name = "aerobot-bridge", version)]
pub struct Args {
    /// Instance name: the `<instance>` of the keys (normally the scenario's name).
    #[arg(long)]
    pub instance: String,
    /// Zenoh JSON5 configuration file (mode, endpoints, …); the flags below go on top.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode: peer, client or router.
    #[arg(long)]
    pub mode: Option<String>,
    /// Endpoint to listen on (repeatable), e.g. tcp/0.0.0.0:7447.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoint to connect to (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Topics to forward, comma-separated (estimate, controller_status, heartbeat, sensor,
    /// events: the lines of `--events`).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "estimate,controller_status,heartbeat"
    )]
    pub topics: Vec<String>,
    /// Forwarding rate, Hz (the newest sample each 1/rate s; >= 1000: every sample).
    #[arg(long, default_value_t = 100.0)]
    pub rate_hz: f64,
    /// Request types taken, comma-separated (disturbance, motion); `none` for none.
    #[arg(long, value_delimiter = ',', default_value = "disturbance,motion")]
    pub accept: Vec<String>,
    /// Remote requests per second (both types), and the burst.
    #[arg(long, default_value_t = 20.0)]
    pub max_requests_per_s: f64,
    /// The stack's clock (lockstep: remote requests must give an absolute `at`).
    #[arg(long, value_enum, default_value_t = Clock::Realtime)]
    pub clock: Clock,
    /// Force interlock of remote pushes, N (as aerobot-disturb's --interlock-n).
    #[arg(long, default_value_t = aerobot_requests::DEFAULT_INTERLOCK_N)]
    pub interlock_n: f64,
    /// Robot description (the links a push may name).
    #[arg(long, default_value = aerobot_process::DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// The launcher's events file (`<run>/events.jsonl`), forwarded as topic `events`.
    #[arg(long, value_name = "FILE")]
    pub events: Option<PathBuf>,
    /// File created once the bridge is ready (the launcher waits for it).
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// Also write the final summary here.
    #[arg(long)]
    pub summary: Option<PathBuf>,
}

/// Why the bridge stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A flag is out of range.
    #[error("--{flag} = {value}: expected {expected}")]
    Arg {
        /// Flag.
        flag: &'static str,
        /// Value.
        value: String,
        /// Expectation.
        expected: &'static str,
    },
    /// The URDF.
    #[error(transparent)]
    Model(#[from] aerobot_process::LoadModelError),
    /// The interlock.
    #[error(transparent)]
    Limits(#[from] aerobot_requests::PushError),
    /// Zenoh.
    #[error(transparent)]
    Remote(#[from] aerobot_remote::RemoteError),
    /// A Zenoh declaration.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// iceoryx2.
    #[error(transparent)]
    Open(#[from] aerobot_transport::OpenError),
    /// A stack publisher.
    #[error(transparent)]
    Publisher(#[from] aerobot_transport::PublisherError),
    /// A forwarded topic.
    #[error(transparent)]
    Forward(#[from] forward::ForwardError),
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

fn accept_flags(accept: &[String]) -> Result<(bool, bool), BridgeError> {
    let (mut d, mut m) = (false, false);
    for a in accept {
        match a.as_str() {
            "disturbance" => d = true,
            "motion" => m = true,
            "none" | "" => {}
            other => {
                return Err(BridgeError::Arg {
                    flag: "accept",
                    value: other.to_string(),
                    expected: "disturbance, motion or none",
                });
            }
        }
    }
    Ok((d, m))
}

/// Runs the bridge until SIGINT/SIGTERM; returns the summary line.
pub fn run(args: &Args) -> Result<String, BridgeError> {
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1000.0) {
        return Err(BridgeError::Arg {
            flag: "rate-hz",
            value: args.rate_hz.to_string(),
            expected: "a rate in (0, 1000] Hz",
        });
    }
    if !(args.max_requests_per_s.is_finite() && args.max_requests_per_s >= 1.0) {
        return Err(BridgeError::Arg {
            flag: "max-requests-per-s",
            value: args.max_requests_per_s.to_string(),
            expected: "a finite rate >= 1",
        });
    }
    let (accept_disturbance, accept_motion) = accept_flags(&args.accept)?;
    let limits = Limits::new(args.interlock_n)?;
    let (model, _) = aerobot_process::load_aerobot(&args.urdf)?;
    let mut gate = Gate::new(
        GateSettings {
            accept_disturbance,
            accept_motion,
            clock: args.clock,
            limits,
            max_per_s: args.max_requests_per_s,
        },
        model,
    );

    let settings = ZenohSettings {
        config_file: args.zenoh_config.clone(),
        mode: args.mode.clone(),
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        multicast_scouting: false,
    };
    let session = settings.open()?;
    let transport = Transport::open(&TransportConfig::new(NODE_NAME))?;
    let mut out: Vec<Box<dyn Forward>> = Vec::new();
    for t in &args.topics {
        out.push(forward::open(
            &transport,
            &session,
            &args.instance,
            t,
            args.events.as_deref(),
        )?);
    }
    let mut disturbance = if accept_disturbance {
        Some(transport.publisher::<Disturbance>(topics::DISTURBANCE, &PubSubQos::stack())?)
    } else {
        None
    };
    let mut motion = if accept_motion {
        Some(transport.publisher::<MotionCommand>(topics::MOTION, &PubSubQos::stack())?)
    } else {
        None
    };
    let queryable = |suffix: &str| {
        session
            .declare_queryable(aerobot_remote::key(&args.instance, suffix))
            .wait()
            .map_err(|e| BridgeError::Zenoh(e.to_string()))
    };
    // Declared even for a disabled type, so a sender hears "disabled" instead of nothing.
    let queries = [
        (Kind::Disturbance, queryable(PUSH_KEY)?),
        (Kind::Motion, queryable(MOTION_KEY)?),
    ];
    if let Some(f) = &args.ready_file {
        std::fs::write(f, b"").map_err(|source| BridgeError::Io {
            path: f.clone(),
            source,
        })?;
    }
    tracing::info!(
        instance = %args.instance,
        topics = ?args.topics,
        rate_hz = args.rate_hz,
        accept = ?args.accept,
        "bridge ready"
    );

    let period = Duration::from_secs_f64(1.0 / args.rate_hz);
    let every = args.rate_hz >= 1000.0;
    let mut sim_now_ns = 0u64;
    // Answers that could not be sent (the sender's session went away first).
    let mut undelivered = 0u64;
    let mut next = Instant::now();
    loop {
        next += period;
        if transport
            .wait(next.saturating_duration_since(Instant::now()))
            .is_err()
        {
            break;
        }
        for f in &mut out {
            if let Some(t) = f.pump(every) {
                sim_now_ns = sim_now_ns.max(t);
            }
        }
        for (kind, q) in &queries {
            for _ in 0..MAX_QUERIES_PER_CYCLE {
                let Ok(Some(query)) = q.try_recv() else {
                    break;
                };
                let payload = query.payload().map(|p| p.to_bytes().into_owned());
                let payload = payload.unwrap_or_default();
                let verdict = gate.check(*kind, &payload, Instant::now(), sim_now_ns);
                let answer = match verdict {
                    Ok(Accepted::Disturbance {
                        origin,
                        seq,
                        sample,
                    }) => match disturbance.as_mut().map(|p| p.publish(&sample)) {
                        Some(Ok(())) => {
                            let text =
                                format!("accepted: push id {} from {origin} seq {seq}", sample.id);
                            tracing::info!(%origin, seq, id = sample.id, "remote push applied");
                            Ok(text)
                        }
                        Some(Err(e)) => Err(format!("not published: {e}")),
                        None => Err("disturbance requests are disabled".into()),
                    },
                    Ok(Accepted::Motion {
                        origin,
                        seq,
                        sample,
                    }) => match motion.as_mut().map(|p| p.publish(&sample)) {
                        Some(Ok(())) => {
                            tracing::info!(%origin, seq, id = sample.id, "remote motion applied");
                            Ok(format!(
                                "accepted: motion id {} from {origin} seq {seq}",
                                sample.id
                            ))
                        }
                        Some(Err(e)) => Err(format!("not published: {e}")),
                        None => Err("motion requests are disabled".into()),
                    },
                    Err(e) => {
                        // Best effort: a malformed payload may still name its sender.
                        let origin = serde_json::from_slice::<serde_json::Value>(&payload)
                            .ok()
                            .and_then(|v| v["origin"].as_str().map(String::from))
                            .unwrap_or_else(|| "?".into());
                        tracing::warn!(
                            kind = kind.name(),
                            %origin,
                            reason = e.counter(),
                            "remote request rejected: {e}"
                        );
                        Err(e.to_string())
                    }
                };
                let key = query.key_expr().clone();
                let sent = match answer {
                    Ok(text) => query.reply(key, text).wait(),
                    Err(text) => query.reply_err(format!("rejected: {text}")).wait(),
                };
                if let Err(e) = sent {
                    // The sender went away before the answer: the request stands as counted.
                    undelivered += 1;
                    tracing::warn!("answer to a remote request not delivered: {e}");
                }
            }
        }
    }
    let forwarded: serde_json::Map<String, serde_json::Value> = out
        .iter()
        .map(|f| {
            (
                f.key().to_string(),
                serde_json::json!({"forwarded": f.forwarded(), "failed": f.failed()}),
            )
        })
        .collect();
    let summary = serde_json::json!({
        "instance": args.instance,
        "forwarded": forwarded,
        "accepted": gate.accepted,
        "rejected": gate.rejected,
        "undelivered_answers": undelivered,
    })
    .to_string();
    if let Some(p) = &args.summary {
        std::fs::write(p, format!("{summary}\n")).map_err(|source| BridgeError::Io {
            path: p.clone(),
            source,
        })?;
    }
    Ok(summary)
}
