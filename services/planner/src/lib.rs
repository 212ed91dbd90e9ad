//! The planner process `aerobot-planner`: answers the controller's plan requests with a TO
//! joint plan (method `To`) or a vertical COM profile (methods `Tsid`, `TsidImproved`) toward
//! the target pose (`Stand`: the tallest pose, `Height`: the most stable pose at a hip height,
//! both from the final-pose optimiser; `Sit`: the sitting joints).
//!
//! - [`Planner::plan`] is the pure part (no clock, no I/O; called by tests and the CLI);
//! - [`PlanServer::serve_one`] answers one request over iceoryx2, [`run`] loops it
//!   (`aerobot-planner serve`) until SIGINT/SIGTERM;
//! - `aerobot-planner solve` plans offline and writes a [`PlanFile`] (bincode 2 or JSON),
//!   `aerobot-planner show` prints one as JSON, `aerobot-planner bench` times the planning
//!   problems of the planner-speed table ([`bench`]).

#![cfg_attr(test, allow(clippy::unwrap_used))]

mod bench;
mod file;
mod serve;

pub use aerobot_nodes::planner::{
    PlanDetails, PlanError, Planner, PlannerError, PlannerSettings, RequestError, accel_integral,
    validate_request,
};
pub use bench::{BenchArgs, bench};
pub use file::{
    EncodeFileError, FileError, FileFormat, PLAN_FILE_VERSION, PlanFile, PlanFileError, StartFile,
    decode_plan_file, encode_plan_file, read_plan, read_plan_file, read_start, write_plan,
};
pub use serve::{PlanServer, ServeError, ServeOutcome, describe_request, qos, summary};

use aerobot_msgs::{MotionMethod, MotionTarget, PlanRequest, PlanStatus, ProfileName, topics};
use aerobot_planner::sqp::{HessianApprox, SqpSettings};
use aerobot_planner::to::ToObjective;
use aerobot_process::{DEFAULT_URDF, LoadModelError, load_aerobot};
use aerobot_transport::{
    OpenError, PublisherError, SubscriberError, Transport, TransportConfig, WaitStrategy,
};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

/// Command line of `aerobot-planner`.
#[derive(Debug, Parser)]
#[command(
    name = "aerobot-planner",
    version,
    about = "Plans Aerobot's height changes: TO joint plans and COM profiles"
)]
pub struct Args {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Answer plan requests on the stack's plan topics until SIGINT/SIGTERM.
    Serve(ServeArgs),
    /// Plan one motion offline and write it to a file.
    Solve(SolveArgs),
    /// Print a plan file as JSON.
    Show(ShowArgs),
    /// Time the planning problems of the planner-speed table (TO stand-up, re-plan, final
    /// pose, COM profile) and print them beside the paper's times.
    Bench(BenchArgs),
}

/// `aerobot-planner serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Robot description.
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// The TO objective's COM-acceleration term: `paper` (eq. 12 as written: the whole-body
    /// COM acceleration squared) or `per-link` (each link's squared on its own).
    #[arg(long, value_enum, default_value = "paper")]
    pub objective: ObjectiveArg,
    /// File created once the process is ready (subscribed and publishing).
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// Print the effective settings (these arguments and the planner's settings: TO, SQP,
    /// final pose, COM profiles) to stdout and exit without opening a port.
    #[arg(long)]
    pub print_settings: bool,
}

/// Motion method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// TO joint plan.
    To,
    /// COM profile for TSID.
    Tsid,
    /// COM profile for TSID with the torso and posture tasks.
    TsidImproved,
}

/// Motion target on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TargetArg {
    /// The tallest pose.
    Stand,
    /// The sitting pose.
    Sit,
    /// The most stable pose at `--height`.
    Height,
}

/// The TO objective on the command line ([`ToObjective`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Eq. 12 as written: `(ẍ_G ξ)ᵀ w₂ (ẍ_G ξ)`, the whole-body COM acceleration squared.
    Paper,
    /// Each link's mass-weighted COM acceleration squared on its own.
    PerLink,
}

impl From<ObjectiveArg> for ToObjective {
    fn from(o: ObjectiveArg) -> Self {
        match o {
            ObjectiveArg::Paper => ToObjective::Paper,
            ObjectiveArg::PerLink => ToObjective::PerLink,
        }
    }
}

