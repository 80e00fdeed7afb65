//! The figure of a campaign's rare-event estimates: per cell, the importance-sampling
//! estimate of the failure probability and its interval beside the Monte Carlo sample's
//! Clopper-Pearson interval, on a log scale (the estimates are of probabilities the Monte
//! Carlo sample is too small to see).

use crate::{draw_error, draw_legend, register_font, svg_and_png, DrawError, ReportError};
use montecarlo::rare_event::{CellEstimate, RareEventStatus};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const ESTIMATE: RGBColor = RGBColor(31, 119, 180);
const MONTE_CARLO: RGBColor = RGBColor(255, 127, 14);

/// `rare_event` (SVG and PNG): for each estimated cell, the estimate (a dot; a downward
/// triangle at the bound when the final sample had no failure) with its interval, and the
/// Monte Carlo interval of the same cell beside it. A lower end of 0 is drawn at the
/// floor of the axis, a decade below the smallest positive value shown. No cells, no
/// figure (an empty list of files).
pub fn render_rare_events(
    cells: &[CellEstimate],
    title: &str,
    out: &Path,
) -> Result<Vec<String>, ReportError> {
    if cells.is_empty() {
        return Ok(Vec::new());
    }
    register_font();
    Ok(svg_and_png!(out, "rare_event", (1000, 600), |root| {
        draw_rare_events(&root, cells, title)
    }))
}

/// The axis floor: a decade below the least positive end or estimate, at most 1e-3 (so a
/// Monte Carlo interval's upper end of a few percent is always above it).
fn floor(cells: &[CellEstimate]) -> f64 {
    let least = cells
        .iter()
        .flat_map(|c| {
            [
                c.estimate.probability,
                c.estimate.interval[0],
                c.estimate.interval[1],
                c.monte_carlo_interval[0],
                c.monte_carlo_interval[1],
            ]
        })
        .filter(|p| *p > 0.0 && p.is_finite())
        .fold(1e-3f64, f64::min);
    10f64.powf(least.log10().floor() - 1.0)
}

fn draw_rare_events<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cells: &[CellEstimate],
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_error)?;
    let lo = floor(cells);
    let at_floor = |p: f64| if p > lo { p } else { lo };
    let caption = if title.is_empty() {
        "rare-event estimates".to_string()
    } else {
        format!("{title}: rare-event estimates")
    };
    let n = cells.len();
    let labels: Vec<String> = cells
        .iter()
        .map(|c| format!("{:.0} % / {}", c.fault * 100.0, c.controller))
        .collect();
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 17))
        .margin(14)
        .x_label_area_size(if n > 6 { 110 } else { 60 })
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, (lo..1.0f64).log_scale())
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("cell (fault level / controller)")
        .y_desc("P(not stable and safe)")
        .x_labels(n.max(1))
        .x_label_formatter(&|v| {
            let k = v.round();
            if (v - k).abs() < 1e-9 && k >= 0.0 && (k as usize) < labels.len() {
                labels[k as usize].clone()
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(draw_error)?;
    let offset = 0.12;
    chart
        .draw_series(cells.iter().enumerate().map(|(k, c)| {
            let x = k as f64 - offset;
            let [a, b] = c.estimate.interval;
            PathElement::new(
                vec![(x, at_floor(a)), (x, at_floor(b))],
                ESTIMATE.stroke_width(3),
            )
        }))
        .map_err(draw_error)?
        .label("importance sampling: estimate and interval")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], ESTIMATE.stroke_width(3)));
    chart
        .draw_series(cells.iter().enumerate().map(|(k, c)| {
            let x = k as f64 - offset;
            let p = c.estimate.probability;
            let e: DynElement<DB, (f64, f64)> =
                if c.estimate.status == RareEventStatus::NoFailure || p <= 0.0 {
                    // No failure in the final sample: the interval's upper end is a bound.
                    TriangleMarker::new((x, at_floor(c.estimate.interval[1])), 7, ESTIMATE.filled())
                        .into_dyn()
                } else {
                    Circle::new((x, p), 5, ESTIMATE.filled()).into_dyn()
                };
            e
        }))
        .map_err(draw_error)?;
    chart
        .draw_series(cells.iter().enumerate().map(|(k, c)| {
            let x = k as f64 + offset;
            let [a, b] = c.monte_carlo_interval;
            PathElement::new(
                vec![(x, at_floor(a)), (x, at_floor(b))],
                MONTE_CARLO.stroke_width(3),
            )
        }))
        .map_err(draw_error)?
        .label("Monte Carlo: Clopper-Pearson interval")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MONTE_CARLO.stroke_width(3)));
    chart
        .draw_series(cells.iter().enumerate().filter_map(|(k, c)| {
            let rate = c.monte_carlo_failures as f64 / c.monte_carlo_flights.max(1) as f64;
            (rate > 0.0).then(|| Circle::new((k as f64 + offset, rate), 4, MONTE_CARLO.filled()))
        }))
        .map_err(draw_error)?;
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}
