//! The recording process: subscribe to every topic, hand samples to the writer thread, count.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use aerobot_msgs::{
    ActuatorCommand, ControllerStatus, Disturbance, Heartbeat, MotionCommand, Plan, PlanRequest,
    ProcessId, ProcessState, SensorSample, StateEstimate,
};
use aerobot_transport::{
    PubSubQos, Publisher, PublisherError, ReceiveError, Subscriber, SubscriberError, Transport,
};
use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError};

use aerobot_recording::{
    GapCounter, RecordingWriter, RunDescription, Sample, TOPIC_COUNT, Topic, TopicMessage,
    TopicStats, WriteError, WriteSummary,
};

use crate::live::{Live, LiveError, LiveOptions};
use crate::log_layer::{LogLines, LogTail};

/// Default capacity of the queue between the receiving loop and the writer thread, samples
/// (≈ 12 MB, 8 s of the four 1 kHz topics).
pub const CHANNEL_CAPACITY: usize = 32_768;
/// Longest sleep of the receiving loop and of the writer thread when nothing is queued (their
/// queues are polled: nobody wakes them). Every wake-up costs CPU beyond the samples it handles
/// (the caches refilled with the recorder's queues, encoder and compressor state, measured
/// with the recorder's own `cpu_us_per_tick`: 5 ms cost ~25 µs per 1 kHz tick more than 20 ms,
/// and 20 ms ~10 µs more than 100 ms), so the recorder wakes seldom: 100 ms fill a 2048-sample
/// queue to 5 % at 1 kHz. A faster stream (lockstep) shortens the receiving loop's sleep to
/// keep its queues under a quarter full ([`adaptive_wait`]).
pub const IDLE_WAIT: Duration = Duration::from_millis(100);
/// [`IDLE_WAIT`] while serving the live view, so that it shows the run as it happens (a client
/// gets the live rate's messages in bursts of at most this long).
pub const LIVE_IDLE_WAIT: Duration = Duration::from_millis(20);
/// Shortest sleep of [`adaptive_wait`].
pub const MIN_WAIT: Duration = Duration::from_millis(1);
/// The sleep when some topic only has a queue shallower than [`DEEP_QUEUE`] (it existed
/// before the recorder with a small limit, e.g. 4): drain every millisecond.
pub const IDLE_WAIT_SHALLOW: Duration = Duration::from_millis(1);
/// Queue depth from which [`IDLE_WAIT`] is safe, samples.
pub const DEEP_QUEUE: usize = 16;
/// Period of the recorder's own [`Heartbeat`].
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(100);
/// Most samples taken from one subscriber per pass, so one busy topic cannot starve the others.
pub const MAX_BATCH: usize = 1024;

/// Most passes over the subscribers after a stop (each takes what is queued; publishers that
/// keep publishing cannot hold the recorder up).
pub const FINAL_DRAIN_PASSES: usize = 8;

/// Subscriber queue the recorder asks for on `topic`, samples: 2048 (2 s at 1 kHz) on the
/// 1 kHz topics, 64 for plans (≈ 2.9 kB each), 256 elsewhere.
pub fn recorder_buffer(topic: Topic) -> usize {
    match topic {
        Topic::Sensor | Topic::Estimate | Topic::Command | Topic::ControllerStatus => 2048,
        Topic::Plan => 64,
        _ => 256,
    }
}

/// Smaller subscriber queues the recorder falls back to, deepest first, when a topic already
/// exists with a smaller limit than [`recorder_buffer`] (64 is what the physics process and its
/// peers use, 4 is [`PubSubQos::default`]).
pub const FALLBACK_BUFFERS: [usize; 4] = [256, 64, 16, 4];

