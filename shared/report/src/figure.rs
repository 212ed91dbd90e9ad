//! The experiment figure in the style of the paper's Fig. 2, drawn with `plotters` into an SVG
//! and a PNG ([`write_figures`]).
//!
//! Panels, all against simulated time: (1) COM x, measured and planned (dashed: what the
//! controller followed), with the support segment shaded; (2) ZMP − COM x in mm; (3) COM
//! height, measured and planned, and hip height; (4) torso angle from vertical; (5) wheel and
//! castor normal forces with the 30 N line; (6) each actuator's |τ| over its effort limit (%).
//! Every panel marks the squat start (dashed vertical line) and the later motions' starts
//! (grey dashes) and shades the push intervals; one legend, right of the panels, names every
//! line of the figure once.
//!
//! Text is rendered with `ab_glyph` from DejaVu Sans, embedded from `launch/fonts/` at compile
//! time, so neither fontconfig nor freetype is needed.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use aerobot_analysis::{Summary, TimeSeries};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// DejaVu Sans (Bitstream Vera licence, `launch/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../../launch/fonts/DejaVuSans.ttf");

/// The font family name the figure asks for.
pub const FONT_FAMILY: &str = "sans-serif";
const FAMILY: &str = FONT_FAMILY;

/// The ZMP line is clipped this far beyond the support segment (m): its spikes (e.g. while a
/// contact opens) would otherwise flatten the rest of the panel.
pub const ZMP_CLIP_M: f64 = 0.1;

/// The COM x panel's range stops this far either side of the starting COM x (m), so that a
/// robot that tipped and rolled away does not flatten it.
pub const COM_X_CLIP_M: f64 = 0.5;

/// The force panel's range ends at this multiple of the median total normal force (≈ the
/// robot's weight) when impact spikes go beyond it.
pub const FORCE_CLIP_FACTOR: f64 = 2.5;

/// PNG size, pixels (the SVG uses the same logical size).
pub const FIGURE_SIZE: (u32, u32) = (1500, 2000);

/// The normal-force line drawn in the force panel (N): the minimum contact force the paper's
/// controllers keep.
pub const FORCE_LINE_N: f64 = 30.0;

/// Failure of [`write_figures`].
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The embedded font could not be parsed (a broken build).
    #[error("the embedded font launch/fonts/DejaVuSans.ttf is not a valid TrueType font")]
    Font,
    /// Nothing to draw.
    #[error("cannot draw {path}: the time series is empty")]
    Empty {
        /// The figure file.
        path: PathBuf,
    },
    /// Drawing or encoding failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// plotters' error.
        message: String,
    },
}

/// Registers the vendored DejaVu Sans with plotters as [`FONT_FAMILY`] (normal and bold), once
/// per process; false if the embedded font cannot be parsed (a broken build). Every figure of
/// the project (this crate's, the push-recovery map's) draws its text with it, so that no
/// system font library is needed.
pub fn register_vendored_font() -> bool {
    static DONE: OnceLock<bool> = OnceLock::new();
    *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok()
    })
}

fn register_font() -> Result<(), FigureError> {
    if register_vendored_font() {
        Ok(())
    } else {
        Err(FigureError::Font)
    }
}

/// Writes the figure of `series` (with the squat start and pushes of `summary`) to `svg` and
/// `png`. `title` heads the figure.
pub fn write_figures(
    series: &TimeSeries,
    summary: &Summary,
    title: &str,
    svg: &Path,
    png: &Path,
) -> Result<(), FigureError> {
    register_font()?;
    for path in [svg, png] {
        if series.is_empty() {
            return Err(FigureError::Empty {
                path: path.to_path_buf(),
            });
        }
    }
    let draw_err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| FigureError::Draw { path, message }
    };
    {
        let root = SVGBackend::new(svg, FIGURE_SIZE).into_drawing_area();
        draw(&root, series, summary, title, false).map_err(draw_err(svg))?;
        root.present().map_err(|e| draw_err(svg)(e.to_string()))?;
    }
    {
        let root = BitMapBackend::new(png, FIGURE_SIZE).into_drawing_area();
        draw(&root, series, summary, title, true).map_err(draw_err(png))?;
        root.present().map_err(|e| draw_err(png)(e.to_string()))?;
    }
    Ok(())
}

/// `[lo, hi]` of `values`, widened by `pad` of the span (and to at least `min_span`).
pub(crate) fn range_of<'a>(
    values: impl IntoIterator<Item = &'a f64>,
    pad: f64,
    min_span: f64,
) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return -1.0..1.0;
    }
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    (mid - 0.5 * span * (1.0 + 2.0 * pad))..(mid + 0.5 * span * (1.0 + 2.0 * pad))
}