/// The SQP's Hessian model of the TO on the command line ([`HessianApprox`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum HessianArg {
    /// Gauss-Newton with a structured secant correction and an adaptive Levenberg factor
    /// (halved after each full step from 1e-5 with eq. 12): the TO's default.
    #[default]
    GaussNewtonSecant,
    /// Plain Gauss-Newton with a fixed Levenberg factor (1e-5 with eq. 12): the TO's default
    /// before 2026-12-17.
    GaussNewton,
    /// Powell-damped BFGS of the Lagrangian's Hessian, as the paper's fmincon SQP (fixed
    /// Levenberg setting; BFGS does not use it).
    DampedBfgs,
}

impl HessianArg {
    /// The name on the command line ([`HessianApprox::name`]).
    pub fn name(self) -> &'static str {
        self.apply(SqpSettings::default()).hessian.name()
    }

    /// `sqp` (the TO's SQP settings) with this Hessian model: `gauss-newton-secant` leaves
    /// them as given; the others set [`SqpSettings::hessian`] and a fixed Levenberg factor
    /// (`levenberg_decrease` 1).
    pub fn apply(self, sqp: SqpSettings) -> SqpSettings {
        match self {
            HessianArg::GaussNewtonSecant => SqpSettings {
                hessian: HessianApprox::GaussNewtonSecant,
                ..sqp
            },
            HessianArg::GaussNewton => SqpSettings {
                hessian: HessianApprox::GaussNewton,
                levenberg_decrease: 1.0,
                ..sqp
            },
            HessianArg::DampedBfgs => SqpSettings {
                hessian: HessianApprox::DampedBfgs,
                levenberg_decrease: 1.0,
                ..sqp
            },
        }
    }
}

/// COM profile on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProfileArg {
    /// Decelerated.
    Slow,
    /// Accelerated.
    Fast,
}

/// `aerobot-planner solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// How the motion is executed.
    #[arg(long, value_enum)]
    pub method: MethodArg,
    /// Where the motion goes.
    #[arg(long, value_enum)]
    pub target: TargetArg,
    /// Hip height of `--target height` (m).
    #[arg(long)]
    pub height: Option<f64>,
    /// COM profile of the TSID methods.
    #[arg(long, value_enum, default_value = "fast")]
    pub profile: ProfileArg,
    /// Start state: `sitting` or a JSON file `{"q": [9 numbers]}` (optional "v", "a").
    #[arg(long, default_value = "sitting")]
    pub from: String,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
    /// Write JSON instead of bincode.
    #[arg(long)]
    pub json: bool,
    /// The TO objective (see `serve --help`).
    #[arg(long, value_enum, default_value = "paper")]
    pub objective: ObjectiveArg,
    /// TO waypoints over the same 0.9 s horizon (the objective's sample times; spacing
    /// 0.9 s / (N − 1)); at least 2. Default 10 (the paper).
    #[arg(long, default_value_t = 10)]
    pub waypoints: usize,
    /// TO constraint checks inside each waypoint interval, at most 50. Default 4; 19 puts the
    /// constraints every 5 ms with 10 waypoints (181 points).
    #[arg(long, default_value_t = 4)]
    pub checks_per_interval: usize,
    /// The TO SQP's Hessian model: `gauss-newton-secant` (the default), `gauss-newton` (the
    /// default before 2026-12-17), `damped-bfgs` (as the paper's fmincon).
    #[arg(long, value_enum, default_value = "gauss-newton-secant")]
    pub hessian: HessianArg,
    /// Robot description.
    #[arg(long, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
}

/// `aerobot-planner show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// Plan file (bincode or JSON).
    pub file: PathBuf,
}

