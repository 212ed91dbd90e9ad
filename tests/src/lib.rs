//! Shared helpers of the integration tests: an in-process closed loop (physics → filters →
//! supervisor → physics at 1 kHz) with the planner called synchronously, as the processes do
//! in lockstep.

use aerobot_control::supervisor::{Mode, Supervisor, SupervisorSettings};
use aerobot_filters::{StateFilter, StateFilterConfig};
use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{
    ContactModel, Data, LoadOptions, Model, center_of_mass_position, model_from_str,
};
use aerobot_observer::{MomentumObserver, ObserverSettings};
use aerobot_planner::com_profile::{ComProfileConfig, ComProfileKind, ComProfileSolver};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::to::{ToRequest, ToSettings, plan_trajectory};
use aerobot_sim::{ExternalForce, SimConfig, Simulator};

/// Where `cargo test --release` put this test's executable's sibling binaries (the release
/// binaries of every workspace package, built before the tests run).
pub fn bin_dir() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(|d| d.parent())
        .expect("target dir")
        .to_path_buf()
}

/// `aerobot-launch run SCENARIO --out OUT --bin-dir <bin_dir()>`, run from the repository root
/// (add arguments, stdio, then `status()`/`spawn()`). Panics with a hint when the binaries have
/// not been built.
pub fn launch_run(
    scenario: impl AsRef<std::ffi::OsStr>,
    out: &std::path::Path,
) -> std::process::Command {
    let bins = bin_dir();
    let launcher = bins.join("aerobot-launch");
    assert!(
        launcher.exists(),
        "{} missing: build the workspace binaries first",
        launcher.display()
    );
    let mut cmd = std::process::Command::new(launcher);
    cmd.current_dir(repo_root())
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .arg("--bin-dir")
        .arg(bins);
    cmd
}

/// The repository root (scenarios and the URDF are named relative to it).
pub fn repo_root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The standing pose the planner aims at from `sit` (the tallest final pose).
pub fn standing_pose(
    model: &Model,
    contacts: &ContactModel,
    sit: &[f64; NQ],
) -> aerobot_planner::final_pose::FinalPose {
    optimise_final_pose(
        model,
        contacts,
        sit,
        PoseTarget::Tallest,
        &FinalPoseSettings::default(),
    )
    .expect("final pose")
}

/// The shipped model.
pub fn aerobot() -> (Model, ContactModel, [f64; NQ]) {
    let xml = include_str!("../../launch/aerobot.urdf");
    let model = model_from_str(xml, "launch/aerobot.urdf", &LoadOptions::default()).expect("URDF");
    let contacts = ContactModel::aerobot(&model).expect("contacts");
    let q0 = sitting_pose(&model, &contacts, &mut Data::new(&model)).expect("pose");
    (model, contacts, q0)
}

/// How a motion is executed in [`closed_loop`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// TO plan + ID/PD.
    To,
    /// COM profile + TSID (paper tasks).
    Tsid(ComProfileKind),
    /// COM profile + TSID (with torso and posture tasks).
    TsidImproved(ComProfileKind),
}

/// One tick of a closed-loop run.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub q: [f64; NQ],
    /// Contact forces.
    pub lambda: [f64; 3],
    /// Both contacts closed.
    pub in_contact: bool,
    /// Hip height (m).
    pub hip: f64,
    /// COM `[x, z]` of the true state (m).
    pub com: [f64; 2],
    /// Mode.
    pub mode: Mode,
    /// Controller fault this tick.
    pub fault: bool,
    /// Why TSID fell back, if it did.
    pub tsid_fault: Option<aerobot_control::tsid::controller::TsidFault>,
    /// TSID task errors on `track-com` ticks.
    pub task_errors: Option<aerobot_control::tsid::formulation::TaskErrors>,
    /// True velocity.
    pub v: [f64; NQ],
    /// The push applied this tick `[f_x, f_z]` (N).
    pub push: [f64; 2],
    /// The observer's estimate of the force at the hip `[f_x, f_z]` (N).
    pub push_estimate: [f64; 2],
    /// The observer's external generalized force.
    pub external: [f64; NQ],
    /// Phase of the push response.
    pub disturbance: aerobot_control::balance::DisturbancePhase,
    /// Desired configuration.
    pub q_d: [f64; NQ],
}

/// A horizontal push at the hip (torso joint origin) in [`closed_loop_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipPush {
    /// Start (s).
    pub at: f64,
    /// Length (s).
    pub duration: f64,
    /// Force along x (N): positive toward the wheel (forward), negative toward the castor.
    pub fx: f64,
}

/// What [`closed_loop_with`] runs.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// How motions are executed.
    pub method: Method,
    /// Stand-up start (s), if any.
    pub stand_at: Option<f64>,
    /// Sit-down start (s), if any.
    pub sit_at: Option<f64>,
    /// Pushes at the hip.
    pub pushes: Vec<HipPush>,
    /// Simulated time (s).
    pub duration: f64,
    /// Supervisor settings (the balance options among them).
    pub settings: SupervisorSettings,
}

