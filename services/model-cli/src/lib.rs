//! The logic of the `aerobot-model` command (kept out of `main.rs` so tests can call it).

use aerobot_model::aerobot::sitting_pose;
use aerobot_model::{
    ContactModel, Data, Model, center_of_mass, compute_all_terms, generalized_gravity, rnea,
    static_equilibrium, zmp,
};
use aerobot_process::{DEFAULT_URDF, LoadModelError, load_aerobot};
use clap::{Args, Parser, Subcommand};
use nalgebra::DMatrix;
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Inspect the planar Aerobot model: coordinates, dynamics terms, statics.
#[derive(Debug, Parser)]
#[command(name = "aerobot-model", version)]
pub struct Cli {
    /// The robot description.
    #[arg(long, global = true, default_value = DEFAULT_URDF)]
    pub urdf: PathBuf,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Coordinates, actuated joints, masses, total mass and limits.
    Info,
    /// Evaluate M, h, g, COM, J_com, J_c and J̇_c q̇ at one state (or at every state of a file).
    Eval(EvalArgs),
    /// The static actuator torques and contact forces that hold a pose.
    Statics {
        /// `sitting`, or a JSON file `{"q": [9 numbers]}`.
        #[arg(long, default_value = "sitting")]
        pose: String,
    },
}

