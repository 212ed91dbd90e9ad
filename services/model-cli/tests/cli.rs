//! `aerobot-model` as a user runs it: argument parsing, output keys, error messages.

#![allow(clippy::unwrap_used)]

use aerobot_model_cli::{Cli, run};
use clap::Parser;
use serde_json::Value;

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/aerobot.urdf");
const SITTING: &str = "0,0.1,0.52,0,-0.82,-2.09,1.5708,0,0";

fn run_args(args: &[&str]) -> Result<Value, String> {
    let mut full = vec!["aerobot-model", "--urdf", URDF];
    full.extend_from_slice(args);
    let cli = Cli::try_parse_from(full).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    run(&cli, &mut out).map_err(|e| e.to_string())?;
    serde_json::from_slice(&out).map_err(|e| e.to_string())
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    k.sort();
    k
}

#[test]
fn eval_prints_exactly_the_documented_keys() {
    let v = run_args(&["eval", "--q", SITTING, "--v", "0,0,0,1,0,0,0,0,0"]).unwrap();
    assert_eq!(
        keys(&v),
        ["J_c", "J_com", "Jc_dot_v", "M", "com", "g", "h", "q", "v"]
    );
    assert_eq!(v["M"].as_array().unwrap().len(), 9);
    assert_eq!(v["J_c"].as_array().unwrap().len(), 3);
    assert_eq!(v["J_c"][0].as_array().unwrap().len(), 9);
    let with_a = run_args(&["eval", "--q", SITTING, "--a", "0,0,0,0,0,0,0,0,0"]).unwrap();
    assert_eq!(
        keys(&with_a),
        [
            "J_c", "J_com", "Jc_dot_v", "M", "a", "com", "g", "h", "q", "rnea", "v", "zmp_x"
        ]
    );
    // At rest, rnea = g and the ZMP is the COM x.
    let (r, g) = (&with_a["rnea"], &with_a["g"]);
    for i in 0..9 {
        assert!((r[i].as_f64().unwrap() - g[i].as_f64().unwrap()).abs() < 1e-9);
    }
    assert!((with_a["zmp_x"].as_f64().unwrap() - with_a["com"][0].as_f64().unwrap()).abs() < 1e-12);
}

#[test]
fn eval_states_file_gives_an_array() {
    let dir = std::env::temp_dir().join(format!("aerobot-model-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("states.jsonl");
    std::fs::write(
        &file,
        format!("{{\"q\": [{SITTING}], \"v\": [0,0,0,0,0,0,0,0,0]}}\n\n{{\"q\": [{SITTING}], \"v\": [0,0,0,1,0,0,0,0,0]}}\n"),
    )
    .unwrap();
    let v = run_args(&["eval", "--states", file.to_str().unwrap()]).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    std::fs::write(&file, "{\"q\": [1, 2]}\n").unwrap();
    let e = run_args(&["eval", "--states", file.to_str().unwrap()]).unwrap_err();
    assert!(
        e.contains("states.jsonl:1 q has 2 values, expected 9"),
        "{e}"
    );
    std::fs::write(&file, "{\"v\": [1]}\n").unwrap();
    let e = run_args(&["eval", "--states", file.to_str().unwrap()]).unwrap_err();
    assert!(e.contains("missing field \"q\""), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn statics_of_the_sitting_pose() {
    let v = run_args(&["statics", "--pose", "sitting"]).unwrap();
    let f = &v["contact_forces"];
    assert!((f["wheel_fz"].as_f64().unwrap() - 300.0).abs() < 5.0);
    assert!((f["castor_fz"].as_f64().unwrap() - 160.0).abs() < 5.0);
    assert!((v["tau"]["thigh_joint"].as_f64().unwrap() - 119.0).abs() < 3.0);
    assert_eq!(v["holds_on_ground"], Value::Bool(true));
}

#[test]
fn bad_input_is_named() {
    let e = run_args(&["eval", "--q", "1,2"]).unwrap_err();
    assert!(e.contains("--q has 2 values, expected 9"), "{e}");
    let e = run_args(&["eval", "--q", "0,0,0,0,0,0,0,NaN,0"]).unwrap_err();
    assert!(e.contains("--q[7] = NaN is not a finite number"), "{e}");
    let e = run_args(&["eval", "--q", "0,0,x,0,0,0,0,0,0"]).unwrap_err();
    assert!(e.contains("invalid value 'x'"), "{e}");
    let e = run_args(&["statics", "--pose", "/nonexistent/pose.json"]).unwrap_err();
    assert!(e.contains("/nonexistent/pose.json"), "{e}");
    let cli =
        Cli::try_parse_from(["aerobot-model", "--urdf", "/nonexistent.urdf", "info"]).unwrap();
    let e = run(&cli, &mut Vec::new()).unwrap_err().to_string();
    assert!(e.contains("cannot read URDF file /nonexistent.urdf"), "{e}");
}
