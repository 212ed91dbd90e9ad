//! The experiments on several plants side by side (issue 19): one column per plant, so that a
//! reader sees what survives the mismatch between the robot and its model.

use crate::Experiment;
use std::fmt::Write as _;

/// One cell: success, whether every motion reached its target height (within the analysis'
/// reach tolerance: a run that keeps its contacts by never moving is not a completed cycle),
/// the smallest support margin and castor force, the estimator's RMS joint and COM errors
/// against the truth.
fn cell(e: Option<&Experiment>) -> String {
    let Some(e) = e else {
        return "—".into();
    };
    let s = &e.summary;
    let ok = if s.success { "yes" } else { "**no**" };
    let reached = s.motions.iter().all(|m| {
        m.target_error_m
            .is_some_and(|err| err.abs() <= s.reach_tolerance_m)
    });
    let motions = match (s.motions.len(), reached) {
        (0, _) => "",
        (_, true) => ", motions done",
        (_, false) => ", **motions not done**",
    };
    let mut out = format!(
        "{ok}{motions}: margin {:.0} mm, castor ≥ {:.0} N",
        s.min_support_margin_m.value * 1e3,
        s.min_castor_normal_force_n.value
    );
    if let Some(est) = &s.estimation {
        let _ = write!(
            out,
            ", est. q {:.2} mrad, COM {:.1} mm",
            est.rms_q_rad * 1e3,
            est.rms_com_m * 1e3
        );
        if let Some(z) = est.rms_zmp_m {
            let _ = write!(out, ", ZMP {:.1} mm", z * 1e3);
        }
    }
    out
}

/// The markdown table: one row per experiment of `plants[0]` (then any only the others
/// have), one column per `(plant name, its experiments)`. Pure: the caller writes it.
pub fn plants_table(plants: &[(String, Vec<Experiment>)]) -> String {
    let mut names: Vec<&str> = Vec::new();
    for (_, exps) in plants {
        for e in exps {
            if !names.contains(&e.name.as_str()) {
                names.push(&e.name);
            }
        }
    }
    let mut out = String::from("| experiment |");
    for (plant, _) in plants {
        let _ = write!(out, " {plant} |");
    }
    out.push_str("\n|---|");
    for _ in plants {
        out.push_str("---|");
    }
    out.push('\n');
    for name in names {
        let _ = write!(out, "| {name} |");
        for (_, exps) in plants {
            let _ = write!(out, " {} |", cell(exps.iter().find(|e| e.name == name)));
        }
        out.push('\n');
    }
    out
}