/// Why `aerobot-planner` failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Model loading.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// Planner set-up.
    #[error(transparent)]
    Planner(#[from] PlannerError),
    /// A plan or start file.
    #[error(transparent)]
    File(#[from] FileError),
    /// `--target height` without `--height`.
    #[error("--target height needs --height H (hip height in m)")]
    MissingHeight,
    /// `--height` with another target.
    #[error("--height is only used with --target height")]
    UnusedHeight,
    /// A TO option out of range.
    #[error("{flag} {value}: expected {expected}")]
    Flag {
        /// The flag.
        flag: &'static str,
        /// The value given.
        value: usize,
        /// What was expected.
        expected: &'static str,
    },
    /// The plan was written but its status is not `Ok`.
    #[error("plan {status:?} (written to {path}): {message}")]
    PlanFailed {
        /// Status.
        status: PlanStatus,
        /// The plan's message.
        message: String,
        /// The file written.
        path: PathBuf,
    },
    /// JSON printing.
    #[error("cannot print the plan as JSON: {0}")]
    Print(serde_json::Error),
    /// `bench --filter` matched no problem.
    #[error(
        "--filter {0:?} matches no problem (names contain e.g. \"TO stand-up\", \"re-plan\", \"final pose\", \"COM\")"
    )]
    Filter(String),
    /// A bench problem failed.
    #[error("bench: {0}")]
    Bench(#[from] Box<aerobot_planner::problems::ProblemError>),
    /// iceoryx2 set-up.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// A publisher could not be created.
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    /// A subscriber could not be created.
    #[error(transparent)]
    Subscriber(#[from] SubscriberError),
    /// Serving failed.
    #[error(transparent)]
    Serve(#[from] ServeError),
    /// The ready file could not be written.
    #[error("cannot write ready file {path}: {source}")]
    Ready {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl CliError {
    /// Process exit code: 2 for a plan that is not `Ok`, 1 for every other error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::PlanFailed { .. } => 2,
            _ => 1,
        }
    }
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<(), CliError> {
    match &args.command {
        Command::Serve(a) => serve(a),
        Command::Solve(a) => {
            let (plan, line) = solve(a)?;
            println!("{line}");
            match PlanStatus::try_from(plan.status) {
                Ok(PlanStatus::Ok) => Ok(()),
                status => Err(CliError::PlanFailed {
                    status: status.unwrap_or(PlanStatus::SolverFailure),
                    message: plan.message().to_string(),
                    path: a.out.clone(),
                }),
            }
        }
        Command::Show(a) => {
            println!("{}", show(a)?);
            Ok(())
        }
        Command::Bench(a) => {
            print!("{}", bench(a)?);
            Ok(())
        }
    }
}

/// The request `aerobot-planner solve` sends to the planner (from the sitting pose if
/// `start` is `None`).
pub fn solve_request(
    args: &SolveArgs,
    start: Option<&StartFile>,
    sitting: &[f64; aerobot_msgs::NQ],
) -> Result<PlanRequest, CliError> {
    let height = match (args.target, args.height) {
        (TargetArg::Height, Some(h)) => h,
        (TargetArg::Height, None) => return Err(CliError::MissingHeight),
        (_, Some(_)) => return Err(CliError::UnusedHeight),
        (_, None) => 0.0,
    };
    let target = match args.target {
        TargetArg::Stand => MotionTarget::Stand,
        TargetArg::Sit => MotionTarget::Sit,
        TargetArg::Height => MotionTarget::Height,
    };
    let method = match args.method {
        MethodArg::To => MotionMethod::To,
        MethodArg::Tsid => MotionMethod::Tsid,
        MethodArg::TsidImproved => MotionMethod::TsidImproved,
    };
    let profile = match args.profile {
        ProfileArg::Slow => ProfileName::Slow,
        ProfileArg::Fast => ProfileName::Fast,
    };
    let mut r = PlanRequest {
        id: 1,
        target: target.into(),
        method: method.into(),
        profile: profile.into(),
        height,
        q0: *sitting,
        ..PlanRequest::default()
    };
    if let Some(s) = start {
        r.q0 = s.q;
        r.v0 = s.v;
        r.a0 = s.a;
    }
    Ok(r)
}

/// `aerobot-planner solve`: plans, writes the file (whatever the plan's status) and returns
/// the plan with its one-line summary.
pub fn solve(args: &SolveArgs) -> Result<(aerobot_msgs::Plan, String), CliError> {
    let start = match args.from.as_str() {
        "sitting" => None,
        path => Some(read_start(std::path::Path::new(path))?),
    };
    let settings = solve_settings(args)?;
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let mut planner = Planner::new(model, contacts, settings)?;
    let request = solve_request(args, start.as_ref(), &planner.sitting_pose())?;
    let (plan, details) = plan_timed(&mut planner, &request);
    let format = if args.json {
        FileFormat::Json
    } else {
        FileFormat::Bincode
    };
    write_plan(&args.out, &plan, format)?;
    let line = summary(&plan, &details);
    Ok((plan, line))
}

/// The planner settings of `aerobot-planner solve`: the defaults with `--objective`,
/// `--waypoints` (over the default horizon), `--checks-per-interval` and `--hessian`, checked.
pub fn solve_settings(args: &SolveArgs) -> Result<PlannerSettings, CliError> {
    if args.waypoints < 2 {
        return Err(CliError::Flag {
            flag: "--waypoints",
            value: args.waypoints,
            expected: "at least 2 (the start and the end)",
        });
    }
    if args.checks_per_interval > 50 {
        return Err(CliError::Flag {
            flag: "--checks-per-interval",
            value: args.checks_per_interval,
            expected: "at most 50",
        });
    }
    let mut settings = PlannerSettings::default();
    let horizon = settings.to.duration();
    settings.to.objective = args.objective.into();
    if args.waypoints != settings.to.waypoints {
        settings.to.waypoints = args.waypoints;
        settings.to.h = horizon / (args.waypoints - 1) as f64;
    }
    settings.to.checks_per_interval = args.checks_per_interval;
    settings.to.sqp = args.hessian.apply(settings.to.sqp);
    Ok(settings)
}

/// `aerobot-planner show`: the plan file as pretty JSON (checked as a plan first).
pub fn show(args: &ShowArgs) -> Result<String, CliError> {
    let file = read_plan_file(&args.file)?;
    aerobot_msgs::Plan::try_from(file.clone()).map_err(|source| FileError::Plan {
        path: args.file.clone(),
        source,
    })?;
    serde_json::to_string_pretty(&file).map_err(CliError::Print)
}

/// [`Planner::plan_with_details`] with `solve_time_ns` measured around it (wall time).
pub fn plan_timed(
    planner: &mut Planner,
    request: &PlanRequest,
) -> (aerobot_msgs::Plan, PlanDetails) {
    let t0 = std::time::Instant::now();
    let (mut plan, details) = planner.plan_with_details(request);
    plan.solve_time_ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
    (plan, details)
}

/// How long one wait for a request lasts before the loop checks again (s).
const IDLE_WAIT: Duration = Duration::from_millis(500);

/// `aerobot-planner serve`: answers requests until SIGINT/SIGTERM.
pub fn serve(args: &ServeArgs) -> Result<(), CliError> {
    let (model, contacts) = load_aerobot(&args.urdf)?;
    let mut settings = PlannerSettings::default();
    settings.to.objective = args.objective.into();
    tracing::info!("TO objective: {}", settings.to.objective.name());
    let planner = Planner::new(model, contacts, settings)?;
    if args.print_settings {
        // The same `name: {value:#?}` sections as the 1 kHz services' `--print-settings`.
        print!("args: {args:#?}\nplanner: {settings:#?}\n");
        return Ok(());
    }
    let mut server = PlanServer::new(planner);
    let strategy = WaitStrategy::Block;
    let transport = Transport::open(&TransportConfig::new("planner").with_wait(strategy))?;
    let mut requests = transport.subscriber::<PlanRequest>(topics::PLAN_REQUEST, &qos())?;
    let mut plans = transport.publisher::<aerobot_msgs::Plan>(topics::PLAN, &qos())?;
    if let Some(path) = &args.ready_file {
        std::fs::write(path, b"ready\n").map_err(|source| CliError::Ready {
            path: path.clone(),
            source,
        })?;
    }
    tracing::info!("planner ready on {}", topics::PLAN_REQUEST);
    // Answered and Idle: wait for the next request; Stopped: SIGINT/SIGTERM, exit 0.
    while !matches!(
        server.serve_one(&mut requests, &mut plans, IDLE_WAIT, strategy)?,
        ServeOutcome::Stopped
    ) {}
    tracing::info!(
        "planner stopped after {} plans ({} not ok)",
        server.answered(),
        server.failed()
    );
    Ok(())
}
