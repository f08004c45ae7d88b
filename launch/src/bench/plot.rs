//! `launch bench --svg`: the per-tick cost of every configuration against the robot count, on
//! log-log axes, so that the bounds read at a glance: where each configuration sits above the
//! lockstep alone, how far a line bends away from linear growth (dashed, from 50 robots), and
//! where 4,000 ticks/s, the target at 50 robots, would be.

use std::error::Error;
use std::path::Path;

use plotters::prelude::*;

use super::{Bench, Config};

/// 4,000 ticks/s, the target for 50 agents.
const TARGET_US: f64 = 250.0;

pub fn write_svg(b: &Bench, path: &Path) -> Result<(), Box<dyn Error>> {
    let mut configs: Vec<Config> = Vec::new();
    for c in &b.cells {
        if !configs.contains(&c.config) {
            configs.push(c.config);
        }
    }
    let robots =
        |f: fn(f64, f64) -> f64, init| b.cells.iter().map(|c| c.robots as f64).fold(init, f);
    let (x_lo, x_hi) = (robots(f64::min, f64::INFINITY), robots(f64::max, 0.0));
    if !x_lo.is_finite() {
        return Err("no cells to plot".into());
    }
    let us = |f: fn(f64, f64) -> f64, init| b.cells.iter().map(|c| c.us_per_tick).fold(init, f);
    let y_lo = us(f64::min, f64::INFINITY).min(TARGET_US) * 0.7;
    let y_hi = us(f64::max, 0.0).max(TARGET_US) * 1.4;
    let axes = Axes {
        caption: format!(
            "Cost per tick against robots ({} CPUs, {} ticks per run, median of {})",
            b.conditions.cpus, b.ticks, b.repeat
        ),
        robots: (x_lo, x_hi),
        cost: (y_lo, y_hi),
        cost_desc: "microseconds per tick (log scale)",
        cost_decimals: 0,
        labels: Some((12, 24)),
        legend: SeriesLabelPosition::UpperLeft,
    };
    draw(path, axes, |chart, (x_lo, x_hi)| {
        guide_and_lines(b, &configs, chart, (x_lo, x_hi))
    })
}

/// The target's line, then each configuration's, and its linear growth dashed.
fn guide_and_lines(
    b: &Bench,
    configs: &[Config],
    chart: &mut RobotsChart<'_>,
    (x_lo, x_hi): (f64, f64),
) -> Result<(), Box<dyn Error>> {
    let guide = RGBColor(150, 150, 150);
    chart
        .draw_series(LineSeries::new(
            [(x_lo, TARGET_US), (x_hi, TARGET_US)],
            guide.stroke_width(1),
        ))?
        .label("250 us per tick = 4,000 ticks/s, the target at 50 robots")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], guide.stroke_width(1)));
    for (i, &config) in configs.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let mut pts: Vec<(f64, f64)> = b
            .cells
            .iter()
            .filter(|c| c.config == config)
            .map(|c| (c.robots as f64, c.us_per_tick))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        line(chart, config.name(), pts.clone(), colour, 2, 4)?;
        // Linear growth from this configuration's 50-robot point (else its first), as in the
        // bench's scaling table: a line that bends above it grows faster than linearly.
        let from = pts.iter().find(|p| p.0 == 50.0).or(pts.first());
        if let Some(&(x0, y0)) = from {
            let dashed = colour.mix(0.45);
            chart.draw_series(DashedLineSeries::new(
                [(x0, y0), (x_hi, y0 * x_hi / x0)],
                6,
                4,
                dashed.stroke_width(1),
            ))?;
        }
    }
    Ok(())
}

/// A chart of a cost against the robot count, on log-log axes, as both benches draw theirs.
pub(super) type RobotsChart<'a> =
    ChartContext<'a, SVGBackend<'a>, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// A [`RobotsChart`]'s caption, axes and legend.
pub(super) struct Axes {
    pub caption: String,
    /// The lowest and highest robot count, which the axis widens a little either side
    /// (halves and doubles, for one count).
    pub robots: (f64, f64),
    /// The cost axis's range, as drawn.
    pub cost: (f64, f64),
    /// The cost axis's description, and its labels' decimals.
    pub cost_desc: &'static str,
    pub cost_decimals: usize,
    /// How many labels the robot and the cost axes have, where not plotters' own choice.
    pub labels: Option<(usize, usize)>,
    pub legend: SeriesLabelPosition,
}

/// Draws a [`RobotsChart`] of `axes` into the SVG file `path`: `series` adds the lines (the
/// robot axis's range handed to it), then the legend goes on and the file is written.
pub(super) fn draw(
    path: &Path,
    axes: Axes,
    series: impl FnOnce(&mut RobotsChart<'_>, (f64, f64)) -> Result<(), Box<dyn Error>>,
) -> Result<(), Box<dyn Error>> {
    let (x_lo, x_hi) = axes.robots;
    let (x_lo, x_hi) = if x_hi > x_lo {
        (x_lo * 0.8, x_hi * 1.25)
    } else {
        (x_lo * 0.5, x_lo * 2.0)
    };
    let (y_lo, y_hi) = axes.cost;
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(axes.caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())?;
    let cost_label = |v: &f64| format!("{:.*}", axes.cost_decimals, v);
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(TRANSPARENT);
    if let Some((robots, cost)) = axes.labels {
        mesh.x_labels(robots).y_labels(cost);
    }
    mesh.x_desc("robots (log scale)")
        .y_desc(axes.cost_desc)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&cost_label)
        .draw()?;
    series(&mut chart, (x_lo, x_hi))?;
    crate::latency_report::legend_and_write(&root, &mut chart, axes.legend)
}

/// One series of a [`RobotsChart`]: its line (and the legend's) `width` wide, labelled
/// `label`, and a dot of `radius` at each point.
pub(super) fn line(
    chart: &mut RobotsChart<'_>,
    label: impl Into<String>,
    pts: Vec<(f64, f64)>,
    colour: RGBAColor,
    width: u32,
    radius: i32,
) -> Result<(), Box<dyn Error>> {
    chart
        .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(width)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(width)));
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, radius, colour.filled())))?;
    Ok(())
}
