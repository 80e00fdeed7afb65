//! The closed-loop eigenvalues over a fault grid (thesis Figure 4.4), SVG and PNG.

use crate::{draw_error, draw_legend, register_font, svg_and_png, DrawError, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

pub use ftc_core::spectrum::SpectrumPoint;

/// Thesis Figure 4.4: the closed-loop eigenvalues at every point of the fault grid, one colour
/// from the healthy end to the worst fault, in two panels (all poles, and a zoom on the
/// slowest ones). Writes `<stem>.svg` and `<stem>.png` into `out`, which must exist.
pub fn render_eigenvalue_map(
    spectra: &[SpectrumPoint],
    title: &str,
    out: &Path,
    stem: &str,
) -> Result<Vec<String>, ReportError> {
    register_font();
    Ok(svg_and_png!(out, stem, (1200, 560), |root| {
        draw_eigenvalues(&root, spectra, title)
    }))
}

/// [`render_eigenvalue_map`] with the poles beside it as `<stem>.csv`, one row per pole: the
/// fault levels `eps1, ...`, then `re`, `im`. Creates `out`; returns the files written.
pub fn write_eigenvalue_map(
    spectra: &[SpectrumPoint],
    title: &str,
    out: &Path,
    stem: &str,
) -> Result<Vec<String>, ReportError> {
    let faults = spectra.first().map_or(0, |p| p.eps.len());
    let mut s = String::new();
    for k in 0..faults {
        let _ = write!(s, "eps{},", k + 1);
    }
    s.push_str("re,im\n");
    for p in spectra {
        for z in &p.poles {
            for e in &p.eps {
                let _ = write!(s, "{e},");
            }
            let _ = writeln!(s, "{},{}", z[0], z[1]);
        }
    }
    let name = format!("{stem}.csv");
    let path = out.join(&name);
    std::fs::create_dir_all(out)
        .and_then(|()| std::fs::write(&path, s))
        .map_err(|source| ReportError::Write { path, source })?;
    let mut files = vec![name];
    files.extend(render_eigenvalue_map(spectra, title, out, stem)?);
    Ok(files)
}

fn draw_eigenvalues<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    spectra: &[SpectrumPoint],
    title: &str,
) -> Result<(), DrawError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_error)?;
    let root = root.titled(title, ("sans-serif", 19)).map_err(draw_error)?;
    let (left, right) = root.split_horizontally(600);
    let all: Vec<(f64, f64)> = spectra
        .iter()
        .flat_map(|p| p.poles.iter().map(|z| (z[0], z[1])))
        .collect();
    let extent = |pts: &[(f64, f64)]| {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let px = ((x1 - x0) * 0.08).max(1e-4);
        let py = ((y1 - y0) * 0.08).max(1e-2);
        (x0 - px, (x1 + px).max(px), y0 - py, y1 + py)
    };
    // The zoom: poles with real part above a tenth of the slowest-but-fastest spread.
    let slow: Vec<(f64, f64)> = all.iter().copied().filter(|p| p.0 > -0.1).collect();
    let n = spectra.len().max(2) as f64;
    for (area, pts, caption) in [
        (&left, &all[..], "all closed-loop poles"),
        (
            &right,
            &slow[..],
            "zoom: poles with Re > -0.1 (the slow modes)",
        ),
    ] {
        if pts.is_empty() {
            continue;
        }
        let (x0, x1, y0, y1) = extent(pts);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .caption(caption, ("sans-serif", 15))
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("real part (1/s)")
            .y_desc("imaginary part (rad/s)")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(draw_error)?;
        for (k, point) in spectra.iter().enumerate() {
            // Blue for the healthy aircraft through red for the worst fault of the grid.
            let f = k as f64 / (n - 1.0);
            let color = RGBColor((30.0 + 200.0 * f) as u8, 60, (220.0 - 190.0 * f) as u8);
            let label = point
                .eps
                .iter()
                .map(|e| format!("{:.0} %", e * 100.0))
                .collect::<Vec<_>>()
                .join(", ");
            let series = chart
                .draw_series(
                    point
                        .poles
                        .iter()
                        .filter(|z| z[0] >= x0 && z[0] <= x1 && z[1] >= y0 && z[1] <= y1)
                        .map(|z| Cross::new((z[0], z[1]), 4, color.stroke_width(1))),
                )
                .map_err(draw_error)?;
            if k == 0 || k + 1 == spectra.len() {
                series
                    .label(format!("loss {label}"))
                    .legend(move |(x, y)| Cross::new((x + 8, y), 4, color.stroke_width(2)));
            }
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, y0), (0.0, y1)],
                5,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(draw_error)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    }
    Ok(())
}
