//! What `aerobot-launch check` and `run` refuse beyond the scenario's own fields: an output
//! path that is empty or climbs out of its folder, times past the scenario's end, and link and
//! point names the robot description does not have.
//!
//! - [`times`] (called by [`Scenario::parse`]): every `at` is already inside `[0, duration)`
//!   there; this adds the ends — a push acts until `at + duration` ≤ the scenario's
//!   `duration` (a push cut short by the end of the run is not the push the scenario states),
//!   an impulse lasts at most 50 ms, and a push has a non-zero force (what `aerobot-disturb`
//!   refuses, refused before anything starts).
//! - [`check_out`]: `--out` is not empty, and no `..` component takes it above where it
//!   points; `/` alone is refused (a run folder directly in `/`).
//! - [`check_name`]: the scenario `name` is one plain path component (the run folder
//!   `<out>/<name>`): not empty, no `/`, not `.` or `..`, not absolute. Scenario parsing
//!   enforces a stricter character set already; this guards the folder whatever that set
//!   becomes.
//! - [`against_model`]: every push's `link` is a link of the URDF and its `point` (`hip`,
//!   `origin`, `com` or `x,z`) lies on that link, as `aerobot-disturb` will resolve it.
//! - [`check`]: all of it, for `check` and `run`.

use std::path::{Component, Path, PathBuf};

use aerobot_model::Model;
use aerobot_model::aerobot::HIP_FRAME;
use aerobot_msgs::{IMPULSE_MAX_DURATION_NS, LINK_NAME_LEN};

use crate::scenario::{Scenario, ScenarioError};

/// Why `check` (or `run`, before it starts anything) refuses a scenario with its options.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// The scenario file itself is invalid (its own fields, times).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// `--out` is unusable.
    #[error("--out {value:?}: expected {expected}")]
    Out {
        /// The value given.
        value: PathBuf,
        /// What was expected.
        expected: &'static str,
    },
    /// The robot description (`--urdf`) cannot be loaded.
    #[error("--urdf: {0}")]
    Urdf(#[from] aerobot_process::LoadModelError),
}

/// Reads `scenario` and checks it, `out` and the model loaded from `urdf`: what `aerobot-launch
/// check` reports and `run` refuses before it starts anything.
pub fn check(scenario: &Path, out: &Path, urdf: &Path) -> Result<Scenario, ValidateError> {
    check_out(out)?;
    let s = Scenario::load(scenario)?;
    let (model, _) = aerobot_process::load_aerobot(urdf)?;
    against_model(&s, scenario, &model)?;
    Ok(s)
}

/// `--out`: not empty, no `..` component, not the file-system root alone.
pub fn check_out(out: &Path) -> Result<(), ValidateError> {
    let err = |expected| ValidateError::Out {
        value: out.to_path_buf(),
        expected,
    };
    if out.as_os_str().is_empty() {
        return Err(err("a folder (it is empty)"));
    }
    if out.components().any(|c| c == Component::ParentDir) {
        return Err(err("a folder without `..` components"));
    }
    if !out
        .components()
        .any(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(err("a folder other than the file-system root"));
    }
    Ok(())
}

/// The scenario `name` as a folder name: one plain component (`Err`: what was expected).
pub fn check_name(name: &str) -> Result<(), &'static str> {
    if name.is_empty() {
        return Err("a non-empty name");
    }
    if name.contains('/') || name.contains('\\') || name.contains('\0') {
        return Err("a name without `/`, `\\` or NUL (it names the folder <out>/<name>)");
    }
    let mut parts = Path::new(name).components();
    match (parts.next(), parts.next()) {
        (Some(Component::Normal(_)), None) => Ok(()),
        _ => Err("a plain folder name, not `.` or `..`"),
    }
}

