//! The command-line arguments every 1 kHz service shares, flattened into its own `Args` with
//! `#[command(flatten)]`.

use aerobot_runtime::DEFAULT_URDF;
use aerobot_transport::WaitStrategy;
use clap::ValueEnum;
use std::path::PathBuf;
use std::time::Duration;

/// How long [`Wait::Spin`] polls before it blocks.
pub const SPIN: Duration = Duration::from_micros(200);

/// `--wait`: how a service waits for its next sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum Wait {
    /// Sleep in the kernel until the sample's notification arrives (lowest CPU use).
    #[default]
    Block,
    /// Poll for 200 µs ([`SPIN`]), then block.
    Spin,
    /// Poll until the sample arrives (lowest latency, burns a core).
    Busy,
}

impl Wait {
    /// The transport's wait strategy.
    pub fn strategy(self) -> WaitStrategy {
        match self {
            Wait::Block => WaitStrategy::Block,
            Wait::Spin => WaitStrategy::SpinThenBlock { spin: SPIN },
            Wait::Busy => WaitStrategy::BusyPoll,
        }
    }
}

/// Arguments of every service process: `--urdf`, `--ready-file`, `--wait`.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct ServiceArgs {
    /// Robot description (checked against the wire-sample layout at start-up).
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// File written once the process is ready (its ports are open), for a launcher's
    /// readiness check.
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// How to wait for samples: block, spin (poll 200 µs, then block) or busy (poll).
    #[arg(long, value_enum, default_value_t = Wait::Block)]
    pub wait: Wait,
}

impl Default for ServiceArgs {
    fn default() -> Self {
        ServiceArgs {
            urdf: PathBuf::from(DEFAULT_URDF),
            ready_file: None,
            wait: Wait::Block,
        }
    }
}

/// What a service does when the physics process is gone (killed or crashed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum OnPhysicsLoss {
    /// Report it (log and a `Stopping` heartbeat) and exit with code 1.
    #[default]
    Exit,
    /// Report it and wait for a new physics process.
    Wait,
}

/// `--on-physics-loss`, of the services that follow the physics (estimator, controller).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::Args)]
pub struct PhysicsLossArgs {
    /// When the physics process dies: `exit` (code 1) or `wait` for a new one.
    #[arg(long, value_enum, default_value_t = OnPhysicsLoss::Exit)]
    pub on_physics_loss: OnPhysicsLoss,
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        service: ServiceArgs,
        #[command(flatten)]
        loss: PhysicsLossArgs,
    }

    #[test]
    fn defaults_and_every_value() {
        let c = Cli::try_parse_from(["x"]).unwrap();
        assert_eq!(c.service, ServiceArgs::default());
        assert_eq!(c.loss.on_physics_loss, OnPhysicsLoss::Exit);
        let c = Cli::try_parse_from([
            "x",
            "--urdf",
            "r.urdf",
            "--ready-file",
            "/tmp/r",
            "--wait",
            "spin",
            "--on-physics-loss",
            "wait",
        ])
        .unwrap();
        assert_eq!(c.service.urdf, PathBuf::from("r.urdf"));
        assert_eq!(c.service.ready_file, Some(PathBuf::from("/tmp/r")));
        assert_eq!(
            c.service.wait.strategy(),
            WaitStrategy::SpinThenBlock { spin: SPIN }
        );
        assert_eq!(c.loss.on_physics_loss, OnPhysicsLoss::Wait);
        assert_eq!(Wait::Busy.strategy(), WaitStrategy::BusyPoll);
    }

    #[test]
    fn an_unknown_wait_names_the_choices() {
        let e = Cli::try_parse_from(["x", "--wait", "sometimes"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sometimes") && e.contains("block, spin, busy"),
            "{e}"
        );
    }
}
