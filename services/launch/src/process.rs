//! The process table: which processes a run starts, in which order, and the command line of
//! each (one function per process), plus the command lines of the injectors (`aerobot-ctl`,
//! `aerobot-disturb`) and of the CSV export. Pure: building arguments touches no file.

use std::path::Path;

use aerobot_msgs::ProcessId;

use crate::paths::RunPaths;
use crate::scenario::{
    Clock, ControllerOptions, EstimatorOptions, FilterDiscretisation, Motion, OnPhysicsLoss, Push,
    Scenario, TsidFormulation,
};

/// A supervised process of the stack (binary `aerobot-<name>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Process {
    /// `aerobot-record run`: every topic to MCAP. Started first: it creates the topics with
    /// its deep queues.
    Record,
    /// `aerobot-physics`: the simulation, the run's clock.
    Physics,
    /// `aerobot-planner serve`: answers plan requests.
    Planner,
    /// `aerobot-estimator`: filters, COM, ZMP.
    Estimator,
    /// `aerobot-controller`: the 1 kHz controller.
    Controller,
}

impl Process {
    /// Every process, in start order (the recorder first, waited for, then the others).
    pub const ALL: [Process; 5] = [
        Process::Record,
        Process::Physics,
        Process::Planner,
        Process::Estimator,
        Process::Controller,
    ];

