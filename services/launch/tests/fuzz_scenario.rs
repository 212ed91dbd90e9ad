//! Property-based fuzzing of the scenario parser and the checks of `aerobot-launch check`
//! (issue 17): any text, and scenarios assembled from the real keys with odd values, are
//! accepted or refused with an error naming the file (and, for a value, the field). No panic,
//! no hang; what is accepted keeps every time inside the duration and every push on a link of
//! the URDF. `PROPTEST_CASES=100000 cargo test -p aerobot-launch --release --test
//! fuzz_scenario` runs longer.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use aerobot_launch::scenario::{Scenario, ScenarioError};
use aerobot_launch::validate;
use aerobot_test_support::fuzz::{config, watchdog};
use proptest::prelude::*;

const PATH: &str = "fuzz/scenario.toml";

fn model() -> &'static aerobot_model::Model {
    static MODEL: std::sync::OnceLock<aerobot_model::Model> = std::sync::OnceLock::new();
    MODEL.get_or_init(|| {
        let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        aerobot_process::load_aerobot(&urdf).unwrap().0
    })
}

/// TOML values, odd ones included.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "0",
            "-1",
            "1",
            "0.5",
            "2.0",
            "6.5",
            "1e308",
            "-1e308",
            "nan",
            "inf",
            "-inf",
            "0.0",
            "-0.0",
            "5e-324",
            "3600.0",
            "3600.0001",
            "1000.0",
            "1000.1",
            "4294967296",
            "true",
            "false",
            "\"\"",
            "\"..\"",
            "\"/etc\"",
            "\"a/b\"",
            "\"torso\"",
            "\"nose\"",
            "\"head\"",
            "\"thigh\"",
            "\"hip\"",
            "\"com\"",
            "\"origin\"",
            "\"0.1,0.2\"",
            "\"nan,0\"",
            "\"1,2,3\"",
            "\"stand\"",
            "\"sit\"",
            "\"height\"",
            "\"to\"",
            "\"tsid\"",
            "\"tsid-improved\"",
            "\"slow\"",
            "\"fast\"",
            "\"step\"",
            "\"ramp\"",
            "\"sine\"",
            "\"impulse\"",
            "\"estimator\"",
            "\"disturb\"",
            "\"on-failure\"",
            "\"realtime\"",
            "[]",
            "[1, 2]",
            "{}",
            "\"\\u0000\"",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|x| format!("{x:?}").replace("NaN", "nan")),
        any::<i64>().prop_map(|x| x.to_string()),
        "[a-z0-9_./-]{0,50}".prop_map(|s| format!("{s:?}")),
    ]
}

/// `(table, key)`: where a line goes. Keys of the real tables and a few that do not exist.
fn slot() -> impl Strategy<Value = (usize, &'static str)> {
    prop_oneof![
        prop::sample::select(vec![
            "name",
            "duration",
            "clock",
            "start_pose",
            "on_physics_loss",
            "expect",
            "bogus",
        ])
        .prop_map(|k| (0, k)),
        prop::sample::select(vec!["at", "target", "height", "method", "profile", "x"])
            .prop_map(|k| (1, k)),
        prop::sample::select(vec![
            "at",
            "link",
            "point",
            "fx",
            "fz",
            "duration",
            "profile",
            "frequency",
            "live",
        ])
        .prop_map(|k| (2, k)),
        prop::sample::select(vec!["at", "process"]).prop_map(|k| (3, k)),
        prop::sample::select(vec!["estimator", "record", "max_restarts"]).prop_map(|k| (4, k)),
        prop::sample::select(vec!["cpu", "fifo", "mlock", "wait", "prewake_lead_us"])
            .prop_map(|k| (5, k)),
        prop::sample::select(vec!["balance", "tsid", "to_feedforward_hz"]).prop_map(|k| (6, k)),
    ]
}

const HEADERS: [&str; 7] = [
    "",
    "[[motion]]",
    "[[push]]",
    "[[kill]]",
    "[restart]",
    "[rt.controller]",
    "[controller]",
];

/// A scenario: a valid base, then lines of odd values in the real tables (later keys in a
/// table override nothing: a duplicate key is a TOML error, which must be reported too).
fn scenario_text() -> impl Strategy<Value = String> {
    prop::collection::vec((slot(), value()), 0..12).prop_map(|lines| {
        let mut tables: [Vec<String>; 7] = Default::default();
        tables[0].push("name = \"fz\"".into());
        tables[0].push("duration = 5.0".into());
        tables[2].extend([
            "at = 1.0".into(),
            "fx = 100.0".into(),
            "duration = 0.1".into(),
        ]);
        tables[1].extend(["at = 0.5".into(), "target = \"stand\"".into()]);
        for ((t, key), v) in lines {
            // Replace the base's line of the same key (else TOML refuses a duplicate).
            tables[t].retain(|l| !l.starts_with(&format!("{key} =")));
            tables[t].push(format!("{key} = {v}"));
        }
        let mut text = String::new();
        for (t, lines) in tables.iter().enumerate() {
            if t > 0 && !lines.is_empty() {
                text.push_str(HEADERS[t]);
                text.push('\n');
            }
            for l in lines {
                text.push_str(l);
                text.push('\n');
            }
        }
        text
    })
}

/// The property: refused naming the file (and the field), or accepted with everything in
/// range.
fn parse_is_total(text: &str) -> Result<(), TestCaseError> {
    let path = Path::new(PATH);
    let result = Scenario::parse(text, path)
        .and_then(|s| validate::against_model(&s, path, model()).map(|()| s));
    match result {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(PATH), "the error names no file: {msg}");
            if let ScenarioError::Field { field, .. } = &e {
                prop_assert!(!field.is_empty() && msg.contains(field.as_str()), "{msg}");
            }
        }
        Ok(s) => {
            prop_assert!(s.duration.is_finite() && s.duration > 0.0);
            prop_assert!(validate::check_name(&s.name).is_ok(), "{:?}", s.name);
            for m in &s.motion {
                prop_assert!(m.at >= 0.0 && m.at < s.duration);
            }
            for k in &s.kill {
                prop_assert!(k.at >= 0.0 && k.at < s.duration);
            }
            for p in &s.push {
                prop_assert!(p.at >= 0.0 && p.at + p.duration <= s.duration + 1e-9);
                prop_assert!(p.fx.hypot(p.fz) <= 1000.0 && p.fx.hypot(p.fz) > 0.0);
                prop_assert!(model().frame_id(&p.link).is_some(), "{:?}", p.link);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn any_text_is_parsed_or_refused_naming_the_file(text in "\\PC{0,300}") {
        let _w = watchdog("fuzz_scenario", Duration::from_secs(10));
        parse_is_total(&text)?;
    }

    #[test]
    fn odd_values_in_real_keys_are_refused_naming_the_field(text in scenario_text()) {
        let _w = watchdog("fuzz_scenario", Duration::from_secs(10));
        parse_is_total(&text)?;
    }

    #[test]
    fn out_paths_are_checked_without_panicking(out in "[./a-z\\\\]{0,12}") {
        let _ = validate::check_out(Path::new(&out));
        if out.split('/').any(|c| c == "..") {
            prop_assert!(validate::check_out(Path::new(&out)).is_err());
        }
    }
}
