//! The map as a figure: one grouped bar chart per controller (groups: direction × phase; one
//! bar per push duration, its height the largest force survived) with a dashed line at the
//! paper's 300 N, drawn with `plotters` into an SVG and a PNG.
//!
//! Text is rendered with `ab_glyph` from DejaVu Sans, embedded from `launch/fonts/` at compile
//! time as in the recorder's figures, so neither fontconfig nor freetype is needed.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::bisect::Limit;
use crate::report::force_text;
use crate::sweep::{CellResult, SweepConfig, SweepResult};

/// The font family name the figure asks for: the vendored DejaVu Sans that `aerobot-report`
/// registers.
const FAMILY: &str = aerobot_report::figure::FONT_FAMILY;

/// Width of the PNG (px); its height grows with the number of controllers.
const WIDTH: u32 = 1400;
/// Height of one controller's panel (px).
const PANEL_H: u32 = 420;
/// Height of the title (px).
const TITLE_H: u32 = 60;
/// Width of the legend column (px).
const LEGEND_W: u32 = 210;

/// Bar colours, one per duration (cycled).
const BAR_COLORS: [RGBColor; 4] = [
    RGBColor(31, 90, 180),
    RGBColor(240, 150, 40),
    RGBColor(60, 170, 90),
    RGBColor(120, 60, 160),
];
const GOAL_COLOR: RGBColor = RGBColor(200, 40, 40);

/// Failure of [`write_figures`].
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The embedded font could not be parsed (a broken build).
    #[error("the embedded font launch/fonts/DejaVuSans.ttf is not a valid TrueType font")]
    Font,
    /// Drawing or encoding failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// plotters' error.
        message: String,
    },
}

fn register_font() -> Result<(), FigureError> {
    if aerobot_report::figure::register_vendored_font() {
        Ok(())
    } else {
        Err(FigureError::Font)
    }
}

/// The figure's size (px) for `controllers` panels.
pub fn figure_size(controllers: usize) -> (u32, u32) {
    let n = u32::try_from(controllers.max(1)).unwrap_or(1);
    (WIDTH, TITLE_H + PANEL_H * n)
}

/// Writes the map of `result` to `svg` and `png`.
pub fn write_figures(
    config: &SweepConfig,
    result: &SweepResult,
    svg: &Path,
    png: &Path,
) -> Result<(), FigureError> {
    register_font()?;
    let size = figure_size(config.controllers.len());
    let draw_err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| FigureError::Draw { path, message }
    };
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        draw(&root, config, result).map_err(draw_err(svg))?;
        root.present().map_err(|e| draw_err(svg)(e.to_string()))?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        draw(&root, config, result).map_err(draw_err(png))?;
        root.present().map_err(|e| draw_err(png)(e.to_string()))?;
    }
    Ok(())
}

