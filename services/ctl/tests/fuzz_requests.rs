//! Property-based fuzzing of motion requests (issue 17): any arguments of `aerobot-ctl` are
//! parsed into a [`aerobot_msgs::MotionCommand`] whose enums are known and whose numbers are
//! in range, or refused naming the argument. No panic, no hang. `PROPTEST_CASES=100000 cargo
//! test -p aerobot-ctl --release --test fuzz_requests` runs longer.
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use aerobot_ctl::{Cli, motion_command};
use aerobot_msgs::{MotionMethod, MotionTarget, ProfileName};
use aerobot_test_support::fuzz::{config, watchdog};
use clap::Parser;
use proptest::prelude::*;

fn arg() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "stand",
            "sit",
            "height",
            "--method",
            "to",
            "tsid",
            "tsid-improved",
            "--profile",
            "slow",
            "fast",
            "--at",
            "--id",
            "--connect-timeout",
            "0.8",
            "-1",
            "nan",
            "inf",
            "1e300",
            "1e6",
            "0",
            "4294967296",
            "--at=-0.0",
            "3",
            "--help",
            "--version",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|x| x.to_string()),
        "\\PC{0,12}",
    ]
}

proptest! {
    #![proptest_config(config(2048))]

    #[test]
    fn any_arguments_make_a_valid_command_or_name_the_argument(
        args in prop::collection::vec(arg(), 0..6),
    ) {
        let _w = watchdog("fuzz_requests", Duration::from_secs(10));
        let argv = std::iter::once("aerobot-ctl".to_string()).chain(args);
        let Ok(cli) = Cli::try_parse_from(argv) else {
            return Ok(()); // clap's own message names the argument
        };
        match motion_command(&cli) {
            Ok(c) => {
                prop_assert!(MotionTarget::try_from(c.target).is_ok());
                prop_assert!(MotionMethod::try_from(c.method).is_ok());
                prop_assert!(ProfileName::try_from(c.profile).is_ok());
                prop_assert!(c.height.is_finite() && c.height >= 0.0 && c.height < 3.0);
                // The requested start comes back as the simulated time it asked for.
                if let Some(at) = cli.at {
                    let back = c.at_sim_ns as f64 * 1e-9;
                    prop_assert!(
                        (back - at).abs() <= 1e-9 * at.max(1.0),
                        "--at {} became {} s", at, back
                    );
                }
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("height") || msg.contains("--"), "{}", msg);
            }
        }
    }
}
