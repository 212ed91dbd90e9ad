use iceoryx2::prelude::ZeroCopySend;

/// Common header at the start of every Aerobot sample. 32 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("aerobot::Header")]
pub struct Header {
    /// Sequence number of this sample, assigned by its publisher (strictly increasing per
    /// publisher; the first sample of a run has `seq = 1`, `0` means "never published").
    pub seq: u64,
    /// Simulation (or robot) time this sample refers to, ns since the start of the run.
    pub sim_time_ns: u64,
    /// `seq` of the sample this one answers (e.g. the `SensorSample` a command was computed
    /// from); `0` if it answers nothing. Used to measure loop latency and detect stale answers.
    pub source_seq: u64,
    /// `CLOCK_MONOTONIC` time at publication, ns. Stamped by the transport's publisher.
    pub wall_ns: u64,
}