/// QoS the recorder opens (or creates) `topic` with: [`PubSubQos::default`] with a
/// `buffer`-sample subscriber queue.
///
/// iceoryx2 fixes a topic's largest subscriber queue when the first process creates it; the
/// others may ask for less, not more. The launcher therefore starts the recorder first and
/// waits for its ready file: the recorder creates every topic with room for its deep queues
/// ([`recorder_buffer`]), and nothing is lost even when it is descheduled for a while. If a
/// topic already exists with a smaller limit, the recorder takes the deepest of
/// [`FALLBACK_BUFFERS`] it allows (warning, listed in [`RecordSummary::shallow_topics`]) and
/// relies on draining at least every [`IDLE_WAIT_SHALLOW`].
pub fn recorder_qos(buffer: usize) -> PubSubQos {
    PubSubQos {
        subscriber_max_buffer_size: buffer,
        ..PubSubQos::default()
    }
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// Output MCAP file (created or truncated; missing directories are created).
    pub out: PathBuf,
    /// Stop after this much wall time; `None`: until SIGINT/SIGTERM (or [`Self::stop`]).
    pub duration: Option<Duration>,
    /// Created (empty) once every subscriber exists; removed first if it is left over.
    pub ready_file: Option<PathBuf>,
    /// Capacity of the queue to the writer thread, samples (≥ 1).
    pub channel_capacity: usize,
    /// An additional stop request (tests, embedding): the loop ends once it is `true`.
    pub stop: Option<Arc<AtomicBool>>,
    /// The run's robot description and metadata records, written into the file (and the
    /// URDF to the live view).
    pub description: RunDescription,
    /// Serve the run live too (Foxglove WebSocket).
    pub live: Option<LiveOptions>,
    /// `/log` lines from the tracing layer ([`crate::log_layer`]), if installed.
    pub log_lines: Option<LogLines>,
    /// Write no file, only serve live (`out` is then unused).
    pub live_only: bool,
    /// Put the other processes' log files of this folder on `/log` (the launcher's
    /// `<run>/logs/`; [`LogTail`]).
    pub log_dir: Option<PathBuf>,
}

impl RecordOptions {
    /// The longest sleep of the receiving loop and the writer thread: [`IDLE_WAIT`], or
    /// [`LIVE_IDLE_WAIT`] with the live view.
    pub fn idle_wait(&self) -> Duration {
        if self.live.is_some() {
            LIVE_IDLE_WAIT
        } else {
            IDLE_WAIT
        }
    }

    /// Record into `out` until stopped, no ready file, [`CHANNEL_CAPACITY`].
    pub fn new(out: impl Into<PathBuf>) -> Self {
        RecordOptions {
            out: out.into(),
            duration: None,
            ready_file: None,
            channel_capacity: CHANNEL_CAPACITY,
            stop: None,
            description: RunDescription::default(),
            live: None,
            log_lines: None,
            live_only: false,
            log_dir: None,
        }
    }
}

/// What a recording run did: per-topic counters and the files written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSummary {
    /// The MCAP file.
    pub file: PathBuf,
    /// The JSON summary file, [`summary_path`] of `file`.
    pub summary_file: PathBuf,
    /// Counters per topic, indexed by [`Topic::index`].
    pub topics: [TopicStats; TOPIC_COUNT],
    /// Messages written to the file per topic.
    pub written: WriteSummary,
    /// Subscriber queue obtained per topic, samples (indexed by [`Topic::index`]).
    pub queues: [usize; TOPIC_COUNT],
    /// CPU time of the whole process (every thread) from the first sensor sample received to
    /// the file finished, ns: what recording the run cost ([`RecordSummary::cpu_us_per_tick`]).
    pub cpu_ns: u64,
}