    /// The name in scenarios (`[rt.<name>]`, `[restart]`, `[[kill]]`), logs and events; the
    /// binary is `aerobot-<name>`.
    pub fn name(self) -> &'static str {
        match self {
            Process::Record => "record",
            Process::Physics => "physics",
            Process::Planner => "planner",
            Process::Estimator => "estimator",
            Process::Controller => "controller",
        }
    }

    /// The process called `name` ([`Self::name`]), if any.
    pub fn from_name(name: &str) -> Option<Process> {
        Process::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The binary's file name, `aerobot-<name>`.
    pub fn binary(self) -> String {
        format!("aerobot-{}", self.name())
    }

    /// The id it puts into its [`aerobot_msgs::Heartbeat`]s.
    pub fn id(self) -> ProcessId {
        match self {
            Process::Record => ProcessId::Recorder,
            Process::Physics => ProcessId::Physics,
            Process::Planner => ProcessId::Planner,
            Process::Estimator => ProcessId::Estimator,
            Process::Controller => ProcessId::Controller,
        }
    }

    /// The command line of this process in a run of `scenario` writing to `paths`.
    pub fn args(self, scenario: &Scenario, paths: &RunPaths, urdf: &str) -> Vec<String> {
        match self {
            Process::Record => record_args(&paths.recording, &paths.ready_file(self)),
            Process::Physics => physics_args(scenario, paths, urdf),
            Process::Planner => planner_args(
                urdf,
                &paths.ready_file(self),
                scenario.planner.objective.as_arg(),
            ),
            Process::Estimator => estimator_args(
                urdf,
                &paths.ready_file(self),
                scenario.on_physics_loss,
                &scenario.estimator,
            ),
            Process::Controller => controller_args(
                urdf,
                scenario.clock,
                &paths.ready_file(self),
                scenario.on_physics_loss,
                &scenario.controller,
            ),
        }
    }

    /// The command line of this process's `restart`-th restart (1, 2, ...): the same as
    /// [`Self::args`], except that a recorder writes `recording.r<restart>.mcap` (what the dead
    /// one wrote is kept).
    pub fn restart_args(
        self,
        scenario: &Scenario,
        paths: &RunPaths,
        urdf: &str,
        restart: u32,
    ) -> Vec<String> {
        match self {
            Process::Record => {
                record_args(&paths.restart_recording(restart), &paths.ready_file(self))
            }
            _ => self.args(scenario, paths, urdf),
        }
    }
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

fn s(x: &str) -> String {
    x.to_string()
}

/// `aerobot-record run --out RECORDING --ready-file READY`.
pub fn record_args(recording: &Path, ready: &Path) -> Vec<String> {
    vec![
        s("run"),
        s("--out"),
        path(recording),
        s("--ready-file"),
        path(ready),
    ]
}

/// `aerobot-physics`: the scenario's clock, duration and start pose, the ready, start and
/// summary files; in lockstep one `--pause-at` per action time (kills, live pushes) and the
/// folder of the pause/resume files.
pub fn physics_args(scenario: &Scenario, paths: &RunPaths, urdf: &str) -> Vec<String> {
    let mut args = vec![
        s("--urdf"),
        s(urdf),
        s("--clock"),
        s(scenario.clock.as_arg()),
        s("--duration"),
        scenario.duration.to_string(),
        s("--start-pose"),
        scenario.start_pose.clone(),
        s("--ready-file"),
        path(&paths.ready_file(Process::Physics)),
        s("--start-file"),
        path(&paths.go_file()),
        s("--summary-file"),
        path(&paths.physics_summary),
    ];
    args.extend(scenario.safe_mode.physics_args());
    args.extend(crate::plant::physics_args(scenario, paths));
    let action_times = scenario.action_times();
    if scenario.clock == Clock::Lockstep && !action_times.is_empty() {
        for t in &action_times {
            args.push(format!("--pause-at={t}"));
        }
        args.extend([s("--pause-dir"), path(&paths.ready)]);
    }
    args
}

/// `aerobot-planner serve --urdf URDF --ready-file READY --objective OBJECTIVE`.
pub fn planner_args(urdf: &str, ready: &Path, objective: &str) -> Vec<String> {
    vec![
        s("serve"),
        s("--urdf"),
        s(urdf),
        s("--ready-file"),
        path(ready),
        s("--objective"),
        s(objective),
    ]
}

/// `aerobot-estimator --urdf URDF --ready-file READY --on-physics-loss LOSS`.
/// (`--filter-discretisation backward-euler` when `[estimator] filters` asks for it).
pub fn estimator_args(
    urdf: &str,
    ready: &Path,
    loss: OnPhysicsLoss,
    options: &EstimatorOptions,
) -> Vec<String> {
    let mut args = vec![
        s("--urdf"),
        s(urdf),
        s("--ready-file"),
        path(ready),
        s("--on-physics-loss"),
        s(loss.as_arg()),
    ];
    if options.filters == FilterDiscretisation::BackwardEuler {
        args.extend([s("--filter-discretisation"), s("backward-euler")]);
    }
    args
}

/// `aerobot-controller --urdf URDF --clock CLOCK --ready-file READY --on-physics-loss LOSS
/// --balance on|off` (`--tsid-formulation strict`, `--to-feedforward-hz HZ` when `[controller]`
/// asks for them).
pub fn controller_args(
    urdf: &str,
    clock: Clock,
    ready: &Path,
    loss: OnPhysicsLoss,
    options: &ControllerOptions,
) -> Vec<String> {
    let balance = options.balance;
    let mut args = vec![
        s("--urdf"),
        s(urdf),
        s("--clock"),
        s(clock.as_arg()),
        s("--ready-file"),
        path(ready),
        s("--on-physics-loss"),
        s(loss.as_arg()),
        s("--balance"),
        s(if balance { "on" } else { "off" }),
    ];
    if options.push_threshold == crate::scenario::PushThreshold::Fixed {
        args.extend([s("--push-threshold"), s("fixed")]);
    }
    if options.push_limits == crate::scenario::PushLimits::Margin {
        args.extend([s("--push-limits"), s("margin")]);
    }
    if options.plan_start == crate::scenario::PlanStart::Measured {
        args.extend([s("--plan-start"), s("measured")]);
    }
    if options.tsid == TsidFormulation::Strict {
        args.extend([s("--tsid-formulation"), s("strict")]);
    }
    if let Some(hz) = options.to_feedforward_hz {
        args.extend([s("--to-feedforward-hz"), hz.to_string()]);
    }
    args
}

/// `aerobot-disturb push ...` for the scenario's push `p`, request id `id` (1-based).
pub fn push_args(p: &Push, id: usize, urdf: &str) -> Vec<String> {
    let mut args = vec![
        s("push"),
        s("--link"),
        p.link.clone(),
        s("--point"),
        p.point.clone(),
        format!("--fx={}", p.fx),
        format!("--fz={}", p.fz),
        s("--duration"),
        p.duration.to_string(),
        s("--at"),
        p.at.to_string(),
        s("--profile"),
        p.profile.clone(),
        s("--id"),
        id.to_string(),
        s("--urdf"),
        s(urdf),
    ];
    if let Some(f) = p.frequency {
        args.extend([s("--frequency"), f.to_string()]);
    }
    args
}

/// `aerobot-ctl TARGET [HEIGHT] --method M --profile P --at T --id ID` for the scenario's
/// motion `m`, request id `id` (1-based).
pub fn motion_args(m: &Motion, id: usize) -> Vec<String> {
    let mut args = vec![m.target.clone()];
    if let Some(h) = m.height {
        args.push(h.to_string());
    }
    args.extend([
        s("--method"),
        m.method.clone(),
        s("--profile"),
        m.profile.clone(),
        s("--at"),
        m.at.to_string(),
        s("--id"),
        id.to_string(),
    ]);
    args
}

/// `aerobot-record export RECORDING --csv DIR`.
pub fn export_args(recording: &Path, csv_dir: &Path) -> Vec<String> {
    vec![s("export"), path(recording), s("--csv"), path(csv_dir)]
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn scenario(text: &str) -> Scenario {
        Scenario::parse(text, Path::new("test.toml")).unwrap()
    }

    fn paths() -> RunPaths {
        RunPaths::new(Path::new("out"), "x")
    }

    #[test]
    fn names_round_trip_and_name_the_binaries() {
        for p in Process::ALL {
            assert_eq!(Process::from_name(p.name()), Some(p));
            assert_eq!(p.binary(), format!("aerobot-{}", p.name()));
        }
        assert_eq!(Process::from_name("disturb"), None);
        assert_eq!(
            Process::ALL[0],
            Process::Record,
            "the recorder starts first"
        );
        assert_eq!(Process::Record.binary(), "aerobot-record");
        assert_eq!(Process::Record.id(), ProcessId::Recorder);
    }

    #[test]
    fn every_killable_name_is_a_kill_target() {
        use crate::scenario::{KILLABLE, Kill, KillTarget};
        for name in KILLABLE {
            let kill = Kill {
                at: 0.0,
                process: name.to_string(),
            };
            let expected = match name {
                "disturb" => KillTarget::Injector,
                _ => KillTarget::Process(Process::from_name(name).unwrap()),
            };
            assert_eq!(kill.target(), Some(expected), "{name}");
        }
        let kill = Kill {
            at: 0.0,
            process: "launcher".into(),
        };
        assert_eq!(kill.target(), None);
    }

    #[test]
    fn the_recorder_writes_the_recording_and_a_restarted_one_its_own_file() {
        let sc = scenario("name = \"x\"\nduration = 1.0\n");
        let p = paths();
        assert_eq!(
            Process::Record.args(&sc, &p, "u.urdf"),
            [
                "run",
                "--out",
                "out/x/recording.mcap",
                "--ready-file",
                "out/x/.ready/record"
            ]
        );
        assert_eq!(
            Process::Record.restart_args(&sc, &p, "u.urdf", 2),
            [
                "run",
                "--out",
                "out/x/recording.r2.mcap",
                "--ready-file",
                "out/x/.ready/record"
            ]
        );
        assert_eq!(
            Process::Estimator.restart_args(&sc, &p, "u.urdf", 1),
            Process::Estimator.args(&sc, &p, "u.urdf")
        );
    }

    #[test]
    fn physics_pauses_at_each_action_only_in_lockstep() {
        let text = "name = \"x\"\nduration = 3.0\n[[push]]\nat = 2.0\nfx = 300.0\nduration = 0.1\nlive = true\n[[kill]]\nat = 1.0\nprocess = \"estimator\"\n[[kill]]\nat = 2.0\nprocess = \"disturb\"\n";
        let p = paths();
        let args = Process::Physics.args(&scenario(text), &p, "u.urdf");
        assert_eq!(
            args,
            [
                "--urdf",
                "u.urdf",
                "--clock",
                "lockstep",
                "--duration",
                "3",
                "--start-pose",
                "sitting",
                "--ready-file",
                "out/x/.ready/physics",
                "--start-file",
                "out/x/.ready/go",
                "--summary-file",
                "out/x/logs/physics.summary.json",
                "--pause-at=1",
                "--pause-at=2",
                "--pause-dir",
                "out/x/.ready",
            ]
        );
        let realtime = text.replace("duration = 3.0\n", "duration = 3.0\nclock = \"realtime\"\n");
        let args = Process::Physics.args(&scenario(&realtime), &p, "u.urdf");
        assert_eq!(args.len(), 14, "{args:?}");
        assert_eq!(args[3], "realtime");
    }

    #[test]
    fn planner_estimator_and_controller_lines() {
        let sc = scenario("name = \"x\"\nduration = 1.0\non_physics_loss = \"wait\"\n");
        let p = paths();
        assert_eq!(
            Process::Planner.args(&sc, &p, "u.urdf"),
            [
                "serve",
                "--urdf",
                "u.urdf",
                "--ready-file",
                "out/x/.ready/planner",
                "--objective",
                "paper"
            ]
        );
        let per_link =
            scenario("name = \"x\"\nduration = 1.0\n[planner]\nobjective = \"per-link\"\n");
        assert_eq!(
            Process::Planner.args(&per_link, &p, "u.urdf")[5..],
            ["--objective", "per-link"]
        );
        assert_eq!(
            Process::Estimator.args(&sc, &p, "u.urdf"),
            [
                "--urdf",
                "u.urdf",
                "--ready-file",
                "out/x/.ready/estimator",
                "--on-physics-loss",
                "wait"
            ]
        );
        assert_eq!(
            Process::Controller.args(&sc, &p, "u.urdf"),
            [
                "--urdf",
                "u.urdf",
                "--clock",
                "lockstep",
                "--ready-file",
                "out/x/.ready/controller",
                "--on-physics-loss",
                "wait",
                "--balance",
                "on"
            ]
        );
        let paper = scenario("name = \"x\"\nduration = 5.0\n[controller]\nbalance = false\n");
        assert_eq!(
            Process::Controller.args(&paper, &p, "u.urdf")[8..],
            ["--balance", "off"]
        );
    }

    #[test]
    fn paper_fidelity_options_reach_the_command_lines() {
        let p = paths();
        let sc = scenario(
            "name = \"x\"\nduration = 5.0\n[controller]\ntsid = \"strict\"\n\
             to_feedforward_hz = 500.0\n[estimator]\nfilters = \"backward-euler\"\n",
        );
        assert_eq!(
            Process::Controller.args(&sc, &p, "u.urdf")[10..],
            ["--tsid-formulation", "strict", "--to-feedforward-hz", "500"]
        );
        assert_eq!(
            Process::Estimator.args(&sc, &p, "u.urdf")[6..],
            ["--filter-discretisation", "backward-euler"]
        );
        let bad = Scenario::parse(
            "name = \"x\"\nduration = 5.0\n[controller]\nto_feedforward_hz = 0.0\n",
            Path::new("bad.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(bad.contains("controller.to_feedforward_hz"), "{bad}");
        let typo = Scenario::parse(
            "name = \"x\"\nduration = 5.0\n[estimator]\nfilter = \"x\"\n",
            Path::new("typo.toml"),
        );
        assert!(typo.is_err());
    }

    #[test]
    fn injector_and_export_lines() {
        let sc = scenario(
            "name = \"x\"\nduration = 5.0\n[[motion]]\nat = 0.5\ntarget = \"height\"\nheight = 0.75\nmethod = \"tsid\"\nprofile = \"fast\"\n[[push]]\nat = 2.0\nfx = -300.0\nduration = 0.2\nprofile = \"sine\"\nfrequency = 2.0\n",
        );
        assert_eq!(
            motion_args(&sc.motion[0], 1),
            [
                "height",
                "0.75",
                "--method",
                "tsid",
                "--profile",
                "fast",
                "--at",
                "0.5",
                "--id",
                "1"
            ]
        );
        assert_eq!(
            push_args(&sc.push[0], 3, "u.urdf"),
            [
                "push",
                "--link",
                "torso",
                "--point",
                "hip",
                "--fx=-300",
                "--fz=0",
                "--duration",
                "0.2",
                "--at",
                "2",
                "--profile",
                "sine",
                "--id",
                "3",
                "--urdf",
                "u.urdf",
                "--frequency",
                "2"
            ]
        );
        assert_eq!(
            export_args(
                &PathBuf::from("r/x/recording.mcap"),
                &PathBuf::from("r/x/csv")
            ),
            ["export", "r/x/recording.mcap", "--csv", "r/x/csv"]
        );
    }
}
