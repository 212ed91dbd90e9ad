//! Resolution of the iceoryx2 config: file, environment overrides, explicit overrides.
//!
//! One test only in this binary: it changes the process environment.
#![allow(clippy::unwrap_used)]

mod common;

use aerobot_transport::*;
use common::TestEnv;
use iceoryx2::config::ConfigCreationError;
use iceoryx2::prelude::SemanticStringError;

const LAUNCH_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/iceoryx2.toml");

fn set(var: &str, value: &str) {
    // SAFETY: this binary holds a single test, so no other thread reads the environment.
    unsafe { std::env::set_var(var, value) }
}

fn unset(var: &str) {
    // SAFETY: as in `set`.
    unsafe { std::env::remove_var(var) }
}

#[test]
fn explicit_settings_beat_environment_which_beats_the_file() {
    for var in [ENV_PREFIX, ENV_ROOT, ENV_CONFIG] {
        unset(var);
    }

    // Built-in config: the launch file's values.
    let env_a = TestEnv::new("ea");
    {
        let t = Transport::open(&env_a.config("explicit")).unwrap();
        let g = &t.iceoryx_config().global;
        assert_eq!(g.prefix.to_string(), env_a.prefix);
        assert_eq!(g.root_path().to_string(), "/tmp/aerobot-iceoryx2/");
        assert_eq!(t.node_name(), "explicit");
    }
    env_a.finish();

    // AEROBOT_IOX_PREFIX applies when no explicit prefix is given ...
    let env_b = TestEnv::new("eb");
    set(ENV_PREFIX, &env_b.prefix);
    {
        let t = Transport::open(&TransportConfig::new("from_env")).unwrap();
        assert_eq!(t.iceoryx_config().global.prefix.to_string(), env_b.prefix);
        // ... and loses against an explicit one.
        let env_c = TestEnv::new("ec");
        {
            let t2 = Transport::open(&env_c.config("explicit")).unwrap();
            assert_eq!(t2.iceoryx_config().global.prefix.to_string(), env_c.prefix);
            // Different prefixes: the two nodes do not see each other.
            assert_eq!(t2.nodes().unwrap().len(), 1);
        }
        env_c.finish();
    }
    env_b.finish();

    // Invalid overrides are reported with their origin.
    set(ENV_PREFIX, "bad/prefix");
    assert_eq!(
        Transport::open(&TransportConfig::new("x")).unwrap_err(),
        OpenError::InvalidPrefix {
            origin: ENV_PREFIX,
            source: SemanticStringError::InvalidContent
        }
    );
    let err = Transport::open(&TransportConfig::new("x").with_prefix("also/bad")).unwrap_err();
    assert!(matches!(
        err,
        OpenError::InvalidPrefix {
            origin: "TransportConfig::prefix",
            ..
        }
    ));
    assert!(err.to_string().contains("TransportConfig::prefix"), "{err}");
    unset(ENV_PREFIX);

    set(ENV_ROOT, "relative/root");
    let err = Transport::open(&TransportConfig::new("x")).unwrap_err();
    assert!(
        matches!(
            err,
            OpenError::InvalidRootPath {
                origin: ENV_ROOT,
                ..
            }
        ),
        "{err}"
    );
    unset(ENV_ROOT);

    // AEROBOT_IOX_ROOT moves everything to another directory.
    let env_d = TestEnv::new("ed");
    let root = format!("/tmp/aerobot-iceoryx2-test-{}/", std::process::id());
    set(ENV_ROOT, &root);
    {
        let t = Transport::open(&env_d.config("rooted")).unwrap();
        assert_eq!(t.iceoryx_config().global.root_path().to_string(), root);
        let _p = t
            .publisher::<aerobot_msgs::Heartbeat>("test/rooted", &PubSubQos::default())
            .unwrap();
        assert!(std::path::Path::new(&root).join("services").is_dir());
    }
    Transport::remove_instance_segment(&env_d.config("rooted")).unwrap();
    unset(ENV_ROOT);
    std::fs::remove_dir_all(&root).unwrap();
    env_d.finish();

    // AEROBOT_IOX_CONFIG names the file; a missing one is an error naming the variable.
    set(ENV_CONFIG, "/nonexistent/iceoryx2.toml");
    assert_eq!(
        Transport::open(&TransportConfig::new("x")).unwrap_err(),
        OpenError::ConfigFile {
            origin: ENV_CONFIG,
            source: ConfigCreationError::ConfigFileDoesNotExist
        }
    );
    // An explicit file wins over the variable.
    let env_e = TestEnv::new("ee");
    {
        let t = Transport::open(&env_e.config("file").with_config_file(LAUNCH_FILE)).unwrap();
        assert_eq!(
            t.iceoryx_config().global.root_path().to_string(),
            "/tmp/aerobot-iceoryx2/"
        );
    }
    unset(ENV_CONFIG);
    env_e.finish();

    // A file that is not an iceoryx2 config.
    let bad = std::env::temp_dir().join(format!("aerobot-bad-config-{}.toml", std::process::id()));
    std::fs::write(&bad, "[global]\nprefix = 42\n").unwrap();
    assert_eq!(
        Transport::open(&TransportConfig::new("x").with_config_file(&bad)).unwrap_err(),
        OpenError::ConfigFile {
            origin: "TransportConfig::config_file",
            source: ConfigCreationError::UnableToDeserializeContents
        }
    );
    std::fs::remove_file(&bad).unwrap();
}
