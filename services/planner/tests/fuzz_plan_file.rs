//! Property-based fuzzing of the plan-file decoder (issue 17): any bytes, and mutations of
//! real bincode and JSON plan files, decode to a plan file or to an error naming the file; a
//! decoded file becomes a [`Plan`] or an error naming its field. No panic, no hang, no huge
//! allocation. `PROPTEST_CASES=100000 cargo test -p aerobot-planner-service --release --test
//! fuzz_plan_file` runs longer (CI: the default below).
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use aerobot_msgs::{MotionMethod, Plan, PlanKind, PlanStatus, ProfileName};
use aerobot_planner_service::{FileFormat, PlanFile, decode_plan_file, encode_plan_file};
use aerobot_test_support::fuzz::{config, watchdog};
use proptest::prelude::*;

const PATH: &str = "fuzz/plan.bin";

fn sample_plan() -> Plan {
    let mut p = Plan {
        id: 3,
        status: PlanStatus::Ok.into(),
        kind: PlanKind::Com.into(),
        method: MotionMethod::Tsid.into(),
        profile: ProfileName::Fast.into(),
        duration: 0.9,
        n_segments: 4,
        com_x0: -0.1,
        com_z0: 0.53,
        ..Plan::default()
    };
    p.snap[..4].copy_from_slice(&[1.0, -2.0, 3.5, 0.25]);
    p.set_message("fuzz seed");
    p
}

fn encoded(format: FileFormat) -> Vec<u8> {
    encode_plan_file(&PlanFile::from(&sample_plan()), format).unwrap()
}

/// One edit of a byte string.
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
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..12))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        // bincode's varint markers with the largest values: corrupt length prefixes.
        (
            any::<usize>(),
            prop::sample::select(vec![
                vec![0xfd, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f],
                vec![0xfc, 0xff, 0xff, 0xff, 0x7f],
                vec![0xfb, 0xff, 0xff],
            ])
        )
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Edit::Remove(i, n)),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    prop::collection::vec(edit, 1..6)
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Set(i, b) if !bytes.is_empty() => bytes[i % n] = *b,
            Edit::Set(..) => {}
            Edit::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Remove(i, k) if !bytes.is_empty() => {
                let at = i % n;
                let end = (at + k).min(bytes.len());
                bytes.drain(at..end);
            }
            Edit::Remove(..) => {}
            Edit::Truncate(i) => bytes.truncate(i % (bytes.len() + 1)),
        }
    }
    bytes
}

/// The property: decoding ends in a plan file or an error naming the file; a plan file
/// becomes a plan or an error naming a field.
fn decode_is_total(bytes: &[u8]) -> Result<(), TestCaseError> {
    match decode_plan_file(bytes, Path::new(PATH)) {
        Ok(file) => {
            if let Err(e) = Plan::try_from(file) {
                let text = e.to_string();
                prop_assert!(
                    text.contains("field `") || text.contains("version"),
                    "an invalid plan file's error names no field: {text}"
                );
            }
        }
        Err(e) => {
            let text = e.to_string();
            prop_assert!(text.starts_with(PATH), "the error names no file: {text}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn any_bytes_decode_or_name_the_file(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _w = watchdog("fuzz_plan_file", Duration::from_secs(10));
        decode_is_total(&bytes)?;
    }

    #[test]
    fn edited_bincode_files_decode_or_name_the_file(e in edits()) {
        let _w = watchdog("fuzz_plan_file", Duration::from_secs(10));
        decode_is_total(&apply(encoded(FileFormat::Bincode), &e))?;
    }

    #[test]
    fn edited_json_files_decode_or_name_the_file(e in edits()) {
        let _w = watchdog("fuzz_plan_file", Duration::from_secs(10));
        decode_is_total(&apply(encoded(FileFormat::Json), &e))?;
    }
}

/// Found while writing these properties: a length prefix of ~2⁶³ for `message` (or `snap`)
/// was allocated before it was read (`memory allocation of 9223372036854775807 bytes failed`,
/// SIGABRT); now bincode's decode limit refuses it with an error naming the file.
#[test]
fn a_huge_length_prefix_is_refused_without_allocating_it() {
    let good = encoded(FileFormat::Bincode);
    let plan = PlanFile::from(&sample_plan());
    // The message's length prefix is one byte (9 = "fuzz seed".len()) before the text.
    let at = good
        .windows(plan.message.len() + 1)
        .position(|w| w[0] as usize == plan.message.len() && &w[1..] == plan.message.as_bytes())
        .unwrap();
    for prefix in [
        [0xfd_u8, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f].as_slice(),
        &[0xfc, 0xff, 0xff, 0xff, 0x7f],
    ] {
        let mut bad = good[..at].to_vec();
        bad.extend_from_slice(prefix);
        bad.extend_from_slice(plan.message.as_bytes());
        let e = decode_plan_file(&bad, Path::new(PATH))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(PATH), "{e}");
    }
}
