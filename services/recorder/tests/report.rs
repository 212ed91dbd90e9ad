//! `aerobot-record report` / `table`: a synthetic recording written with the real writer →
//! summary.json, timeseries.csv, figure.svg, figure.png → README.md; and bad input.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use aerobot_model::aerobot::{BASE_Z, sitting_pose};
use aerobot_model::{ContactModel, Data};
use aerobot_msgs::*;
use aerobot_recording::{RecordingWriter, Sample};
use aerobot_report::{ReportError, ReportOptions, TableError, report, table};
use common::temp_dir;

const BIN: &str = env!("CARGO_BIN_EXE_aerobot-record");
const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/aerobot.urdf");
const MS: u64 = 1_000_000;

/// A 3 s run: sitting; a `to` stand-up requested at 0.5 s, tracked 0.501–1.5 s, raising the
/// base (and so the hip) by `rise` m linearly; a `push_n` N push 2.0–2.2 s; castor force
/// `castor_n`; ZMP `zmp_offset` m in front of the COM x = −0.10 within the support
/// [−0.40, 0.02]; solve times 1..=100 µs.
fn write_run(path: &Path, rise: f64, push_n: f64, castor_n: f64, zmp_offset: f64) {
    let (model, _) = aerobot_process::load_aerobot(Path::new(URDF)).unwrap();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).unwrap();
    let mut w = RecordingWriter::create(path).unwrap();
    let mut motion = MotionCommand {
        id: 1,
        target: MotionTarget::Stand.into(),
        method: MotionMethod::To.into(),
        at_sim_ns: 500 * MS,
        ..Default::default()
    };
    motion.header.seq = 1;
    w.write(&Sample::Motion(motion)).unwrap();
    for k in 0..3000u64 {
        let t = k * MS;
        let mut q = q0;
        let frac = (k.saturating_sub(500) as f64 / 1000.0).min(1.0);
        q[BASE_Z] += rise * frac;
        let pushed = (2000..2200).contains(&k);
        let mut s = SensorSample {
            q,
            contact_force: [300.0, 4.0, castor_n],
            contact_flags: contact_flags::WHEEL_IN_CONTACT | contact_flags::CASTOR_IN_CONTACT,
            tau_applied: [1.0, -20.0, 125.0, 10.0, 0.5, 0.5],
            disturbance: AppliedDisturbance {
                force: [if pushed { push_n } else { 0.0 }, 0.0],
                point: [0.0, 0.9],
                active: u32::from(pushed),
                id: u32::from(pushed),
            },
            ..Default::default()
        };
        s.header.seq = k + 1;
        s.header.sim_time_ns = t;
        w.write(&Sample::Sensor(s)).unwrap();
        let mut e = StateEstimate {
            q,
            com: [-0.10, 0.53 + rise * frac],
            zmp_x: -0.10 + zmp_offset,
            support: [-0.40, 0.02],
            flags: estimate_flags::VALID,
            ..Default::default()
        };
        e.header.seq = k + 1;
        e.header.sim_time_ns = t;
        e.header.source_seq = k + 1;
        w.write(&Sample::Estimate(e)).unwrap();
        let tracking = (501..=1500).contains(&k);
        let mut c = ControllerStatus {
            mode: if tracking {
                ControlMode::TrackTo.into()
            } else {
                ControlMode::Hold.into()
            },
            solve_time_ns: (k % 100 + 1) * 1000,
            ..Default::default()
        };
        if tracking {
            c.joint_error[1] = 0.03;
        }
        c.header.seq = k;
        c.header.sim_time_ns = t;
        w.write(&Sample::ControllerStatus(c)).unwrap();
        if k == 500 {
            let mut r = PlanRequest {
                id: 1,
                target: motion.target,
                method: motion.method,
                q0: q,
                ..Default::default()
            };
            r.header.sim_time_ns = t;
            w.write(&Sample::PlanRequest(r)).unwrap();
            let mut qn = q0;
            qn[BASE_Z] += rise;
            let mut p = Plan {
                id: 1,
                status: PlanStatus::Ok.into(),
                duration: 1.0,
                q0: q,
                qn,
                ..Default::default()
            };
            p.header.sim_time_ns = t;
            w.write(&Sample::Plan(Box::new(p))).unwrap();
        }
    }
    w.finish().unwrap();
}

fn opts(mcap: &Path, out: &Path) -> ReportOptions {
    let mut o = ReportOptions::new(mcap.to_path_buf(), out.to_path_buf());
    o.urdf = PathBuf::from(URDF);
    o
}

