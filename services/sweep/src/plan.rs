//! What the sweep runs: the controllers, push directions, phases and durations, the cells they
//! span, and each trial's scenario file (the format of `services/launch/src/scenario.rs`).
//!
//! Every trial has the schedule of the shipped experiments (`launch/scenarios/*-push.toml`):
//! a sitting start, a stand-up at [`STAND_AT_S`], a sit-down at [`SIT_AT_S`], [`DURATION_S`]
//! simulated seconds in lockstep, and one step push at the hip of the torso.

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

/// Simulated length of a trial (s), as the shipped experiments.
pub const DURATION_S: f64 = 6.5;
/// Start of the stand-up (s).
pub const STAND_AT_S: f64 = 0.5;
/// Start of the sit-down (s).
pub const SIT_AT_S: f64 = 4.0;
/// Start of the mid stand-up push (s): 0.3 s into the stand-up, inside every profile's motion
/// (TO 0.9 s, TSID slow 1.6 s, fast 0.9 s); a 0.5 s push still ends inside the fast 0.9 s.
pub const STAND_UP_PUSH_AT_S: f64 = 0.8;
/// Start of the mid sit-down push (s): 0.3 s into the sit-down, as the stand-up push.
pub const SIT_DOWN_PUSH_AT_S: f64 = 4.3;
/// Start of the standing push (s): after every stand-up has ended (the slow one at 2.1 s) and
/// 1.5 s before the sit-down, the recovery time the issue asks for.
pub const STANDING_PUSH_AT_S: f64 = 2.5;
/// Longest push duration the schedule has room for (s): a standing push must end before the
/// sit-down starts.
pub const MAX_PUSH_DURATION_S: f64 = SIT_AT_S - STANDING_PUSH_AT_S;

/// The motion method of a controller (the scenario's `method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// TO plan followed by inverse dynamics + PD.
    To,
    /// The paper's TSID on a COM profile.
    Tsid,
    /// TSID with the torso and posture tasks.
    TsidImproved,
}

impl Method {
    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::To => "to",
            Method::Tsid => "tsid",
            Method::TsidImproved => "tsid-improved",
        }
    }
}

/// The COM profile of the TSID methods (the scenario's `profile`; TO ignores it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// 1.6 s.
    Slow,
    /// 0.9 s.
    Fast,
}

impl Profile {
    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Profile::Slow => "slow",
            Profile::Fast => "fast",
        }
    }
}

/// One controller of the sweep: a method and its profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Controller {
    /// Method.
    pub method: Method,
    /// Profile (written for TO too, where it has no effect).
    pub profile: Profile,
}

impl Controller {
    /// The defaults of the sweep: TO, the paper's TSID (slow), the improved TSID (fast).
    pub const DEFAULTS: [Controller; 3] = [
        Controller {
            method: Method::To,
            profile: Profile::Slow,
        },
        Controller {
            method: Method::Tsid,
            profile: Profile::Slow,
        },
        Controller {
            method: Method::TsidImproved,
            profile: Profile::Fast,
        },
    ];
}

impl fmt::Display for Controller {
    /// `to`, `tsid/slow`, `tsid-improved/fast` (TO has no profile).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.method {
            Method::To => f.write_str("to"),
            m => write!(f, "{}/{}", m.as_str(), self.profile.as_str()),
        }
    }
}

/// Why a `--controller` value is rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ControllerParseError {
    /// Not a method.
    #[error("unknown method {0:?}: expected to, tsid or tsid-improved")]
    Method(String),
    /// Not a profile.
    #[error("unknown profile {0:?}: expected slow or fast")]
    Profile(String),
}

impl FromStr for Controller {
    type Err = ControllerParseError;

    /// `METHOD[:PROFILE]`, e.g. `to`, `tsid:slow`, `tsid-improved:fast` (profile default slow).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (method, profile) = s.split_once(':').unwrap_or((s, "slow"));
        let method = match method.trim() {
            "to" => Method::To,
            "tsid" => Method::Tsid,
            "tsid-improved" => Method::TsidImproved,
            other => return Err(ControllerParseError::Method(other.to_string())),
        };
        let profile = match profile.trim() {
            "slow" => Profile::Slow,
            "fast" => Profile::Fast,
            other => return Err(ControllerParseError::Profile(other.to_string())),
        };
        Ok(Controller { method, profile })
    }
}

/// Direction of the horizontal hip push.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// `+fx`: toward the wheel (forward), the direction that tips a braked wheel.
    Wheel,
    /// `−fx`: toward the castor (backward).
    Castor,
}

impl Direction {
    /// Every direction, in table order.
    pub const ALL: [Direction; 2] = [Direction::Wheel, Direction::Castor];

    /// The sign of `fx`.
    pub fn sign(self) -> f64 {
        match self {
            Direction::Wheel => 1.0,
            Direction::Castor => -1.0,
        }
    }

