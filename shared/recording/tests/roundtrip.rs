//! Writer → MCAP file → `read_recording` / CSV export, without the transport.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;

use aerobot_msgs::*;
use aerobot_recording::proto::ProtoDecode;
use aerobot_recording::*;
use common::{Rng, temp_dir};

/// `n` samples of every type, written interleaved; returns the expected recording.
fn write_all_types(path: &Path, n: u64) -> (Recording, WriteSummary) {
    let mut rng = Rng::new(0x5eed);
    let mut expected = Recording::default();
    let mut w = RecordingWriter::create(path).unwrap();
    for seq in 1..=n {
        let samples = [
            Sample::Sensor(rng.sensor(seq)),
            Sample::Estimate(rng.estimate(seq)),
            Sample::Command(rng.command(seq)),
            Sample::Disturbance(rng.disturbance(seq)),
            Sample::ControllerStatus(rng.status(seq)),
            Sample::Heartbeat(rng.heartbeat(seq)),
            Sample::PlanRequest(rng.plan_request(seq)),
            Sample::Plan(Box::new(rng.plan(seq))),
            Sample::Motion(rng.motion(seq)),
        ];
        for s in samples {
            w.write(&s).unwrap();
            match s {
                Sample::Sensor(x) => expected.sensor.push(x),
                Sample::Estimate(x) => expected.estimate.push(x),
                Sample::Command(x) => expected.command.push(x),
                Sample::Disturbance(x) => expected.disturbance.push(x),
                Sample::ControllerStatus(x) => expected.controller_status.push(x),
                Sample::Heartbeat(x) => expected.heartbeat.push(x),
                Sample::PlanRequest(x) => expected.plan_request.push(x),
                Sample::Plan(x) => expected.plan.push(*x),
                Sample::Motion(x) => expected.motion.push(x),
            }
        }
    }
    let summary = w.finish().unwrap();
    (expected, summary)
}