/// The times of `s` against its `duration` (beyond each `at` in `[0, duration)`, checked by
/// the scenario's own validation): each push ends by the end of the run, an impulse lasts at
/// most 50 ms, a push has a force. Called from [`Scenario::parse`].
pub fn times(s: &Scenario, path: &Path) -> Result<(), ScenarioError> {
    let err = |field: String, value: String, expected: &str| ScenarioError::Field {
        path: path.to_path_buf(),
        field,
        value,
        expected: expected.to_string(),
    };
    if let Err(expected) = check_name(&s.name) {
        return Err(err("name".into(), format!("{:?}", s.name), expected));
    }
    for (i, p) in s.push.iter().enumerate() {
        // `at` and `duration` are finite and in range here (the scenario's own checks).
        let end = p.at + p.duration;
        if end > s.duration + 1e-9 {
            return Err(err(
                format!("push[{i}].duration"),
                format!("{} (the push ends at {end} s)", p.duration),
                &format!(
                    "a push that ends by the scenario's duration ({} s)",
                    s.duration
                ),
            ));
        }
        let impulse_max_s = IMPULSE_MAX_DURATION_NS as f64 * 1e-9;
        if p.profile == "impulse" && p.duration > impulse_max_s {
            return Err(err(
                format!("push[{i}].duration"),
                p.duration.to_string(),
                "at most 0.05 s for an impulse",
            ));
        }
        if p.profile != "sine" && p.frequency.is_some() {
            return Err(err(
                format!("push[{i}].frequency"),
                format!("{:?}", p.frequency),
                "no frequency unless profile = \"sine\"",
            ));
        }
        if p.fx == 0.0 && p.fz == 0.0 {
            return Err(err(
                format!("push[{i}].fx"),
                "0 (and fz = 0)".into(),
                "a non-zero force (fx or fz)",
            ));
        }
    }
    Ok(())
}

/// Every push's `link` and `point` against `model` (errors name `push[i].link` /
/// `push[i].point` and list what the URDF has).
pub fn against_model(s: &Scenario, path: &Path, model: &Model) -> Result<(), ScenarioError> {
    let err = |field: String, value: String, expected: String| ScenarioError::Field {
        path: path.to_path_buf(),
        field,
        value,
        expected,
    };
    for (i, p) in s.push.iter().enumerate() {
        let Some(frame) = model.frame_id(&p.link) else {
            let links: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
            return Err(err(
                format!("push[{i}].link"),
                format!("{:?}", p.link),
                format!("a link of the URDF: {}", links.join(", ")),
            ));
        };
        if p.link.len() > LINK_NAME_LEN {
            return Err(err(
                format!("push[{i}].link"),
                format!("{:?}", p.link),
                format!("a link name of at most {LINK_NAME_LEN} bytes (the wire's limit)"),
            ));
        }
        point_on_link(&p.point, model, frame).map_err(|expected| {
            err(
                format!("push[{i}].point"),
                format!("{:?}", p.point),
                expected,
            )
        })?;
    }
    Ok(())
}