    /// `toward wheel (+fx)` / `toward castor (−fx)`.
    pub fn label(self) -> &'static str {
        match self {
            Direction::Wheel => "toward wheel (+fx)",
            Direction::Castor => "toward castor (−fx)",
        }
    }
}

/// When the push starts, relative to the schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Standing, between the motions ([`STANDING_PUSH_AT_S`]).
    Standing,
    /// Mid stand-up ([`STAND_UP_PUSH_AT_S`]).
    StandUp,
    /// Mid sit-down ([`SIT_DOWN_PUSH_AT_S`]).
    SitDown,
}

impl Phase {
    /// Every phase, in table order.
    pub const ALL: [Phase; 3] = [Phase::Standing, Phase::StandUp, Phase::SitDown];

    /// Simulated start time of the push (s).
    pub fn push_at_s(self) -> f64 {
        match self {
            Phase::Standing => STANDING_PUSH_AT_S,
            Phase::StandUp => STAND_UP_PUSH_AT_S,
            Phase::SitDown => SIT_DOWN_PUSH_AT_S,
        }
    }

    /// `standing`, `mid stand-up`, `mid sit-down`.
    pub fn label(self) -> &'static str {
        match self {
            Phase::Standing => "standing",
            Phase::StandUp => "mid stand-up",
            Phase::SitDown => "mid sit-down",
        }
    }
}

/// One cell of the map: the largest push survived is searched for each.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cell {
    /// 1-based number (in trial names).
    pub number: usize,
    /// Index into the sweep's controllers.
    pub controller: usize,
    /// Direction.
    pub direction: Direction,
    /// Phase.
    pub phase: Phase,
    /// Push duration (s).
    pub duration_s: f64,
}

/// Every cell, numbered from 1, in table order: controller, direction, phase, duration.
pub fn cells(
    controllers: usize,
    directions: &[Direction],
    phases: &[Phase],
    durations_s: &[f64],
) -> Vec<Cell> {
    let mut out = Vec::new();
    for controller in 0..controllers {
        for &direction in directions {
            for &phase in phases {
                for &duration_s in durations_s {
                    out.push(Cell {
                        number: out.len() + 1,
                        controller,
                        direction,
                        phase,
                        duration_s,
                    });
                }
            }
        }
    }
    out
}

/// The push of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PushSpec {
    /// Start (simulated s).
    pub at_s: f64,
    /// Signed horizontal force (N).
    pub fx_n: f64,
    /// Duration (s).
    pub duration_s: f64,
}

impl PushSpec {
    /// The push of `cell` with magnitude `force_n`.
    pub fn of(cell: &Cell, force_n: f64) -> PushSpec {
        PushSpec {
            at_s: cell.phase.push_at_s(),
            fx_n: cell.direction.sign() * force_n,
            duration_s: cell.duration_s,
        }
    }
}

/// A TOML float (`2.5`, `-300.0`).
fn float(x: f64) -> String {
    toml::Value::Float(x).to_string()
}