/// The bar of a cell: its height (N) and the label above it.
fn bar(c: &CellResult) -> (f64, String) {
    if c.skipped.is_some() {
        return (0.0, "skipped".into());
    }
    if c.error.is_some() && c.limit == Limit::Untested {
        return (0.0, "not run".into());
    }
    match c.limit {
        Limit::Untested => (0.0, "—".into()),
        Limit::AtLeast { survived_n } => (survived_n, format!("≥{}", force_text(survived_n))),
        Limit::Between {
            failed_n,
            any_survived: false,
            ..
        } => (0.0, format!("<{}", force_text(failed_n))),
        Limit::Between { survived_n, .. } => (survived_n, force_text(survived_n)),
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    config: &SweepConfig,
    result: &SweepResult,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (title, body) = root.split_vertically(TITLE_H);
    title
        .draw(&Text::new(
            "Push-recovery map: largest hip push survived",
            (20, 16),
            (FAMILY, 30).into_font().style(FontStyle::Bold),
        ))
        .map_err(err)?;
    let panels = body.split_evenly((config.controllers.len().max(1), 1));
    let groups: Vec<_> = config
        .directions
        .iter()
        .flat_map(|&d| config.phases.iter().map(move |&p| (d, p)))
        .collect();
    let n_groups = groups.len().max(1);
    let n_bars = config.durations_s.len().max(1);
    let y_max = config.bisect.max_n * 1.12;
    let label_font = (FAMILY, 16).into_font();
    let (w, _) = root.dim_in_pixel();
    for (k, (controller, area)) in config.controllers.iter().zip(&panels).enumerate() {
        let (plot_area, legend_area) = area.split_horizontally(w.saturating_sub(LEGEND_W));
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(controller.to_string(), (FAMILY, 24))
            .margin_left(12)
            .margin_right(16)
            .margin_top(4)
            .margin_bottom(4)
            .x_label_area_size(56)
            .y_label_area_size(92)
            .build_cartesian_2d(-0.5..(n_groups as f64 - 0.5), 0.0..y_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_label_formatter(&|_| String::new())
            .y_desc("largest push survived (N)")
            .y_label_formatter(&|v: &f64| format!("{v:.0}"))
            .label_style((FAMILY, 18))
            .axis_desc_style((FAMILY, 18))
            .light_line_style(RGBColor(246, 246, 246))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(err)?;
        let width = 0.8 / n_bars as f64;
        for (g, &(direction, phase)) in groups.iter().enumerate() {
            for (j, &d) in config.durations_s.iter().enumerate() {
                let Some(c) = result.cells.iter().find(|c| {
                    c.cell.controller == k
                        && c.cell.direction == direction
                        && c.cell.phase == phase
                        && c.cell.duration_s == d
                }) else {
                    continue;
                };
                let (value, label) = bar(c);
                let x0 = g as f64 - 0.4 + j as f64 * width;
                let x1 = x0 + 0.9 * width;
                let color = BAR_COLORS[j % BAR_COLORS.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, 0.0), (x1, value)],
                        color.filled(),
                    )))
                    .map_err(err)?;
                let style = label_font
                    .clone()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Bottom));
                chart
                    .draw_series(std::iter::once(Text::new(
                        label,
                        (0.5 * (x0 + x1), value + 0.01 * y_max),
                        style,
                    )))
                    .map_err(err)?;
            }
            // Group labels under the axis, two lines: direction, phase.
            let (px, py) = chart.backend_coord(&(g as f64, 0.0));
            for (line, text) in [
                (0, direction_short(direction)),
                (1, phase.label().to_string()),
            ] {
                root.draw(&Text::new(
                    text,
                    (px, py + 8 + 20 * line),
                    label_font
                        .clone()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Center, VPos::Top)),
                ))
                .map_err(err)?;
            }
        }
        if let Some(goal) = config.bisect.goal_n {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    vec![(-0.5, goal), (n_groups as f64 - 0.5, goal)],
                    8,
                    6,
                    GOAL_COLOR.stroke_width(2),
                )))
                .map_err(err)?;
        }
        // Legend column.
        let font = (FAMILY, 18).into_font();
        for (j, &d) in config.durations_s.iter().enumerate() {
            let y = 52 + 30 * j as i32;
            let color = BAR_COLORS[j % BAR_COLORS.len()];
            legend_area
                .draw(&Rectangle::new([(6, y - 8), (40, y + 8)], color.filled()))
                .map_err(err)?;
            legend_area
                .draw(&Text::new(
                    format!("{d} s push"),
                    (50, y - 10),
                    font.clone(),
                ))
                .map_err(err)?;
        }
        if let Some(goal) = config.bisect.goal_n {
            let y = 52 + 30 * n_bars as i32;
            legend_area
                .draw(&DashedPathElement::new(
                    vec![(6, y), (40, y)],
                    6,
                    4,
                    GOAL_COLOR.stroke_width(2),
                ))
                .map_err(err)?;
            legend_area
                .draw(&Text::new(
                    format!("paper: {} N", force_text(goal)),
                    (50, y - 10),
                    font.clone(),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

fn direction_short(d: crate::plan::Direction) -> String {
    match d {
        crate::plan::Direction::Wheel => "toward wheel".into(),
        crate::plan::Direction::Castor => "toward castor".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bisect::BisectSettings;
    use crate::plan::{Cell, Controller, Direction, Phase};

    #[test]
    fn figures_are_written_as_svg_and_png() {
        let config = SweepConfig {
            controllers: Controller::DEFAULTS[..2].to_vec(),
            directions: Direction::ALL.to_vec(),
            phases: Phase::ALL.to_vec(),
            durations_s: vec![0.1, 0.5],
            bisect: BisectSettings::default(),
            jobs: 2,
            reference: false,
        };
        let cells = config
            .cells()
            .into_iter()
            .map(|cell| CellResult {
                cell,
                controller: config.controllers[cell.controller],
                limit: match cell.number % 3 {
                    0 => Limit::AtLeast { survived_n: 1000.0 },
                    1 => Limit::Between {
                        survived_n: 40.0 * cell.number as f64,
                        failed_n: 40.0 * cell.number as f64 + 8.0,
                        any_survived: true,
                    },
                    _ => Limit::Between {
                        survived_n: 0.0,
                        failed_n: 7.8,
                        any_survived: false,
                    },
                },
                monotone: true,
                skipped: (cell.number == 5).then(|| "reference fails".into()),
                error: None,
                trials: Vec::new(),
            })
            .collect::<Vec<_>>();
        let result = SweepResult {
            references: Vec::new(),
            cells,
            failures: Vec::new(),
            runs: 0,
            wall_s: 0.0,
        };
        let _: &Cell = &result.cells[0].cell;
        let dir = std::env::temp_dir().join(format!("aerobot-sweep-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("mkdir");
        let (svg, png) = (dir.join("figure.svg"), dir.join("figure.png"));
        write_figures(&config, &result, &svg, &png).expect("figures");
        let text = std::fs::read_to_string(&svg).expect("svg");
        assert!(text.contains("toward castor") && text.contains("tsid/slow"));
        assert!(text.contains("≥1000") && text.contains("paper: 300 N"));
        let bytes = std::fs::read(&png).expect("png");
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_dir_all(&dir).expect("rm");
    }
}