const COM_COLOR: RGBColor = RGBColor(31, 90, 180);
const PLANNED_COLOR: RGBColor = RGBColor(0, 0, 0);
const ZMP_COLOR: RGBColor = RGBColor(200, 40, 40);
const SUPPORT_COLOR: RGBColor = RGBColor(60, 170, 90);
const PUSH_COLOR: RGBColor = RGBColor(240, 150, 40);
const HIP_COLOR: RGBColor = RGBColor(120, 60, 160);
const TORSO_COLOR: RGBColor = RGBColor(20, 120, 120);
const WHEEL_COLOR: RGBColor = RGBColor(0, 110, 60);
const CASTOR_COLOR: RGBColor = RGBColor(200, 110, 20);
/// One colour per actuator of the torque panel ([`TimeSeries::ACTUATORS`] order).
const ACTUATOR_COLORS: [RGBColor; 6] = [
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(110, 110, 110),
    RGBColor(160, 160, 20),
    RGBColor(23, 170, 190),
    RGBColor(60, 60, 200),
];
/// The actuators in words, for the legend.
const ACTUATOR_WORDS: [&str; 6] = [
    "wheel torque",
    "stabiliser torque",
    "thigh torque",
    "torso torque",
    "left shoulder torque",
    "right shoulder torque",
];

/// A data line of a panel: legend label, colour, dashed, `(t, value)` points.
type DataLine<'a> = (&'a str, RGBColor, bool, Vec<(f64, f64)>);

/// One panel: its y label, y range and what to draw on it.
struct Panel<'a> {
    title: String,
    y_label: &'a str,
    /// Decimals of the y tick labels.
    decimals: usize,
    y: Range<f64>,
    lines: Vec<DataLine<'a>>,
    band: Option<(&'a str, Vec<(f64, f64)>)>,
    hline: Option<(String, f64)>,
}