/// A TOML basic string, escaped.
fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The scenario file of one trial: `controller` stands up and sits down, with `push` (none: the
/// unpushed reference run). `name` is the run's name (output folder, iceoryx2 prefix).
/// The launcher's CSV export is off: the sweep reads only the summary.
pub fn scenario_text(name: &str, controller: &Controller, push: Option<&PushSpec>) -> String {
    let description = match push {
        Some(p) => format!(
            "push sweep: {controller}, fx = {} N for {} s at {} s",
            float(p.fx_n),
            float(p.duration_s),
            float(p.at_s)
        ),
        None => format!("push sweep: {controller}, no push (reference)"),
    };
    let mut s = format!(
        "# Generated by aerobot-sweep (one trial of the push-recovery map).\n\
         name = {name}\n\
         description = {description}\n\
         duration = {duration}\n\
         clock = \"lockstep\"\n\
         start_pose = \"sitting\"\n\
         \n\
         [outputs]\n\
         csv = false\n",
        name = string(name),
        description = string(&description),
        duration = float(DURATION_S),
    );
    for (at, target) in [(STAND_AT_S, "stand"), (SIT_AT_S, "sit")] {
        s.push_str(&format!(
            "\n[[motion]]\nat = {}\ntarget = {}\nmethod = {}\nprofile = {}\n",
            float(at),
            string(target),
            string(controller.method.as_str()),
            string(controller.profile.as_str()),
        ));
    }
    if let Some(p) = push {
        s.push_str(&format!(
            "\n[[push]]\nat = {}\nlink = \"torso\"\npoint = \"hip\"\nfx = {}\nduration = {}\n",
            float(p.at_s),
            float(p.fx_n),
            float(p.duration_s),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse::<toml::Table>().expect("valid TOML")
    }

    #[test]
    fn scenario_text_parses_back_with_the_trial_fields() {
        let c: Controller = "tsid-improved:fast".parse().expect("controller");
        let cell = Cell {
            number: 7,
            controller: 0,
            direction: Direction::Wheel,
            phase: Phase::StandUp,
            duration_s: 0.5,
        };
        let push = PushSpec::of(&cell, 437.5);
        let t = table(&scenario_text("sw-7-3", &c, Some(&push)));
        assert_eq!(t["name"].as_str(), Some("sw-7-3"));
        assert_eq!(t["duration"].as_float(), Some(DURATION_S));
        assert_eq!(t["clock"].as_str(), Some("lockstep"));
        assert_eq!(t["start_pose"].as_str(), Some("sitting"));
        assert_eq!(t["outputs"]["csv"].as_bool(), Some(false));
        let motions = t["motion"].as_array().expect("[[motion]]");
        assert_eq!(motions.len(), 2);
        for (m, (at, target)) in motions.iter().zip([(0.5, "stand"), (4.0, "sit")]) {
            assert_eq!(m["at"].as_float(), Some(at));
            assert_eq!(m["target"].as_str(), Some(target));
            assert_eq!(m["method"].as_str(), Some("tsid-improved"));
            assert_eq!(m["profile"].as_str(), Some("fast"));
        }
        let pushes = t["push"].as_array().expect("[[push]]");
        assert_eq!(pushes.len(), 1);
        let p = &pushes[0];
        assert_eq!(p["at"].as_float(), Some(0.8));
        assert_eq!(p["fx"].as_float(), Some(437.5));
        assert_eq!(p["duration"].as_float(), Some(0.5));
        assert_eq!(p["link"].as_str(), Some("torso"));
        assert_eq!(p["point"].as_str(), Some("hip"));
    }

    #[test]
    fn castor_pushes_are_negative_and_whole_forces_stay_floats() {
        let cell = Cell {
            number: 1,
            controller: 0,
            direction: Direction::Castor,
            phase: Phase::SitDown,
            duration_s: 0.1,
        };
        let text = scenario_text(
            "sw-1-1",
            &Controller::DEFAULTS[0],
            Some(&PushSpec::of(&cell, 300.0)),
        );
        let t = table(&text);
        let p = &t["push"].as_array().expect("[[push]]")[0];
        // A float, not the integer -300 (the launcher's fx is an f64 field).
        assert_eq!(p["fx"].as_float(), Some(-300.0));
        assert_eq!(p["at"].as_float(), Some(4.3));
        assert_eq!(
            t["motion"].as_array().expect("motions")[0]["method"].as_str(),
            Some("to")
        );
    }

    #[test]
    fn the_reference_run_has_no_push() {
        let t = table(&scenario_text("sw-r1", &Controller::DEFAULTS[1], None));
        assert!(t.get("push").is_none());
        assert_eq!(t["motion"].as_array().map(Vec::len), Some(2));
        assert!(
            t["description"]
                .as_str()
                .is_some_and(|d| d.contains("no push"))
        );
    }

    #[test]
    fn every_push_window_fits_the_schedule() {
        for phase in Phase::ALL {
            let end = phase.push_at_s() + MAX_PUSH_DURATION_S;
            assert!(end <= DURATION_S, "{phase:?} ends at {end}");
        }
        // The stand-up push (0.5 s long) still ends inside the fastest stand-up (0.9 s).
        assert!(Phase::StandUp.push_at_s() + 0.5 < STAND_AT_S + 0.9 + 1e-9);
        assert!(Phase::Standing.push_at_s() > STAND_AT_S + 1.6);
        for (at, motion) in [
            (STAND_UP_PUSH_AT_S, STAND_AT_S),
            (SIT_DOWN_PUSH_AT_S, SIT_AT_S),
        ] {
            assert!((at - motion - 0.3).abs() < 1e-9, "0.3 s into the motion");
        }
    }

    #[test]
    fn controllers_parse_and_display() {
        let c: Controller = "tsid".parse().expect("tsid");
        assert_eq!(c, Controller::DEFAULTS[1]);
        assert_eq!(c.to_string(), "tsid/slow");
        assert_eq!(Controller::DEFAULTS[0].to_string(), "to");
        assert_eq!(
            "lqr".parse::<Controller>(),
            Err(ControllerParseError::Method("lqr".into()))
        );
        assert_eq!(
            "tsid:medium".parse::<Controller>(),
            Err(ControllerParseError::Profile("medium".into()))
        );
    }

    #[test]
    fn cells_are_numbered_in_table_order() {
        let c = cells(2, &Direction::ALL, &Phase::ALL, &[0.1, 0.5]);
        assert_eq!(c.len(), 2 * 2 * 3 * 2);
        assert_eq!(c[0].number, 1);
        assert_eq!(c[23].number, 24);
        assert_eq!((c[1].phase, c[1].duration_s), (Phase::Standing, 0.5));
        assert_eq!(c[12].controller, 1);
    }
}
