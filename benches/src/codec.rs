//! The real wire samples as benchmark payloads: their iceoryx2 topic names for the round trip,
//! and a bincode encoding (through serde's remote derive, which the compiler checks
//! field-by-field against `aerobot_msgs`) for the Unix-socket baseline.

use aerobot_msgs::{
    ActuatorCommand, AppliedDisturbance, ControllerStatus, Header, SensorSample, StateEstimate,
    WireMessage,
};
use serde::{Deserialize, Serialize};

/// Largest bincode encoding of any [`BenchSample`] (bytes); the socket buffers have this size.
pub const MAX_ENCODED: usize = 1024;

/// Which sample type a benchmark case sends.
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
pub enum SampleKind {
    /// [`SensorSample`], 488 bytes (physics → estimator).
    Sensor,
    /// [`StateEstimate`], 352 bytes (estimator → controller).
    Estimate,
    /// [`ActuatorCommand`], 88 bytes (controller → physics).
    Command,
    /// [`ControllerStatus`], 136 bytes (controller → recorder).
    ControllerStatus,
}

impl SampleKind {
    /// Every kind, in loop order.
    pub const ALL: [SampleKind; 4] = [
        SampleKind::Sensor,
        SampleKind::Estimate,
        SampleKind::Command,
        SampleKind::ControllerStatus,
    ];

    /// Kebab-case name (CLI and report spelling).
    pub fn name(self) -> &'static str {
        match self {
            SampleKind::Sensor => "sensor",
            SampleKind::Estimate => "estimate",
            SampleKind::Command => "command",
            SampleKind::ControllerStatus => "controller-status",
        }
    }

    /// Size of the in-memory sample, bytes.
    pub fn size(self) -> usize {
        match self {
            SampleKind::Sensor => SensorSample::SIZE,
            SampleKind::Estimate => StateEstimate::SIZE,
            SampleKind::Command => ActuatorCommand::SIZE,
            SampleKind::ControllerStatus => ControllerStatus::SIZE,
        }
    }
}

/// Why a sample could not be encoded or decoded for the socket.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    /// bincode could not encode (buffer too small).
    #[error("bincode encode of {type_name}: {source}")]
    Encode {
        /// Sample type.
        type_name: &'static str,
        /// bincode's error.
        source: bincode::error::EncodeError,
    },
    /// The datagram is not a valid encoding of the type.
    #[error("bincode decode of {type_name}: {source}")]
    Decode {
        /// Sample type.
        type_name: &'static str,
        /// bincode's error.
        source: bincode::error::DecodeError,
    },
}

/// A wire sample usable in the round-trip benchmark.
pub trait BenchSample: WireMessage {
    /// Its kind.
    const KIND: SampleKind;
    /// Topic the measuring side publishes on.
    const PING_TOPIC: &'static str;
    /// Topic the echo side answers on.
    const PONG_TOPIC: &'static str;
    /// A sample with every field non-zero (so no encoding is trivially short).
    fn example() -> Self;
    /// bincode (standard config) into `buf`; returns the length.
    fn encode(&self, buf: &mut [u8]) -> Result<usize, CodecError>;
    /// Inverse of [`BenchSample::encode`].
    fn decode(buf: &[u8]) -> Result<Self, CodecError>;
}

fn fill<const N: usize>(base: f64) -> [f64; N] {
    core::array::from_fn(|i| base + 0.125 * i as f64)
}

fn example_header() -> Header {
    Header {
        seq: 123_456,
        sim_time_ns: 12_345_678_901,
        source_seq: 123_455,
        wall_ns: 9_876_543_210_123,
    }
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Header")]
struct HeaderDef {
    seq: u64,
    sim_time_ns: u64,
    source_seq: u64,
    wall_ns: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "AppliedDisturbance")]
struct AppliedDisturbanceDef {
    force: [f64; 2],
    point: [f64; 2],
    active: u32,
    id: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "SensorSample")]
struct SensorSampleDef {
    #[serde(with = "HeaderDef")]
    header: Header,
    q: [f64; 9],
    v: [f64; 9],
    tau_applied: [f64; 6],
    contact_force: [f64; 3],
    contact_flags: u32,
    _pad0: u32,
    #[serde(with = "AppliedDisturbanceDef")]
    disturbance: AppliedDisturbance,
    status_flags: u32,
    _pad1: u32,
    missed_commands: u64,
    rejected_commands: u64,
    q_true: [f64; 9],
    v_true: [f64; 9],
    com_true: [f64; 2],
    zmp_true: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "StateEstimate")]