/// Arguments of `eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Configuration, nq comma-separated numbers.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required_unless_present = "states"
    )]
    pub q: Option<Vec<f64>>,
    /// Velocity, nv comma-separated numbers (default zeros).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        conflicts_with = "states"
    )]
    pub v: Option<Vec<f64>>,
    /// Acceleration, nv comma-separated numbers: adds `a`, `rnea` and `zmp_x` to the output.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        conflicts_with = "states"
    )]
    pub a: Option<Vec<f64>>,
    /// A file of JSON lines `{"q": [...], "v": [...]}` (`"a"` optional); prints a JSON array.
    #[arg(long, conflicts_with = "q")]
    pub states: Option<PathBuf>,
}

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The model could not be loaded.
    #[error(transparent)]
    Model(#[from] LoadModelError),
    /// A vector argument has the wrong length.
    #[error("{what} has {found} values, expected {expected} ({names})")]
    Length {
        /// Which argument.
        what: String,
        /// Its length.
        found: usize,
        /// The expected length.
        expected: usize,
        /// The coordinate names, in order.
        names: String,
    },
    /// A value is NaN or infinite.
    #[error("{what}[{index}] = {value} is not a finite number")]
    NonFinite {
        /// Which argument.
        what: String,
        /// Index.
        index: usize,
        /// Value.
        value: f64,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A JSON document or line is malformed.
    #[error("{path}:{line}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line number (1 for whole-file documents).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The pose cannot be held or built.
    #[error("{0}")]
    Pose(String),
    /// Writing the output failed.
    #[error("cannot write output: {0}")]
    Write(#[from] std::io::Error),
}

/// Runs `cli`, writing its output to `out`.
pub fn run(cli: &Cli, out: &mut dyn Write) -> Result<(), CliError> {
    let (model, contacts) = load_aerobot(&cli.urdf)?;
    let value = match &cli.command {
        Command::Info => info(&model, &contacts),
        Command::Eval(args) => eval(&model, &contacts, args)?,
        Command::Statics { pose } => statics(&model, &contacts, pose)?,
    };
    serde_json::to_writer_pretty(&mut *out, &value).map_err(std::io::Error::from)?;
    writeln!(out)?;
    Ok(())
}

fn matrix(m: &DMatrix<f64>) -> Value {
    json!(
        (0..m.nrows())
            .map(|r| m.row(r).iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    )
}

fn info(model: &Model, contacts: &ContactModel) -> Value {
    let joints: Vec<Value> = model
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let bound = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
            json!({
                "index": i,
                "name": j.name,
                "actuated": j.actuated,
                "lower": bound(j.limits.lower),
                "upper": bound(j.limits.upper),
                "effort": j.limits.effort,
                "velocity": bound(j.limits.velocity),
            })
        })
        .collect();
    let links: Vec<Value> = model
        .frames
        .iter()
        .map(|f| json!({"name": f.name, "mass": f.inertia.mass, "com": [f.inertia.com.x, f.inertia.com.y], "iyy": f.inertia.i_com}))
        .collect();
    json!({
        "robot": model.name,
        "nq": model.nq(),
        "nv": model.nv(),
        "nu": model.nu(),
        "total_mass": model.total_mass(),
        "gravity": model.gravity,
        "joints": joints,
        "links": links,
        "contacts": {
            "wheel": {"link": model.frames[contacts.wheel_frame].name, "radius": contacts.wheel_radius, "mu": contacts.mu},
            "castor": {"link": model.frames[contacts.castor_frame].name, "radius": contacts.castor_radius},
        },
    })
}

fn names(model: &Model) -> String {
    model
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn check(model: &Model, what: &str, x: &[f64]) -> Result<(), CliError> {
    if x.len() != model.nv() {
        return Err(CliError::Length {
            what: what.into(),
            found: x.len(),
            expected: model.nv(),
            names: names(model),
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(CliError::NonFinite {
            what: what.into(),
            index,
            value: x[index],
        });
    }
    Ok(())
}

/// One evaluated state (the `eval` output object).
fn eval_state(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: Option<&[f64]>,
) -> Value {
    compute_all_terms(model, contacts, data, q, v);
    let mut obj = json!({
        "q": q,
        "v": v,
        "M": matrix(&data.m),
        "h": data.nle.as_slice(),
        "com": [data.com[0].x, data.com[0].y],
        "J_com": matrix(&data.j_com),
        "J_c": matrix(&data.jc),
        "Jc_dot_v": data.jc_dot_v.as_slice(),
    });
    obj["g"] = json!(generalized_gravity(model, data, q).as_slice());
    if let Some(a) = a {
        obj["a"] = json!(a);
        obj["rnea"] = json!(rnea(model, data, q, v, a).as_slice());
        center_of_mass(model, data, q, v, a);
        obj["zmp_x"] = zmp(model, data).map_or(Value::Null, |x| json!(x));
    }
    obj
}

fn eval(model: &Model, contacts: &ContactModel, args: &EvalArgs) -> Result<Value, CliError> {
    let mut data = Data::new(model);
    if let Some(path) = &args.states {
        let text = read(path)?;
        let mut out = Vec::new();
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let err = |message: String| CliError::Json {
                path: path.clone(),
                line: i + 1,
                message,
            };
            let doc: Value = serde_json::from_str(line).map_err(|e| err(e.to_string()))?;
            let vector = |key: &str, required: bool| -> Result<Option<Vec<f64>>, CliError> {
                match doc.get(key) {
                    None if !required => Ok(None),
                    None => Err(err(format!(
                        "missing field \"{key}\" (an array of {} numbers)",
                        model.nv()
                    ))),
                    Some(v) => serde_json::from_value::<Vec<f64>>(v.clone())
                        .map(Some)
                        .map_err(|e| err(format!("field \"{key}\": {e}"))),
                }
            };
            let q = vector("q", true)?.unwrap_or_default();
            let v = vector("v", false)?.unwrap_or_else(|| vec![0.0; model.nv()]);
            let a = vector("a", false)?;
            let at = |what: &str| format!("{}:{} {what}", path.display(), i + 1);
            check(model, &at("q"), &q)?;
            check(model, &at("v"), &v)?;
            if let Some(a) = &a {
                check(model, &at("a"), a)?;
            }
            out.push(eval_state(model, contacts, &mut data, &q, &v, a.as_deref()));
        }
        return Ok(Value::Array(out));
    }
    let q = args.q.clone().unwrap_or_default();
    let v = args.v.clone().unwrap_or_else(|| vec![0.0; model.nv()]);
    check(model, "--q", &q)?;
    check(model, "--v", &v)?;
    if let Some(a) = &args.a {
        check(model, "--a", a)?;
    }
    Ok(eval_state(
        model,
        contacts,
        &mut data,
        &q,
        &v,
        args.a.as_deref(),
    ))
}

fn read(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|source| CliError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a pose: `sitting` or a JSON file `{"q": [...]}`.
pub fn pose(
    model: &Model,
    contacts: &ContactModel,
    data: &mut Data,
    pose: &str,
) -> Result<Vec<f64>, CliError> {
    if pose == "sitting" {
        return sitting_pose(model, contacts, data)
            .map(|q| q.to_vec())
            .map_err(|e| CliError::Pose(e.to_string()));
    }
    let path = PathBuf::from(pose);
    let text = read(&path)?;
    let err = |message: String| CliError::Json {
        path: path.clone(),
        line: 1,
        message,
    };
    let doc: Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    let q: Vec<f64> = doc
        .get("q")
        .ok_or_else(|| {
            err(format!(
                "missing field \"q\" (an array of {} numbers)",
                model.nq()
            ))
        })
        .and_then(|v| {
            serde_json::from_value(v.clone()).map_err(|e| err(format!("field \"q\": {e}")))
        })?;
    check(model, &format!("{} q", path.display()), &q)?;
    Ok(q)
}

fn statics(model: &Model, contacts: &ContactModel, which: &str) -> Result<Value, CliError> {
    let mut data = Data::new(model);
    let q = pose(model, contacts, &mut data, which)?;
    let s = static_equilibrium(model, contacts, &mut data, &q)
        .map_err(|e| CliError::Pose(e.to_string()))?;
    let com = aerobot_model::center_of_mass_position(model, &mut data, &q);
    let torques: serde_json::Map<String, Value> = model
        .actuated
        .iter()
        .enumerate()
        .map(|(k, &j)| (model.joints[j].name.clone(), json!(s.tau[k])))
        .collect();
    let over: Vec<&str> = model
        .actuated
        .iter()
        .enumerate()
        .filter(|&(k, &j)| s.tau[k].abs() > model.joints[j].limits.effort)
        .map(|(_, &j)| model.joints[j].name.as_str())
        .collect();
    Ok(json!({
        "pose": which,
        "q": q,
        "com": [com.x, com.y],
        "tau": torques,
        "contact_forces": {"wheel_fz": s.lambda[0], "wheel_fx": s.lambda[1], "castor_fz": s.lambda[2]},
        "holds_on_ground": s.lambda[0] >= 0.0 && s.lambda[2] >= 0.0 && s.lambda[1].abs() <= contacts.mu * s.lambda[0],
        "over_effort": over,
    }))
}
