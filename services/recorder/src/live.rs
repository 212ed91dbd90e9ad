//! The live view: a Foxglove WebSocket server (the SDK's, protocol `foxglove.websocket.v1`)
//! on its own context, fed by the writer thread through the same [`Outlet`] as the file, at a
//! decimated rate.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use aerobot_recording::{Outlet, Sample, Topic, Visuals};
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};

/// Default address of the live view.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";
/// Default rate of the 1 kHz topics and of `/tf`, `/scene` in the live view, Hz (sim time).
pub const DEFAULT_LIVE_RATE_HZ: f64 = 50.0;
/// How often `/robot_description` and `/tf_static` are sent again, so a client that connects
/// later gets them.
pub const ROBOT_DESCRIPTION_PERIOD: Duration = Duration::from_secs(1);

/// Where and how fast to serve the live view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveOptions {
    /// Listening address (port 0: any free port, see [`Live::port`]).
    pub addr: SocketAddr,
    /// Rate of the 1 kHz topics, `/tf` and `/scene`, Hz of sim time (> 0).
    pub rate_hz: f64,
}

/// Failure of [`Live::start`].
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// `rate_hz` is not a finite rate > 0.
    #[error("live rate {0} Hz: expected a finite rate > 0")]
    Rate(f64),
    /// The server could not listen on the address.
    #[error("cannot serve the live view on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The SDK's error.
        source: foxglove::FoxgloveError,
    },
}

/// The running live view.
pub struct Live {
    _ctx: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    outlet: Outlet,
    visuals: Option<Visuals>,
    urdf: Option<String>,
    period_ns: u64,
    next_ns: [u64; 4],
    next_description: Instant,
    last_sim_ns: u64,
}

impl core::fmt::Debug for Live {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Live")
            .field("period_ns", &self.period_ns)
            .finish_non_exhaustive()
    }
}

/// Index of the decimated (1 kHz) topics; `None` for the others (always sent).
fn fast_index(topic: Topic) -> Option<usize> {
    match topic {
        Topic::Sensor => Some(0),
        Topic::Estimate => Some(1),
        Topic::Command => Some(2),
        Topic::ControllerStatus => Some(3),
        _ => None,
    }
}

impl Live {
    /// Starts the server on `opts.addr`; `urdf` (the robot description) gives `/tf`, `/scene`
    /// and `/robot_description`.
    pub fn start(opts: &LiveOptions, urdf: Option<&str>) -> Result<Self, LiveError> {
        if !opts.rate_hz.is_finite() || opts.rate_hz <= 0.0 {
            return Err(LiveError::Rate(opts.rate_hz));
        }
        let visuals = urdf.and_then(|u| match Visuals::new(u) {
            Ok(v) => Some(v),
            Err(e) => {
                tracing::warn!(error = %e, "live view without the robot");
                None
            }
        });
        let ctx = Context::new();
        let outlet = Outlet::new(&ctx);
        let server = WebSocketServer::new()
            .name("aerobot")
            .bind(opts.addr.ip().to_string(), opts.addr.port())
            .context(&ctx)
            .start_blocking()
            .map_err(|source| LiveError::Bind {
                addr: opts.addr,
                source,
            })?;
        tracing::info!(
            addr = %opts.addr,
            port = server.port(),
            rate_hz = opts.rate_hz,
            "live view: open a Foxglove WebSocket connection to ws://{}:{}",
            opts.addr.ip(),
            server.port()
        );
        Ok(Live {
            _ctx: ctx,
            server: Some(server),
            outlet,
            visuals,
            urdf: urdf.map(str::to_owned),
            period_ns: (1e9 / opts.rate_hz).round().max(1.0) as u64,
            next_ns: [0; 4],
            next_description: Instant::now(),
            last_sim_ns: 0,
        })
    }

    /// The port the server listens on.
    pub fn port(&self) -> Option<u16> {
        self.server.as_ref().map(WebSocketServerHandle::port)
    }

    /// Sends `sample` if its topic is due (1 kHz topics at the live rate of sim time, the
    /// others always); every [`ROBOT_DESCRIPTION_PERIOD`] also the robot description.
    pub fn offer(&mut self, sample: &Sample) {
        let t = sample.header().sim_time_ns;
        self.last_sim_ns = self.last_sim_ns.max(t);
        let now = Instant::now();
        if now >= self.next_description {
            self.next_description = now + ROBOT_DESCRIPTION_PERIOD;
            if let Some(u) = &self.urdf {
                self.outlet.log_robot_description(u, self.last_sim_ns);
            }
            if let Some(v) = &self.visuals {
                self.outlet.log_tf_static(v, self.last_sim_ns);
            }
        }
        let topic = sample.topic();
        if let Some(i) = fast_index(topic) {
            // The sim clock went back (a new run on the same recorder): start over.
            if t + self.period_ns < self.next_ns[i] {
                self.next_ns[i] = 0;
            }
            if t < self.next_ns[i] {
                // The truth's pose is kept current for the next /tf all the same.
                if let (Sample::Sensor(s), Some(v)) = (sample, self.visuals.as_mut()) {
                    v.truth(s);
                }
                return;
            }
            self.next_ns[i] = t - t % self.period_ns + self.period_ns;
        }
        self.outlet.log_sample(sample, self.visuals.as_mut(), true);
    }

    /// The channels (for `/log`).
    pub fn outlet(&self) -> &Outlet {
        &self.outlet
    }

    /// Stops the server.
    pub fn stop(&mut self) {
        if let Some(s) = self.server.take() {
            // Waits for the connections to close.
            drop(s.stop());
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.stop();
    }
}
