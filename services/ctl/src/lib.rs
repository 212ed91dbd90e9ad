//! `aerobot-ctl [--run NAME] stand|sit|height H [--method to|tsid|tsid-improved] [--profile
//! slow|fast] [--at SIM_SECONDS]`: builds a [`MotionCommand`] and publishes it to the
//! controller (of the running stack `NAME`, found in the run registry `aerobot-runs`).

use aerobot_msgs::{MotionCommand, topics};
use aerobot_requests::motion::{Goal, MotionError, MotionSpec};
use aerobot_transport::{
    OpenError, PubSubQos, PublishError, PublisherError, Transport, TransportConfig,
};
use clap::{Parser, Subcommand};
use std::time::{Duration, Instant};

/// Start a motion on the running controller.
#[derive(Debug, Parser)]
#[command(name = "aerobot-ctl", version)]
pub struct Cli {
    /// The motion.
    #[command(subcommand)]
    pub target: Target,
    /// How to execute it.
    #[arg(long, value_enum, global = true, default_value_t = Method::To)]
    pub method: Method,
    /// COM profile for the TSID methods.
    #[arg(long, value_enum, global = true, default_value_t = Profile::Slow)]
    pub profile: Profile,
    /// Start at this simulated time (s); default: as soon as the controller receives it.
    #[arg(long, global = true, allow_hyphen_values = true)]
    pub at: Option<f64>,
    /// Motion id (echoed in the controller's log).
    #[arg(long, global = true, default_value_t = 1)]
    pub id: u32,
    /// The running stack to command, by its scenario name (`NAME`, or `NAME@PID` when two
    /// runs share it; `aerobot-launch list` shows them). Default: the stack of
    /// `AEROBOT_IOX_PREFIX` / `AEROBOT_IOX_ROOT`.
    #[arg(long, global = true, value_name = "NAME")]
    pub run: Option<String>,
    /// Send through Zenoh to the `aerobot-bridge` reachable at ENDPOINT (e.g.
    /// tcp/192.168.1.20:7447) instead of into a local stack; `--run NAME` is then the
    /// bridge's instance. The bridge applies the same validation and answers.
    #[arg(long, global = true, value_name = "ENDPOINT", requires = "run")]
    pub remote: Option<String>,
    /// How long to wait for the controller to be listening (s).
    #[arg(long, global = true, default_value_t = 2.0)]
    pub connect_timeout: f64,
}

/// Where to go.
#[derive(Debug, Clone, Copy, Subcommand)]
pub enum Target {
    /// Stand up to the tallest static pose.
    Stand,
    /// Sit down to the sitting pose.
    Sit,
    /// Go to the most stable pose with the hip at this height (m).
    Height {
        /// Hip height (m).
        height: f64,
    },
}

pub use aerobot_requests::motion::{Method, Profile};