struct StateEstimateDef {
    #[serde(with = "HeaderDef")]
    header: Header,
    q: [f64; 9],
    v: [f64; 9],
    a: [f64; 9],
    com: [f64; 2],
    com_vel: [f64; 2],
    com_acc: [f64; 2],
    zmp_x: f64,
    support: [f64; 2],
    contact_force: [f64; 3],
    contact_flags: u32,
    flags: u32,
    external_force: [f64; 9],
    push_estimate: [f64; 2],
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ActuatorCommand")]
struct ActuatorCommandDef {
    #[serde(with = "HeaderDef")]
    header: Header,
    tau: [f64; 6],
    mode: u32,
    flags: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ControllerStatus")]
struct ControllerStatusDef {
    #[serde(with = "HeaderDef")]
    header: Header,
    mode: u32,
    qp_status: u32,
    solve_time_ns: u64,
    iterations: u32,
    active_set_size: u32,
    com_desired: [f64; 2],
    com_velocity_desired: [f64; 2],
    com_error: [f64; 2],
    torso_error: f64,
    posture_error: f64,
    wheel_error: f64,
    progress: f64,
    q_desired: [f64; 9],
    joint_error: [f64; 3],
    active_constraints: u64,
    flags: u32,
    _pad: u32,
    disturbance: u32,
    pushes: u32,
    shift_x: f64,
}

macro_rules! bench_sample {
    ($t:ty, $def:literal, $kind:expr, $ping:literal, $pong:literal, $example:expr) => {
        impl BenchSample for $t {
            const KIND: SampleKind = $kind;
            const PING_TOPIC: &'static str = $ping;
            const PONG_TOPIC: &'static str = $pong;

            fn example() -> Self {
                $example
            }

            fn encode(&self, buf: &mut [u8]) -> Result<usize, CodecError> {
                #[derive(Serialize)]
                struct Wire<'a>(#[serde(with = $def)] &'a $t);
                bincode::serde::encode_into_slice(Wire(self), buf, bincode::config::standard())
                    .map_err(|source| CodecError::Encode {
                        type_name: <$t as WireMessage>::TYPE_NAME,
                        source,
                    })
            }

            fn decode(buf: &[u8]) -> Result<Self, CodecError> {
                #[derive(Deserialize)]
                struct Wire(#[serde(with = $def)] $t);
                bincode::serde::decode_from_slice::<Wire, _>(buf, bincode::config::standard())
                    .map(|(w, _)| w.0)
                    .map_err(|source| CodecError::Decode {
                        type_name: <$t as WireMessage>::TYPE_NAME,
                        source,
                    })
            }
        }
    };
}

bench_sample!(
    SensorSample,
    "SensorSampleDef",
    SampleKind::Sensor,
    "aerobot_bench/sensor/ping",
    "aerobot_bench/sensor/pong",
    SensorSample {
        header: example_header(),
        q: fill(0.1),
        v: fill(-0.2),
        tau_applied: fill(3.0),
        contact_force: fill(150.0),
        contact_flags: 3,
        _pad0: 0,
        disturbance: AppliedDisturbance {
            force: fill(100.0),
            point: fill(0.3),
            active: 1,
            id: 7,
        },
        status_flags: 2,
        _pad1: 0,
        missed_commands: 17,
        rejected_commands: 2,
        q_true: fill(0.1),
        v_true: fill(-0.2),
        com_true: fill(0.4),
        zmp_true: 0.02,
    }
);

bench_sample!(
    StateEstimate,
    "StateEstimateDef",
    SampleKind::Estimate,
    "aerobot_bench/estimate/ping",
    "aerobot_bench/estimate/pong",
    StateEstimate {
        header: example_header(),
        q: fill(0.1),
        v: fill(-0.2),
        a: fill(1.5),
        com: fill(0.4),
        com_vel: fill(0.01),
        com_acc: fill(0.2),
        zmp_x: -0.05,
        support: [-0.3, 0.02],
        contact_force: fill(150.0),
        contact_flags: 3,
        flags: 1,
        external_force: fill(30.0),
        push_estimate: [300.0, 0.0],
    }
);

bench_sample!(
    ActuatorCommand,
    "ActuatorCommandDef",
    SampleKind::Command,
    "aerobot_bench/command/ping",
    "aerobot_bench/command/pong",
    ActuatorCommand {
        header: example_header(),
        tau: fill(12.5),
        mode: 2,
        flags: 0,
    }
);

bench_sample!(
    ControllerStatus,
    "ControllerStatusDef",
    SampleKind::ControllerStatus,
    "aerobot_bench/controller_status/ping",
    "aerobot_bench/controller_status/pong",
    ControllerStatus {
        header: example_header(),
        mode: 2,
        qp_status: 0,
        solve_time_ns: 85_000,
        iterations: 4,
        active_set_size: 2,
        com_desired: fill(0.3),
        com_velocity_desired: fill(0.01),
        com_error: fill(0.001),
        torso_error: 0.002,
        posture_error: 0.003,
        wheel_error: 0.004,
        progress: 0.5,
        q_desired: fill(0.1),
        joint_error: fill(0.001),
        active_constraints: 0b1011,
        flags: 0,
        _pad: 0,
        disturbance: 1,
        pushes: 1,
        shift_x: 0.25,
    }
);

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn round_trip<T: BenchSample + PartialEq>() {
        let s = T::example();
        let mut buf = [0u8; MAX_ENCODED];
        let n = s.encode(&mut buf).unwrap();
        assert!(n > 8 && n <= MAX_ENCODED);
        assert_eq!(T::decode(&buf[..n]).unwrap(), s);
        assert!(
            T::decode(&buf[..n / 2]).is_err(),
            "a truncated datagram is rejected"
        );
        assert_eq!(T::KIND.size(), T::SIZE);
    }

    #[test]
    fn every_sample_survives_bincode() {
        round_trip::<SensorSample>();
        round_trip::<StateEstimate>();
        round_trip::<ActuatorCommand>();
        round_trip::<ControllerStatus>();
    }

    #[test]
    fn topics_are_distinct() {
        let topics = [
            SensorSample::PING_TOPIC,
            SensorSample::PONG_TOPIC,
            StateEstimate::PING_TOPIC,
            StateEstimate::PONG_TOPIC,
            ActuatorCommand::PING_TOPIC,
            ActuatorCommand::PONG_TOPIC,
            ControllerStatus::PING_TOPIC,
            ControllerStatus::PONG_TOPIC,
        ];
        let set: std::collections::BTreeSet<_> = topics.iter().collect();
        assert_eq!(set.len(), topics.len());
    }
}
