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
    let (x_lo, x_hi) = if x_hi > x_lo {
        (x_lo * 0.8, x_hi * 1.25)
    } else {
        (x_lo * 0.5, x_lo * 2.0)
    };
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Cost per tick against robots ({} CPUs, {} ticks per run, median of {})",
                b.cpus, b.ticks, b.repeat
            ),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_labels(12)
        .y_labels(24)
        .x_desc("robots (log scale)")
        .y_desc("microseconds per tick (log scale)")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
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
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
            .label(config.name())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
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
    crate::latency_report::legend_and_write(&root, &mut chart, SeriesLabelPosition::UpperLeft)
}