/// Whether `point` names a point of link `frame` (the rules of `aerobot-disturb --point`).
fn point_on_link(point: &str, model: &Model, frame: usize) -> Result<(), String> {
    let f = &model.frames[frame];
    match point.trim() {
        "origin" => Ok(()),
        "com" if f.inertia.mass > 0.0 => Ok(()),
        "com" => Err(format!(
            "a point of link `{}` other than com (it has no mass)",
            f.name
        )),
        "hip" => match model.frame_id(HIP_FRAME).map(|h| model.frames[h].body) {
            Some(body) if body == f.body => Ok(()),
            _ => Err(format!(
                "origin, com or x,z: the hip (the origin of link `{HIP_FRAME}`) does not move \
                 rigidly with link `{}`",
                f.name
            )),
        },
        text => {
            let mut parts = text.split(',');
            let coords = match (parts.next(), parts.next(), parts.next()) {
                (Some(x), Some(z), None) => x
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .zip(z.trim().parse::<f64>().ok()),
                _ => None,
            };
            match coords {
                Some((x, z)) if x.is_finite() && z.is_finite() => Ok(()),
                _ => Err(
                    "hip, origin, com or x,z in metres (two finite numbers, e.g. 0.05,0.3)"
                        .to_string(),
                ),
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    fn model() -> Model {
        let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        aerobot_process::load_aerobot(&urdf).unwrap().0
    }

    fn with_push(push: &str) -> String {
        format!("name = \"x\"\nduration = 5.0\n[[push]]\nat = 2.0\nfx = 100.0\n{push}\n")
    }

    fn check_text(text: &str) -> Result<Scenario, String> {
        let path = Path::new("p.toml");
        let s = Scenario::parse(text, path).map_err(|e| e.to_string())?;
        against_model(&s, path, &model()).map_err(|e| e.to_string())?;
        Ok(s)
    }

    #[test]
    fn links_and_points_are_checked_against_the_urdf() {
        for ok in [
            "duration = 0.1",
            "duration = 0.1\nlink = \"head\"\npoint = \"hip\"",
            "duration = 0.1\nlink = \"thigh\"\npoint = \"origin\"",
            "duration = 0.1\nlink = \"thigh\"\npoint = \"com\"",
            "duration = 0.1\nlink = \"torso\"\npoint = \" 0.05 , -0.3 \"",
        ] {
            check_text(&with_push(ok)).unwrap();
        }
        for (bad, expected) in [
            (
                "duration = 0.1\nlink = \"nose\"",
                "p.toml: push[0].link = \"nose\": expected a link of the URDF: ",
            ),
            (
                "duration = 0.1\nlink = \"thigh\"\npoint = \"hip\"",
                "push[0].point = \"hip\": expected origin, com or x,z",
            ),
            (
                "duration = 0.1\npoint = \"knee\"",
                "push[0].point = \"knee\": expected hip, origin, com or x,z",
            ),
            (
                "duration = 0.1\npoint = \"1,nan\"",
                "push[0].point = \"1,nan\"",
            ),
            ("duration = 0.1\npoint = \"1,2,3\"", "push[0].point"),
        ] {
            let e = check_text(&with_push(bad)).unwrap_err();
            assert!(e.contains(expected), "{bad:?}: {e}");
        }
        // The list of links names the real ones.
        let e = check_text(&with_push("duration = 0.1\nlink = \"nose\"")).unwrap_err();
        assert!(e.contains("torso") && e.contains("thigh"), "{e}");
    }

    #[test]
    fn push_ends_impulses_and_forces_are_checked_against_the_duration() {
        for (bad, expected) in [
            (
                "duration = 3.5",
                "push[0].duration = 3.5 (the push ends at 5.5 s): expected a push that ends by \
                 the scenario's duration (5 s)",
            ),
            (
                "duration = 0.2\nprofile = \"impulse\"",
                "push[0].duration = 0.2: expected at most 0.05 s for an impulse",
            ),
            (
                "duration = 0.1\nfrequency = 2.0",
                "push[0].frequency = Some(2.0): expected no frequency unless profile = \"sine\"",
            ),
        ] {
            let e = check_text(&with_push(bad)).unwrap_err();
            assert!(e.contains(expected), "{bad:?}: {e}");
        }
        // A push that ends exactly at the end is fine; one with no force is not.
        check_text(&with_push("duration = 3.0")).unwrap();
        let zero = "name = \"x\"\nduration = 5.0\n[[push]]\nat = 2.0\nfx = 0.0\nduration = 0.1\n";
        let e = check_text(zero).unwrap_err();
        assert!(e.contains("push[0].fx = 0 (and fz = 0)"), "{e}");
    }

    #[test]
    fn names_that_would_leave_the_output_folder_are_refused() {
        for name in ["", "..", ".", "a/b", "/abs", "../up", "a\\b"] {
            assert!(check_name(name).is_err(), "{name:?}");
            let text = format!("name = {name:?}\nduration = 1.0\n");
            let e = Scenario::parse(&text, Path::new("n.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("scenario n.toml: name = "), "{name:?}: {e}");
        }
        check_name("hold-with-a_name").unwrap();
    }

    #[test]
    fn out_must_be_a_folder_that_stays_where_it_points() {
        for ok in ["results", "/tmp/x", "./r", "a/b/c"] {
            check_out(Path::new(ok)).unwrap();
        }
        for (bad, expected) in [
            ("", "--out \"\": expected a folder (it is empty)"),
            (
                "..",
                "--out \"..\": expected a folder without `..` components",
            ),
            ("results/../..", "without `..`"),
            (
                "/",
                "--out \"/\": expected a folder other than the file-system root",
            ),
        ] {
            let e = check_out(Path::new(bad)).unwrap_err().to_string();
            assert!(e.contains(expected), "{bad:?}: {e}");
        }
    }

    #[test]
    fn run_refuses_before_it_starts_anything() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let dir = std::env::temp_dir().join(format!("aerobot-validate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let nose = dir.join("nose.toml");
        std::fs::write(&nose, with_push("duration = 0.1\nlink = \"nose\"")).unwrap();
        let opts = |scenario: PathBuf, out: PathBuf| crate::LaunchOptions {
            scenario,
            out,
            bin_dir: PathBuf::from("/nonexistent"),
            urdf: root.join("launch/aerobot.urdf"),
            realtime: false,
            timeout: None,
            rt_defaults: false,
            live: None,
            live_rate_hz: None,
            plant: None,
            push_limits: None,
            plan_start: None,
        };
        let out = dir.join("out");
        let e = crate::run(&opts(nose, out.clone()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("push[0].link = \"nose\""), "{e}");
        let e = crate::run(&opts(
            root.join("launch/scenarios/hold.toml"),
            out.join(".."),
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("--out"), "{e}");
        // Nothing was started: no run folder was made.
        assert!(!out.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn every_shipped_scenario_passes() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/scenarios");
        let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/aerobot.urdf");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                check(&path, Path::new("results"), &urdf)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                n += 1;
            }
        }
        assert!(n >= 20, "{n} scenarios");
    }
}