impl RecordSummary {
    /// Topics whose queue is shallower than [`recorder_buffer`] (they existed before the
    /// recorder, see [`recorder_qos`]).
    pub fn shallow_topics(&self) -> Vec<&'static str> {
        Topic::ALL
            .into_iter()
            .filter(|t| self.queues[t.index()] < recorder_buffer(*t))
            .map(Topic::name)
            .collect()
    }

    /// [`Self::cpu_ns`] per sensor sample received (one per 1 kHz tick), µs; `None` before the
    /// first one.
    pub fn cpu_us_per_tick(&self) -> Option<f64> {
        let ticks = self.topics[Topic::Sensor.index()].received;
        (ticks > 0).then(|| self.cpu_ns as f64 * 1e-3 / ticks as f64)
    }

    /// The one-line summary: `{"topics": {"aerobot/sensor": {"received": N, "gaps": G,
    /// "missing": M, "restarts": R, "dropped": D, "written": W, "queue": Q}, ...}, "file": ...,
    /// "written": total, "shallow_topics": [...], "cpu_s": S, "cpu_us_per_tick": U}`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut topics = serde_json::Map::new();
        for t in Topic::ALL {
            let s = &self.topics[t.index()];
            topics.insert(
                t.name().to_owned(),
                serde_json::json!({
                    "received": s.received,
                    "gaps": s.gaps,
                    "missing": s.missing,
                    "restarts": s.restarts,
                    "dropped": s.dropped,
                    "written": self.written.messages[t.index()],
                    "queue": self.queues[t.index()],
                }),
            );
        }
        serde_json::json!({
            "topics": topics,
            "file": self.file.display().to_string(),
            "written": self.written.total(),
            "shallow_topics": self.shallow_topics(),
            "cpu_s": self.cpu_ns as f64 * 1e-9,
            "cpu_us_per_tick": self.cpu_us_per_tick(),
        })
    }
}

/// `FILE.mcap` → `FILE.summary.json` (any other extension is replaced the same way).
pub fn summary_path(out: &Path) -> PathBuf {
    out.with_extension("summary.json")
}