/// Draws the figure on `root`; `segments` draws the data lines as separate two-point segments
/// (for the bitmap backend) instead of polylines.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    ts: &TimeSeries,
    summary: &Summary,
    title: &str,
    segments: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(title, (FAMILY, 26).into_font().style(FontStyle::Bold))
        .map_err(err)?;

    let t_first = ts.t_s.first().copied().unwrap_or(0.0);
    let t_last = ts.t_s.last().copied().unwrap_or(1.0);
    let t_range = t_first..t_last.max(t_first + 1e-3);
    let pts =
        |y: &[f64]| -> Vec<(f64, f64)> { ts.t_s.iter().copied().zip(y.iter().copied()).collect() };

    // Panel 1: COM x measured and planned, support segment. The y range covers the segment and
    // the COM.
    // A robot that tipped and rolled away would flatten the panel: the range stops
    // COM_X_CLIP_M either side of the starting COM.
    let x0 = ts.com_x_m.first().copied().unwrap_or(0.0);
    let (x_lo, x_hi) = (x0 - COM_X_CLIP_M, x0 + COM_X_CLIP_M);
    let x_clipped = ts
        .com_x_m
        .iter()
        .chain(&ts.support_min_m)
        .chain(&ts.support_max_m)
        .any(|&x| x < x_lo || x > x_hi);
    let x_range = range_of(
        ts.support_min_m
            .iter()
            .chain(&ts.support_max_m)
            .chain(&ts.com_x_m)
            .chain(&ts.planned_com_x_m)
            .map(|x| x.clamp(x_lo, x_hi))
            .collect::<Vec<_>>()
            .iter(),
        0.05,
        0.05,
    );
    let mut band: Vec<(f64, f64)> = ts
        .t_s
        .iter()
        .copied()
        .zip(ts.support_max_m.iter().map(|x| x.clamp(x_lo, x_hi)))
        .collect();
    band.extend(
        ts.t_s
            .iter()
            .copied()
            .zip(ts.support_min_m.iter().map(|x| x.clamp(x_lo, x_hi)))
            .rev(),
    );
    // Panel 2: ZMP − COM x in mm, clipped at ZMP_CLIP_M so one spike cannot flatten the rest.
    let clip_mm = ZMP_CLIP_M * 1000.0;
    let zmp_com: Vec<f64> = ts
        .zmp_x_m
        .iter()
        .zip(&ts.com_x_m)
        .map(|(z, c)| ((z - c) * 1000.0).clamp(-clip_mm, clip_mm))
        .collect();
    let zmp_was_clipped = ts
        .zmp_x_m
        .iter()
        .zip(&ts.com_x_m)
        .any(|(z, c)| ((z - c) * 1000.0).abs() > clip_mm);
    let torso_deg: Vec<f64> = ts.torso_angle_rad.iter().map(|a| a.to_degrees()).collect();
    // Forces: up to FORCE_CLIP_FACTOR times the median total normal force (≈ the weight), so
    // impact spikes do not flatten the rest.
    let mut totals: Vec<f64> = ts
        .wheel_fz_n
        .iter()
        .zip(&ts.castor_fz_n)
        .map(|(a, b)| a + b)
        .collect();
    totals.sort_by(f64::total_cmp);
    let median_total = totals.get(totals.len() / 2).copied().unwrap_or(0.0);
    let force_cap = (FORCE_CLIP_FACTOR * median_total).max(4.0 * FORCE_LINE_N);
    let force_max = ts
        .wheel_fz_n
        .iter()
        .chain(&ts.castor_fz_n)
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let force_range = {
        let r = range_of(
            ts.wheel_fz_n
                .iter()
                .chain(&ts.castor_fz_n)
                .map(|f| f.min(force_cap))
                .collect::<Vec<_>>()
                .iter()
                .chain(&[0.0, FORCE_LINE_N]),
            0.06,
            10.0,
        );
        r.start.min(0.0)..r.end
    };
    // Torques over their limits (%), and how many ticks some actuator was at its limit.
    let ratio_pct: Vec<Vec<f64>> = (0..6)
        .map(|k| ts.torque_ratio.iter().map(|r| 100.0 * r[k]).collect())
        .collect();
    let at_limit = ts
        .torque_ratio
        .iter()
        .filter(|r| r.iter().any(|&x| x >= 0.999))
        .count();
    let ratio_max = ratio_pct
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let clip_note = |clipped: bool, note: String| if clipped { note } else { String::new() };
    let has_plan = ts.planned_com_x_m.iter().any(|v| v.is_finite());
    let mut com_x_lines = vec![("COM (measured)", COM_COLOR, false, pts(&ts.com_x_m))];
    let mut com_z_lines = vec![("COM (measured)", COM_COLOR, false, pts(&ts.com_z_m))];
    if has_plan {
        com_x_lines.push((
            "COM (planned)",
            PLANNED_COLOR,
            true,
            pts(&ts.planned_com_x_m),
        ));
        com_z_lines.push((
            "COM (planned)",
            PLANNED_COLOR,
            true,
            pts(&ts.planned_com_z_m),
        ));
    }
    com_z_lines.push(("hip height", HIP_COLOR, false, pts(&ts.hip_z_m)));
    let panels = [
        Panel {
            title: format!(
                "COM x, measured and planned (support segment shaded){}",
                clip_note(
                    x_clipped,
                    format!("; clipped {COM_X_CLIP_M:.1} m from the start")
                )
            ),
            y_label: "x (m)",
            decimals: 2,
            y: x_range,
            lines: com_x_lines,
            band: Some(("support (castor–wheel)", band)),
            hline: None,
        },
        Panel {
            title: format!(
                "ZMP x − COM x{}",
                clip_note(zmp_was_clipped, format!("; clipped at ±{clip_mm:.0} mm"))
            ),
            y_label: "ZMP x − COM x (mm)",
            decimals: 0,
            y: range_of(zmp_com.iter().chain(&[0.0]), 0.08, 10.0),
            lines: vec![("ZMP x − COM x", ZMP_COLOR, false, pts(&zmp_com))],
            band: None,
            hline: None,
        },
        Panel {
            title: "Heights, measured and planned".into(),
            y_label: "z (m)",
            decimals: 2,
            y: range_of(
                ts.com_z_m
                    .iter()
                    .chain(&ts.hip_z_m)
                    .chain(&ts.planned_com_z_m),
                0.08,
                0.05,
            ),
            lines: com_z_lines,
            band: None,
            hline: None,
        },
        Panel {
            title: "Torso angle from vertical (+ = leaning forward)".into(),
            y_label: "angle (deg)",
            decimals: 1,
            y: range_of(torso_deg.iter().chain(&[0.0]), 0.1, 2.0),
            lines: vec![("torso angle", TORSO_COLOR, false, pts(&torso_deg))],
            band: None,
            hline: Some(("upright / zero".into(), 0.0)),
        },
        Panel {
            title: format!(
                "Contact normal forces{}",
                clip_note(
                    force_max > force_cap,
                    format!("; clipped at {force_cap:.0} N (peak {force_max:.0} N)")
                )
            ),
            y_label: "force (N)",
            decimals: 0,
            y: force_range,
            lines: vec![
                (
                    "wheel normal force",
                    WHEEL_COLOR,
                    false,
                    pts(&ts.wheel_fz_n),
                ),
                (
                    "castor normal force",
                    CASTOR_COLOR,
                    false,
                    pts(&ts.castor_fz_n),
                ),
            ],
            band: None,
            hline: Some((format!("{FORCE_LINE_N:.0} N floor"), FORCE_LINE_N)),
        },
        Panel {
            title: format!(
                "Torques over their limits |τ| / τ_max ({at_limit} ticks with an actuator at its limit)"
            ),
            y_label: "|τ| / τ_max (%)",
            decimals: 0,
            y: 0.0..(ratio_max.max(100.0) * 1.06),
            lines: (0..6)
                .map(|k| {
                    (
                        ACTUATOR_WORDS[k],
                        ACTUATOR_COLORS[k],
                        false,
                        pts(&ratio_pct[k]),
                    )
                })
                .collect(),
            band: None,
            hline: Some(("100 % (effort limit)".into(), 100.0)),
        },
    ];

    let (w, _h) = root.dim_in_pixel();
    // One legend for the whole figure, in a column right of the panels.
    let (plots, legend_area) = root.split_horizontally(w.saturating_sub(LEGEND_W));
    let areas = plots.split_evenly((panels.len(), 1));

    let pushes: Vec<(f64, f64)> = summary
        .pushes
        .iter()
        .map(|p| (p.start_s, p.end_s))
        .collect();
    let squat = summary.squat_start_s;
    // The later motions' starts (the first one is the squat start).
    let later: Vec<f64> = summary
        .motions
        .iter()
        .skip(1)
        .map(|m| {
            m.started_at_s
                .or(m.requested_at_s)
                .unwrap_or(m.commanded_at_s)
        })
        .filter(|t| t_range.contains(t))
        .collect();
    let mut legend: Vec<(String, Swatch)> = Vec::new();
    let add = |legend: &mut Vec<(String, Swatch)>, label: String, swatch: Swatch| {
        if !legend.iter().any(|(l, _)| *l == label) {
            legend.push((label, swatch));
        }
    };
    let n = panels.len();
    for (k, (panel, plot_area)) in panels.iter().zip(&areas).enumerate() {
        let last = k + 1 == n;
        let mut chart = ChartBuilder::on(plot_area)
            .caption(&panel.title, (FAMILY, 20))
            .margin_left(12)
            .margin_right(16)
            .margin_top(4)
            .margin_bottom(4)
            .x_label_area_size(if last { 52 } else { 28 })
            .y_label_area_size(92)
            .build_cartesian_2d(t_range.clone(), panel.y.clone())
            .map_err(err)?;
        let decimals = panel.decimals;
        let y_fmt = move |v: &f64| {
            // No "-0.00".
            let s = format!("{v:.decimals$}");
            if s.trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                s.trim_start_matches('-').to_string()
            } else {
                s
            }
        };
        let x_fmt = |v: &f64| format!("{v:.1}");
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(panel.y_label)
            .y_label_formatter(&y_fmt)
            .x_label_formatter(&x_fmt)
            .label_style((FAMILY, 17))
            .axis_desc_style((FAMILY, 18))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210));
        if last {
            mesh.x_desc("time (s)");
        }
        mesh.draw().map_err(err)?;

        let (y0, y1) = (panel.y.start, panel.y.end);
        // Pushes (drawn first, under the data).
        for &(a, b) in &pushes {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    PUSH_COLOR.mix(0.25).filled(),
                )))
                .map_err(err)?;
        }
        if !pushes.is_empty() {
            add(&mut legend, "push".into(), Swatch::Fill(PUSH_COLOR, 0.35));
        }
        if let Some((label, band)) = &panel.band {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band.clone(),
                    SUPPORT_COLOR.mix(0.18).filled(),
                )))
                .map_err(err)?;
            add(
                &mut legend,
                (*label).into(),
                Swatch::Fill(SUPPORT_COLOR, 0.3),
            );
        }
        if let Some((label, y)) = &panel.hline {
            let y = *y;
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(t_range.start, y), (t_range.end, y)],
                    8,
                    6,
                    BLACK.mix(0.6).stroke_width(2),
                )))
                .map_err(err)?;
            add(
                &mut legend,
                label.clone(),
                Swatch::Dashed(RGBColor(100, 100, 100)),
            );
        }
        let px = chart.plotting_area().get_pixel_range().0;
        let columns = usize::try_from((px.end - px.start).max(1)).unwrap_or(1);
        for (label, color, dashed, data) in &panel.lines {
            let style = color.stroke_width(2);
            // One line per run of defined values (a NaN, e.g. an undefined ZMP or no plan,
            // breaks the line), clipped to the panel's y range and reduced to its min and max
            // per pixel column.
            for run in data.split(|(_, v)| v.is_nan()).filter(|r| !r.is_empty()) {
                let clipped: Vec<(f64, f64)> =
                    run.iter().map(|&(t, v)| (t, v.clamp(y0, y1))).collect();
                let reduced = min_max_per_column(&clipped, &t_range, columns);
                if *dashed {
                    chart
                        .draw_series(std::iter::once(DashedPathElement::new(
                            reduced, 7, 5, style,
                        )))
                        .map_err(err)?;
                } else if segments {
                    // Separate two-point segments between distinct pixels: the bitmap
                    // rasteriser's joins of a wide polyline spike at sharp reversals.
                    let mut segs = Vec::with_capacity(reduced.len());
                    let mut prev: Option<((f64, f64), (i32, i32))> = None;
                    for &p in &reduced {
                        let px = chart.backend_coord(&p);
                        match prev {
                            Some((_, q)) if q == px => continue,
                            Some((a, _)) => segs.push(PathElement::new(vec![a, p], style)),
                            None => {}
                        }
                        prev = Some((p, px));
                    }
                    chart.draw_series(segs).map_err(err)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(reduced, style))
                        .map_err(err)?;
                }
            }
            let swatch = if *dashed {
                Swatch::Dashed(*color)
            } else {
                Swatch::Line(*color)
            };
            add(&mut legend, (*label).into(), swatch);
        }
        for &t in &later {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(t, y0), (t, y1)],
                    4,
                    6,
                    BLACK.mix(0.5).stroke_width(2),
                )))
                .map_err(err)?;
        }
        if !later.is_empty() {
            add(
                &mut legend,
                "later motion start".into(),
                Swatch::Dashed(RGBColor(128, 128, 128)),
            );
        }
        if let Some(t) = squat {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(t, y0), (t, y1)],
                    10,
                    6,
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?;
            add(
                &mut legend,
                format!("squat start {t:.2} s"),
                Swatch::Dashed(BLACK),
            );
        }
    }
    draw_legend(&legend_area, &legend).map_err(err)?;
    Ok(())
}

