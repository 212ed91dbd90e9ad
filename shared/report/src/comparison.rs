//! The comparison figure in the style of the paper's Fig. 2 ([`write_comparison`]):
//! `comparison.svg` / `comparison.png` over the experiments of a results folder, from their
//! `timeseries.csv`.
//!
//! Columns: without a push, and with the 300 N × 0.1 s push toward the castor while standing
//! (the TO follower's at 2.5 s, the TSIDs' at 3.0 s, shaded from the runs' own data). Rows:
//! COM height, ZMP − COM x (mm) and torso angle, each row on one y range for both columns and
//! every panel on the same time axis. One line per controller and profile: the TO follower,
//! the paper's TSID (slow dashed, fast solid), the improved TSID (slow dashed, fast solid). One
//! legend for the figure.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::figure::{
    FONT_FAMILY, FigureError, LEGEND_W, Swatch, ZMP_CLIP_M, draw_legend, min_max_per_column,
    range_of, register_vendored_font,
};
use crate::report::TIMESERIES_FILE;

/// SVG file written by [`write_comparison`].
pub const COMPARISON_SVG: &str = "comparison.svg";
/// PNG file written by [`write_comparison`].
pub const COMPARISON_PNG: &str = "comparison.png";
/// Figure size (px).
pub const COMPARISON_SIZE: (u32, u32) = (1800, 1350);

/// One line of the comparison: its words, its experiments without and with the push, colour,
/// dashed.
struct Entry {
    label: &'static str,
    unpushed: &'static str,
    pushed: &'static str,
    color: RGBColor,
    dashed: bool,
}

const ENTRIES: [Entry; 5] = [
    Entry {
        label: "TO plan + ID/PD",
        unpushed: "to",
        pushed: "to-push",
        color: RGBColor(0, 0, 0),
        dashed: false,
    },
    Entry {
        label: "paper's TSID, slow profile",
        unpushed: "tsid-slow",
        pushed: "tsid-slow-push",
        color: RGBColor(200, 40, 40),
        dashed: true,
    },
    Entry {
        label: "paper's TSID, fast profile",
        unpushed: "tsid-fast",
        pushed: "tsid-fast-push",
        color: RGBColor(200, 40, 40),
        dashed: false,
    },
    Entry {
        label: "improved TSID, slow profile",
        unpushed: "improved-slow",
        pushed: "improved-slow-push",
        color: RGBColor(31, 90, 180),
        dashed: true,
    },
    Entry {
        label: "improved TSID, fast profile",
        unpushed: "improved-fast",
        pushed: "improved-fast-push",
        color: RGBColor(31, 90, 180),
        dashed: false,
    },
];

/// The columns of one experiment's `timeseries.csv` the figure uses.
#[derive(Debug, Clone, Default)]
struct Series {
    t: Vec<f64>,
    com_z: Vec<f64>,
    zmp_com_mm: Vec<f64>,
    torso_deg: Vec<f64>,
    /// Push intervals `(start, end)` (s), from `push_active`.
    pushes: Vec<(f64, f64)>,
}

/// Failure of [`write_comparison`].
#[derive(Debug, thiserror::Error)]
pub enum ComparisonError {
    /// A time series cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A time series is not one `aerobot-record report` wrote.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong (column, line).
        message: String,
    },
    /// The figure cannot be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

fn read_series(path: &Path) -> Result<Series, ComparisonError> {
    let text = std::fs::read_to_string(path).map_err(|source| ComparisonError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let parse_err = |message: String| ComparisonError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| parse_err("empty file".into()))?
        .split(',')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| parse_err(format!("no column {name}")))
    };
    let (ct, cz, cx, czmp, ctorso) = (
        col("t_s")?,
        col("com_z_m")?,
        col("com_x_m")?,
        col("zmp_x_m")?,
        col("torso_angle_rad")?,
    );
    let cpush = col("push_active")?;
    let mut s = Series::default();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let get = |c: usize| -> Result<f64, ComparisonError> {
            cells
                .get(c)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| parse_err(format!("line {}: column {} is not a number", i + 2, c)))
        };
        let clip = ZMP_CLIP_M * 1000.0;
        s.t.push(get(ct)?);
        s.com_z.push(get(cz)?);
        s.zmp_com_mm
            .push(((get(czmp)? - get(cx)?) * 1000.0).clamp(-clip, clip));
        s.torso_deg.push(get(ctorso)?.to_degrees());
        let t = get(ct)?;
        if get(cpush)? > 0.5 {
            match s.pushes.last_mut() {
                Some((_, end)) if t - *end < 0.0015 => *end = t,
                _ => s.pushes.push((t, t)),
            }
        }
    }
    Ok(s)
}