/// Why no command was sent.
#[derive(Debug, thiserror::Error)]
pub enum CtlError {
    /// A number is out of range.
    #[error("{what} = {value}: expected {expected}")]
    Value {
        /// Argument.
        what: &'static str,
        /// Value.
        value: f64,
        /// Expectation.
        expected: &'static str,
    },
    /// The motion is invalid.
    #[error(transparent)]
    Motion(#[from] MotionError),
    /// The remote request failed (no bridge, or rejected).
    #[error(transparent)]
    Remote(#[from] aerobot_remote::RemoteError),
    /// `--run` names no single running stack.
    #[error(transparent)]
    Run(#[from] aerobot_runs::FindError),
    /// iceoryx2 set-up.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// Publisher creation.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// Publishing.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Nobody listens.
    #[error(
        "no controller is listening on {topic} after {timeout_s} s (is aerobot-controller running with the same AEROBOT_IOX_PREFIX?)"
    )]
    NoController {
        /// Topic.
        topic: &'static str,
        /// Timeout.
        timeout_s: f64,
    },
}

/// The request of `cli`, as a remote bridge takes it too.
pub fn motion_spec(cli: &Cli) -> MotionSpec {
    let (goal, height) = match cli.target {
        Target::Stand => (Goal::Stand, None),
        Target::Sit => (Goal::Sit, None),
        Target::Height { height } => (Goal::Height, Some(height)),
    };
    MotionSpec {
        goal,
        height,
        method: cli.method,
        profile: cli.profile,
        at: cli.at,
        id: cli.id,
    }
}

/// Builds the command (validated by `aerobot_requests::motion::motion_command`).
pub fn motion_command(cli: &Cli) -> Result<MotionCommand, CtlError> {
    Ok(aerobot_requests::motion::motion_command(&motion_spec(cli))?)
}

/// How long `aerobot-ctl` keeps its publisher alive after sending.
pub const LINGER: Duration = Duration::from_millis(200);

/// Sends the command; returns a JSON line describing it.
pub fn run(cli: &Cli) -> Result<String, CtlError> {
    let cmd = motion_command(cli)?;
    if !(cli.connect_timeout.is_finite() && cli.connect_timeout > 0.0) {
        return Err(CtlError::Value {
            what: "--connect-timeout",
            value: cli.connect_timeout,
            expected: "a finite time > 0 s",
        });
    }
    if let (Some(endpoint), Some(instance)) = (&cli.remote, &cli.run) {
        let envelope = aerobot_requests::remote::Envelope {
            origin: aerobot_requests::remote::default_origin(),
            seq: 1,
            request: motion_spec(cli),
        };
        // A MotionSpec of plain numbers and enums always encodes.
        let payload = serde_json::to_vec(&envelope).unwrap_or_default();
        let session = aerobot_remote::ZenohSettings::connect_to(endpoint).open()?;
        let answer = aerobot_remote::send_request(
            &session,
            instance,
            aerobot_requests::remote::MOTION_KEY,
            &payload,
            endpoint,
            Duration::from_secs_f64(cli.connect_timeout),
        )?;
        return Ok(format!(
            "{{\"remote\": {endpoint:?}, \"answer\": {answer:?}}}"
        ));
    }
    let mut config = TransportConfig::new("ctl");
    if let Some(run) = &cli.run {
        let entry = aerobot_runs::find(run)?;
        config = config.with_prefix(entry.prefix).with_root_path(entry.root);
    }
    let transport = Transport::open(&config)?;
    let qos = PubSubQos::stack();
    let mut publisher = transport.publisher::<MotionCommand>(topics::MOTION, &qos)?;
    let deadline = Instant::now() + Duration::from_secs_f64(cli.connect_timeout);
    while publisher.subscriber_count() == 0 {
        if Instant::now() >= deadline {
            return Err(CtlError::NoController {
                topic: topics::MOTION,
                timeout_s: cli.connect_timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // The first (and only) sample of this publisher, numbered like every stream (from 1):
    // with seq 0 the recording's seq check could not tell it from a missing stamp.
    let mut cmd = cmd;
    cmd.header.seq = 1;
    publisher.publish(&cmd)?;
    // The sample lives in this process's shared memory: stay until the controller (which polls
    // its motion queue at least every 20 ms while it waits) has taken it.
    let _ = transport.wait(LINGER);
    Ok(format!(
        "{{\"sent\": \"motion\", \"id\": {}, \"target\": {:?}, \"method\": {:?}, \"profile\": {:?}, \"height\": {}, \"at_s\": {}}}",
        cmd.id,
        format!("{:?}", cli.target).to_lowercase(),
        format!("{:?}", cli.method).to_lowercase(),
        format!("{:?}", cli.profile).to_lowercase(),
        cmd.height,
        cmd.at_sim_ns as f64 * 1e-9
    ))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;
    use aerobot_msgs::{MotionMethod, MotionTarget, ProfileName};

    fn parse(args: &[&str]) -> Result<MotionCommand, String> {
        let cli = Cli::try_parse_from(args).map_err(|e| e.to_string())?;
        motion_command(&cli).map_err(|e| e.to_string())
    }

    #[test]
    fn builds_commands_and_rejects_bad_values() {
        let c = parse(&[
            "aerobot-ctl",
            "stand",
            "--method",
            "tsid",
            "--profile",
            "fast",
            "--at",
            "1.5",
        ])
        .unwrap();
        assert_eq!(c.target, u32::from(MotionTarget::Stand));
        assert_eq!(c.method, u32::from(MotionMethod::Tsid));
        assert_eq!(c.profile, u32::from(ProfileName::Fast));
        assert_eq!(c.at_sim_ns, 1_500_000_000);
        let e = parse(&["aerobot-ctl", "height", "NaN"]).unwrap_err();
        assert!(e.contains("height = NaN"), "{e}");
        let e = parse(&["aerobot-ctl", "sit", "--at=-1"]).unwrap_err();
        assert!(e.contains("--at = -1"), "{e}");
        assert!(parse(&["aerobot-ctl", "jump"]).is_err());
        // Found by tests/fuzz_requests.rs: a huge start time saturated instead of failing.
        let e = parse(&["aerobot-ctl", "stand", "--at", "1e300"]).unwrap_err();
        assert!(
            e.starts_with("--at = 1000")
                && e.ends_with("expected a finite simulated time in [0, 1e6] s"),
            "{e}"
        );
        assert_eq!(
            parse(&["aerobot-ctl", "stand", "--at", "1e6"])
                .unwrap()
                .at_sim_ns,
            1_000_000_000_000_000
        );
    }
}
