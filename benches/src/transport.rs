//! Transport micro-benchmark: round trips of the real wire samples between two processes over
//! iceoryx2 (through `aerobot-transport`, with each [`WaitStrategy`]), the same samples over a
//! Unix datagram socket with bincode (the baseline every ratio refers to), and crossbeam
//! channels between two threads of one process (the in-process lower bound).
//!
//! A case = mechanism × sample type × pacing (1 kHz or flat out) × placement (both ends on one
//! CPU or on two). The measuring side ("ping") runs on its own thread, pinned; the echo side is
//! this benchmark's binary re-executed as `aerobot-bench echo …` (pinned by itself), or a
//! second thread for crossbeam. Each round trip records:
//! * round trip: ping's `CLOCK_MONOTONIC` before sending → after receiving the answer;
//! * one way: before sending → the echo's receive time (written by the echo into
//!   `header.sim_time_ns`; both ends read the same clock).

use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use aerobot_msgs::{ActuatorCommand, ControllerStatus, SensorSample, StateEstimate};
use aerobot_process::{monotonic_ns, sleep_until_ns};
use aerobot_transport::{
    ENV_PREFIX, PubSubQos, Publisher, Subscriber, Transport, TransportConfig, WaitError,
    WaitStrategy,
};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use crate::codec::{BenchSample, CodecError, MAX_ENCODED, SampleKind};
use crate::cpu::place_thread;
use crate::stats::{LatencySummary, latency_histogram, record};

/// `header.seq` of the sample that tells an echo process to exit.
pub const STOP_SEQ: u64 = u64::MAX;
/// How long the ping side waits for one answer before counting it lost.
pub const ANSWER_TIMEOUT: Duration = Duration::from_millis(100);
/// How long an echo process waits for the next ping before giving up (the ping side died).
pub const ECHO_IDLE_TIMEOUT: Duration = Duration::from_secs(10);
/// How long the ping side waits for the echo process to connect.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// Tick period of the paced cases (1 kHz), ns.
pub const PACED_PERIOD_NS: u64 = 1_000_000;

/// How the two ends exchange samples.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Mechanism {
    /// iceoryx2, both ends sleep on the topic's event listener ([`WaitStrategy::Block`]).
    IoxBlock,
    /// iceoryx2, poll for the spin time, then block ([`WaitStrategy::SpinThenBlock`]).
    IoxSpin,
    /// iceoryx2, both ends busy-poll ([`WaitStrategy::BusyPoll`]).
    IoxBusy,
    /// iceoryx2, both ends pre-wake ([`WaitStrategy::PreWake`]: block until 20 µs before the
    /// next 1 kHz sample is due, poll until 100 µs after, then block). Flat out, every sample
    /// comes early and ends the blocking phase: it then measures the blocking path.
    #[value(name = "iox-prewake")]
    #[serde(rename = "iox-prewake")]
    IoxPreWake,
    /// Unix datagram socket between two processes, bincode-encoded, blocking `recv` (baseline).
    UnixSocket,
    /// crossbeam bounded channels between two threads of this process, blocking `recv`.
    Crossbeam,
}

impl Mechanism {
    /// Every mechanism.
    pub const ALL: [Mechanism; 6] = [
        Mechanism::IoxBlock,
        Mechanism::IoxSpin,
        Mechanism::IoxBusy,
        Mechanism::IoxPreWake,
        Mechanism::UnixSocket,
        Mechanism::Crossbeam,
    ];

    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Mechanism::IoxBlock => "iox-block",
            Mechanism::IoxSpin => "iox-spin",
            Mechanism::IoxBusy => "iox-busy",
            Mechanism::IoxPreWake => "iox-prewake",
            Mechanism::UnixSocket => "unix-socket",
            Mechanism::Crossbeam => "crossbeam",
        }
    }

    /// The transport wait strategy of an iceoryx2 mechanism.
    pub fn wait_strategy(self, spin: Duration) -> Option<WaitStrategy> {
        match self {
            Mechanism::IoxBlock => Some(WaitStrategy::Block),
            Mechanism::IoxSpin => Some(WaitStrategy::SpinThenBlock { spin }),
            Mechanism::IoxBusy => Some(WaitStrategy::BusyPoll),
            Mechanism::IoxPreWake => Some(crate::full_loop::Wait::Prewake.strategy()),
            Mechanism::UnixSocket | Mechanism::Crossbeam => None,
        }
    }

    fn busy(self) -> bool {
        matches!(self, Mechanism::IoxBusy)
    }
}

