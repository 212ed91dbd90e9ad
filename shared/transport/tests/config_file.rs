//! `launch/iceoryx2.toml` is a complete, valid iceoryx2 0.10 config with the project's root
//! path and prefix.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;

use aerobot_transport::EMBEDDED_CONFIG;
use iceoryx2::config::Config;
use iceoryx2::prelude::{FilePath, SemanticString};

const LAUNCH_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../launch/iceoryx2.toml");

fn key_paths(prefix: &str, table: &toml::Table, out: &mut BTreeSet<String>) {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => key_paths(&path, t, out),
            _ => {
                out.insert(path);
            }
        }
    }
}

#[test]
fn config_file_matches_iceoryx2_schema() {
    let file: toml::Table = toml::from_str(&std::fs::read_to_string(LAUNCH_FILE).unwrap()).unwrap();
    let schema: toml::Table =
        toml::from_str(&toml::to_string(&Config::default()).unwrap()).unwrap();
    let mut in_file = BTreeSet::new();
    let mut in_schema = BTreeSet::new();
    key_paths("", &file, &mut in_file);
    key_paths("", &schema, &mut in_schema);
    let unknown: Vec<_> = in_file.difference(&in_schema).collect();
    let missing: Vec<_> = in_schema.difference(&in_file).collect();
    assert!(
        unknown.is_empty(),
        "keys iceoryx2 0.10 does not know: {unknown:?}"
    );
    assert!(
        missing.is_empty(),
        "keys missing from the launch file: {missing:?}"
    );
}

#[test]
fn config_file_loads_with_the_project_root_and_prefix() {
    let from_file = Config::from_file(&FilePath::new(LAUNCH_FILE.as_bytes()).unwrap()).unwrap();
    assert_eq!(
        from_file.global.root_path().to_string(),
        "/tmp/aerobot-iceoryx2/"
    );
    assert_eq!(from_file.global.prefix.to_string(), "aerobot_");
    assert_eq!(from_file.defaults.publish_subscribe.max_publishers, 8);
    assert_eq!(from_file.defaults.publish_subscribe.max_nodes, 16);
    assert!(from_file.defaults.publish_subscribe.enable_safe_overflow);
    // The built-in copy parses to the same config as iceoryx2's own loader reads from disk.
    let embedded: Config = toml::from_str(EMBEDDED_CONFIG).unwrap();
    assert_eq!(embedded, from_file);
    assert_ne!(
        embedded,
        Config::default(),
        "the file must change the defaults"
    );
}
