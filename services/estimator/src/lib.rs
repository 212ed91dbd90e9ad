//! The state estimator: the paper's first-order low-pass filters on `q` (980 Hz), `v` (500 Hz)
//! and `a` (100 Hz, from the filtered `v`; corners as −3 dB points, see [`aerobot_filters`]), then COM position/velocity/acceleration, ZMP and the
//! support segment from the filtered state; and the external-force observer (De Luca and
//! Mattone's generalized-momentum residual, [`aerobot_observer`]) on the raw `q`, `v`, the
//! applied torques and the measured contact forces, published as `external_force` and, as a
//! force at the hip, `push_estimate`. [`Estimator::update`] is the pure node
//! ([`aerobot_nodes::estimator`], called by tests and the latency floor with recorded inputs);
//! [`run`] is its loop in the service shell.
//!
//! Watchdog ([`aerobot_service::Shell`]): the process publishes a [`aerobot_msgs::Heartbeat`]
//! every 100 ms of wall time (state `Running`, `Degraded` while no sensor sample came for
//! [`PEER_CHECK`], `Stopping` on the way out). When no sensor sample arrives for
//! [`PEER_CHECK`] it looks the physics node up in iceoryx2's node registry; a physics process
//! that was alive and is gone (killed, crashed) is noticed within ~[`PEER_CHECK`]: with
//! `--on-physics-loss exit` (default) the estimator reports it and exits 1, with `wait` it logs
//! it and waits for a new physics (its filters restart on the new physics' first sample). A
//! sensor seq that goes back (a new physics) also restarts the filters.

use aerobot_filters::{Discretisation, StateFilterConfig};
use aerobot_msgs::{ProcessId, SensorSample, StateEstimate, topics};
use aerobot_observer::ObserverSettings;
use aerobot_process::{LoadModelError, load_aerobot};
use aerobot_service::{
    NextError, Peer, PhysicsLossArgs, ReadyFileError, ServiceArgs, Shell, ShellConfig,
    ShellOpenError,
};
use aerobot_transport::{PublishError, Publisher, PublisherError, Subscriber, SubscriberError};
use clap::Parser;

pub use aerobot_nodes::estimator::{Estimator, EstimatorConfigError, imu_base};
pub use aerobot_service::PEER_CHECK;

/// iceoryx2 node name of this process.
pub const NODE_NAME: &str = "estimator";

/// Command line of `aerobot-estimator`.
#[derive(Debug, Parser)]
#[command(
    name = "aerobot-estimator",
    version,
    about = "Filters sensor samples into state estimates (COM, ZMP)"
)]
pub struct Args {
    /// `--urdf`, `--ready-file`, `--wait`.
    #[command(flatten)]
    pub service: ServiceArgs,
    /// `--on-physics-loss`.
    #[command(flatten)]
    pub loss: PhysicsLossArgs,
    /// Sample rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Corner frequency of the position filter (Hz).
    #[arg(long, default_value_t = 980.0)]
    pub q_corner_hz: f64,
    /// Corner frequency of the velocity filter (Hz).
    #[arg(long, default_value_t = 500.0)]
    pub v_corner_hz: f64,
    /// Corner frequency of the acceleration filter (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub a_corner_hz: f64,
    /// How the corners become the filters' smoothing factors: `corner-matched` (the corners are
    /// the −3 dB points; at or above Nyquist the band edge gets the continuous filter's
    /// attenuation) or `backward-euler` (α = ωΔt/(1+ωΔt), the filters before 2026-12-17).
    #[arg(long, value_enum, default_value_t = FilterDiscretisation::CornerMatched)]
    pub filter_discretisation: FilterDiscretisation,
    /// Gain of the external-force observer (1/s): its estimate follows a push with this
    /// inverse time constant.
    #[arg(long, default_value_t = ObserverSettings::default().gain)]
    pub observer_gain: f64,
}

