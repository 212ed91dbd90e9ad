//! Shared helpers of the integration tests: an in-process closed loop (physics → filters →
//! supervisor → physics at 1 kHz) with the planner called synchronously, as the processes do
//! in lockstep.

use aerobot_control::supervisor::{Mode, Supervisor, SupervisorSettings};
use aerobot_filters::{StateFilter, StateFilterConfig};
use aerobot_model::aerobot::{NQ, sitting_pose};
use aerobot_model::{
    ContactModel, Data, LoadOptions, Model, center_of_mass_position, model_from_str,
};
use aerobot_planner::com_profile::{ComProfileConfig, ComProfileKind, ComProfileSolver};
use aerobot_planner::final_pose::{FinalPoseSettings, PoseTarget, optimise_final_pose};
use aerobot_planner::to::{ToRequest, ToSettings, plan_trajectory};
use aerobot_sim::{SimConfig, Simulator};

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
    let (model, contacts, sit) = aerobot();
    let mut sim =
        Simulator::new(model.clone(), contacts.clone(), SimConfig::default(), &sit).expect("sim");
    let mut filter = StateFilter::<NQ>::new(&StateFilterConfig::default()).expect("filter");
    let mut sup = Supervisor::new(&model, &contacts, &sit, SupervisorSettings::default())
        .expect("supervisor");
    let hip_frame = sim.frame_id("torso").expect("torso frame");
    let stand = standing_pose(&model, &contacts, &sit);
    let mut com_solver = ComProfileSolver::new(ComProfileConfig::default()).expect("com solver");
    let mut data = Data::new(&model);
    let mut tau = [0.0; 6];
    let mut ticks = Vec::new();
    let steps = (duration * 1000.0).round() as usize;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let out = sim.step(&tau, &[]).expect("step");
        let (qf, vf, af) = filter.update(&out.q, &out.v);
        let (qf, vf, af) = (*qf, *vf, *af);
        for (start, target) in [(0.2, stand.q), (sit_at, sit)] {
            if (t - start).abs() < 0.5e-3 {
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
        let o = sup.update(t, &qf, &vf);
        tau = o.tau;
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
        });
    }
    let targets = Targets {
        stand_hip: stand.hip_height,
        stand_com_z: center_of_mass_position(&model, &mut data, &stand.q).y,
        sit_com_z: center_of_mass_position(&model, &mut data, &sit).y,
    };
    (ticks, targets)
}
