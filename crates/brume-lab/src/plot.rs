//! error_vs_time.{svg,png}: one log-log panel per scene, S relative RMSE against GPU time,
//! one series per method, the Pareto front drawn (plotters; text in the Ubuntu font egui
//! ships, so no system font is needed).
use crate::{LabError, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const SERIES: &[(&str, RGBColor)] = &[
    ("froxel", RGBColor(40, 90, 200)),
    ("march", RGBColor(210, 50, 40)),
    ("march-jittered", RGBColor(230, 150, 20)),
];

/// One measured configuration on one scene: where it sits on the plot.
#[derive(Clone, Copy, Debug)]
pub struct Point<'a> {
    /// The scene's panel.
    pub scene: &'a str,
    /// The series: "froxel", "march" or "march-jittered".
    pub method: &'a str,
    /// GPU time, ms (x).
    pub gpu_ms: f64,
    /// S relative RMSE against the reference (y).
    pub error: f64,
    /// On the scene's Pareto front.
    pub pareto: bool,
}

fn plot_err<E: std::fmt::Display>(e: E) -> LabError {
    LabError::Other(format!("plotting error_vs_time: {e}"))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, rows: &[Point]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(plot_err)?;
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene).collect();
    scenes.dedup();
    let cols = scenes.len().clamp(1, 3);
    let panels = root.split_evenly((scenes.len().div_ceil(cols), cols));
    for (scene, area) in scenes.iter().zip(panels) {
        let rs: Vec<&Point> =
            rows.iter().filter(|r| r.scene == *scene && r.gpu_ms > 0.0 && r.error > 0.0).collect();
        if rs.is_empty() {
            continue;
        }
        let (t0, t1) = rs.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.gpu_ms), b.max(r.gpu_ms)));
        let (e0, e1) = rs.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.error), b.max(r.error)));
        let mut chart = ChartBuilder::on(&area)
            .caption(*scene, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((t0 / 1.5..t1 * 1.5).log_scale(), (e0 / 1.5..e1 * 1.5).log_scale())
            .map_err(plot_err)?;
        // Log axes: a label at each decade only (plotters' own ticks at 100, 200, … 900
        // collide), no minor grid (it hid the points), the major grid light.
        chart
            .configure_mesh()
            .x_desc("GPU ms per frame")
            .y_desc("S relative RMSE")
            .x_label_formatter(&|v| log_label(*v, t1 / t0, |d| format!("{d}")))
            .y_label_formatter(&|v| log_label(*v, e1 / e0, |d| format!("{}%", d * 100.0)))
            .light_line_style(TRANSPARENT)
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(plot_err)?;
        for (method, colour) in SERIES {
            let pts: Vec<(f64, f64)> =
                rs.iter().filter(|r| r.method == *method).map(|r| (r.gpu_ms, r.error)).collect();
            if pts.is_empty() {
                continue;
            }
            let c = *colour;
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(plot_err)?
                .label(*method)
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        let mut front: Vec<(f64, f64)> =
            rs.iter().filter(|r| r.pareto).map(|r| (r.gpu_ms, r.error)).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))
            .map_err(plot_err)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// `v`'s label on a log axis whose data spans `span` (largest / smallest): at each power
/// of ten, and on an axis spanning under 1.5 decades also at 2 and 5 times one (a panel
/// such as height_fog's 0.3–8% would otherwise show one label or none). Within float
/// noise; `fmt` gets the exact value.
fn log_label(v: f64, span: f64, fmt: impl Fn(f64) -> String) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    let decade = 10f64.powi(v.log10().floor() as i32);
    let narrow = span < 10f64.powf(1.5);
    for m in [1.0, 2.0, 5.0, 10.0] {
        if (m == 1.0 || m == 10.0 || narrow) && (v / (m * decade) - 1.0).abs() < 1e-6 {
            // m * decade rounded to the digits it has, so 0.02 prints as 0.02.
            let exact: f64 = format!("{:e}", m * decade).parse().unwrap_or(m * decade);
            return fmt(exact);
        }
    }
    String::new()
}

/// Writes `dir/error_vs_time.svg` and `.png`.
pub fn error_vs_time(dir: &Path, rows: &[Point]) -> Result<()> {
    // ab_glyph needs a font for layout in both backends; registering twice is harmless.
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene).collect();
    scenes.dedup();
    let cols = scenes.len().clamp(1, 3) as u32;
    let size = (520 * cols, 420 * (scenes.len() as u32).div_ceil(cols).max(1));
    let svg = dir.join("error_vs_time.svg");
    draw(SVGBackend::new(&svg, size).into_drawing_area(), rows)?;
    let png = dir.join("error_vs_time.png");
    draw(BitMapBackend::new(&png, size).into_drawing_area(), rows)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_axes_label_decades_only_and_narrow_ones_also_2_and_5() {
        let wide = |v: f64| log_label(v, 1000.0, |d| format!("{d}"));
        assert_eq!(wide(100.0), "100");
        assert_eq!(wide(0.01), "0.01");
        assert_eq!(wide(1000.0000001), "1000");
        assert_eq!(wide(300.0), "");
        assert_eq!(wide(200.0), "");
        assert_eq!(wide(0.0), "");
        let narrow = |v: f64| log_label(v, 25.0, |d| format!("{d}"));
        assert_eq!(narrow(0.02), "0.02");
        assert_eq!(narrow(0.05), "0.05");
        assert_eq!(narrow(500.0), "500");
        assert_eq!(narrow(0.03), "");
        assert_eq!(narrow(0.1), "0.1");
    }
}
