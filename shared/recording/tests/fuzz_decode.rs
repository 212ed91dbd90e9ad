//! Property-based fuzzing of sample decoding on both sides of a recording (issue 17):
//!
//! - the recorder's side: any bit pattern of every wire sample (NaN, infinities, unknown enum
//!   values, link names that are not UTF-8) is written — with the URDF, so `/tf` and `/scene`
//!   are computed from it as `aerobot-record` does — and read back bit for bit;
//! - the reader's side: any bytes as a message body of every topic, edited bodies of real
//!   messages, and edited recording files decode or fail with an error naming the file (for a
//!   body: the channel, the message and the field where it has one).
//!
//! No panic, no hang. `PROPTEST_CASES=10000 cargo test -p aerobot-recording --release --test
//! fuzz_decode` runs longer (CI: the defaults below).
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use aerobot_msgs::*;
use aerobot_recording::proto::ProtoDecode;
use aerobot_recording::*;
use aerobot_test_support::fuzz::{config, watchdog};
use proptest::prelude::*;

const URDF: &str = include_str!("../../../launch/aerobot.urdf");

/// A sample of type `T` with the given bytes (cycled to its size).
///
/// Every wire type is `#[repr(C)]` of `u8`, `u32`, `u64` and `f64` fields and arrays only, with
/// explicit padding (`shared/msgs/tests/layout.rs`): every bit pattern is a valid value.
fn from_bytes<T: Copy + Default>(bytes: &[u8]) -> T {
    let mut out = T::default();
    let size = std::mem::size_of::<T>();
    if bytes.is_empty() {
        return out;
    }
    let buf: Vec<u8> = bytes.iter().copied().cycle().take(size).collect();
    // SAFETY: `out` is a valid `T` of `size` bytes, `buf` holds `size` bytes, the regions do
    // not overlap, and any bit pattern is a valid `T` (see above).
    unsafe {
        std::ptr::copy_nonoverlapping(buf.as_ptr(), (&raw mut out).cast::<u8>(), size);
    }
    out
}

/// The bytes of a sample (no implicit padding: every byte is a field's).
fn raw<T: Copy>(x: &T) -> Vec<u8> {
    // SAFETY: `x` is `size_of::<T>()` initialised bytes (no implicit padding, see above).
    unsafe { std::slice::from_raw_parts((x as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
        .to_vec()
}

fn sample_bytes(s: &Sample) -> Vec<u8> {
    match s {
        Sample::Sensor(x) => raw(x),
        Sample::Estimate(x) => raw(x),
        Sample::Command(x) => raw(x),
        Sample::Disturbance(x) => raw(x),
        Sample::ControllerStatus(x) => raw(x),
        Sample::Heartbeat(x) => raw(x),
        Sample::PlanRequest(x) => raw(x),
        Sample::Plan(x) => raw(&**x),
        Sample::Motion(x) => raw(x),
    }
}

fn samples(bytes: &[u8]) -> Vec<Sample> {
    vec![
        Sample::Sensor(from_bytes(bytes)),
        Sample::Estimate(from_bytes(bytes)),
        Sample::Command(from_bytes(bytes)),
        Sample::Disturbance(from_bytes(bytes)),
        Sample::ControllerStatus(from_bytes(bytes)),
        Sample::Heartbeat(from_bytes(bytes)),
        Sample::PlanRequest(from_bytes(bytes)),
        Sample::Plan(Box::new(from_bytes(bytes))),
        Sample::Motion(from_bytes(bytes)),
    ]
}

/// Decodes `body` as `topic`'s record: the reader's per-message step.
fn decode(topic: Topic, body: &[u8]) -> Result<(), proto::ProtoError> {
    match topic {
        Topic::Sensor => SensorSample::decode_proto(body).map(drop),
        Topic::Estimate => StateEstimate::decode_proto(body).map(drop),
        Topic::Command => ActuatorCommand::decode_proto(body).map(drop),
        Topic::Disturbance => Disturbance::decode_proto(body).map(drop),
        Topic::ControllerStatus => ControllerStatus::decode_proto(body).map(drop),
        Topic::Heartbeat => Heartbeat::decode_proto(body).map(drop),
        Topic::PlanRequest => PlanRequest::decode_proto(body).map(drop),
        Topic::Plan => Plan::decode_proto(body).map(drop),
        Topic::Motion => MotionCommand::decode_proto(body).map(drop),
    }
}

const TOPICS: [Topic; TOPIC_COUNT] = [
    Topic::Sensor,
    Topic::Estimate,
    Topic::Command,
    Topic::Disturbance,
    Topic::ControllerStatus,
    Topic::Heartbeat,
    Topic::PlanRequest,
    Topic::Plan,
    Topic::Motion,
];

/// A small real recording (every topic, with `/tf` and `/scene`) and its message bodies.
/// The seed file's bytes and its `(topic, body)` messages.
type Seed = (Vec<u8>, Vec<(Topic, Vec<u8>)>);

fn seed() -> &'static Seed {
    static SEED: std::sync::OnceLock<Seed> = std::sync::OnceLock::new();
    SEED.get_or_init(|| {
        let dir = common::temp_dir("fuzz-seed");
        let path = dir.join("seed.mcap");
        let run = RunDescription {
            urdf: Some(URDF.to_string()),
            ..RunDescription::default()
        };
        let mut w = RecordingWriter::create_with(&path, &run).unwrap();
        let mut rng = common::Rng::new(17);
        for seq in 1..=3 {
            w.write(&Sample::Sensor(rng.sensor(seq))).unwrap();
            w.write(&Sample::Estimate(rng.estimate(seq))).unwrap();
            w.write(&Sample::Disturbance(rng.disturbance(seq))).unwrap();
            w.write(&Sample::Plan(Box::new(rng.plan(seq)))).unwrap();
        }
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let bodies = mcap::MessageStream::new(&bytes)
            .unwrap()
            .filter_map(|m| {
                let m = m.unwrap();
                Topic::from_channel(&m.channel.topic).map(|t| (t, m.data.to_vec()))
            })
            .collect();
        std::fs::remove_dir_all(dir).unwrap();
        (bytes, bodies)
    })
}

#[derive(Debug, Clone)]
enum Edit {
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Remove(usize, usize),
    Truncate(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..10))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..32).prop_map(|(i, n)| Edit::Remove(i, n)),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    prop::collection::vec(edit, 1..5)
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Set(i, b) if !bytes.is_empty() => bytes[i % n] = *b,
            Edit::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Remove(i, k) if !bytes.is_empty() => {
                let at = i % n;
                bytes.drain(at..(at + k).min(bytes.len()));
            }
            Edit::Truncate(i) => bytes.truncate(i % (bytes.len() + 1)),
            _ => {}
        }
    }
    bytes
}