/// Writes `dir/comparison.svg` and `dir/comparison.png` from the time series of the
/// experiments of [`ENTRIES`] found in `dir`; returns the experiments drawn (none: nothing is
/// written).
pub fn write_comparison(dir: &Path) -> Result<Vec<String>, ComparisonError> {
    let mut runs: Vec<(usize, bool, Series)> = Vec::new();
    let mut drawn = Vec::new();
    for (k, e) in ENTRIES.iter().enumerate() {
        for (pushed, name) in [(false, e.unpushed), (true, e.pushed)] {
            let path = dir.join(name).join(TIMESERIES_FILE);
            if path.is_file() {
                runs.push((k, pushed, read_series(&path)?));
                drawn.push(name.to_string());
            }
        }
    }
    if runs.is_empty() {
        return Ok(drawn);
    }
    if !register_vendored_font() {
        return Err(FigureError::Font.into());
    }
    let svg = dir.join(COMPARISON_SVG);
    let png = dir.join(COMPARISON_PNG);
    let draw_err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| ComparisonError::Figure(FigureError::Draw { path, message })
    };
    {
        let root = SVGBackend::new(&svg, COMPARISON_SIZE).into_drawing_area();
        draw(&root, &runs).map_err(draw_err(&svg))?;
        root.present().map_err(|e| draw_err(&svg)(e.to_string()))?;
    }
    {
        let root = BitMapBackend::new(&png, COMPARISON_SIZE).into_drawing_area();
        draw(&root, &runs).map_err(draw_err(&png))?;
        root.present().map_err(|e| draw_err(&png)(e.to_string()))?;
    }
    Ok(drawn)
}

type Pick = fn(&Series) -> &Vec<f64>;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[(usize, bool, Series)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            "Stand up at 0.5 s, sit down at 4.0 s: TO vs the paper's TSID vs the improved TSID",
            (FONT_FAMILY, 28).into_font().style(FontStyle::Bold),
        )
        .map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let (plots, legend_area) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let rows: [(&str, &str, Pick, usize, f64); 3] = [
        ("COM height", "z (m)", |s| &s.com_z, 2, 0.05),
        (
            "ZMP − COM x (clipped at ±100 mm)",
            "ZMP − COM (mm)",
            |s| &s.zmp_com_mm,
            0,
            10.0,
        ),
        (
            "Torso angle (+ = forward)",
            "angle (deg)",
            |s| &s.torso_deg,
            0,
            2.0,
        ),
    ];
    let t_end = runs
        .iter()
        .filter_map(|(_, _, s)| s.t.last().copied())
        .fold(0.0, f64::max)
        .max(1e-3);
    let t_range: Range<f64> = 0.0..t_end;
    let areas = plots.split_evenly((rows.len(), 2));
    for (r, (title, y_label, pick, decimals, min_span)) in rows.iter().enumerate() {
        // One y range for the row: shared axes across the two columns.
        let y = range_of(
            runs.iter().flat_map(|(_, _, s)| pick(s).iter()),
            0.06,
            *min_span,
        );
        for (c, pushed) in [false, true].into_iter().enumerate() {
            let area = &areas[r * 2 + c];
            let mut starts: Vec<f64> = runs
                .iter()
                .filter(|(_, p, _)| *p == pushed)
                .flat_map(|(_, _, s)| s.pushes.iter().map(|p| (p.0 * 100.0).round() / 100.0))
                .collect();
            starts.sort_by(f64::total_cmp);
            starts.dedup();
            let at: Vec<String> = starts.iter().map(|t| format!("{t:.1} s")).collect();
            let caption = if pushed {
                format!("{title}: push toward the castor at {}", at.join(", "))
            } else {
                format!("{title}: no push")
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT_FAMILY, 20))
                .margin(8)
                .x_label_area_size(if r + 1 == rows.len() { 50 } else { 28 })
                .y_label_area_size(80)
                .build_cartesian_2d(t_range.clone(), y.clone())
                .map_err(err)?;
            let d = *decimals;
            let y_fmt = move |v: &f64| format!("{v:.d$}");
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(*y_label)
                .y_label_formatter(&y_fmt)
                .x_label_formatter(&|v: &f64| format!("{v:.1}"))
                .label_style((FONT_FAMILY, 16))
                .axis_desc_style((FONT_FAMILY, 18))
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(210, 210, 210));
            if r + 1 == rows.len() {
                mesh.x_desc("time (s)");
            }
            mesh.draw().map_err(err)?;
            for (_, _, s) in runs.iter().filter(|(_, p, _)| *p == pushed) {
                for &(a, b) in &s.pushes {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(a, y.start), (b, y.end)],
                            RGBColor(240, 150, 40).mix(0.3).filled(),
                        )))
                        .map_err(err)?;
                }
            }
            let px = chart.plotting_area().get_pixel_range().0;
            let columns = usize::try_from((px.end - px.start).max(1)).unwrap_or(1);
            for (k, _, s) in runs.iter().filter(|(_, p, _)| *p == pushed) {
                let e = &ENTRIES[*k];
                let style = e.color.stroke_width(2);
                let pts: Vec<(f64, f64)> =
                    s.t.iter().copied().zip(pick(s).iter().copied()).collect();
                for run in pts.split(|(_, v)| !v.is_finite()).filter(|r| !r.is_empty()) {
                    let reduced = min_max_per_column(run, &t_range, columns);
                    if e.dashed {
                        chart
                            .draw_series(std::iter::once(DashedPathElement::new(
                                reduced, 8, 5, style,
                            )))
                            .map_err(err)?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(reduced, style))
                            .map_err(err)?;
                    }
                }
            }
        }
    }
    let mut legend: Vec<(String, Swatch)> = ENTRIES
        .iter()
        .enumerate()
        .filter(|(k, _)| runs.iter().any(|(j, _, _)| j == k))
        .map(|(_, e)| {
            let swatch = if e.dashed {
                Swatch::Dashed(e.color)
            } else {
                Swatch::Line(e.color)
            };
            (e.label.to_string(), swatch)
        })
        .collect();
    legend.push((
        "push (300 N, 0.1 s)".into(),
        Swatch::Fill(RGBColor(240, 150, 40), 0.35),
    ));
    draw_legend(&legend_area, &legend).map_err(err)?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap
mod tests {
    use super::*;

    fn series_csv(push_at: Option<f64>) -> String {
        let mut s = String::from(
            "t_s,com_x_m,com_z_m,zmp_x_m,support_min_m,support_max_m,hip_z_m,torso_angle_rad,\
             wheel_fz_n,castor_fz_n,push_fx_n,push_active\n",
        );
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let push = push_at.is_some_and(|a| t >= a && t < a + 0.1);
            let zmp = if k == 10 { f64::NAN } else { -0.1 + 0.01 * t };
            s.push_str(&format!(
                "{t},-0.1,{},{zmp},-0.3,0.0,0.5,0.01,300,150,{},{}\n",
                0.5 + 0.1 * t,
                if push { -300.0 } else { 0.0 },
                u8::from(push)
            ));
        }
        s
    }

    #[test]
    fn draws_the_experiments_it_finds_and_nothing_without_them() {
        let dir = std::env::temp_dir().join(format!("aerobot-comparison-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert!(write_comparison(&dir).unwrap().is_empty());
        assert!(!dir.join(COMPARISON_PNG).exists());
        for (name, push) in [("to", None), ("tsid-fast-push", Some(1.0))] {
            std::fs::create_dir_all(dir.join(name)).unwrap();
            std::fs::write(dir.join(name).join(TIMESERIES_FILE), series_csv(push)).unwrap();
        }
        assert_eq!(write_comparison(&dir).unwrap(), ["to", "tsid-fast-push"]);
        assert!(dir.join(COMPARISON_PNG).is_file() && dir.join(COMPARISON_SVG).is_file());
        let pushed = read_series(&dir.join("tsid-fast-push").join(TIMESERIES_FILE)).unwrap();
        assert_eq!(pushed.pushes.len(), 1);
        assert!((pushed.pushes[0].0 - 1.0).abs() < 1e-9);
        // A broken series names its file.
        std::fs::write(dir.join("to").join(TIMESERIES_FILE), "t_s,com_z_m\n0,1\n").unwrap();
        let e = write_comparison(&dir).unwrap_err().to_string();
        assert!(e.contains("timeseries.csv") && e.contains("com_x_m"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