/// Width of the figure's one legend column, right of the panels (px).
pub(crate) const LEGEND_W: u32 = 290;

/// What a legend entry shows.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Fill(RGBColor, f64),
}

pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Swatch)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = (FAMILY, 18).into_font();
    for (i, (label, swatch)) in entries.iter().enumerate() {
        let y = 52 + 30 * i as i32;
        let (x0, x1) = (6, 40);
        match *swatch {
            Swatch::Line(c) => {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(3)))?;
            }
            Swatch::Dashed(c) => {
                area.draw(&DashedPathElement::new(
                    vec![(x0, y), (x1, y)],
                    6,
                    4,
                    c.stroke_width(2),
                ))?;
            }
            Swatch::Fill(c, alpha) => {
                area.draw(&Rectangle::new(
                    [(x0, y - 8), (x1, y + 8)],
                    c.mix(alpha).filled(),
                ))?;
            }
        }
        area.draw(&Text::new(label.clone(), (x1 + 10, y - 10), font.clone()))?;
    }
    Ok(())
}

/// `points` (in time order) reduced to at most two per pixel column of `t_range` split into
/// `columns`: each column's smallest and largest value, in time order, so spikes survive.
pub(crate) fn min_max_per_column(
    points: &[(f64, f64)],
    t_range: &Range<f64>,
    columns: usize,
) -> Vec<(f64, f64)> {
    let span = (t_range.end - t_range.start).max(f64::MIN_POSITIVE);
    let column = |t: f64| ((t - t_range.start) / span * columns as f64).floor() as i64;
    let mut out = Vec::with_capacity(points.len().min(2 * columns + 2));
    let mut i = 0;
    while i < points.len() {
        let c = column(points[i].0);
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < points.len() && column(points[j].0) == c {
            if points[j].1 < points[lo].1 {
                lo = j;
            }
            if points[j].1 > points[hi].1 {
                hi = j;
            }
            j += 1;
        }
        // Keep the column's first and last point too, so a line crossing it stays continuous.
        let mut keep = [i, lo, hi, j - 1];
        keep.sort_unstable();
        let mut prev = None;
        for k in keep {
            if prev != Some(k) {
                out.push(points[k]);
                prev = Some(k);
            }
        }
        i = j;
    }
    out
}
