//! `time_series` and `results_table` on synthetic runs.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_analysis::*;
use aerobot_model::ContactModel;
use aerobot_model::aerobot::BASE_Z;
use aerobot_msgs::{ControlMode, contact_flags, estimate_flags};
use common::{Run, aerobot};

#[test]
fn the_series_joins_estimates_with_their_sensor_samples() {
    let model = aerobot();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let mut run = Run::still(&model, 1000);
    run.push(400, 450, 250.0, 1);
    run.sensor[700].q[BASE_Z] += 0.05;
    run.sensor[700].contact_force[2] = 42.0;
    run.estimate[300].zmp_x = -0.2;
    run.estimate[301].zmp_x = f64::NAN;
    let ts = time_series(&model, &contacts, &run.view()).unwrap();
    assert!(ts.zmp_x_m[301].is_nan(), "an undefined ZMP stays NaN");
    assert_eq!(ts.len(), 1000);
    assert_eq!(TimeSeries::COLUMNS.len(), ts.row(0).unwrap().len());
    assert!(ts.row(1000).is_none());
    assert!((ts.t_s[700] - 0.7).abs() < 1e-12);
    assert_eq!(ts.zmp_x_m[300], -0.2);
    assert_eq!(ts.castor_fz_n[700], 42.0);
    assert_eq!(ts.wheel_fz_n[700], 300.0);
    assert!((ts.hip_z_m[700] - ts.hip_z_m[699] - 0.05).abs() < 1e-12);
    assert!(ts.torso_angle_rad.iter().all(|a| a.abs() < 1e-12));
    assert_eq!(ts.push_active[399..451], {
        let mut v = vec![1u8; 52];
        v[0] = 0;
        v[51] = 0;
        v
    });
    assert_eq!(ts.push_fx_n[420], 250.0);
    assert_eq!(ts.push_fx_n[460], 0.0);
    assert_eq!((ts.support_min_m[0], ts.support_max_m[0]), (-0.40, 0.02));

    // A missing sensor sample drops its estimate's row; an invalid estimate is left out.
    run.sensor.remove(500);
    run.estimate[600].flags &= !estimate_flags::VALID;
    let ts = time_series(&model, &contacts, &run.view()).unwrap();
    assert_eq!(ts.len(), 998);
    assert!((ts.t_s[500] - 0.501).abs() < 1e-12);

    // Nothing to join: a clear error.
    for e in &mut run.estimate {
        e.header.source_seq += 10_000;
    }
    let err = time_series(&model, &contacts, &run.view()).unwrap_err();
    assert!(
        err.to_string().contains("matching a sensor sample"),
        "{err}"
    );
}

/// The planned COM of TSID ticks is the COM task's reference (the status's `com_desired`),
/// none while holding; the torque ratio is |τ_applied| over the URDF effort.
#[test]
fn the_series_carries_the_planned_com_and_the_torque_ratios() {
    let model = aerobot();
    let contacts = ContactModel::aerobot(&model).unwrap();
    let mut run = Run::still(&model, 200);
    for (k, st) in run.status.iter_mut().enumerate() {
        st.header.source_seq = k as u64 + 1;
        if (50..150).contains(&k) {
            st.mode = ControlMode::TrackCom.into();
            // The reference the controller published: the still robot's COM plus an offset.
            st.com_desired = [-0.10 + 0.01, 0.53 + 0.002 * (k - 50) as f64];
        }
    }
    let ts = time_series(&model, &contacts, &run.view()).unwrap();
    assert!(ts.planned_com_x_m[10].is_nan() && ts.planned_com_z_m[160].is_nan());
    assert!((ts.planned_com_x_m[60] - (-0.10 + 0.01)).abs() < 1e-12);
    assert!((ts.planned_com_z_m[100] - (0.53 + 0.1)).abs() < 1e-12);
    let thigh = model.actuated[2];
    let effort = model.joints[thigh].limits.effort;
    assert!((ts.torque_ratio[0][2] - 100.0 / effort).abs() < 1e-12);
    assert!(
        ts.torque_ratio
            .iter()
            .flatten()
            .all(|r| (0.0..=1.0).contains(r))
    );
    assert_eq!(ts.planned_com_x_m.len(), ts.len());
    assert_eq!(ts.torque_ratio.len(), ts.len());
}

fn experiment(name: &str, run: &Run) -> Experiment {
    Experiment {
        name: name.into(),
        summary: summarize(&aerobot(), &run.view(), &AnalysisSettings::default()).unwrap(),
    }
}

