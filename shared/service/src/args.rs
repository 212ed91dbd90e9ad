//! The command-line arguments every 1 kHz service shares, flattened into its own `Args` with
//! `#[command(flatten)]`.

use aerobot_process::DEFAULT_URDF;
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
    /// For the 1 kHz samples: block until `--prewake-lead-us` before the next one is due,
    /// poll until `--prewake-poll-us` after, then block ([`WaitStrategy::PreWake`]).
    Prewake,
    /// For the 1 kHz samples of a loop on one CPU whose producers preempt their consumers:
    /// the awaited topic has no listener, so nobody notifies; sleep on the clock until
    /// `--prewake-lead-us` before the next sample is due, poll until `--prewake-poll-us`
    /// after, then look every 100 µs ([`WaitStrategy::Timed`]).
    Timed,
}

/// Default of `--prewake-period-us`: the loop's period.
pub const PREWAKE_PERIOD_US: u64 = 1000;
/// Default of `--prewake-lead-us`.
pub const PREWAKE_LEAD_US: u64 = 20;
/// Default of `--prewake-poll-us`.
pub const PREWAKE_POLL_US: u64 = 100;

impl Wait {
    /// The transport's wait strategy, a pre-wake with the default timing.
    pub fn strategy(self) -> WaitStrategy {
        self.strategy_with(PREWAKE_PERIOD_US, PREWAKE_LEAD_US, PREWAKE_POLL_US)
    }

    /// The transport's wait strategy; a pre-wake with this timing (µs).
    pub fn strategy_with(self, period_us: u64, lead_us: u64, poll_us: u64) -> WaitStrategy {
        match self {
            Wait::Block => WaitStrategy::Block,
            Wait::Spin => WaitStrategy::SpinThenBlock { spin: SPIN },
            Wait::Busy => WaitStrategy::BusyPoll,
            Wait::Prewake => WaitStrategy::PreWake {
                period: Duration::from_micros(period_us),
                lead: Duration::from_micros(lead_us),
                poll: Duration::from_micros(poll_us),
            },
            Wait::Timed => WaitStrategy::Timed {
                period: Duration::from_micros(period_us),
                lead: Duration::from_micros(lead_us),
                poll: Duration::from_micros(poll_us),
            },
        }
    }
}

/// The text `--print-settings` prints: one `name: {value:#?}` section per entry, in order.
pub fn settings_text(sections: &[(&str, &dyn std::fmt::Debug)]) -> String {
    let mut text = String::new();
    for (name, value) in sections {
        text.push_str(&format!("{name}: {value:#?}\n"));
    }
    text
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
    /// How to wait for samples: block, spin (poll 200 µs, then block), busy (poll), prewake
    /// (block until shortly before the next periodic sample is due, then poll) or timed (no
    /// notification: sleep on the clock until shortly before it is due, then poll).
    #[arg(long, value_enum, default_value_t = Wait::Block)]
    pub wait: Wait,
    /// `--wait prewake|timed`: the samples' period, µs.
    #[arg(long, default_value_t = PREWAKE_PERIOD_US, value_parser = clap::value_parser!(u64).range(100..=1_000_000))]
    pub prewake_period_us: u64,
    /// `--wait prewake|timed`: how long before a sample is due polling starts, µs.
    #[arg(long, default_value_t = PREWAKE_LEAD_US, value_parser = clap::value_parser!(u64).range(0..=10_000))]
    pub prewake_lead_us: u64,
    /// `--wait prewake|timed`: how long after a sample is due polling goes on before blocking
    /// (timed: before looking every 100 µs), µs.
    #[arg(long, default_value_t = PREWAKE_POLL_US, value_parser = clap::value_parser!(u64).range(0..=10_000))]
    pub prewake_poll_us: u64,
    /// Print the effective settings (the arguments after defaults and validation, and the
    /// gains, filter, solver and model settings they select) to stdout and exit without
    /// opening a port. The launcher stores them in the run's description.
    #[arg(long)]
    pub print_settings: bool,
}

impl ServiceArgs {
    /// The wait strategy these arguments ask for.
    pub fn wait_strategy(&self) -> WaitStrategy {
        self.wait.strategy_with(
            self.prewake_period_us,
            self.prewake_lead_us,
            self.prewake_poll_us,
        )
    }
}

impl Default for ServiceArgs {
    fn default() -> Self {
        ServiceArgs {
            urdf: PathBuf::from(DEFAULT_URDF),
            ready_file: None,
            wait: Wait::Block,
            prewake_period_us: PREWAKE_PERIOD_US,
            prewake_lead_us: PREWAKE_LEAD_US,
            prewake_poll_us: PREWAKE_POLL_US,
            print_settings: false,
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
        assert_eq!(
            Cli::try_parse_from(["x", "--wait", "timed", "--prewake-lead-us", "5"])
                .unwrap()
                .service
                .wait_strategy(),
            WaitStrategy::Timed {
                period: Duration::from_micros(1000),
                lead: Duration::from_micros(5),
                poll: Duration::from_micros(100),
            }
        );
        let c = Cli::try_parse_from([
            "x",
            "--wait",
            "prewake",
            "--prewake-lead-us",
            "35",
            "--prewake-poll-us",
            "80",
        ])
        .unwrap();
        assert_eq!(
            c.service.wait_strategy(),
            WaitStrategy::PreWake {
                period: Duration::from_micros(1000),
                lead: Duration::from_micros(35),
                poll: Duration::from_micros(80),
            }
        );
    }

    #[test]
    fn a_prewake_period_out_of_range_is_refused() {
        let e = Cli::try_parse_from(["x", "--prewake-period-us", "5"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("prewake-period-us") && e.contains("100"), "{e}");
    }

    #[test]
    fn an_unknown_wait_names_the_choices() {
        let e = Cli::try_parse_from(["x", "--wait", "sometimes"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sometimes") && e.contains("block, spin, busy, prewake"),
            "{e}"
        );
    }
}