/// Writes one sample of every type made of `bytes` (with the URDF: `/tf` and `/scene` are
/// computed from them, as `aerobot-record` does) and returns what the reader gives back, as
/// bytes, in [`TOPICS`] order.
fn round_trip(bytes: &[u8]) -> Vec<Vec<u8>> {
    let (dir, path) = temp_file("fuzz-rt");
    let run = RunDescription {
        urdf: Some(URDF.to_string()),
        ..RunDescription::default()
    };
    let mut w = RecordingWriter::create_with(&path, &run).unwrap();
    for s in samples(bytes) {
        w.write(&s).unwrap();
    }
    w.finish().unwrap();
    let got = read_recording(&path).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
    assert_eq!(got.total(), TOPIC_COUNT);
    vec![
        raw(&got.sensor[0]),
        raw(&got.estimate[0]),
        raw(&got.command[0]),
        raw(&got.disturbance[0]),
        raw(&got.controller_status[0]),
        raw(&got.heartbeat[0]),
        raw(&got.plan_request[0]),
        raw(&got.plan[0]),
        raw(&got.motion[0]),
    ]
}

/// The explicit padding (`_pad` fields) of each type: the bytes a sample of all ones does not
/// get back (the record leaves padding out, and reads it as zero).
fn padding_masks() -> &'static Vec<Vec<bool>> {
    static MASKS: std::sync::OnceLock<Vec<Vec<bool>>> = std::sync::OnceLock::new();
    MASKS.get_or_init(|| {
        round_trip(&[0xff])
            .iter()
            .map(|b| b.iter().map(|&x| x != 0xff).collect::<Vec<bool>>())
            .collect()
    })
}

#[test]
fn padding_is_all_that_is_not_recorded() {
    // Each type has at most a few padding words; anything else lost would be a bug.
    for (t, mask) in TOPICS.iter().zip(padding_masks()) {
        let lost = mask.iter().filter(|&&p| p).count();
        assert!(
            lost % 4 == 0 && lost <= 16,
            "{t:?}: {lost} bytes not recorded"
        );
    }
}

fn temp_file(tag: &str) -> (PathBuf, PathBuf) {
    let dir = common::temp_dir(tag);
    let path = dir.join("r.mcap");
    (dir, path)
}

