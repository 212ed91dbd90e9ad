//! The results table over several experiments ([`results_table`]) and its generated
//! comparison ([`comparison`]), written from the numbers of each [`Summary`].

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

use crate::Summary;
use crate::summary::ContactLossReason;

/// The torso counts as upright in the comparison when its largest tilt from vertical stays
/// below this (rad; 5°).
pub const UPRIGHT_TILT_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// One experiment's `summary.json`: its name and its metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    /// Experiment (scenario) name.
    pub name: String,
    /// Its metrics.
    #[serde(flatten)]
    pub summary: Summary,
}

fn opt(v: Option<f64>, scale: f64, decimals: usize) -> String {
    v.map_or_else(
        || "—".to_string(),
        |x| format!("{:.*}", decimals, x * scale),
    )
}

fn signed(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{:+.*}", decimals, x))
}

/// "a", "a and b", "a, b and c".
fn join(names: &[String]) -> String {
    match names {
        [] => String::new(),
        [a] => a.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// Why a run failed, in words ("castor contact lost at 3.214 s"), or `None` on success.
fn failure(s: &Summary) -> Option<String> {
    let mut why = Vec::new();
    if let Some(l) = &s.first_contact_loss {
        let how = match l.reason {
            ContactLossReason::FlagCleared => "lost",
            ContactLossReason::NonPositiveForce => "unloaded",
        };
        why.push(format!(
            "{} contact {how} at {:.3} s",
            l.contact.name(),
            l.t_s
        ));
    }
    if let Some(t) = &s.first_tip {
        why.push(format!("tipped at {:.3} s", t.t_s));
    }
    (!why.is_empty()).then(|| why.join(", "))
}

fn tracking(s: &Summary) -> String {
    let mut parts = Vec::new();
    if let Some(e) = s.rms_com_error_m {
        parts.push(format!("{:.1} mm (COM)", e * 1e3));
    }
    if let Some(e) = s.rms_joint_error_rad {
        parts.push(format!("{:.1} mrad (joints)", e * 1e3));
    }
    if parts.is_empty() {
        "—".into()
    } else {
        parts.join("; ")
    }
}

fn pushes(s: &Summary) -> String {
    if s.pushes.is_empty() {
        return "—".into();
    }
    let survived = s.pushes.iter().filter(|p| p.survived).count();
    let peak = s
        .pushes
        .iter()
        .map(|p| p.peak_force_n[0].hypot(p.peak_force_n[1]))
        .fold(0.0, f64::max);
    let mut out = format!("{survived}/{} survived (peak {peak:.0} N)", s.pushes.len());
    for p in &s.pushes {
        let fx = p.peak_force_n[0];
        let toward = if fx >= 0.0 { "the wheel" } else { "the castor" };
        out.push_str(&format!(
            "; {fx:+.0} N toward {toward} at {:.2} s: rolled {:+.3} m, {}",
            p.start_s,
            p.rolled_m,
            match p.drift_settle_s {
                Some(t) => format!("at rest after {t:.2} s"),
                None => "not at rest".into(),
            }
        ));
    }
    out
}

/// The markdown table, one row per experiment in the given order, followed by the
/// [`comparison`] as a bullet list. Pure: the caller writes it to a file.
pub fn results_table(experiments: &[Experiment]) -> String {
    let mut out = String::new();
    out.push_str(
        "| experiment | success | Δ hip height (m) | time to height (s) | max \\|ZMP − COM x\\| (mm) \
         | min support margin (mm) | min normal force wheel / castor (N) | max torso tilt (°) \
         | RMS tracking error | peak torque ratio | solve time p50 / p99 (µs) | squat start (s) \
         | pushes |\n",
    );
    out.push_str("|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|\n");
    for e in experiments {
        let s = &e.summary;
        let success = match failure(s) {
            None => "yes".to_string(),
            Some(why) => format!("no: {why}"),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.1} | {:.1} | {:.0} / {:.0} | {:.1} | {} | {:.2} ({}) | {} / {} | {} | {} |",
            e.name,
            success,
            signed(s.height_change_m, 3),
            opt(s.time_to_height_s, 1.0, 2),
            s.max_abs_zmp_com_x_m.value * 1e3,
            s.min_support_margin_m.value * 1e3,
            s.min_wheel_normal_force_n.value,
            s.min_castor_normal_force_n.value,
            s.max_torso_tilt_rad.value.to_degrees(),
            tracking(s),
            s.peak_torque_ratio.value,
            s.peak_torque_joint.trim_end_matches("_joint"),
            opt(s.solve_time_p50_us, 1.0, 0),
            opt(s.solve_time_p99_us, 1.0, 0),
            opt(s.squat_start_s, 1.0, 2),
            pushes(s),
        );
    }
    let sentences = comparison(experiments);
    if !sentences.is_empty() {
        out.push('\n');
        for s in sentences {
            let _ = writeln!(out, "- {s}");
        }
    }
    out
}

/// The experiments of `pool` with the smallest and the largest `key` (those without one left
/// out).
fn extremes<'a>(
    pool: &[&'a Experiment],
    key: &dyn Fn(&Summary) -> Option<f64>,
) -> Option<(&'a Experiment, &'a Experiment)> {
    let mut with: Vec<(&'a Experiment, f64)> = pool
        .iter()
        .filter_map(|&e| key(&e.summary).map(|v| (e, v)))
        .collect();
    with.sort_by(|a, b| a.1.total_cmp(&b.1));
    Some((with.first()?.0, with.last()?.0))
}

/// The comparison, one sentence per finding, generated from the numbers: success, which
/// experiment kept the ZMP closest to the COM and which swung it most (over the run, among the
/// successful experiments when two or more succeeded; and right after the squat start, among
/// all), the ZMP inside the support segment or not, pushes survived or not,
/// torso upright (< [`UPRIGHT_TILT_RAD`]) or not, the largest height change.
pub fn comparison(experiments: &[Experiment]) -> Vec<String> {
    let mut out = Vec::new();
    if experiments.is_empty() {
        return out;
    }
    let names = |f: &dyn Fn(&Summary) -> bool| -> Vec<String> {
        experiments
            .iter()
            .filter(|e| f(&e.summary))
            .map(|e| e.name.clone())
            .collect()
    };

    // Success.
    let failed: Vec<String> = experiments
        .iter()
        .filter_map(|e| failure(&e.summary).map(|w| format!("{} ({w})", e.name)))
        .collect();
    if failed.is_empty() {
        out.push(format!(
            "All {} experiments kept both contacts loaded and did not tip.",
            experiments.len()
        ));
    } else {
        out.push(format!(
            "{} of {} experiments kept both contacts and did not tip; failed: {}.",
            experiments.len() - failed.len(),
            experiments.len(),
            join(&failed)
        ));
    }

    // ZMP against COM over the run: among the successful experiments when there are two or
    // more (a fall swings the ZMP arbitrarily far), else among all.
    let all: Vec<&Experiment> = experiments.iter().collect();
    let successful: Vec<&Experiment> = experiments.iter().filter(|e| e.summary.success).collect();
    let (pool, prefix) = if successful.len() >= 2 && successful.len() < experiments.len() {
        (&successful, "Among the successful experiments, ")
    } else {
        (&all, "")
    };
    if pool.len() >= 2
        && let Some((lo, hi)) = extremes(pool, &|s| Some(s.max_abs_zmp_com_x_m.value))
    {
        out.push(format!(
            "{prefix}{} kept the ZMP closest to the COM (max |ZMP − COM x| {:.1} mm); {} swung it the most ({:.1} mm at {:.2} s).",
            lo.name,
            lo.summary.max_abs_zmp_com_x_m.value * 1e3,
            hi.name,
            hi.summary.max_abs_zmp_com_x_m.value * 1e3,
            hi.summary.max_abs_zmp_com_x_m.t_s,
        ));
    }
    // Right after the squat start.
    let with_start: Vec<&Experiment> = experiments
        .iter()
        .filter(|e| e.summary.max_abs_zmp_com_x_start_m.is_some())
        .collect();
    if with_start.len() >= 2
        && let Some((lo, hi)) = extremes(&with_start, &|s| {
            s.max_abs_zmp_com_x_start_m.map(|e| e.value)
        })
    {
        let v = |e: &Experiment| e.summary.max_abs_zmp_com_x_start_m.map_or(0.0, |x| x.value);
        out.push(format!(
            "In the first {:.1} s after the squat start the ZMP swung most in {} ({:.1} mm) and least in {} ({:.1} mm).",
            hi.summary.start_window_s,
            hi.name,
            v(hi) * 1e3,
            lo.name,
            v(lo) * 1e3,
        ));
    }

    // ZMP inside the support segment.
    let inside = names(&|s| s.zmp_outside_ticks == 0);
    let outside: Vec<String> = experiments
        .iter()
        .filter(|e| e.summary.zmp_outside_ticks > 0)
        .map(|e| {
            let s = &e.summary;
            let n = s.zmp_outside_ticks;
            let mut t = format!("{} ({n} tick{}", e.name, if n == 1 { "" } else { "s" });
            if s.min_support_margin_m.value < 0.0 {
                let _ = write!(
                    t,
                    ", worst {:.1} mm outside at {:.2} s",
                    -s.min_support_margin_m.value * 1e3,
                    s.min_support_margin_m.t_s
                );
            }
            if s.zmp_undefined_ticks > 0 {
                let _ = write!(t, ", {} in free fall", s.zmp_undefined_ticks);
            }
            t.push(')');
            t
        })
        .collect();
    if outside.is_empty() {
        out.push(format!(
            "The ZMP stayed inside the support segment throughout in {}.",
            if inside.len() == experiments.len() && inside.len() > 1 {
                "every experiment".to_string()
            } else {
                join(&inside)
            }
        ));
    } else {
        out.push(format!(
            "The ZMP left the support segment in {}{}.",
            join(&outside),
            if inside.is_empty() {
                String::new()
            } else {
                format!("; it stayed inside in {}", join(&inside))
            }
        ));
    }

    // Pushes.
    let pushed: Vec<&Experiment> = experiments
        .iter()
        .filter(|e| !e.summary.pushes.is_empty())
        .collect();
    if !pushed.is_empty() {
        let mut ok = Vec::new();
        let mut lost = Vec::new();
        for e in pushed {
            // The controller's posture error 1.5 s after each push (where its reference is
            // a posture: not inside a motion of the paper's TSID).
            let worst = e
                .summary
                .pushes
                .iter()
                .filter(|p| p.posture_recovered.is_some())
                .filter_map(|p| p.posture_error_after_rad)
                .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))));
            if e.summary.pushes.iter().all(|p| p.survived) {
                let later = if e.summary.success {
                    ""
                } else {
                    "; the run failed later"
                };
                let posture = match worst {
                    Some(w) => format!("posture within {w:.3} rad of its reference 1.5 s after"),
                    None => "no posture reference".into(),
                };
                ok.push(format!("{} ({posture}{later})", e.name));
            } else {
                lost.push(e.name.clone());
            }
        }
        let mut s = String::new();
        if !ok.is_empty() {
            let _ = write!(s, "The pushes were survived in {}", join(&ok));
        }
        if !lost.is_empty() {
            if !s.is_empty() {
                s.push_str("; ");
            }
            let _ = write!(s, "not survived in {}", join(&lost));
        }
        s.push('.');
        out.push(s);
    }

    // Torso.
    let upright = names(&|s| s.max_torso_tilt_rad.value < UPRIGHT_TILT_RAD);
    let tilted: Vec<String> = experiments
        .iter()
        .filter(|e| e.summary.max_torso_tilt_rad.value >= UPRIGHT_TILT_RAD)
        .map(|e| {
            format!(
                "{} (up to {:.1}° at {:.2} s)",
                e.name,
                e.summary.max_torso_tilt_rad.value.to_degrees(),
                e.summary.max_torso_tilt_rad.t_s
            )
        })
        .collect();
    let mut s = String::new();
    if !upright.is_empty() {
        let _ = write!(
            s,
            "The torso stayed upright (tilt < {:.0}°) in {}",
            UPRIGHT_TILT_RAD.to_degrees(),
            join(&upright)
        );
    }
    if !tilted.is_empty() {
        if s.is_empty() {
            s.push_str("The torso tilted");
        } else {
            s.push_str("; it tilted");
        }
        let _ = write!(s, " in {}", join(&tilted));
    }
    s.push('.');
    out.push(s);

    // Height.
    if let Some(e) = experiments
        .iter()
        .filter(|e| e.summary.height_change_m.is_some())
        .max_by(|a, b| {
            let k = |e: &Experiment| e.summary.height_change_m.map_or(0.0, f64::abs);
            k(a).total_cmp(&k(b))
        })
    {
        out.push(format!(
            "The largest hip height change was in {} ({} m{}).",
            e.name,
            signed(e.summary.height_change_m, 3),
            e.summary
                .time_to_height_s
                .map_or(String::new(), |t| format!(
                    ", within {:.0} mm of its final height after {t:.2} s",
                    e.summary.reach_tolerance_m * 1e3
                ))
        ));
    }
    out
}