/// Failure of [`run`].
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// `channel_capacity` is 0.
    #[error("RecordOptions::channel_capacity is 0; expected >= 1")]
    ZeroCapacity,
    /// A topic could not be subscribed to.
    #[error("cannot subscribe: {0}")]
    Subscribe(#[from] SubscriberError),
    /// The recorder's heartbeat publisher could not be created.
    #[error("cannot publish the recorder heartbeat: {0}")]
    Heartbeat(#[from] PublisherError),
    /// Receiving from a topic failed.
    #[error(transparent)]
    Receive(#[from] ReceiveError),
    /// The ready file could not be created (or a stale one removed).
    #[error("cannot create ready file {path}: {source}")]
    ReadyFile {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The summary file could not be written.
    #[error("cannot write summary file {path}: {source}")]
    Summary {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The writer thread could not be started.
    #[error("cannot start the MCAP writer thread: {0}")]
    Spawn(std::io::Error),
    /// The live view could not be started.
    #[error(transparent)]
    Live(#[from] LiveError),
    /// The writer thread panicked (a bug).
    #[error("the MCAP writer thread for {path} panicked")]
    WriterPanicked {
        /// The file.
        path: PathBuf,
    },
}

/// Opens `topic` with the deepest queue it allows: [`recorder_buffer`], else the first of
/// [`FALLBACK_BUFFERS`] that works. Returns the subscriber and the QoS used.
fn open_subscriber<T: TopicMessage>(
    transport: &Transport,
) -> Result<(Subscriber<T>, PubSubQos), SubscriberError> {
    let topic = T::TOPIC;
    let wanted = recorder_buffer(topic);
    let first = recorder_qos(wanted);
    // Polled: no listener, so no publisher of the loop notifies (wakes, or sends a datagram
    // to) the recorder; its loop drains every queue every `IDLE_WAIT` instead.
    let mut error = match transport.polled_subscriber::<T>(topic.name(), &first) {
        Ok(s) => return Ok((s, first)),
        Err(e @ SubscriberError::Service { .. }) => e,
        Err(e) => return Err(e),
    };
    for buffer in FALLBACK_BUFFERS.into_iter().filter(|&b| b < wanted) {
        let qos = recorder_qos(buffer);
        match transport.polled_subscriber::<T>(topic.name(), &qos) {
            Ok(s) => {
                tracing::warn!(
                    topic = topic.name(),
                    error = %error,
                    "topic exists with a smaller subscriber queue limit; recording it with a \
                     {buffer}-sample queue (start the recorder before the other processes to \
                     get {wanted})"
                );
                return Ok((s, qos));
            }
            Err(e @ SubscriberError::Service { .. }) => error = e,
            Err(e) => return Err(e),
        }
    }
    Err(error)
}

struct Subscribers {
    sensor: Subscriber<SensorSample>,
    estimate: Subscriber<StateEstimate>,
    command: Subscriber<ActuatorCommand>,
    disturbance: Subscriber<Disturbance>,
    controller_status: Subscriber<ControllerStatus>,
    heartbeat: Subscriber<Heartbeat>,
    plan_request: Subscriber<PlanRequest>,
    plan: Subscriber<Plan>,
    motion: Subscriber<MotionCommand>,
    qos: [PubSubQos; TOPIC_COUNT],
}

impl Subscribers {
    fn open(transport: &Transport) -> Result<Self, SubscriberError> {
        let mut qos = [PubSubQos::default(); TOPIC_COUNT];
        macro_rules! open {
            ($t:ty) => {{
                let (s, q) = open_subscriber::<$t>(transport)?;
                qos[<$t as TopicMessage>::TOPIC.index()] = q;
                s
            }};
        }
        Ok(Subscribers {
            sensor: open!(SensorSample),
            estimate: open!(StateEstimate),
            command: open!(ActuatorCommand),
            disturbance: open!(Disturbance),
            controller_status: open!(ControllerStatus),
            heartbeat: open!(Heartbeat),
            plan_request: open!(PlanRequest),
            plan: open!(Plan),
            motion: open!(MotionCommand),
            qos,
        })
    }

    fn queues(&self) -> [usize; TOPIC_COUNT] {
        self.qos.map(|q| q.subscriber_max_buffer_size)
    }
}

/// What one pass over the subscribers did ([`Sink::drain_all`]).
#[derive(Debug, Clone, Copy)]
struct Pass {
    /// Samples taken.
    taken: usize,
    /// A subscriber gave [`MAX_BATCH`] samples: its queue may not be empty yet.
    more_left: bool,
}

/// The receiving side: counters, the queue to the writer, the newest sim time.
struct Sink {
    tx: Sender<Sample>,
    counter: GapCounter,
    writer_gone: bool,
    last_sim_time_ns: u64,
    /// [`aerobot_process::process_cpu_ns`] when the first sensor sample arrived.
    cpu_at_first_tick: Option<u64>,
}

impl Sink {
    fn accept<T: TopicMessage>(&mut self, sample: T, wrap: fn(T) -> Sample) {
        let topic = T::TOPIC;
        let h = *sample.header();
        self.counter.observe(topic, sample.stream_key(), h.seq);
        if topic == Topic::Sensor {
            self.last_sim_time_ns = h.sim_time_ns;
            if self.cpu_at_first_tick.is_none() {
                self.cpu_at_first_tick = Some(aerobot_process::process_cpu_ns());
            }
        }
        match self.tx.try_send(wrap(sample)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => self.counter.dropped(topic, 1),
            Err(TrySendError::Disconnected(_)) => {
                // The writer thread ended on an I/O error; `run` reports it.
                self.counter.dropped(topic, 1);
                self.writer_gone = true;
            }
        }
    }

    /// Takes up to [`MAX_BATCH`] queued samples from `sub`; returns how many.
    fn drain<T: TopicMessage>(
        &mut self,
        sub: &mut Subscriber<T>,
        wrap: fn(T) -> Sample,
    ) -> Result<usize, ReceiveError> {
        let mut n = 0;
        while n < MAX_BATCH {
            match sub.try_receive()? {
                Some(s) => {
                    self.accept(s, wrap);
                    n += 1;
                }
                None => break,
            }
        }
        Ok(n)
    }

    /// One pass over every subscriber: how many samples it took, and whether some queue may
    /// still hold samples (a subscriber gave its [`MAX_BATCH`]).
    fn drain_all(&mut self, subs: &mut Subscribers) -> Result<Pass, ReceiveError> {
        let taken = [
            self.drain(&mut subs.sensor, Sample::Sensor)?,
            self.drain(&mut subs.estimate, Sample::Estimate)?,
            self.drain(&mut subs.command, Sample::Command)?,
            self.drain(&mut subs.disturbance, Sample::Disturbance)?,
            self.drain(&mut subs.controller_status, Sample::ControllerStatus)?,
            self.drain(&mut subs.heartbeat, Sample::Heartbeat)?,
            self.drain(&mut subs.plan_request, Sample::PlanRequest)?,
            self.drain(&mut subs.plan, |p| Sample::Plan(Box::new(p)))?,
            self.drain(&mut subs.motion, Sample::Motion)?,
        ];
        Ok(Pass {
            taken: taken.iter().sum(),
            more_left: taken.contains(&MAX_BATCH),
        })
    }
}

/// The writer thread's outputs: the file (full rate) and the live view (decimated).
struct Outputs {
    file: Option<RecordingWriter>,
    live: Option<Live>,
    log_lines: Option<LogLines>,
    log_tail: Option<LogTail>,
    last_sim_ns: u64,
    written: WriteSummary,
}

impl Outputs {
    fn write(&mut self, sample: &Sample) -> Result<(), WriteError> {
        self.last_sim_ns = self.last_sim_ns.max(sample.header().sim_time_ns);
        if let Some(f) = self.file.as_mut() {
            f.write(sample)?;
        } else {
            self.written.messages[sample.topic().index()] += 1;
        }
        if let Some(l) = self.live.as_mut() {
            l.offer(sample);
        }
        Ok(())
    }

    /// Moves the queued `/log` lines (this process's and the followed log files') to the
    /// outputs.
    fn logs(&mut self) {
        let (file, live, t) = (&self.file, &self.live, self.last_sim_ns);
        let mut emit = |line: foxglove::messages::Log| {
            if let Some(f) = file {
                f.outlet().log_line(&line, t);
            }
            if let Some(l) = live {
                l.outlet().log_line(&line, t);
            }
        };
        if let Some(lines) = &self.log_lines {
            while let Some(line) = lines.try_next() {
                emit(line);
            }
        }
        if let Some(tail) = self.log_tail.as_mut() {
            tail.poll(&mut emit);
        }
    }

    fn finish(mut self) -> Result<WriteSummary, WriteError> {
        self.logs();
        if let Some(mut l) = self.live.take() {
            l.stop();
        }
        match self.file.take() {
            Some(f) => f.finish(),
            None => Ok(self.written),
        }
    }
}

/// How often the writer thread moves the `/log` lines (this process's, the other processes'
/// log files) to the outputs.
pub const LOG_PERIOD: Duration = Duration::from_millis(100);

/// The writer thread: writes what the receiving loop queued, sleeping `wait` whenever the
/// queue is empty. It polls instead of blocking on the queue, so the receiving loop's sends
/// never wake it (a wake-up per sample cost more CPU than writing the sample), and it ends once
/// the loop has dropped its end of the queue and the queue is empty.
fn writer_loop(
    mut out: Outputs,
    rx: Receiver<Sample>,
    wait: Duration,
) -> Result<WriteSummary, WriteError> {
    let mut next_logs = Instant::now();
    loop {
        match rx.try_recv() {
            Ok(sample) => out.write(&sample)?,
            Err(TryRecvError::Empty) => std::thread::sleep(wait),
            Err(TryRecvError::Disconnected) => break,
        }
        let now = Instant::now();
        if now >= next_logs {
            out.logs();
            next_logs = now + LOG_PERIOD;
        }
    }
    out.finish()
}

fn join_writer(
    handle: JoinHandle<Result<WriteSummary, WriteError>>,
    path: &Path,
) -> Result<WriteSummary, RecordError> {
    match handle.join() {
        Ok(result) => Ok(result?),
        Err(_) => Err(RecordError::WriterPanicked {
            path: path.to_path_buf(),
        }),
    }
}

/// Drain requests received (`SIGUSR1`, see [`block_drain_requests`]).
static DRAIN_REQUESTS: AtomicU64 = AtomicU64::new(0);

extern "C" fn on_drain_request(_signal: libc::c_int) {
    DRAIN_REQUESTS.fetch_add(1, Ordering::Relaxed);
}

/// `SIGUSR1` is a *drain request*: the receiving loop wakes at once, takes every queued
/// sample, and publishes a heartbeat whose `header.source_seq` is the number of requests
/// answered by a pass that began after them. `aerobot-launch` sends it when a process died,
/// before the dead process's iceoryx2 resources are removed (samples the recorder has not
/// taken from a removed publisher are lost), and waits for the answer.
///
/// This blocks the signal on the calling thread, so that every thread started afterwards (the
/// writer, the live server's) has it blocked; the receiving loop installs the handler (after
/// iceoryx2's own signal handler, which would replace it) and unblocks the signal on its own
/// thread, so the signal interrupts the sleep of the thread that must wake. Call it first
/// thing in `main`, before any thread starts.
pub fn block_drain_requests() -> std::io::Result<()> {
    // SAFETY: see `set_drain_request_mask`.
    match unsafe { set_drain_request_mask(libc::SIG_BLOCK) } {
        0 => Ok(()),
        rc => Err(std::io::Error::from_raw_os_error(rc)),
    }
}

/// Installs the drain-request handler (see [`block_drain_requests`]) and unblocks `SIGUSR1` on
/// the calling thread. The handler only increments an atomic (async-signal-safe). It is
/// installed with `SA_RESTART`, so an interrupted system call of the loop's other work is
/// restarted, while its sleep (`nanosleep`, never restarted) ends at once.
fn listen_for_drain_requests() -> std::io::Result<()> {
    // iceoryx2 registers its handlers for every non-fatal signal (SIGUSR1 too) when its signal
    // handler is first used: make that happen before ours is set.
    let _ = aerobot_transport::stop_requested();
    // SAFETY: `sigaction` with a zeroed, then filled `struct sigaction`.
    let rc = unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_drain_request as extern "C" fn(libc::c_int) as usize;
        libc::sigemptyset(&mut action.sa_mask);
        action.sa_flags = libc::SA_RESTART;
        libc::sigaction(libc::SIGUSR1, &action, std::ptr::null_mut())
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: see `set_drain_request_mask`.
    match unsafe { set_drain_request_mask(libc::SIG_UNBLOCK) } {
        0 => Ok(()),
        rc => Err(std::io::Error::from_raw_os_error(rc)),
    }
}

/// `pthread_sigmask(how, {SIGUSR1})` on the calling thread; 0 or the error number.
unsafe fn set_drain_request_mask(how: libc::c_int) -> libc::c_int {
    // SAFETY: the set is initialised by `sigemptyset` before use.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGUSR1);
        libc::pthread_sigmask(how, &set, std::ptr::null_mut())
    }
}

struct HeartbeatTx {
    publisher: Publisher<Heartbeat>,
    seq: u64,
    next: Instant,
    /// Drain requests answered, sent as `header.source_seq`.
    drained: u64,
}

impl HeartbeatTx {
    fn beat(&mut self, sim_time_ns: u64, state: ProcessState) {
        self.seq += 1;
        let (seq, drained) = (self.seq, self.drained);
        let result = self.publisher.publish_with(|hb| {
            hb.header.seq = seq;
            hb.header.source_seq = drained;
            hb.header.sim_time_ns = sim_time_ns;
            hb.process = ProcessId::Recorder.into();
            hb.state = state.into();
        });
        if let Err(e) = result {
            tracing::warn!(error = %e, "recorder heartbeat not published");
        }
    }
}

/// Records every topic of `transport`'s iceoryx2 instance into `opts.out` until SIGINT/SIGTERM,
/// `opts.duration` or `opts.stop`, then drains what is queued, finishes the MCAP file, writes
/// [`RecordSummary::to_json`] to [`summary_path`] and returns the summary.
///
/// The receiving loop never touches the disk: it copies each sample into a bounded queue read
/// by a writer thread (protobuf + MCAP + lz4 through the Foxglove SDK, and the live view); a full queue drops the sample and counts it. It
/// also publishes the recorder's [`Heartbeat`] every [`HEARTBEAT_PERIOD`].
///
/// Errors: the output file cannot be created or written ([`RecordError::Write`], naming the
/// file), subscribing/receiving fails, the ready or summary file cannot be written.
pub fn run(transport: &Transport, opts: &RecordOptions) -> Result<RecordSummary, RecordError> {
    if opts.channel_capacity == 0 {
        return Err(RecordError::ZeroCapacity);
    }
    if let Some(ready) = &opts.ready_file {
        match std::fs::remove_file(ready) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(RecordError::ReadyFile {
                    path: ready.clone(),
                    source,
                });
            }
        }
    }
    let file = if opts.live_only {
        None
    } else {
        Some(RecordingWriter::create_with(&opts.out, &opts.description)?)
    };
    let live = opts
        .live
        .as_ref()
        .map(|l| Live::start(l, opts.description.urdf.as_deref()))
        .transpose()?;
    let outputs = Outputs {
        file,
        live,
        log_lines: opts.log_lines.clone(),
        log_tail: opts.log_dir.as_ref().map(|d| LogTail::new(d, "record")),
        last_sim_ns: 0,
        written: WriteSummary::default(),
    };
    let (tx, rx) = crossbeam_channel::bounded(opts.channel_capacity);
    let wait = opts.idle_wait();
    let handle = std::thread::Builder::new()
        .name("mcap-writer".to_owned())
        .spawn(move || writer_loop(outputs, rx, wait))
        .map_err(RecordError::Spawn)?;

    let mut sink = Sink {
        tx,
        counter: GapCounter::new(),
        writer_gone: false,
        last_sim_time_ns: 0,
        cpu_at_first_tick: None,
    };
    // From here on, errors must still stop the writer thread (drop `sink.tx`) and join it.
    let outcome = record_loop(transport, opts, &mut sink);
    let Sink {
        tx,
        counter,
        cpu_at_first_tick,
        ..
    } = sink;
    drop(tx);
    let written = join_writer(handle, &opts.out);
    let cpu_ns = cpu_at_first_tick.map_or(0, |t0| aerobot_process::process_cpu_ns() - t0);
    let queues = outcome?;
    let written = written?;

    let summary = RecordSummary {
        file: opts.out.clone(),
        summary_file: summary_path(&opts.out),
        topics: *counter.stats(),
        written,
        queues,
        cpu_ns,
    };
    if !opts.live_only {
        let mut text = summary.to_json().to_string();
        text.push('\n');
        std::fs::write(&summary.summary_file, text).map_err(|source| RecordError::Summary {
            path: summary.summary_file.clone(),
            source,
        })?;
    }
    Ok(summary)
}

/// The receiving loop's next sleep: `longest`, shortened so that at the rate of the last
/// `samples` received over `elapsed` a `queue`-sample queue fills to at most a quarter
/// (lockstep runs stream samples ~10 times faster than 1 kHz), and at least [`MIN_WAIT`].
pub fn adaptive_wait(longest: Duration, samples: u64, elapsed: Duration, queue: usize) -> Duration {
    if samples == 0 || longest <= MIN_WAIT {
        return longest;
    }
    let rate = samples as f64 / elapsed.as_secs_f64().max(1e-6);
    let quarter = Duration::from_secs_f64(queue as f64 / 4.0 / rate);
    quarter.clamp(MIN_WAIT, longest)
}

fn record_loop(
    transport: &Transport,
    opts: &RecordOptions,
    sink: &mut Sink,
) -> Result<[usize; TOPIC_COUNT], RecordError> {
    let mut subs = Subscribers::open(transport)?;
    let hb_qos = subs.qos[Topic::Heartbeat.index()];
    let start = Instant::now();
    let mut heartbeat = HeartbeatTx {
        publisher: transport.publisher::<Heartbeat>(Topic::Heartbeat.name(), &hb_qos)?,
        seq: 0,
        next: start,
        drained: 0,
    };
    if let Some(ready) = &opts.ready_file {
        std::fs::write(ready, b"").map_err(|source| RecordError::ReadyFile {
            path: ready.clone(),
            source,
        })?;
    }
    tracing::info!(
        file = %opts.out.display(),
        topics = TOPIC_COUNT,
        "recording"
    );
    let deadline = opts.duration.map(|d| start + d);
    let idle_wait = if subs
        .qos
        .iter()
        .any(|q| q.subscriber_max_buffer_size < DEEP_QUEUE)
    {
        IDLE_WAIT_SHALLOW
    } else {
        opts.idle_wait()
    };
    // The sensor topic paces the 1 kHz streams: its samples since the last sleep began and its
    // queue size set the next sleep.
    let sensor_queue = subs.qos[Topic::Sensor.index()].subscriber_max_buffer_size;
    let mut slept_at = Instant::now();
    let mut sensor_seen = sink.counter.stats()[Topic::Sensor.index()].received;
    let external_stop = || {
        opts.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    };

    if let Err(e) = listen_for_drain_requests() {
        tracing::warn!(error = %e, "no SIGUSR1 drain requests: a launcher waits for them in vain");
    }
    loop {
        // Read before the pass: the requests counted here were made before it began.
        let requests = DRAIN_REQUESTS.load(Ordering::Relaxed);
        let pass = sink.drain_all(&mut subs)?;
        if sink.writer_gone {
            break;
        }
        let now = Instant::now();
        // A drain request is answered after a pass that left every queue empty: what the
        // requester's dead peer published before the request has then all been taken (a pass
        // takes at most `MAX_BATCH` per topic, less than the deep queues hold).
        if requests != heartbeat.drained && !pass.more_left {
            heartbeat.drained = requests;
            heartbeat.beat(sink.last_sim_time_ns, ProcessState::Running);
        } else if now >= heartbeat.next {
            heartbeat.beat(sink.last_sim_time_ns, ProcessState::Running);
            heartbeat.next += HEARTBEAT_PERIOD;
            if heartbeat.next < now {
                heartbeat.next = now + HEARTBEAT_PERIOD;
            }
        }
        if deadline.is_some_and(|d| now >= d) || external_stop() {
            break;
        }
        if pass.taken > 0 {
            if transport.stop_requested() {
                break;
            }
            continue;
        }
        // Nothing queued: sleep, then drain every topic. The queues hold seconds of samples;
        // waking on every physics tick (as this loop used to, on the sensor topic's listener)
        // cost more CPU in context switches than the recording itself.
        let received = sink.counter.stats()[Topic::Sensor.index()].received;
        let wait = adaptive_wait(
            idle_wait,
            received - sensor_seen,
            now.saturating_duration_since(slept_at),
            sensor_queue,
        );
        slept_at = now;
        sensor_seen = received;
        if transport.wait(wait).is_err() {
            break;
        }
    }
    // Whatever arrived before the stop is still written.
    heartbeat.beat(sink.last_sim_time_ns, ProcessState::Stopping);
    for _ in 0..FINAL_DRAIN_PASSES {
        if sink.writer_gone || sink.drain_all(&mut subs)?.taken == 0 {
            break;
        }
    }
    tracing::info!(file = %opts.out.display(), "recording stopped");
    Ok(subs.queues())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_receiving_loop_sleeps_long_at_1_khz_and_shorter_when_lockstep_streams_faster() {
        let ms = Duration::from_millis;
        // Idle, or 100 samples in 100 ms (1 kHz): a 2048 queue fills in 2 s, sleep the longest.
        assert_eq!(adaptive_wait(IDLE_WAIT, 0, ms(100), 2048), IDLE_WAIT);
        assert_eq!(adaptive_wait(IDLE_WAIT, 100, ms(100), 2048), IDLE_WAIT);
        // 12 kHz (a fast lockstep run): a quarter of 2048 in ~43 ms.
        let w = adaptive_wait(IDLE_WAIT, 1200, ms(100), 2048);
        assert!(w > ms(40) && w < ms(45), "{w:?}");
        // Absurd rates stop at the floor; a live view's shorter longest sleep is kept.
        assert_eq!(adaptive_wait(IDLE_WAIT, 1_000_000, ms(1), 2048), MIN_WAIT);
        assert_eq!(
            adaptive_wait(LIVE_IDLE_WAIT, 100, ms(100), 2048),
            LIVE_IDLE_WAIT
        );
    }
}