#[test]
fn every_sample_type_round_trips_exactly() {
    let dir = temp_dir("rt");
    let path = dir.join("all.mcap");
    let (expected, summary) = write_all_types(&path, 50);
    assert_eq!(summary.messages, [50; TOPIC_COUNT]);
    assert_eq!(summary.total(), 450);
    let got = read_recording(&path).unwrap();
    assert_eq!(got.total(), 450);
    assert_eq!(got.sensor, expected.sensor);
    assert_eq!(got.estimate, expected.estimate);
    assert_eq!(got.command, expected.command);
    assert_eq!(got.disturbance, expected.disturbance);
    assert_eq!(got.controller_status, expected.controller_status);
    assert_eq!(got.heartbeat, expected.heartbeat);
    assert_eq!(got.plan_request, expected.plan_request);
    assert_eq!(got.plan, expected.plan);
    assert_eq!(got.motion, expected.motion);
    assert!(got.skipped.is_empty());
    assert_eq!(got, expected);
    // Exact bits, not only `==` (which equates 0.0 and -0.0).
    for (a, b) in got.sensor.iter().zip(&expected.sensor) {
        for (x, y) in a.q.iter().zip(&b.q) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn non_finite_values_and_corrupt_text_survive() {
    let dir = temp_dir("nf");
    let path = dir.join("nan.mcap");
    let mut cmd = ActuatorCommand::default();
    cmd.header.seq = 1;
    cmd.tau = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -0.0,
        1e-310,
        3.5,
    ];
    let mut d = Disturbance::default();
    d.link[0] = b'a';
    d.link[1] = 0xff; // not UTF-8
    d.link[9] = b'z'; // not NUL-padded
    let mut w = RecordingWriter::create(&path).unwrap();
    w.write(&Sample::Command(cmd)).unwrap();
    w.write(&Sample::Disturbance(d)).unwrap();
    w.finish().unwrap();
    let got = read_recording(&path).unwrap();
    let bits = |a: &[f64]| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&got.command[0].tau), bits(&cmd.tau));
    assert_eq!(got.disturbance[0].link, d.link);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_file_has_foxglove_channels_and_sim_time_log_times() {
    let dir = temp_dir("ch");
    let path = dir.join("ch.mcap");
    let (expected, _) = write_all_types(&path, 3);
    let bytes = std::fs::read(&path).unwrap();
    let mut seen = std::collections::BTreeMap::new();
    let mut sensor_i = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let ch = &m.channel;
        assert_eq!(ch.message_encoding, "protobuf");
        let schema = ch.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "protobuf");
        assert!(!schema.data.is_empty());
        assert_eq!(
            ch.metadata.get(META_LAYOUT_HASH).unwrap(),
            &format!("{:016x}", layout_hash())
        );
        *seen.entry(ch.topic.clone()).or_insert(0) += 1;
        if ch.topic == "/aerobot/sensor" {
            let h = expected.sensor[sensor_i].header;
            assert_eq!(m.log_time, h.sim_time_ns);
            assert_eq!(schema.name, "sensorsample.SensorSample");
            let body = aerobot_msgs::SensorSample::decode_proto(&m.data).unwrap();
            assert_eq!(body, expected.sensor[sensor_i]);
            sensor_i += 1;
        }
    }
    let topics: Vec<&str> = seen.keys().map(String::as_str).collect();
    let mut want: Vec<String> = topics::ALL.iter().map(|t| format!("/{t}")).collect();
    want.sort();
    assert_eq!(topics, want);
    assert!(seen.values().all(|&n| n == 3));
    // The summary section is there (indexed readers, e.g. Foxglove, need it).
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 27);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn csv_export_has_flattened_headers_and_one_row_per_sample() {
    let dir = temp_dir("csv");
    let path = dir.join("rec.mcap");
    let (expected, _) = write_all_types(&path, 20);
    let out = dir.join("csv");
    let files = export_csv(&path, &out).unwrap();
    assert_eq!(files.len(), TOPIC_COUNT);
    for f in &files {
        assert_eq!(f.rows, 20, "{:?}", f.topic);
        assert_eq!(f.path, out.join(format!("{}.csv", f.topic.csv_stem())));
    }
    let text = std::fs::read_to_string(out.join("sensor.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 21);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[0], "header.seq");
    assert!(header.contains(&"q[0]") && header.contains(&"contact_force[2]"));
    assert_eq!(header.len(), Topic::Sensor.csv_columns().len());
    let row: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(row.len(), header.len());
    assert_eq!(row[0], "1");
    let q0 = header.iter().position(|c| *c == "q[0]").unwrap();
    assert_eq!(row[q0].parse::<f64>().unwrap(), expected.sensor[0].q[0]);
    // The plan's message holds a comma and quotes: quoted per RFC 4180, still one line.
    let plan = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    assert_eq!(plan.lines().count(), 21);
    assert!(plan.contains("\"infeasible: height 1.9 m out of reach, \"\"quoted\"\", comma, é\""));
    let disturbance = std::fs::read_to_string(out.join("disturbance.csv")).unwrap();
    assert!(disturbance.lines().next().unwrap().contains(",link,"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn reading_bad_files_names_the_file() {
    let dir = temp_dir("bad");
    let missing = dir.join("missing.mcap");
    let err = read_recording(&missing).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!("cannot read recording {}", missing.display())),
        "{err}"
    );
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap file at all").unwrap();
    let err = read_recording(&garbage).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!("{} is not a valid MCAP file", garbage.display())),
        "{err}"
    );
    let err = export_csv(&garbage, &dir.join("out"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("garbage.mcap"), "{err}");

    // A recording of the former JSON layout: refused, naming the layout.
    let old = dir.join("old.mcap");
    let header = |channel_id| mcap::records::MessageHeader {
        channel_id,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&old).unwrap(),
        ))
        .unwrap();
        let ch = w
            .add_channel(0, "/aerobot/command", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(&header(ch), br#"{"header": {"seq": 1}}"#)
            .unwrap();
        w.finish().unwrap();
    }
    let err = read_recording(&old).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!(
            "{}: channel /aerobot/command is in the old JSON recording layout",
            old.display()
        )) && err.contains(aerobot_recording::LAYOUT),
        "{err}"
    );

    // A channel of a build with another wire layout (the controller status before its fields
    // had names, say): refused, naming the channel and both layout hashes.
    let other_layout = dir.join("other_layout.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&other_layout).unwrap(),
        ))
        .unwrap();
        let meta = std::collections::BTreeMap::from([(
            aerobot_recording::META_LAYOUT_HASH.to_owned(),
            "00000000deadbeef".to_owned(),
        )]);
        let ch = w
            .add_channel(0, "/aerobot/controller_status", "protobuf", &meta)
            .unwrap();
        w.write_to_known_channel(&header(ch), &[0x08, 0x01])
            .unwrap();
        w.finish().unwrap();
    }
    let err = read_recording(&other_layout).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!(
            "{}: channel /aerobot/controller_status was recorded with wire layout hash \
             00000000deadbeef; this build reads layout hash {:016x}",
            other_layout.display(),
            aerobot_msgs::layout_hash()
        )),
        "{err}"
    );

    // A protobuf body that is not the topic's record.
    let foreign = dir.join("foreign.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&foreign).unwrap(),
        ))
        .unwrap();
        let ch = w
            .add_channel(0, "/aerobot/command", "protobuf", &Default::default())
            .unwrap();
        let other = w
            .add_channel(0, "/other/topic", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(&header(other), b"{}").unwrap();
        // Field 5 (tau, double) as a varint.
        w.write_to_known_channel(&header(ch), &[0x08, 0x01, 0x28, 0x07])
            .unwrap();
        w.finish().unwrap();
    }
    let err = read_recording(&foreign).unwrap_err().to_string();
    assert_eq!(
        err,
        format!(
            "{}: message 0 of /aerobot/command: field tau: expected double, found a varint value",
            foreign.display()
        )
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unwritable_output_is_an_error_naming_the_file() {
    let dir = temp_dir("uw");
    let blocker = dir.join("a_file");
    std::fs::write(&blocker, b"x").unwrap();
    let out = blocker.join("rec.mcap");
    let err = RecordingWriter::create(&out).unwrap_err().to_string();
    assert!(
        err.starts_with(&format!("cannot create recording file {}", out.display())),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
