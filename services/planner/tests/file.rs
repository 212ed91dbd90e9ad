//! Plan files: bincode and JSON round trips, and the errors of bad files.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_msgs::{MotionMethod, MotionTarget, Plan, PlanKind, PlanStatus, ProfileName};
use aerobot_planner_service::{
    FileError, FileFormat, PLAN_FILE_VERSION, PlanFile, PlanFileError, decode_plan_file,
    encode_plan_file, read_plan, read_plan_file, write_plan,
};
use common::{planner, request, temp_dir};
use std::path::Path;

/// A joint plan with awkward numbers (non-representable decimals, subnormals, extremes).
fn joint_plan() -> Plan {
    let mut p = Plan {
        id: 7,
        status: PlanStatus::Ok.into(),
        kind: PlanKind::Joint.into(),
        method: MotionMethod::To.into(),
        duration: 0.9,
        iterations: 12,
        solve_time_ns: 312_345_678,
        objective: 0.1 + 0.2,
        worst_ratio: 1.0 - f64::EPSILON,
        ..Plan::default()
    };
    for (j, row) in p.coeffs.iter_mut().enumerate() {
        for (k, c) in row.iter_mut().enumerate() {
            *c = ((j * 8 + k) as f64 * 0.37).sin() / 3.0;
        }
    }
    p.coeffs[4][7] = 5e-324;
    p.coeffs[3][6] = -1.7976931348623157e308;
    p.q0 = [
        0.1,
        0.1,
        0.52,
        -1.3,
        -0.82,
        -2.09,
        std::f64::consts::FRAC_PI_2,
        0.0,
        -0.0,
    ];
    p.qn = p.q0.map(|x| x * 1.000_000_1);
    p.set_message("converged in 12 iterations — ok");
    p
}

/// A real COM plan (64 segments).
fn com_plan() -> Plan {
    let mut pl = planner();
    let sit = pl.sitting_pose();
    let mut plan = pl.plan(&request(
        sit,
        MotionTarget::Stand,
        MotionMethod::Tsid,
        ProfileName::Fast,
    ));
    plan.header = Default::default();
    plan.solve_time_ns = 99;
    plan
}

/// A modification of a value under test.
type Edit<T> = fn(&mut T);

/// Every float of a plan file, as bits.
fn float_bits(f: &PlanFile) -> Vec<u64> {
    let scalars = [f.duration, f.com_x0, f.com_z0, f.objective, f.worst_ratio];
    (f.coeffs.iter().flatten())
        .chain(&f.q0)
        .chain(&f.qn)
        .chain(&f.snap)
        .chain(&scalars)
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn bincode_and_json_round_trips_are_exact() {
    assert_eq!(joint_plan().q0[8].to_bits(), (-0.0f64).to_bits());
    for plan in [joint_plan(), com_plan()] {
        let file = PlanFile::from(&plan);
        assert_eq!(file.version, PLAN_FILE_VERSION);
        assert_eq!(file.snap.len(), plan.n_segments as usize);
        for format in [FileFormat::Bincode, FileFormat::Json] {
            let bytes = encode_plan_file(&file, format).unwrap();
            let back = decode_plan_file(&bytes, Path::new("mem")).unwrap();
            assert_eq!(back, file, "{format:?}");
            // Bit-exact, including -0.0 and subnormals (`==` alone takes -0.0 for 0.0).
            assert_eq!(float_bits(&back), float_bits(&file), "{format:?}");
            let sample = Plan::try_from(back).unwrap();
            assert_eq!(sample, plan, "{format:?}");
        }
    }
    let com = com_plan();
    assert_eq!(com.n_segments, 64);
    let bin = encode_plan_file(&PlanFile::from(&com), FileFormat::Bincode).unwrap();
    assert!(
        bin.len() < 2 * (64 + 40 + 18) * 9,
        "bincode size {}",
        bin.len()
    );
}

#[test]
fn files_on_disk_round_trip_and_errors_name_the_file() {
    let dir = temp_dir("file");
    let plan = joint_plan();
    for (name, format) in [("p.bin", FileFormat::Bincode), ("p.json", FileFormat::Json)] {
        let path = dir.join(name);
        write_plan(&path, &plan, format).unwrap();
        assert_eq!(read_plan(&path).unwrap(), plan);
    }
    let text = std::fs::read_to_string(dir.join("p.json")).unwrap();
    assert!(
        text.contains("\"message\": \"converged in 12 iterations — ok\""),
        "{text}"
    );

    let missing = dir.join("missing.bin");
    let err = read_plan(&missing).unwrap_err();
    assert!(matches!(err, FileError::Io { .. }));
    assert!(err.to_string().contains("missing.bin"), "{err}");

    let garbage = dir.join("garbage.bin");
    std::fs::write(&garbage, [0xff, 0xfe, 0x01]).unwrap();
    let err = read_plan(&garbage).unwrap_err();
    assert!(matches!(err, FileError::Decode { .. }), "{err}");
    assert!(err.to_string().contains("garbage.bin"), "{err}");

    let mut bytes = std::fs::read(dir.join("p.bin")).unwrap();
    bytes.push(0);
    let trailing = dir.join("trailing.bin");
    std::fs::write(&trailing, &bytes).unwrap();
    assert!(matches!(
        read_plan(&trailing),
        Err(FileError::Trailing { extra: 1, .. })
    ));

    let unknown = dir.join("unknown.json");
    std::fs::write(
        &unknown,
        text.replace("\"version\"", "\"colour\": 1, \"version\""),
    )
    .unwrap();
    let err = read_plan(&unknown).unwrap_err();
    assert!(err.to_string().contains("unknown field `colour`"), "{err}");
    assert!(err.to_string().contains("unknown.json"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_plan_files_are_rejected_naming_the_field() {
    let good = PlanFile::from(&joint_plan());
    let cases: [(Edit<PlanFile>, &str); 5] = [
        (|f| f.version = 9, "version 9"),
        (|f| f.status = 4, "`status`"),
        (|f| f.kind = 2, "`kind`"),
        (|f| f.snap = vec![0.0; 3], "`snap` has 3 entries"),
        (|f| f.message = "x".repeat(161), "`message` (161 bytes)"),
    ];
    for (edit, needle) in cases {
        let mut f = good.clone();
        edit(&mut f);
        let err: PlanFileError = Plan::try_from(f).unwrap_err();
        assert!(err.to_string().contains(needle), "{needle}: {err}");
    }
    // A file whose bytes decode but whose plan is invalid is reported with its path.
    let dir = temp_dir("invalid");
    let path = dir.join("v9.bin");
    let mut f = good;
    f.version = 9;
    std::fs::write(&path, encode_plan_file(&f, FileFormat::Bincode).unwrap()).unwrap();
    assert_eq!(read_plan_file(&path).unwrap().version, 9);
    let err = read_plan(&path).unwrap_err();
    assert!(
        err.to_string().contains("v9.bin") && err.to_string().contains("version 9"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