impl Args {
    /// The filter settings (validated by [`Estimator::new`]).
    pub fn filter_config(&self) -> StateFilterConfig {
        StateFilterConfig {
            rate_hz: self.rate_hz,
            q_corner_hz: self.q_corner_hz,
            v_corner_hz: self.v_corner_hz,
            a_corner_hz: self.a_corner_hz,
            discretisation: self.filter_discretisation.into(),
        }
    }
}

/// `--filter-discretisation` ([`Discretisation`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FilterDiscretisation {
    /// [`Discretisation::CornerMatched`].
    CornerMatched,
    /// [`Discretisation::BackwardEuler`].
    BackwardEuler,
}

impl From<FilterDiscretisation> for Discretisation {
    fn from(d: FilterDiscretisation) -> Self {
        match d {
            FilterDiscretisation::CornerMatched => Discretisation::CornerMatched,
            FilterDiscretisation::BackwardEuler => Discretisation::BackwardEuler,
        }
    }
}

/// Why the estimator stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// Model loading.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// Filter or observer settings.
    #[error(transparent)]
    Config(#[from] EstimatorConfigError),
    /// The shell (transport, single instance, heartbeat) could not be opened.
    #[error(transparent)]
    Open(#[from] ShellOpenError),
    /// A publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// A subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// The ready file could not be written.
    #[error(transparent)]
    Ready(#[from] ReadyFileError),
    /// Publishing failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// Waiting failed, or the physics process died (`--on-physics-loss exit`).
    #[error(transparent)]
    Next(#[from] NextError),
}

/// Runs the estimator until SIGINT/SIGTERM (or the physics' loss, see the crate docs).
pub fn run(args: &Args) -> Result<(), EstimatorError> {
    let (model, contacts) = load_aerobot(&args.service.urdf)?;
    let config = args.filter_config();
    let observer = ObserverSettings {
        gain: args.observer_gain,
        dt: 1.0 / args.rate_hz,
    };
    let mut estimator = Estimator::new(model, contacts, &config, observer)?;
    if args.service.print_settings {
        print!(
            "{}",
            aerobot_service::settings_text(&[
                ("args", args),
                ("filters", &config),
                ("observer", &observer),
            ])
        );
        return Ok(());
    }
    let shell_config =
        ShellConfig::new(NODE_NAME, &args.service).with_heartbeat(ProcessId::Estimator);
    let mut shell = Shell::open(shell_config, [Peer::physics(args.loss.on_physics_loss)])?;
    let mut sensor = shell.input_subscriber::<SensorSample>(topics::SENSOR)?;
    let mut estimate = shell.publisher::<StateEstimate>(topics::ESTIMATE)?;
    shell.ready()?;
    tracing::info!(
        "estimator ready: filters q {} Hz, v {} Hz, a {} Hz at {} Hz; observer gain {} /s",
        config.q_corner_hz,
        config.v_corner_hz,
        config.a_corner_hz,
        config.rate_hz,
        observer.gain
    );
    let result = serve(&mut shell, &mut sensor, &mut estimate, &mut estimator);
    tracing::info!(
        "estimator stopped after {} samples ({} filter restarts)",
        sensor.received(),
        estimator.restarts()
    );
    result
}

/// The loop: one estimate per sensor sample, until a stop signal.
fn serve(
    shell: &mut Shell<1>,
    sensor: &mut Subscriber<SensorSample>,
    estimate: &mut Publisher<StateEstimate>,
    estimator: &mut Estimator,
) -> Result<(), EstimatorError> {
    while let Some(s) = shell.next(sensor)? {
        estimate.publish(&estimator.update(&s))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_command_line_runs_the_nodes_default_settings() {
        let args = Args::parse_from(["aerobot-estimator"]);
        let (filters, observer) = aerobot_nodes::estimator::default_settings();
        assert_eq!(args.filter_config(), filters);
        assert_eq!(args.observer_gain, observer.gain);
        assert_eq!(1.0 / args.rate_hz, observer.dt);
    }
}