#[test]
fn report_writes_the_summary_series_and_figures_and_table_compares_two() {
    let dir = temp_dir("rep");
    let a = dir.join("calm");
    std::fs::create_dir_all(&a).unwrap();
    write_run(&a.join("recording.mcap"), 0.2, 300.0, 150.0, 0.002);
    let b_rec = dir.join("swingy.mcap");
    // Castor unloaded (0 N) from the start: contact lost.
    write_run(&b_rec, 0.1, 200.0, 0.0, 0.03);

    // Library call, name from the folder.
    let r = report(&opts(&a.join("recording.mcap"), &a)).unwrap();
    assert_eq!(r.experiment.name, "calm");
    assert_eq!(r.rows, 3000);
    for f in [
        &r.files.summary,
        &r.files.timeseries,
        &r.files.svg,
        &r.files.png,
    ] {
        assert!(f.is_file(), "{} missing", f.display());
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&r.files.summary).unwrap()).unwrap();
    assert_eq!(v["name"], "calm");
    assert_eq!(v["success"], true);
    assert_eq!(v["sensor_ticks"], 3000);
    // Measured from the first tracking tick at 0.501 s (one 0.2 mm step into the rise).
    let dh = v["height_change_m"].as_f64().unwrap();
    assert!((dh - (0.2 - 0.2 / 1000.0)).abs() < 1e-9, "{dh}");
    assert!((v["squat_start_s"].as_f64().unwrap() - 0.501).abs() < 1e-9);
    assert!((v["max_abs_zmp_com_x_m"]["value"].as_f64().unwrap() - 0.002).abs() < 1e-12);
    assert!((v["min_support_margin_m"]["value"].as_f64().unwrap() - 0.118).abs() < 1e-12);
    assert_eq!(v["min_castor_normal_force_n"]["value"], 150.0);
    assert!((v["peak_torque_ratio"]["value"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert_eq!(v["peak_torque_joint"], "thigh_joint");
    assert_eq!(v["solve_time_p50_us"], 50.0);
    assert_eq!(v["solve_time_p99_us"], 99.0);
    assert!((v["rms_joint_error_rad"].as_f64().unwrap() - 0.03).abs() < 1e-12);
    assert_eq!(v["pushes"][0]["survived"], true);
    assert!((v["pushes"][0]["impulse_ns"][0].as_f64().unwrap() - 60.0).abs() < 1e-9);

    let csv = std::fs::read_to_string(&r.files.timeseries).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,com_x_m,com_z_m,zmp_x_m,support_min_m,support_max_m,hip_z_m,torso_angle_rad,wheel_fz_n,castor_fz_n,push_fx_n,push_active"
    );
    assert_eq!(lines.clone().count(), 3000);
    let row_2100: Vec<f64> = lines
        .nth(2100)
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(row_2100[0], 2.1);
    assert_eq!((row_2100[10], row_2100[11]), (300.0, 1.0));

    let png = std::fs::read(&r.files.png).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert!(png.len() > 20_000, "PNG only {} bytes", png.len());
    let svg = std::fs::read_to_string(&r.files.svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for label in [
        "COM x",
        "ZMP x",
        "squat start",
        "hip height",
        "castor",
        "30 N",
        "time (s)",
    ] {
        assert!(svg.contains(label), "SVG lacks {label:?}");
    }

    // The binary, with an explicit name and another output folder.
    let b = dir.join("swingy");
    let out = Command::new(BIN)
        .arg("report")
        .arg(&b_rec)
        .arg("--out")
        .arg(&b)
        .args(["--name", "swingy", "--urdf", URDF])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(line["name"], "swingy");
    assert_eq!(line["success"], false, "the castor carries 0 N");

    // `table` over both.
    let out = Command::new(BIN).arg("table").arg(&dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("README.md")).unwrap();
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(rows.len(), 3, "{md}");
    assert!(
        rows[1].starts_with("| calm | yes | +0.200 |"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("| swingy | no: castor contact unloaded at 0.005 s | +0.100 |"),
        "{}",
        rows[2]
    );
    assert!(md.contains("calm kept the ZMP closest to the COM (max |ZMP − COM x| 2.0 mm); swingy swung it the most (30.0 mm"), "{md}");
    assert!(md.contains("[calm](calm/figure.png)"), "{md}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_input_gives_errors_naming_the_file() {
    let dir = temp_dir("bad");
    // Missing recording.
    let missing = dir.join("nope.mcap");
    let err = report(&opts(&missing, &dir.join("o"))).unwrap_err();
    assert!(matches!(err, ReportError::Read(_)));
    assert!(err.to_string().contains("nope.mcap"), "{err}");

    // Corrupt recording.
    let corrupt = dir.join("corrupt.mcap");
    std::fs::write(&corrupt, b"\x89MCAP0\r\nthis is not an MCAP file at all").unwrap();
    let err = report(&opts(&corrupt, &dir.join("o"))).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("corrupt.mcap") && msg.contains("not a valid MCAP"),
        "{msg}"
    );

    // Empty recording (valid MCAP, no messages).
    let empty = dir.join("empty.mcap");
    RecordingWriter::create(&empty).unwrap().finish().unwrap();
    let err = report(&opts(&empty, &dir.join("o"))).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("empty.mcap") && msg.contains("no sensor samples"),
        "{msg}"
    );
    assert!(
        !dir.join("o").exists(),
        "nothing written for a bad recording"
    );

    // An output folder that cannot be created (below a regular file).
    let good = dir.join("good.mcap");
    write_run(&good, 0.1, 100.0, 100.0, 0.0);
    let blocker = dir.join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let err = report(&opts(&good, &blocker.join("sub"))).unwrap_err();
    assert!(matches!(err, ReportError::CreateDir { .. }), "{err}");
    assert!(err.to_string().contains("file/sub"), "{err}");

    // The binary exits 1 and names the file on stderr.
    let out = Command::new(BIN)
        .arg("report")
        .arg(&corrupt)
        .arg("--out")
        .arg(dir.join("o"))
        .args(["--urdf", URDF])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("corrupt.mcap"), "{stderr}");

    // `table`: no summaries, then a corrupt one.
    let t = dir.join("tables");
    std::fs::create_dir_all(t.join("x")).unwrap();
    let err = table(&t).unwrap_err();
    assert!(matches!(err, TableError::NoSummaries { .. }), "{err}");
    std::fs::write(t.join("x/summary.json"), b"{\"name\": \"x\"}").unwrap();
    let err = table(&t).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("x/summary.json") && msg.contains("not an experiment summary"),
        "{msg}"
    );
    let err = table(&dir.join("no-such-dir")).unwrap_err();
    assert!(err.to_string().contains("no-such-dir"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}
