//! `latency.svg`: the latency distributions of a [`BenchReport`] — the full loop's
//! sensor → command latency per configuration, and the transport's round trip per mechanism
//! and placement — drawn with `plotters`, text in the project's vendored font
//! ([`aerobot_report::figure::register_vendored_font`]).

use std::path::Path;

use aerobot_report::figure::{FONT_FAMILY, register_vendored_font};
use plotters::prelude::*;

use crate::codec::SampleKind;
use crate::report::{BenchReport, ReportError};
use crate::stats::{log_buckets, us};
use crate::transport::Pacing;

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

type Series = (String, Vec<(f64, f64)>);

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    series: &[Series],
) -> Result<(), String> {
    let x_max = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.0))
        .fold(10.0_f64, f64::max)
        * 1.5;
    let y_max = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(0.01_f64, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT_FAMILY, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((0.5f64..x_max).log_scale(), 0f64..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("latency (µs, log scale)")
        .y_desc("fraction of samples per bucket")
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Draws `latency.svg`: the full loop's end-to-end distribution per configuration (top) and the
/// transport round trip of the sensor sample at 1 kHz per mechanism and placement (bottom).
pub fn draw_figure(r: &BenchReport, path: &Path) -> Result<(), ReportError> {
    let fail = |message: String| ReportError::Draw {
        path: path.to_path_buf(),
        message,
    };
    if !register_vendored_font() {
        return Err(fail(
            "the embedded font launch/fonts/DejaVuSans.ttf is not a valid TrueType font".into(),
        ));
    }
    let mut loop_series: Vec<Series> = Vec::new();
    for l in r.loops.iter().chain(r.soak.iter()) {
        if let Some(h) = &l.histograms
            && !h.sensor_to_command.is_empty()
        {
            loop_series.push((
                format!(
                    "{} (p99 {} µs)",
                    l.config.name,
                    us(l.stats.sensor_to_command.p99_ns)
                ),
                log_buckets(&h.sensor_to_command),
            ));
        }
    }
    let mut transport_series: Vec<Series> = Vec::new();
    if let Some(t) = &r.transport {
        let sample = if t.cases.iter().any(|c| c.sample == SampleKind::Sensor) {
            SampleKind::Sensor
        } else {
            t.cases.first().map_or(SampleKind::Sensor, |c| c.sample)
        };
        for c in &t.cases {
            if c.sample == sample
                && c.pacing == Pacing::Hz1000
                && let Some(h) = &c.round_trip_histogram
                && !h.is_empty()
            {
                transport_series.push((
                    format!("{} {}", c.mechanism.name(), c.placement.name()),
                    log_buckets(h),
                ));
            }
        }
    }
    let panels = usize::from(!loop_series.is_empty()) + usize::from(!transport_series.is_empty());
    let height = 420 * panels.max(1) as u32;
    let root = SVGBackend::new(path, (1000, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let areas = root.split_evenly((panels.max(1), 1));
    let mut i = 0;
    if !loop_series.is_empty() {
        draw_panel(
            &areas[i],
            "Full loop: sensor → command latency (realtime 1 kHz)",
            &loop_series,
        )
        .map_err(fail)?;
        i += 1;
    }
    if !transport_series.is_empty() {
        draw_panel(
            &areas[i],
            "Transport: SensorSample round trip at 1 kHz",
            &transport_series,
        )
        .map_err(fail)?;
    }
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}
