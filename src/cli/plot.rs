//! `fhsim compare --svg`: the work-precision plot, log-log, one line with markers per setup.

use fhsim::compare::{Comparison, PointResult};
use plotters::prelude::*;

/// A plotted quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Axis {
    /// The `error` column (the chosen metric).
    Error,
    /// The fastest timed run, seconds.
    Time,
    /// Steps taken.
    Steps,
    /// Right-hand-side evaluations.
    #[value(name = "rhs_evals")]
    RhsEvals,
}

impl Axis {
    fn value(self, p: &PointResult) -> Option<f64> {
        let v = match self {
            Axis::Error => p.error?,
            Axis::Time => p.time_min_s,
            Axis::Steps => p.stats.steps as f64,
            Axis::RhsEvals => p.stats.rhs_evals as f64,
        };
        (v.is_finite() && v > 0.0).then_some(v)
    }
    fn label(self, c: &Comparison) -> String {
        match self {
            Axis::Error => format!("error ({})", c.metric.keyword()),
            Axis::Time => "time [s] (minimum of the repeats)".into(),
            Axis::Steps => "steps".into(),
            Axis::RhsEvals => "right-hand-side evaluations".into(),
        }
    }
}

/// The bounds of `values` widened to whole decades (log axes need a positive range).
fn decades(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return 0.1..10.0;
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    lo..hi
}

/// The SVG text of the plot. Points without a positive value on both axes (failed points,
/// an error of exactly zero) are left out and listed in a note under the plot.
pub fn work_precision_svg(c: &Comparison, x: Axis, y: Axis) -> Result<String, String> {
    let mut svg = String::new();
    let left_out: Vec<String> = c
        .points
        .iter()
        .filter(|p| x.value(p).is_none() || y.value(p).is_none())
        .map(|p| {
            let at = match (p.rtol, p.dt) {
                (Some(r), _) => format!("rtol {r:e}"),
                (None, Some(dt)) => format!("dt {dt:e}"),
                _ => String::new(),
            };
            format!("{} at {at} ({})", p.setup, p.status.keyword())
        })
        .collect();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 620)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| format!("drawing the plot: {e}");
        root.fill(&WHITE).map_err(e)?;
        let (plot, note) = root.split_vertically(590);
        let xs = decades(c.points.iter().filter_map(|p| x.value(p)));
        let ys = decades(c.points.iter().filter_map(|p| y.value(p)));
        let mut chart = ChartBuilder::on(&plot)
            .caption("work-precision", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xs.log_scale(), ys.log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x.label(c))
            .y_desc(y.label(c))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(e)?;
        for (k, name) in c.setups.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let mut pts: Vec<(f64, f64)> =
                c.points.iter().filter(|p| &p.setup == name).filter_map(|p| Some((x.value(p)?, y.value(p)?))).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(e)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled()))).map_err(e)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        if !left_out.is_empty() {
            let text = format!("not plotted: {}", left_out.join("; "));
            note.draw(&Text::new(text, (12, 8), ("sans-serif", 13))).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    Ok(svg)
}