/// What a closed-loop run aimed at.
#[derive(Debug, Clone, Copy)]
pub struct Targets {
    /// Hip height of the standing end pose (m).
    pub stand_hip: f64,
    /// COM height of the standing end pose (m).
    pub stand_com_z: f64,
    /// COM height of the sitting pose (m).
    pub sit_com_z: f64,
}

/// Runs sit → stand (at 0.2 s) → sit (at `sit_at`) for `duration` s; returns every tick and
/// the heights the planner aimed at.
pub fn closed_loop(method: Method, sit_at: f64, duration: f64) -> (Vec<Tick>, Targets) {
    closed_loop_with(&LoopConfig {
        method,
        stand_at: Some(0.2),
        sit_at: Some(sit_at),
        pushes: Vec::new(),
        duration,
        settings: SupervisorSettings::default(),
    })
}

/// Runs `config`: physics → filters and observer → supervisor → physics at 1 kHz, the planner
/// called synchronously at each motion start.
pub fn closed_loop_with(config: &LoopConfig) -> (Vec<Tick>, Targets) {
    let (model, contacts, sit) = aerobot();
    let method = config.method;
    let mut sim =
        Simulator::new(model.clone(), contacts.clone(), SimConfig::default(), &sit).expect("sim");
    let mut filter = StateFilter::<NQ>::new(&StateFilterConfig::default()).expect("filter");
    let mut observer =
        MomentumObserver::new(&model, &contacts, ObserverSettings::default()).expect("observer");
    let mut sup = Supervisor::new(&model, &contacts, &sit, config.settings).expect("supervisor");
    let hip_frame = sim.frame_id("torso").expect("torso frame");
    let stand = standing_pose(&model, &contacts, &sit);
    let mut com_solver = ComProfileSolver::new(ComProfileConfig::default()).expect("com solver");
    let mut data = Data::new(&model);
    let mut tau = [0.0; 6];
    let mut ticks = Vec::new();
    let steps = (config.duration * 1000.0).round() as usize;
    let (mut last_target, mut replan) = (None, false);
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let mut push = [0.0; 2];
        for p in &config.pushes {
            if t >= p.at - 1e-9 && t < p.at + p.duration - 1e-9 {
                push[0] += p.fx;
            }
        }
        let ext = ExternalForce {
            frame: hip_frame,
            point: [0.0, 0.0],
            force: push,
        };
        let pushes: &[ExternalForce] = if push[0] != 0.0 { &[ext] } else { &[] };
        let out = sim.step(&tau, pushes).expect("step");
        let (qf, vf, af) = filter.update(&out.q, &out.v);
        let (qf, vf, af) = (*qf, *vf, *af);
        let estimate = observer.update(&out.q, &out.v, &out.tau_applied, &out.contact_force);
        let push_estimate = observer
            .point_force(&out.q, hip_frame, [0.0, 0.0], &estimate.generalized)
            .unwrap_or([f64::NAN; 2]);
        let motions = [
            config.stand_at.map(|at| (at, stand.q)),
            config.sit_at.map(|at| (at, sit)),
        ];
        let mut starts = [None; 3];
        for (i, (start, target)) in motions.into_iter().flatten().enumerate() {
            if (t - start).abs() < 0.5e-3 {
                starts[i] = Some(target);
                last_target = Some(target);
            }
        }
        if replan {
            starts[2] = last_target;
        }
        for target in starts.into_iter().flatten() {
            {
                match method {
                    Method::To => {
                        let req = ToRequest {
                            q0: qf,
                            v0: vf,
                            a0: af,
                            qn: target,
                        };
                        let sol = plan_trajectory(&model, &contacts, &req, &ToSettings::default())
                            .expect("TO plan");
                        sup.start_joint_plan(sol.plan, t);
                    }
                    Method::Tsid(kind) | Method::TsidImproved(kind) => {
                        let c0 = center_of_mass_position(&model, &mut data, &qf);
                        let c1 = center_of_mass_position(&model, &mut data, &target);
                        let profile = com_solver
                            .solve(kind, c0.x, c0.y, c1.y)
                            .expect("COM profile");
                        sup.start_com_profile(
                            profile,
                            qf,
                            target,
                            matches!(method, Method::TsidImproved(_)),
                            t,
                        );
                    }
                }
            }
        }
        let o = sup.update_with(t, &qf, &vf, &estimate.generalized);
        tau = o.tau;
        replan = o.replan;
        let hip = sim.frame_point(hip_frame, [0.0, 0.0]).expect("hip")[1];
        let com = center_of_mass_position(&model, &mut data, &out.q);
        ticks.push(Tick {
            t,
            q: out.q,
            lambda: out.contact_force,
            in_contact: out.contact.wheel && out.contact.castor,
            hip,
            com: [com.x, com.y],
            mode: o.mode,
            fault: o.fault,
            tsid_fault: o.tsid.and_then(|t| t.error),
            task_errors: o.tsid.map(|t| t.errors),
            v: out.v,
            push,
            push_estimate,
            external: estimate.generalized,
            disturbance: o.disturbance,
            q_d: o.q_d,
        });
    }
    let targets = Targets {
        stand_hip: stand.hip_height,
        stand_com_z: center_of_mass_position(&model, &mut data, &stand.q).y,
        sit_com_z: center_of_mass_position(&model, &mut data, &sit).y,
    };
    (ticks, targets)
}