/// When the ping side sends.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Pacing {
    /// One round trip per 1 ms tick (absolute deadlines), like the control loop.
    Hz1000,
    /// The next round trip right after the previous answer.
    FlatOut,
}

impl Pacing {
    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Pacing::Hz1000 => "1kHz",
            Pacing::FlatOut => "flat-out",
        }
    }
}

/// Where the two ends run.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// Both on [`TransportBenchConfig::same_cpu`].
    SameCore,
    /// Ping on [`TransportBenchConfig::split_cpus`]`.0`, echo on `.1`.
    SplitCores,
}

impl Placement {
    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Placement::SameCore => "same-core",
            Placement::SplitCores => "split-cores",
        }
    }
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct TransportBenchConfig {
    /// Mechanisms (the socket baseline is needed for the ratios).
    pub mechanisms: Vec<Mechanism>,
    /// Sample types.
    pub samples: Vec<SampleKind>,
    /// Pacings.
    pub pacings: Vec<Pacing>,
    /// Placements.
    pub placements: Vec<Placement>,
    /// Length of each paced case.
    pub paced_duration: Duration,
    /// Round trips of each flat-out case (fewer if [`Self::flat_max_duration`] passes first).
    pub flat_round_trips: u64,
    /// Time limit of each flat-out case.
    pub flat_max_duration: Duration,
    /// Unrecorded round trips before each case.
    pub warmup: u64,
    /// CPU of both ends in [`Placement::SameCore`].
    pub same_cpu: usize,
    /// CPUs (ping, echo) in [`Placement::SplitCores`].
    pub split_cpus: (usize, usize),
    /// Spin time of [`Mechanism::IoxSpin`] (the services' `--wait spin` uses 200 µs).
    pub spin: Duration,
    /// Run both ends under `SCHED_FIFO` at this priority (`None`: `SCHED_OTHER`). Busy-poll
    /// cases on one core are skipped then (two FIFO spinners on one CPU starve each other).
    pub fifo: Option<i32>,
    /// The `aerobot-bench` executable, re-executed as the echo process.
    pub peer_exe: PathBuf,
    /// Folder for the Unix sockets (created, and removed at the end).
    pub socket_dir: PathBuf,
    /// iceoryx2 prefix isolating this run (`AEROBOT_IOX_PREFIX` of the echo processes).
    pub iox_prefix: String,
}

impl TransportBenchConfig {
    /// Every case, with the given timing, the echo executable `peer_exe` and a prefix and
    /// socket folder unique to this process.
    pub fn new(peer_exe: PathBuf, paced: Duration, flat_round_trips: u64) -> Self {
        let pid = std::process::id();
        Self {
            mechanisms: Mechanism::ALL.to_vec(),
            samples: SampleKind::ALL.to_vec(),
            pacings: vec![Pacing::Hz1000, Pacing::FlatOut],
            placements: vec![Placement::SameCore, Placement::SplitCores],
            paced_duration: paced,
            flat_round_trips,
            flat_max_duration: Duration::from_secs(5),
            warmup: 50,
            same_cpu: 1,
            split_cpus: (0, 1),
            spin: Duration::from_micros(200),
            fifo: None,
            peer_exe,
            socket_dir: std::env::temp_dir().join(format!("aerobot-bench-{pid}")),
            iox_prefix: format!("aerobot_bench_{pid}_"),
        }
    }

    fn cpus(&self, placement: Placement) -> (usize, usize) {
        match placement {
            Placement::SameCore => (self.same_cpu, self.same_cpu),
            Placement::SplitCores => self.split_cpus,
        }
    }
}