#[test]
fn the_table_has_a_row_per_experiment_and_compares_them_from_the_numbers() {
    let model = aerobot();
    // "calm": stands up, ZMP within 2 mm of the COM, pushed and survives.
    let mut calm = Run::still(&model, 3000);
    calm.stand_up(500, 1000, 0.20, 0.01);
    for e in &mut calm.estimate[600..700] {
        e.zmp_x = e.com[0] + 0.002;
    }
    calm.push(2000, 2200, 300.0, 1);
    // "swingy": ZMP 5 cm off the COM right after its start and out of the segment, torso
    // tilted 10°, castor lost after its push.
    let mut swingy = Run::still(&model, 3000);
    swingy.stand_up(500, 1000, 0.10, 0.01);
    for e in &mut swingy.estimate[550..560] {
        e.zmp_x = e.com[0] + 0.15;
    }
    swingy.sensor[1500].q[6] += 10f64.to_radians();
    swingy.push(2000, 2200, 300.0, 1);
    swingy.sensor[2500].contact_flags = contact_flags::WHEEL_IN_CONTACT;
    let exps = [experiment("calm", &calm), experiment("swingy", &swingy)];

    let table = results_table(&exps);
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(rows.len(), 3, "{table}");
    assert!(rows[0].contains("max \\|ZMP − COM x\\| (mm)"));
    assert!(
        rows[1].starts_with("| calm | yes | +0.200 |"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("| swingy | no: castor contact lost at 2.500 s | +0.100 |"),
        "{}",
        rows[2]
    );
    assert!(rows[1].contains("1/1 survived (peak 300 N)"));
    assert!(rows[2].contains("0/1 survived"));
    assert!(rows[1].contains("10.0 mrad (joints)"));
    // Every row has as many cells as the header.
    let cells = |l: &str| l.matches(" | ").count();
    assert!(rows.iter().all(|r| cells(r) == cells(rows[0])), "{table}");

    let text = comparison(&exps).join("\n");
    assert!(text.contains("1 of 2 experiments"), "{text}");
    assert!(
        text.contains("calm kept the ZMP closest to the COM (max |ZMP − COM x| 2.0 mm); swingy swung it the most (150.0 mm at 0.55 s)"),
        "{text}"
    );
    assert!(
        text.contains("the ZMP swung most in swingy (150.0 mm) and least in calm (2.0 mm)"),
        "{text}"
    );
    assert!(
        text.contains("The ZMP left the support segment in swingy (10 ticks"),
        "{text}"
    );
    assert!(text.contains("The pushes were survived in calm"), "{text}");
    assert!(text.contains("not survived in swingy"), "{text}");
    assert!(text.contains("The torso stayed upright (tilt < 5°) in calm; it tilted in swingy (up to 10.0° at 1.50 s)"), "{text}");
    assert!(
        text.contains("The largest hip height change was in calm (+0.200 m"),
        "{text}"
    );
    assert!(table.contains("- All") || table.contains("- 1 of 2"));
}

#[test]
fn a_fall_does_not_win_the_zmp_comparison_among_successful_runs() {
    let model = aerobot();
    let mut a = Run::still(&model, 1000);
    for e in &mut a.estimate[100..110] {
        e.zmp_x = e.com[0] + 0.01;
    }
    let mut b = Run::still(&model, 1000);
    for e in &mut b.estimate[100..110] {
        e.zmp_x = e.com[0] + 0.02;
    }
    let mut fell = Run::still(&model, 1000);
    for e in &mut fell.estimate[100..110] {
        e.zmp_x = e.com[0] + 0.001;
    }
    fell.sensor[500].q[2] = 1.5;
    let exps = [
        experiment("a", &a),
        experiment("b", &b),
        experiment("fell", &fell),
    ];
    let text = comparison(&exps).join("\n");
    assert!(
        text.contains("Among the successful experiments, a kept the ZMP closest to the COM (max |ZMP − COM x| 10.0 mm); b swung it the most (20.0 mm"),
        "{text}"
    );
    assert!(text.contains("failed: fell (tipped at 0.500 s)"), "{text}");
}

#[test]
fn the_table_of_nothing_is_just_the_header() {
    let t = results_table(&[]);
    assert_eq!(t.lines().count(), 2);
    assert!(comparison(&[]).is_empty());
}
