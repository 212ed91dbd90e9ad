//! Property-based fuzzing of push requests (issue 17): any values in every field of
//! `aerobot-disturb push` (the command line's [`PushSpec`]) and of a schedule file's
//! `[[push]]` tables become a valid [`aerobot_msgs::Disturbance`] within the interlock, on a
//! link of the URDF, or an error naming the argument (`--fx`) or the file and field. No panic,
//! no hang. `PROPTEST_CASES=100000 cargo test -p aerobot-disturb --release --test
//! fuzz_requests` runs longer.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use aerobot_disturb::{Limits, Profile, PushSpec, Style, build_disturbance, parse_schedule};
use aerobot_model::Model;
use aerobot_test_support::fuzz::{config, watchdog};
use proptest::prelude::*;

fn model() -> &'static Model {
    static MODEL: std::sync::OnceLock<Model> = std::sync::OnceLock::new();
    MODEL.get_or_init(|| {
        let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        aerobot_process::load_aerobot(&urdf).unwrap().0
    })
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.05,
            0.0500001,
            0.1,
            300.0,
            1000.0,
            1000.0001,
            1e6,
            1e6 + 1.0,
            1e-10,
            5e-324,
            1e308,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ]),
        -2000.0..2000.0f64,
        any::<f64>(),
    ]
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "torso",
            "thigh",
            "head",
            "castor",
            "nose",
            "",
            "hip",
            "com",
            "origin",
            "0.1,0.2",
            "nan,1",
            "1,2,3",
            " 0.1 , 2 ",
        ])
        .prop_map(str::to_string),
        "\\PC{0,40}",
    ]
}

fn spec() -> impl Strategy<Value = PushSpec> {
    (
        (text(), text(), float(), float(), float()),
        (
            prop::option::of(float()),
            prop::option::of(float()),
            prop::sample::select(vec![
                Profile::Step,
                Profile::Ramp,
                Profile::Sine,
                Profile::Impulse,
            ]),
            prop::option::of(float()),
            prop::option::of(any::<u32>()),
        ),
    )
        .prop_map(
            |((link, point, fx, fz, duration), (delay, at, profile, frequency, id))| PushSpec {
                link,
                point,
                fx,
                fz,
                duration,
                delay,
                at,
                profile,
                frequency,
                id,
            },
        )
}

proptest! {
    #![proptest_config(config(2048))]

    #[test]
    fn any_push_spec_is_valid_within_the_interlock_or_names_the_argument(s in spec()) {
        let _w = watchdog("fuzz_requests", Duration::from_secs(10));
        match build_disturbance(&s, model(), &Limits::default(), 1, Style::Cli) {
            Ok(d) => {
                prop_assert!(d.validate().is_ok(), "{d:?}");
                prop_assert!(d.force[0].hypot(d.force[1]) <= 1000.0);
                prop_assert!(model().frame_id(d.link_name().unwrap()).is_some());
                prop_assert!(d.point.iter().all(|x| x.is_finite()));
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("--"), "the error names no argument: {msg}");
            }
        }
    }

    #[test]
    fn any_schedule_is_parsed_or_refused_naming_the_file(
        pushes in prop::collection::vec(
            prop::collection::vec((prop::sample::select(vec![
                "link", "point", "fx", "fz", "duration", "delay", "at", "profile", "frequency",
                "id", "bogus",
            ]), prop_oneof![
                float().prop_map(|x| format!("{x:?}").replace("NaN", "nan")),
                text().prop_map(|s| format!("{s:?}")),
                any::<i64>().prop_map(|i| i.to_string()),
            ]), 0..8),
            0..4,
        ),
    ) {
        let _w = watchdog("fuzz_requests", Duration::from_secs(10));
        let mut text = String::new();
        for p in &pushes {
            text.push_str("[[push]]\n");
            let mut seen = std::collections::BTreeSet::new();
            for (k, v) in p {
                if seen.insert(*k) {
                    text.push_str(&format!("{k} = {v}\n"));
                }
            }
        }
        let path = Path::new("fuzz/schedule.toml");
        if let Err(e) = parse_schedule(&text, path, model(), &Limits::default()) {
            let msg = e.to_string();
            prop_assert!(msg.contains("fuzz/schedule.toml"), "the error names no file: {msg}");
        }
    }
}
