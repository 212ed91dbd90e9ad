//! Remote requests in: the checks a request passes before the bridge publishes it into the
//! stack. Pure (no Zenoh, no iceoryx2): the time and the simulated time are arguments.
//!
//! In order: the payload decodes ([`aerobot_requests::remote::decode`]: size, JSON, fields,
//! `seq ≥ 1`); the command type is enabled; the rate limit (a token bucket of
//! `max_per_s` requests, refilled continuously) has a token; `(origin, seq)` is newer than the
//! last one applied from that origin (a repeat is refused as `duplicate`, so nothing is
//! applied twice); the clock rule (lockstep: the request must start at an absolute simulated
//! time `at` still ahead, so a remote request cannot make a lockstep run depend on network
//! timing); and the very validation of the local tools ([`build_disturbance`] with the force
//! interlock and the URDF's links, [`motion_command`]).

use std::collections::HashMap;
use std::time::Instant;

use aerobot_model::Model;
use aerobot_msgs::{Disturbance, MotionCommand};
use aerobot_requests::motion::{MotionError, MotionSpec, motion_command};
use aerobot_requests::remote::{Envelope, EnvelopeError, decode};
use aerobot_requests::{Limits, PushError, PushSpec, Style, build_disturbance};

/// A command type the bridge takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A push (`aerobot/<instance>/cmd/disturbance`).
    Disturbance,
    /// A motion (`aerobot/<instance>/cmd/motion`).
    Motion,
}

impl Kind {
    /// `disturbance` or `motion`, as in `--accept`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Disturbance => "disturbance",
            Kind::Motion => "motion",
        }
    }
}

/// How the stack's physics is clocked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Clock {
    /// Deterministic: remote requests must give `at`.
    Lockstep,
    /// Wall-clock 1 kHz.
    Realtime,
}

/// Why a remote request was not applied (one counter each).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// Not a request.
    #[error("malformed: {0}")]
    Malformed(#[from] EnvelopeError),
    /// The command type is disabled in the scenario's `[bridge] accept`.
    #[error("{0} requests are disabled on this bridge")]
    Disabled(&'static str),
    /// Over the rate limit.
    #[error("rate limit: more than {max_per_s} requests per second")]
    RateLimited {
        /// The limit.
        max_per_s: f64,
    },
    /// Already applied (or older than the last applied) from this origin.
    #[error("duplicate: seq {seq} from {origin:?} is not after {last} (already applied)")]
    Duplicate {
        /// Origin.
        origin: String,
        /// Its seq.
        seq: u64,
        /// The last applied.
        last: u64,
    },
    /// The lockstep rule.
    #[error(
        "lockstep run: a remote request must start at an absolute simulated time `at` after the current {now_s:.3} s{}", at.map(|a| format!(" (got at = {a})")).unwrap_or_default()
    )]
    Lockstep {
        /// Current simulated time, s.
        now_s: f64,
        /// The request's `at`, s.
        at: Option<f64>,
    },
    /// The push failed the local tool's validation.
    #[error("invalid push: {0}")]
    Push(#[from] PushError),
    /// The motion failed the local tool's validation.
    #[error("invalid motion: {0}")]
    Motion(#[from] MotionError),
}

impl Rejection {
    /// The counter this rejection goes to.
    pub fn counter(&self) -> &'static str {
        match self {
            Rejection::Malformed(_) => "malformed",
            Rejection::Disabled(_) => "disabled",
            Rejection::RateLimited { .. } => "rate_limited",
            Rejection::Duplicate { .. } => "duplicate",
            Rejection::Lockstep { .. } => "lockstep",
            Rejection::Push(_) | Rejection::Motion(_) => "invalid",
        }
    }
}

/// A request that passed: the sample to publish, and who sent it.
#[derive(Debug, Clone, PartialEq)]
pub enum Accepted {
    /// A push.
    Disturbance {
        /// Sender.
        origin: String,
        /// Sender's seq.
        seq: u64,
        /// The sample.
        sample: Disturbance,
    },
    /// A motion.
    Motion {
        /// Sender.
        origin: String,
        /// Sender's seq.
        seq: u64,
        /// The sample.
        sample: MotionCommand,
    },
}

/// Settings of the [`Gate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateSettings {
    /// Pushes accepted.
    pub accept_disturbance: bool,
    /// Motions accepted.
    pub accept_motion: bool,
    /// The stack's clock.
    pub clock: Clock,
    /// The force interlock.
    pub limits: Limits,
    /// Requests per second (both types together), and the burst.
    pub max_per_s: f64,
}