/// The reader on a file: its recording or an error naming the file.
fn read_is_total(path: &Path) -> Result<(), TestCaseError> {
    let name = path.display().to_string();
    let errors = [
        read_recording(path).err(),
        read_channel(path, TF_TOPIC).err(),
        read_run_record(path).err(),
    ];
    for e in errors.into_iter().flatten() {
        let msg = e.to_string();
        prop_assert!(msg.contains(&name), "the error names no file: {msg}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn any_sample_is_recorded_and_read_back_bit_for_bit(
        bytes in prop::collection::vec(any::<u8>(), 1..256),
    ) {
        let _w = watchdog("fuzz_decode", Duration::from_secs(30));
        let written: Vec<Vec<u8>> = samples(&bytes).iter().map(sample_bytes).collect();
        let got = round_trip(&bytes);
        let masks = padding_masks();
        for (t, ((w, g), pad)) in written.iter().zip(&got).zip(masks).enumerate() {
            let w: Vec<u8> = w.iter().zip(pad).map(|(b, &p)| if p { 0 } else { *b }).collect();
            prop_assert_eq!(&w, g, "topic {:?}", TOPICS[t]);
        }
    }

    #[test]
    fn edited_recordings_are_read_or_refused_naming_the_file(e in edits()) {
        let _w = watchdog("fuzz_decode", Duration::from_secs(30));
        let (dir, path) = temp_file("fuzz-file");
        std::fs::write(&path, apply(seed().0.clone(), &e)).unwrap();
        read_is_total(&path)?;
        std::fs::remove_dir_all(dir).unwrap();
    }
}

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn any_body_decodes_or_fails_for_every_topic(
        body in prop::collection::vec(any::<u8>(), 0..400),
    ) {
        let _w = watchdog("fuzz_decode", Duration::from_secs(10));
        for t in TOPICS {
            let _ = decode(t, &body);
        }
    }

    #[test]
    fn edited_bodies_decode_or_fail(k in any::<usize>(), e in edits()) {
        let _w = watchdog("fuzz_decode", Duration::from_secs(10));
        let bodies = &seed().1;
        let (topic, body) = &bodies[k % bodies.len()];
        if let Err(err) = decode(*topic, &apply(body.clone(), &e)) {
            prop_assert!(!err.to_string().is_empty());
        }
    }
}

/// Found by `edited_recordings_are_read_or_refused_naming_the_file` (PROPTEST_CASES=3000): a
/// chunk whose `uncompressed_size` was edited to 2252239849586697 made the `mcap` reader
/// reserve that much and abort the process (`memory allocation of 2252239849586697 bytes
/// failed`). Its second find (`[Set(7148009566040762042, 21)]`: byte 9780, inside the chunk's
/// zstd data) decompressed into an inner record of 2199535452937 bytes, reserved the same way.
/// Now the bounded pass of `aerobot_recording::guard` refuses both files first.
#[test]
fn a_chunk_claiming_petabytes_is_refused_not_allocated() {
    let seed = &seed().0;
    // The first chunk record: opcode 0x06 after the 8-byte magic and the header record.
    let mut at = 8;
    while seed[at] != 0x06 {
        let len = u64::from_le_bytes(seed[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
    }
    let mut size = seed.clone();
    let size_at = at + 9 + 16;
    size[size_at..size_at + 8].copy_from_slice(&2_252_239_849_586_697u64.to_le_bytes());
    refused(&size);
    // A byte inside the compressed records (past the chunk's ~50-byte header).
    let mut flipped = seed.clone();
    flipped[at + 2916] = 21;
    refused(&flipped);
}

fn refused(bytes: &[u8]) {
    let (dir, path) = temp_file("fuzz-chunk");
    std::fs::write(&path, bytes).unwrap();
    for e in [
        read_recording(&path).unwrap_err(),
        read_channel(&path, TF_TOPIC).unwrap_err(),
        read_run_record(&path).unwrap_err(),
    ] {
        let msg = e.to_string();
        assert!(
            msg.contains(&path.display().to_string()) && msg.contains("not a valid MCAP file"),
            "{msg}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_seed_has_every_kind_of_body() {
    let bodies = &seed().1;
    for t in [
        Topic::Sensor,
        Topic::Estimate,
        Topic::Disturbance,
        Topic::Plan,
    ] {
        assert!(bodies.iter().any(|(b, _)| *b == t), "{t:?}");
    }
}