/// Why the benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum TransportBenchError {
    /// iceoryx2 transport could not be opened.
    #[error("iceoryx2 transport: {0}")]
    Open(#[from] aerobot_transport::OpenError),
    /// A publisher could not be created.
    #[error("iceoryx2 publisher: {0}")]
    Publisher(#[from] aerobot_transport::PublisherError),
    /// A subscriber could not be created.
    #[error("iceoryx2 subscriber: {0}")]
    Subscriber(#[from] aerobot_transport::SubscriberError),
    /// Publishing failed.
    #[error("iceoryx2 publish: {0}")]
    Publish(#[from] aerobot_transport::PublishError),
    /// Waiting failed.
    #[error("iceoryx2 wait: {0}")]
    Wait(#[from] WaitError),
    /// SIGINT/SIGTERM.
    #[error("interrupted")]
    Interrupted,
    /// Socket I/O.
    #[error("unix socket {path}: {source}")]
    Socket {
        /// Socket path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// bincode.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// The echo process could not be started.
    #[error("cannot start the echo process {exe}: {source}")]
    Spawn {
        /// Executable.
        exe: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The echo side did not connect in time.
    #[error("{mechanism} echo for {sample} did not connect within {CONNECT_TIMEOUT:?}")]
    Connect {
        /// Mechanism.
        mechanism: &'static str,
        /// Sample type.
        sample: &'static str,
    },
    /// The echo process exited with an error.
    #[error("echo process ({mechanism}, {sample}) exited with {status}")]
    Echo {
        /// Mechanism.
        mechanism: &'static str,
        /// Sample type.
        sample: &'static str,
        /// Its exit status.
        status: String,
    },
    /// The measuring thread panicked.
    #[error("the measuring thread panicked")]
    Panicked,
    /// The socket folder could not be created.
    #[error("{path}: {source}")]
    Dir {
        /// Folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// One measured case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseResult {
    /// Mechanism.
    pub mechanism: Mechanism,
    /// Sample type.
    pub sample: SampleKind,
    /// Sample size in memory, bytes.
    pub sample_bytes: usize,
    /// Pacing.
    pub pacing: Pacing,
    /// Placement.
    pub placement: Placement,
    /// CPUs (ping, echo).
    pub cpus: (usize, usize),
    /// `SCHED_FIFO` priority of both ends, if any.
    pub fifo: Option<i32>,
    /// Why it was not run (then the summaries are empty).
    pub skipped: Option<String>,
    /// Round-trip latency.
    pub round_trip: LatencySummary,
    /// One-way latency ping → echo.
    pub one_way: LatencySummary,
    /// Round trips without an answer within [`ANSWER_TIMEOUT`].
    pub lost: u64,
    /// Wall time of the case, s.
    pub wall_s: f64,
    /// Round-trip p50 / the socket baseline's p50 (same sample, pacing, placement, run).
    pub ratio_p50_vs_socket: Option<f64>,
    /// Round-trip p99 / the socket baseline's p99.
    pub ratio_p99_vs_socket: Option<f64>,
    /// Warnings of the thread placement (e.g. SCHED_FIFO not permitted).
    pub warnings: Vec<String>,
    /// The round-trip histogram (not serialised).
    #[serde(skip)]
    pub round_trip_histogram: Option<Histogram<u64>>,
}

/// Result of [`run_transport_bench`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TransportReport {
    /// Every case, in run order.
    pub cases: Vec<CaseResult>,
    /// iceoryx2 prefix used.
    pub iox_prefix: String,
    /// Files of that prefix still present after the run (should be empty).
    pub leftover_files: Vec<String>,
}

struct Measured {
    rtt: Histogram<u64>,
    one_way: Histogram<u64>,
    lost: u64,
}

/// The ping side's view of a link.
trait PingLink<T> {
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError>;
    /// The next answer, `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError>;
}

/// The echo side's view of a link.
trait EchoLink<T> {
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError>;
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError>;
}

struct Iox<T: BenchSample> {
    tx: Publisher<T>,
    rx: Subscriber<T>,
    strategy: WaitStrategy,
}

fn iox_recv<T: BenchSample>(
    rx: &mut Subscriber<T>,
    timeout: Duration,
    strategy: WaitStrategy,
) -> Result<Option<T>, TransportBenchError> {
    match rx.wait_for(timeout, strategy) {
        Ok(s) => Ok(s),
        Err(WaitError::Interrupted) => Err(TransportBenchError::Interrupted),
        Err(e) => Err(e.into()),
    }
}

impl<T: BenchSample> PingLink<T> for Iox<T> {
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError> {
        Ok(self.tx.publish(s)?)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError> {
        iox_recv(&mut self.rx, timeout, self.strategy)
    }
}

impl<T: BenchSample> EchoLink<T> for Iox<T> {
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError> {
        iox_recv(&mut self.rx, timeout, self.strategy)
    }
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError> {
        Ok(self.tx.publish(s)?)
    }
}

struct Uds {
    sock: UnixDatagram,
    path: PathBuf,
    buf: [u8; MAX_ENCODED],
    timeout: Option<Duration>,
}

impl Uds {
    fn io(&self) -> impl FnOnce(std::io::Error) -> TransportBenchError + '_ {
        move |source| TransportBenchError::Socket {
            path: self.path.clone(),
            source,
        }
    }

    fn send_sample<T: BenchSample>(&mut self, s: &T) -> Result<(), TransportBenchError> {
        let n = s.encode(&mut self.buf)?;
        self.sock
            .send(&self.buf[..n])
            .map_err(|source| TransportBenchError::Socket {
                path: self.path.clone(),
                source,
            })?;
        Ok(())
    }

    fn recv_sample<T: BenchSample>(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<T>, TransportBenchError> {
        if self.timeout != Some(timeout) {
            self.sock
                .set_read_timeout(Some(timeout))
                .map_err(self.io())?;
            self.timeout = Some(timeout);
        }
        match self.sock.recv(&mut self.buf) {
            Ok(n) => Ok(Some(T::decode(&self.buf[..n])?)),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(None),
            Err(source) => Err(TransportBenchError::Socket {
                path: self.path.clone(),
                source,
            }),
        }
    }
}

impl<T: BenchSample> PingLink<T> for Uds {
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError> {
        self.send_sample(s)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError> {
        self.recv_sample(timeout)
    }
}

impl<T: BenchSample> EchoLink<T> for Uds {
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError> {
        self.recv_sample(timeout)
    }
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError> {
        self.send_sample(s)
    }
}

struct Channel<T> {
    tx: crossbeam_channel::Sender<T>,
    rx: crossbeam_channel::Receiver<T>,
}

impl<T: BenchSample> PingLink<T> for Channel<T> {
    fn send(&mut self, s: &T) -> Result<(), TransportBenchError> {
        // The echo thread outlives the measurement; a failed send shows up as a lost answer.
        let _ = self.tx.send(*s);
        Ok(())
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<T>, TransportBenchError> {
        Ok(self.rx.recv_timeout(timeout).ok())
    }
}

/// Pacing, warm-up and recording: the measuring loop shared by every mechanism.
fn measure<T: BenchSample, L: PingLink<T>>(
    link: &mut L,
    pacing: Pacing,
    cfg: &TransportBenchConfig,
) -> Result<Measured, TransportBenchError> {
    let mut m = Measured {
        rtt: latency_histogram(),
        one_way: latency_histogram(),
        lost: 0,
    };
    let mut sample = T::example();
    let start = Instant::now();
    let (limit_n, limit_t) = match pacing {
        Pacing::Hz1000 => (u64::MAX, cfg.paced_duration),
        Pacing::FlatOut => (cfg.flat_round_trips, cfg.flat_max_duration),
    };
    let mut next = monotonic_ns();
    let mut measuring_since = None;
    let mut recorded = 0u64;
    let mut seq = 0u64;
    loop {
        seq += 1;
        let warm = seq <= cfg.warmup;
        if !warm {
            let since = *measuring_since.get_or_insert_with(Instant::now);
            if recorded >= limit_n || since.elapsed() >= limit_t {
                break;
            }
        } else if start.elapsed() > limit_t + CONNECT_TIMEOUT {
            // Warm-up that cannot finish: nothing answers.
            break;
        }
        if pacing == Pacing::Hz1000 {
            next += PACED_PERIOD_NS;
            let now = monotonic_ns();
            if now > next + PACED_PERIOD_NS {
                next = now; // more than a tick behind: restart the schedule, no burst
            }
            sleep_until_ns(next);
        }
        sample.header_mut().seq = seq;
        let t0 = monotonic_ns();
        link.send(&sample)?;
        loop {
            match link.recv(ANSWER_TIMEOUT)? {
                Some(answer) if answer.header().seq == seq => {
                    let t1 = monotonic_ns();
                    if !warm {
                        record(&mut m.rtt, t1.saturating_sub(t0));
                        record(
                            &mut m.one_way,
                            answer.header().sim_time_ns.saturating_sub(t0),
                        );
                        recorded += 1;
                    }
                    break;
                }
                Some(_) => {} // a late answer to an earlier round trip
                None => {
                    if !warm {
                        m.lost += 1;
                        recorded += 1;
                    }
                    break;
                }
            }
        }
    }
    Ok(m)
}

/// The echo loop: answer every sample with its copy, receive time in `header.sim_time_ns`,
/// until [`STOP_SEQ`] or [`ECHO_IDLE_TIMEOUT`] without a sample.
fn echo_loop<T: BenchSample, L: EchoLink<T>>(link: &mut L) -> Result<u64, TransportBenchError> {
    let mut answered = 0;
    loop {
        let Some(mut s) = link.recv(ECHO_IDLE_TIMEOUT)? else {
            return Ok(answered);
        };
        if s.header().seq == STOP_SEQ {
            return Ok(answered);
        }
        s.header_mut().sim_time_ns = monotonic_ns();
        link.send(&s)?;
        answered += 1;
    }
}

/// What an echo process was asked to do (`aerobot-bench echo …`).
#[derive(Debug, Clone)]
pub struct EchoArgs {
    /// Mechanism (iceoryx2 or socket; crossbeam has no echo process).
    pub mechanism: Mechanism,
    /// Sample type.
    pub sample: SampleKind,
    /// CPU to pin to.
    pub cpu: usize,
    /// SCHED_FIFO priority.
    pub fifo: Option<i32>,
    /// Spin time of [`Mechanism::IoxSpin`].
    pub spin: Duration,
    /// Socket folder ([`Mechanism::UnixSocket`]).
    pub socket_dir: PathBuf,
}

fn ping_path(dir: &Path, sample: SampleKind) -> PathBuf {
    dir.join(format!("{}-ping.sock", sample.name()))
}

fn echo_path(dir: &Path, sample: SampleKind) -> PathBuf {
    dir.join(format!("{}-echo.sock", sample.name()))
}

/// Runs the echo side in this process (the `echo` subcommand); returns the answered count.
/// The iceoryx2 prefix comes from `AEROBOT_IOX_PREFIX`.
pub fn run_echo(args: &EchoArgs) -> Result<u64, TransportBenchError> {
    for w in place_thread(args.cpu, args.fifo).warnings {
        eprintln!("aerobot-bench echo: warning: {w}");
    }
    match args.sample {
        SampleKind::Sensor => echo_typed::<SensorSample>(args),
        SampleKind::Estimate => echo_typed::<StateEstimate>(args),
        SampleKind::Command => echo_typed::<ActuatorCommand>(args),
        SampleKind::ControllerStatus => echo_typed::<ControllerStatus>(args),
    }
}

fn echo_typed<T: BenchSample>(args: &EchoArgs) -> Result<u64, TransportBenchError> {
    if let Some(strategy) = args.mechanism.wait_strategy(args.spin) {
        let transport = Transport::open(&TransportConfig::new("bench_echo"))?;
        let qos = PubSubQos::default();
        let mut link = Iox {
            rx: transport.subscriber::<T>(T::PING_TOPIC, &qos)?,
            tx: transport.publisher::<T>(T::PONG_TOPIC, &qos)?,
            strategy,
        };
        echo_loop(&mut link)
    } else {
        let path = echo_path(&args.socket_dir, args.sample);
        let _ = std::fs::remove_file(&path);
        let sock = UnixDatagram::bind(&path).map_err(|source| TransportBenchError::Socket {
            path: path.clone(),
            source,
        })?;
        let peer = ping_path(&args.socket_dir, args.sample);
        sock.connect(&peer)
            .map_err(|source| TransportBenchError::Socket {
                path: peer.clone(),
                source,
            })?;
        let mut link = Uds {
            sock,
            path: path.clone(),
            buf: [0; MAX_ENCODED],
            timeout: None,
        };
        // Hello: the ping side learns that the echo socket exists.
        let hello = T::example();
        EchoLink::<T>::send(&mut link, &hello)?;
        let r = echo_loop::<T, _>(&mut link);
        let _ = std::fs::remove_file(&path);
        r
    }
}

struct EchoProcess {
    child: Child,
    mechanism: &'static str,
    sample: &'static str,
}

impl EchoProcess {
    fn spawn(
        cfg: &TransportBenchConfig,
        mechanism: Mechanism,
        sample: SampleKind,
        cpu: usize,
    ) -> Result<EchoProcess, TransportBenchError> {
        let mut cmd = Command::new(&cfg.peer_exe);
        cmd.arg("echo")
            .args(["--mechanism", mechanism.name()])
            .args(["--sample", sample.name()])
            .args(["--cpu", &cpu.to_string()])
            .args(["--spin-us", &cfg.spin.as_micros().to_string()])
            .arg("--socket-dir")
            .arg(&cfg.socket_dir)
            .env(ENV_PREFIX, &cfg.iox_prefix)
            .env_remove(aerobot_process::ENV_RT)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit());
        if let Some(p) = cfg.fifo {
            cmd.args(["--fifo", &p.to_string()]);
        }
        let child = cmd.spawn().map_err(|source| TransportBenchError::Spawn {
            exe: cfg.peer_exe.clone(),
            source,
        })?;
        Ok(EchoProcess {
            child,
            mechanism: mechanism.name(),
            sample: sample.name(),
        })
    }

    /// Waits for the exit (killing it after 5 s); an error exit is an error.
    fn finish(mut self) -> Result<(), TransportBenchError> {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) if status.success() => return Ok(()),
                Ok(Some(status)) => {
                    return Err(TransportBenchError::Echo {
                        mechanism: self.mechanism,
                        sample: self.sample,
                        status: status.to_string(),
                    });
                }
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                _ => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    return Err(TransportBenchError::Echo {
                        mechanism: self.mechanism,
                        sample: self.sample,
                        status: "no exit within 5 s (killed)".into(),
                    });
                }
            }
        }
    }

    fn exited(&mut self) -> Option<String> {
        match self.child.try_wait() {
            Ok(Some(s)) => Some(s.to_string()),
            _ => None,
        }
    }
}

impl Drop for EchoProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn wait_connected(
    echo: &mut EchoProcess,
    mut ready: impl FnMut() -> Result<bool, TransportBenchError>,
) -> Result<(), TransportBenchError> {
    let deadline = Instant::now() + CONNECT_TIMEOUT;
    while !ready()? {
        if let Some(status) = echo.exited() {
            return Err(TransportBenchError::Echo {
                mechanism: echo.mechanism,
                sample: echo.sample,
                status,
            });
        }
        if Instant::now() >= deadline {
            return Err(TransportBenchError::Connect {
                mechanism: echo.mechanism,
                sample: echo.sample,
            });
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

fn run_iox<T: BenchSample>(
    cfg: &TransportBenchConfig,
    mechanism: Mechanism,
    pacing: Pacing,
    echo_cpu: usize,
    strategy: WaitStrategy,
) -> Result<Measured, TransportBenchError> {
    let transport =
        Transport::open(&TransportConfig::new("bench_ping").with_prefix(&cfg.iox_prefix))?;
    let qos = PubSubQos::default();
    let mut link = Iox {
        tx: transport.publisher::<T>(T::PING_TOPIC, &qos)?,
        rx: transport.subscriber::<T>(T::PONG_TOPIC, &qos)?,
        strategy,
    };
    let mut echo = EchoProcess::spawn(cfg, mechanism, T::KIND, echo_cpu)?;
    wait_connected(&mut echo, || {
        Ok(link.tx.subscriber_count() > 0 && link.rx.has_publishers())
    })?;
    let m = measure::<T, _>(&mut link, pacing, cfg)?;
    let mut stop = T::example();
    stop.header_mut().seq = STOP_SEQ;
    link.tx.publish(&stop)?;
    echo.finish()?;
    Ok(m)
}

fn run_uds<T: BenchSample>(
    cfg: &TransportBenchConfig,
    pacing: Pacing,
    echo_cpu: usize,
) -> Result<Measured, TransportBenchError> {
    let path = ping_path(&cfg.socket_dir, T::KIND);
    let _ = std::fs::remove_file(&path);
    let sock = UnixDatagram::bind(&path).map_err(|source| TransportBenchError::Socket {
        path: path.clone(),
        source,
    })?;
    let mut link = Uds {
        sock,
        path: path.clone(),
        buf: [0; MAX_ENCODED],
        timeout: None,
    };
    let mut echo = EchoProcess::spawn(cfg, Mechanism::UnixSocket, T::KIND, echo_cpu)?;
    // The echo's hello datagram says its socket is bound.
    wait_connected(&mut echo, || {
        Ok(PingLink::<T>::recv(&mut link, Duration::from_millis(5))?.is_some())
    })?;
    let peer = echo_path(&cfg.socket_dir, T::KIND);
    link.sock
        .connect(&peer)
        .map_err(|source| TransportBenchError::Socket {
            path: peer.clone(),
            source,
        })?;
    let m = measure::<T, _>(&mut link, pacing, cfg)?;
    let mut stop = T::example();
    stop.header_mut().seq = STOP_SEQ;
    PingLink::<T>::send(&mut link, &stop)?;
    let r = echo.finish();
    let _ = std::fs::remove_file(&path);
    r.map(|()| m)
}

fn run_crossbeam<T: BenchSample>(
    cfg: &TransportBenchConfig,
    pacing: Pacing,
    echo_cpu: usize,
) -> Result<Measured, TransportBenchError> {
    let (ping_tx, ping_rx) = crossbeam_channel::bounded::<T>(64);
    let (pong_tx, pong_rx) = crossbeam_channel::bounded::<T>(64);
    let fifo = cfg.fifo;
    let echo = std::thread::spawn(move || {
        let _ = place_thread(echo_cpu, fifo);
        while let Ok(mut s) = ping_rx.recv() {
            s.header_mut().sim_time_ns = monotonic_ns();
            if pong_tx.send(s).is_err() {
                break;
            }
        }
    });
    let mut link = Channel {
        tx: ping_tx,
        rx: pong_rx,
    };
    let m = measure::<T, _>(&mut link, pacing, cfg);
    drop(link); // disconnects: the echo thread ends
    echo.join().map_err(|_| TransportBenchError::Panicked)?;
    m
}

fn run_case_typed<T: BenchSample>(
    cfg: &TransportBenchConfig,
    mechanism: Mechanism,
    pacing: Pacing,
    echo_cpu: usize,
) -> Result<Measured, TransportBenchError> {
    match mechanism.wait_strategy(cfg.spin) {
        Some(strategy) => run_iox::<T>(cfg, mechanism, pacing, echo_cpu, strategy),
        None if mechanism == Mechanism::UnixSocket => run_uds::<T>(cfg, pacing, echo_cpu),
        None => run_crossbeam::<T>(cfg, pacing, echo_cpu),
    }
}

/// Runs one case on a fresh thread pinned as the placement says (the caller's thread keeps its
/// affinity and policy).
pub fn run_case(
    cfg: &TransportBenchConfig,
    mechanism: Mechanism,
    sample: SampleKind,
    pacing: Pacing,
    placement: Placement,
) -> Result<CaseResult, TransportBenchError> {
    let cpus = cfg.cpus(placement);
    let mut result = CaseResult {
        mechanism,
        sample,
        sample_bytes: sample.size(),
        pacing,
        placement,
        cpus,
        fifo: cfg.fifo,
        skipped: None,
        round_trip: LatencySummary::default(),
        one_way: LatencySummary::default(),
        lost: 0,
        wall_s: 0.0,
        ratio_p50_vs_socket: None,
        ratio_p99_vs_socket: None,
        warnings: Vec::new(),
        round_trip_histogram: None,
    };
    if cfg.fifo.is_some() && mechanism.busy() && cpus.0 == cpus.1 {
        result.skipped =
            Some("two SCHED_FIFO busy-pollers on one CPU starve each other".to_string());
        return Ok(result);
    }
    let started = Instant::now();
    let worker_cfg = cfg.clone();
    let (warnings, measured) = std::thread::scope(|s| {
        s.spawn(move || {
            let warnings = place_thread(cpus.0, worker_cfg.fifo).warnings;
            let m = match sample {
                SampleKind::Sensor => {
                    run_case_typed::<SensorSample>(&worker_cfg, mechanism, pacing, cpus.1)
                }
                SampleKind::Estimate => {
                    run_case_typed::<StateEstimate>(&worker_cfg, mechanism, pacing, cpus.1)
                }
                SampleKind::Command => {
                    run_case_typed::<ActuatorCommand>(&worker_cfg, mechanism, pacing, cpus.1)
                }
                SampleKind::ControllerStatus => {
                    run_case_typed::<ControllerStatus>(&worker_cfg, mechanism, pacing, cpus.1)
                }
            };
            (warnings, m)
        })
        .join()
        .map_err(|_| TransportBenchError::Panicked)
    })?;
    let m = measured?;
    result.warnings = warnings;
    result.wall_s = started.elapsed().as_secs_f64();
    result.round_trip = LatencySummary::of(&m.rtt);
    result.one_way = LatencySummary::of(&m.one_way);
    result.lost = m.lost;
    result.round_trip_histogram = Some(m.rtt);
    Ok(result)
}

/// Fills the ratios of every case to the socket case with the same sample, pacing and
/// placement.
pub fn fill_ratios(cases: &mut [CaseResult]) {
    let baselines: Vec<(SampleKind, Pacing, Placement, LatencySummary)> = cases
        .iter()
        .filter(|c| c.mechanism == Mechanism::UnixSocket && c.round_trip.count > 0)
        .map(|c| (c.sample, c.pacing, c.placement, c.round_trip))
        .collect();
    for c in cases.iter_mut() {
        let Some(base) = baselines
            .iter()
            .find(|b| b.0 == c.sample && b.1 == c.pacing && b.2 == c.placement)
            .map(|b| b.3)
        else {
            continue;
        };
        if c.round_trip.count == 0 {
            continue;
        }
        let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
        c.ratio_p50_vs_socket = ratio(c.round_trip.p50_ns, base.p50_ns);
        c.ratio_p99_vs_socket = ratio(c.round_trip.p99_ns, base.p99_ns);
    }
}

/// Runs every case of `cfg` (sample-major, then placement, pacing, mechanism, so each socket
/// baseline is measured next to the cases compared with it), calls `progress` after each, then
/// removes the run's iceoryx2 instance counter and socket folder and lists what is left.
pub fn run_transport_bench(
    cfg: &TransportBenchConfig,
    mut progress: impl FnMut(&CaseResult),
) -> Result<TransportReport, TransportBenchError> {
    std::fs::create_dir_all(&cfg.socket_dir).map_err(|source| TransportBenchError::Dir {
        path: cfg.socket_dir.clone(),
        source,
    })?;
    let mut cases = Vec::new();
    let outcome: Result<(), TransportBenchError> = (|| {
        for &sample in &cfg.samples {
            for &placement in &cfg.placements {
                for &pacing in &cfg.pacings {
                    for &mechanism in &cfg.mechanisms {
                        let c = run_case(cfg, mechanism, sample, pacing, placement)?;
                        progress(&c);
                        cases.push(c);
                    }
                }
            }
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&cfg.socket_dir);
    let _ = Transport::remove_instance_segment(
        &TransportConfig::new("bench_cleanup").with_prefix(&cfg.iox_prefix),
    );
    outcome?;
    fill_ratios(&mut cases);
    Ok(TransportReport {
        cases,
        iox_prefix: cfg.iox_prefix.clone(),
        leftover_files: aerobot_transport::leftovers(&cfg.iox_prefix)
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
    })
}