/// The checks, with their state (tokens, last seq per origin) and counters.
#[derive(Debug)]
pub struct Gate {
    settings: GateSettings,
    model: Model,
    tokens: f64,
    refilled: Option<Instant>,
    last_seq: HashMap<(Kind, String), u64>,
    next_id: u32,
    /// Accepted requests.
    pub accepted: u64,
    /// Rejections per [`Rejection::counter`].
    pub rejected: HashMap<&'static str, u64>,
}

impl Gate {
    /// A gate for the robot `model`.
    pub fn new(settings: GateSettings, model: Model) -> Self {
        Self {
            tokens: settings.max_per_s,
            settings,
            model,
            refilled: None,
            last_seq: HashMap::new(),
            next_id: 1,
            accepted: 0,
            rejected: HashMap::new(),
        }
    }

    /// Checks one payload of `kind` received at `now`, the stack's latest simulated time being
    /// `sim_now_ns`; counts the outcome.
    pub fn check(
        &mut self,
        kind: Kind,
        payload: &[u8],
        now: Instant,
        sim_now_ns: u64,
    ) -> Result<Accepted, Rejection> {
        let r = self.check_inner(kind, payload, now, sim_now_ns);
        match &r {
            Ok(_) => self.accepted += 1,
            Err(e) => *self.rejected.entry(e.counter()).or_insert(0) += 1,
        }
        r
    }

    fn check_inner(
        &mut self,
        kind: Kind,
        payload: &[u8],
        now: Instant,
        sim_now_ns: u64,
    ) -> Result<Accepted, Rejection> {
        let enabled = match kind {
            Kind::Disturbance => self.settings.accept_disturbance,
            Kind::Motion => self.settings.accept_motion,
        };
        if !enabled {
            return Err(Rejection::Disabled(kind.name()));
        }
        self.take_token(now)?;
        let sim_now_s = sim_now_ns as f64 * 1e-9;
        match kind {
            Kind::Disturbance => {
                let e: Envelope<PushSpec> = decode(payload)?;
                self.check_seq(kind, &e)?;
                if self.settings.clock == Clock::Lockstep
                    && (e.request.delay.is_some() || !e.request.at.is_some_and(|a| a > sim_now_s))
                {
                    return Err(Rejection::Lockstep {
                        now_s: sim_now_s,
                        at: e.request.at,
                    });
                }
                let mut sample = build_disturbance(
                    &e.request,
                    &self.model,
                    &self.settings.limits,
                    self.next_id,
                    Style::Toml,
                )?;
                sample.header.seq = self.next_id.into();
                sample.header.sim_time_ns = sim_now_ns;
                self.next_id += 1;
                self.last_seq.insert((kind, e.origin.clone()), e.seq);
                Ok(Accepted::Disturbance {
                    origin: e.origin,
                    seq: e.seq,
                    sample,
                })
            }
            Kind::Motion => {
                let e: Envelope<MotionSpec> = decode(payload)?;
                self.check_seq(kind, &e)?;
                if self.settings.clock == Clock::Lockstep
                    && !e.request.at.is_some_and(|a| a > sim_now_s)
                {
                    return Err(Rejection::Lockstep {
                        now_s: sim_now_s,
                        at: e.request.at,
                    });
                }
                let mut sample = motion_command(&e.request)?;
                sample.header.seq = e.seq;
                sample.header.sim_time_ns = sim_now_ns;
                self.last_seq.insert((kind, e.origin.clone()), e.seq);
                Ok(Accepted::Motion {
                    origin: e.origin,
                    seq: e.seq,
                    sample,
                })
            }
        }
    }

    fn take_token(&mut self, now: Instant) -> Result<(), Rejection> {
        let max = self.settings.max_per_s;
        if let Some(t) = self.refilled {
            let dt = now.saturating_duration_since(t).as_secs_f64();
            self.tokens = (self.tokens + dt * max).min(max);
        }
        self.refilled = Some(now);
        if self.tokens < 1.0 {
            return Err(Rejection::RateLimited { max_per_s: max });
        }
        self.tokens -= 1.0;
        Ok(())
    }

    fn check_seq<T>(&self, kind: Kind, e: &Envelope<T>) -> Result<(), Rejection> {
        match self.last_seq.get(&(kind, e.origin.clone())) {
            Some(&last) if e.seq <= last => Err(Rejection::Duplicate {
                origin: e.origin.clone(),
                seq: e.seq,
                last,
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn gate(clock: Clock) -> Gate {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/aerobot.urdf");
        let (model, _) = aerobot_process::load_aerobot(std::path::Path::new(urdf)).unwrap();
        Gate::new(
            GateSettings {
                accept_disturbance: true,
                accept_motion: true,
                clock,
                limits: Limits::default(),
                max_per_s: 20.0,
            },
            model,
        )
    }

    fn push(seq: u64, extra: &str) -> Vec<u8> {
        format!(
            r#"{{"origin":"b","seq":{seq},"request":{{"link":"torso","point":"hip","fx":80,"duration":0.2{extra}}}}}"#
        )
        .into_bytes()
    }

    #[test]
    fn a_push_passes_once_and_its_repeat_is_a_duplicate() {
        let mut g = gate(Clock::Realtime);
        let t = Instant::now();
        let a = g.check(Kind::Disturbance, &push(1, ""), t, 0).unwrap();
        let Accepted::Disturbance { sample, .. } = a else {
            panic!("{a:?}")
        };
        assert_eq!(sample.force[0], 80.0);
        let e = g.check(Kind::Disturbance, &push(1, ""), t, 0).unwrap_err();
        assert_eq!(e.counter(), "duplicate");
        g.check(Kind::Disturbance, &push(2, ""), t, 0).unwrap();
        assert_eq!(g.accepted, 2);
        assert_eq!(g.rejected["duplicate"], 1);
    }

    #[test]
    fn the_local_checks_apply_to_remote_requests() {
        let mut g = gate(Clock::Realtime);
        let t = Instant::now();
        let over = br#"{"origin":"b","seq":1,"request":{"link":"torso","point":"hip","fx":5000,"duration":0.2}}"#;
        let e = g
            .check(Kind::Disturbance, over, t, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("interlock") || e.contains("1000"), "{e}");
        let nose = br#"{"origin":"b","seq":2,"request":{"link":"nose","point":"hip","fx":50,"duration":0.2}}"#;
        let e = g
            .check(Kind::Disturbance, nose, t, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nose"), "{e}");
        let e = g.check(Kind::Disturbance, b"\xff\x00", t, 0).unwrap_err();
        assert_eq!(e.counter(), "malformed");
        let nan = br#"{"origin":"b","seq":3,"request":{"goal":"height","height":-1,"method":"to","profile":"slow","id":1}}"#;
        let e = g.check(Kind::Motion, nan, t, 0).unwrap_err().to_string();
        assert!(e.contains("height"), "{e}");
        assert_eq!(g.rejected["invalid"], 3);
    }

    #[test]
    fn lockstep_needs_an_absolute_future_time() {
        let mut g = gate(Clock::Lockstep);
        let t = Instant::now();
        let e = g
            .check(Kind::Disturbance, &push(1, ""), t, 2_000_000_000)
            .unwrap_err();
        assert_eq!(e.counter(), "lockstep");
        let e = g
            .check(
                Kind::Disturbance,
                &push(2, r#","at":1.5"#),
                t,
                2_000_000_000,
            )
            .unwrap_err();
        assert!(e.to_string().contains("at = 1.5"), "{e}");
        g.check(
            Kind::Disturbance,
            &push(3, r#","at":2.5"#),
            t,
            2_000_000_000,
        )
        .unwrap();
    }

    #[test]
    fn a_flood_is_limited_and_disabled_types_refused() {
        let mut g = gate(Clock::Realtime);
        let t0 = Instant::now();
        // 1 kHz for 1 s.
        for i in 0..1000u64 {
            let _ = g.check(
                Kind::Disturbance,
                &push(i + 1, ""),
                t0 + Duration::from_millis(i),
                0,
            );
        }
        // The burst (20) plus ~20 refilled over the second.
        assert!((35..=41).contains(&g.accepted), "{}", g.accepted);
        assert_eq!(g.accepted + g.rejected["rate_limited"], 1000);
        let mut off = gate(Clock::Realtime);
        off.settings.accept_motion = false;
        let m = br#"{"origin":"b","seq":1,"request":{"goal":"stand","method":"to","profile":"slow","id":1}}"#;
        let e = off.check(Kind::Motion, m, t0, 0).unwrap_err();
        assert_eq!(e.counter(), "disabled");
    }
}
