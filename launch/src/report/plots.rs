//! The report's SVG figures: the study's Figure 3 (histogram and ECDF of each metric) and
//! Figure 4 (scatter with its least-squares line), and for sweeps each metric against the
//! swept value.
//!
//! SVG keeps the plots diffable in git and needs no fonts or system libraries (plotters
//! writes text as SVG text elements for the viewer to render).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{HORIZON, Kind, METRICS, MetricStats, Report, STUDY_CHAIN_MAX, STUDY_CHAIN_MIN};
use crate::batch::store::Row;

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// A figure the markdown links to.
#[derive(Clone, Debug)]
pub struct Plot {
    /// File name inside `plots/`.
    pub file: String,
    pub alt: String,
}

const W: u32 = 720;
const H: u32 = 450;
const FONT: &str = "sans-serif";
const BAR: RGBColor = RGBColor(70, 110, 170);
const LINE: RGBColor = RGBColor(200, 60, 40);
const GUIDE: RGBColor = RGBColor(150, 150, 150);

pub fn draw_all(dir: &Path, report: &Report, rows: &[Row]) -> DrawResult<Vec<Plot>> {
    let mut plots = Vec::new();
    // An experiment without metrics has nothing to plot.
    if report.correlation.is_none() {
        return Ok(plots);
    }
    let max_ticks = rows
        .iter()
        .map(|r| r.max_ticks)
        .max()
        .unwrap_or(report.manifest.params.max_ticks);
    match &report.sweep {
        None => {
            for (m, s) in METRICS.iter().zip(&report.metrics) {
                let values: Vec<f64> = rows.iter().filter_map(m.value).collect();
                let file = format!("hist_{}.svg", m.id);
                histogram(&dir.join(&file), s, &values)?;
                plots.push(Plot {
                    file,
                    alt: format!("Histogram: {}", m.title),
                });
                let file = format!("ecdf_{}.svg", m.id);
                ecdf(&dir.join(&file), s, &values, max_ticks)?;
                plots.push(Plot {
                    file,
                    alt: format!("Empirical CDF: {}", m.title),
                });
            }
            let file = "scatter_chain_vs_completion.svg".to_string();
            scatter(&dir.join(&file), report, rows)?;
            plots.push(Plot {
                file,
                alt: "Completion time against robots in chain, with the least-squares line".into(),
            });
        }
        Some(sweep) => {
            for (i, m) in METRICS.iter().enumerate() {
                let file = format!("sweep_{}.svg", m.id);
                sweep_metric(&dir.join(&file), &sweep.key, sweep, i, max_ticks)?;
                plots.push(Plot {
                    file,
                    alt: format!(
                        "{} against {} (median and interquartile range)",
                        m.title, sweep.key
                    ),
                });
            }
            let file = "sweep_completion_fraction.svg".to_string();
            sweep_fraction(&dir.join(&file), sweep, max_ticks)?;
            plots.push(Plot {
                file,
                alt: format!("Fraction of runs completed against {}", sweep.key),
            });
            let file = "sweep_ecdf_completion_tick.svg".to_string();
            sweep_ecdf(&dir.join(&file), sweep, rows, max_ticks)?;
            plots.push(Plot {
                file,
                alt: format!("Empirical CDF of completion time for each {}", sweep.key),
            });
        }
    }
    Ok(plots)
}

fn root(path: &Path) -> DrawingArea<SVGBackend<'_>, Shift> {
    let root = SVGBackend::new(path, (W, H)).into_drawing_area();
    let _ = root.fill(&WHITE);
    root
}

/// Draws the legend, in the house style, at `at`, and writes the file.
fn finish<'a, CT: CoordTranslate>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    at: SeriesLabelPosition,
) -> DrawResult<()> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.9))
        .border_style(GUIDE)
        .label_font((FONT, 14))
        .draw()?;
    root.present()?;
    Ok(())
}

fn censored_note(s: &MetricStats) -> String {
    if s.censored == 0 {
        String::new()
    } else {
        match s.kind {
            Kind::Count => format!(
                " ({} not shown)",
                plural(s.censored, "incomplete run", "incomplete runs")
            ),
            Kind::Ticks => format!(" ({} of {} runs censored)", s.censored, s.runs),
        }
    }
}

/// A bin width of 1, 2 or 5 times a power of ten giving about a dozen bins.
fn nice_width(span: f64) -> f64 {
    if span <= 0.0 {
        return 1.0;
    }
    let raw = span / 12.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|w| *w >= raw)
        .unwrap_or(10.0 * p)
}

fn histogram(path: &Path, s: &MetricStats, values: &[f64]) -> DrawResult<()> {
    let root = root(path);
    let caption = format!("{}{}", s.title, censored_note(s));
    let (lo, hi) = min_max(values).unwrap_or((0.0, 1.0));
    let (width, start) = match s.kind {
        Kind::Count => (1.0, lo - 0.5),
        Kind::Ticks => {
            let w = nice_width(hi - lo);
            (w, (lo / w).floor() * w)
        }
    };
    let bins = (((hi - start) / width).floor() as usize + 1).max(1);
    let mut counts = vec![0usize; bins];
    for v in values {
        let i = (((v - start) / width).floor() as usize).min(bins - 1);
        counts[i] += 1;
    }
    let end = start + bins as f64 * width;
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(start..end, 0.0..top)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_label_formatter(&int_label)
        .y_label_formatter(&int_label)
        .x_desc(axis_name(s))
        .y_desc("runs")
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        let x0 = start + i as f64 * width;
        Rectangle::new([(x0, 0.0), (x0 + width, c as f64)], BAR.mix(0.8).filled())
    }))?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        let x0 = start + i as f64 * width;
        Rectangle::new([(x0, 0.0), (x0 + width, c as f64)], WHITE.stroke_width(1))
    }))?;
    if values.is_empty() {
        chart.draw_series(std::iter::once(Text::new(
            "no observed value",
            (start + width * 0.1, top * 0.5),
            (FONT, 16),
        )))?;
    }
    root.present()?;
    Ok(())
}

fn int_label(v: &f64) -> String {
    format!("{v:.0}")
}

/// Sweep values as typed (0.8, 1.5, 20), not as 0.800000001.
fn short_label(v: &f64) -> String {
    let r = (v * 1000.0).round() / 1000.0;
    format!("{r}")
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn axis_name(s: &MetricStats) -> &'static str {
    match s.kind {
        Kind::Count => "robots in chain",
        Kind::Ticks => "ticks (10 per second)",
    }
}

fn min_max(values: &[f64]) -> Option<(f64, f64)> {
    let lo = values.iter().copied().reduce(f64::min)?;
    let hi = values.iter().copied().reduce(f64::max)?;
    Some((lo, hi))
}

/// The empirical CDF's staircase: over all runs for times (censored runs never step, so the
/// curve ends below 1), over completed runs for the chain count (undefined otherwise).
fn staircase(values: &[f64], n: usize, x_end: f64) -> Vec<(f64, f64)> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut pts = Vec::with_capacity(2 * sorted.len() + 2);
    let x0 = sorted.first().copied().unwrap_or(0.0).min(x_end);
    pts.push((x0, 0.0));
    let mut level = 0.0;
    for (i, v) in sorted.iter().enumerate() {
        if i + 1 < sorted.len() && sorted[i + 1] == *v {
            continue;
        }
        pts.push((*v, level));
        level = (i + 1) as f64 / n.max(1) as f64;
        pts.push((*v, level));
    }
    pts.push((x_end.max(x0), level));
    pts
}

fn ecdf(path: &Path, s: &MetricStats, values: &[f64], max_ticks: u64) -> DrawResult<()> {
    let root = root(path);
    let caption = format!("ECDF: {}{}", s.title, censored_note(s));
    let (x_range, n) = match s.kind {
        Kind::Count => {
            let (lo, hi) = min_max(values).unwrap_or((0.0, 1.0));
            ((lo - 1.0)..(hi + 1.0), values.len())
        }
        Kind::Ticks => (0.0..max_ticks as f64, s.runs),
    };
    let x_end = x_range.end;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x_range.clone(), 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_label_formatter(&int_label)
        .x_desc(axis_name(s))
        .y_desc(match s.kind {
            Kind::Count => "fraction of completed runs",
            Kind::Ticks => "fraction of all runs",
        })
        .draw()?;
    if s.kind == Kind::Ticks && (HORIZON as f64) < x_end {
        let h = HORIZON as f64;
        chart.draw_series(LineSeries::new([(h, 0.0), (h, 1.0)], GUIDE.stroke_width(1)))?;
        if s.id == "completion_tick" {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (h, super::STUDY_FRACTION_WITHIN),
                    6,
                    LINE.stroke_width(2),
                )))?
                .label("study: about 75 % by 30,000 ticks")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, LINE.stroke_width(2)));
        }
    }
    chart
        .draw_series(LineSeries::new(
            staircase(values, n, x_end),
            BAR.stroke_width(2),
        ))?
        .label(format!("this batch ({n} runs)"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BAR.stroke_width(2)));
    finish(&root, &mut chart, SeriesLabelPosition::LowerRight)
}

fn scatter(path: &Path, report: &Report, rows: &[Row]) -> DrawResult<()> {
    let root = root(path);
    let (x, y) = super::completed_pairs(rows);
    let Some(c) = &report.correlation else {
        return Ok(());
    };
    let caption = if c.omitted_incomplete > 0 {
        format!(
            "Completion time vs robots in chain ({} omitted)",
            plural(c.omitted_incomplete, "incomplete run", "incomplete runs")
        )
    } else {
        "Completion time vs robots in chain".to_string()
    };
    let (xlo, xhi) = min_max(&x).unwrap_or((STUDY_CHAIN_MIN as f64, STUDY_CHAIN_MAX as f64));
    let xlo = xlo.min(STUDY_CHAIN_MIN as f64) - 1.0;
    let xhi = xhi.max(STUDY_CHAIN_MAX as f64) + 1.0;
    let yhi = y.iter().copied().fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xlo..xhi, 0.0..yhi)?;
    chart
        .configure_mesh()
        .x_label_formatter(&int_label)
        .y_label_formatter(&int_label)
        .x_desc("robots in chain at completion")
        .y_desc("completion tick")
        .draw()?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(STUDY_CHAIN_MIN as f64, 0.0), (STUDY_CHAIN_MAX as f64, yhi)],
            GUIDE.mix(0.15).filled(),
        )))?
        .label("study's range of robots in chain (30-41)")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], GUIDE.mix(0.3).filled()));
    chart
        .draw_series(
            x.iter()
                .zip(&y)
                .map(|(a, b)| Circle::new((*a, *b), 4, BAR.mix(0.8).filled())),
        )?
        .label(format!("completed runs ({})", x.len()))
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BAR.filled()));
    if let Some(fit) = &c.fit {
        let line = [xlo, xhi].map(|v| (v, fit.intercept + fit.slope * v));
        chart
            .draw_series(LineSeries::new(line, LINE.stroke_width(2)))?
            .label(format!(
                "least squares: {:.0} + {:.0} x (R² {:.2})",
                fit.intercept, fit.slope, fit.r_squared
            ))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LINE.stroke_width(2)));
    }
    finish(&root, &mut chart, SeriesLabelPosition::UpperLeft)
}

fn x_range(sweep: &super::SweepStats) -> std::ops::Range<f64> {
    let vals: Vec<f64> = sweep.points.iter().map(|p| p.value).collect();
    let (lo, hi) = min_max(&vals).unwrap_or((0.0, 1.0));
    let pad = ((hi - lo) * 0.08).max(0.5 * lo.abs().max(1.0) * 0.05);
    (lo - pad)..(hi + pad)
}

fn sweep_metric(
    path: &Path,
    key: &str,
    sweep: &super::SweepStats,
    metric: usize,
    max_ticks: u64,
) -> DrawResult<()> {
    let root = root(path);
    let m = &METRICS[metric];
    let stats: Vec<(f64, &MetricStats)> = sweep
        .points
        .iter()
        .map(|p| (p.value, &p.metrics[metric]))
        .collect();
    let top = match m.kind {
        Kind::Ticks => max_ticks as f64,
        Kind::Count => {
            stats
                .iter()
                .filter_map(|(_, s)| s.summary.as_ref().map(|x| x.max))
                .fold(1.0, f64::max)
                * 1.1
        }
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{} vs {key}", m.title), (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        // Headroom above the data for the legend, so it never hides a marker.
        .build_cartesian_2d(x_range(sweep), 0.0..top * 1.3)?;
    chart
        .configure_mesh()
        .x_label_formatter(&short_label)
        .y_label_formatter(&int_label)
        .x_desc(key)
        .y_desc(match m.kind {
            Kind::Count => "robots in chain (completed runs)",
            Kind::Ticks => "ticks (all runs; censored above the limit)",
        })
        .draw()?;
    let cap = (x_range(sweep).end - x_range(sweep).start) * 0.01;
    // Interquartile bars, with the upper end at the limit when it is censored.
    for (v, s) in &stats {
        let (Some(q1), q3) = (s.all_runs_q1, s.all_runs_q3) else {
            continue;
        };
        let q3v = q3.unwrap_or(top);
        chart.draw_series(LineSeries::new([(*v, q1), (*v, q3v)], BAR.stroke_width(2)))?;
        chart.draw_series(LineSeries::new(
            [(*v - cap, q1), (*v + cap, q1)],
            BAR.stroke_width(2),
        ))?;
        if q3.is_some() {
            chart.draw_series(LineSeries::new(
                [(*v - cap, q3v), (*v + cap, q3v)],
                BAR.stroke_width(2),
            ))?;
        }
    }
    let medians: Vec<(f64, f64)> = stats
        .iter()
        .filter_map(|(v, s)| Some((*v, s.all_runs_median?)))
        .collect();
    chart
        .draw_series(LineSeries::new(medians.clone(), BAR.stroke_width(1)))?
        .label("median, bar = interquartile range")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BAR.stroke_width(2)));
    chart.draw_series(medians.iter().map(|p| Circle::new(*p, 5, BAR.filled())))?;
    let unknown: Vec<(f64, f64)> = stats
        .iter()
        .filter(|(_, s)| s.all_runs_median.is_none())
        // A censored time is beyond the limit, drawn at it; a missing count has no value,
        // drawn on the axis.
        .map(|(v, _)| (*v, if m.kind == Kind::Ticks { top } else { 0.0 }))
        .collect();
    if !unknown.is_empty() {
        chart
            .draw_series(
                unknown
                    .iter()
                    .map(|p| TriangleMarker::new(*p, 7, LINE.stroke_width(2))),
            )?
            .label(match m.kind {
                Kind::Ticks => "median beyond the tick limit (censored)",
                Kind::Count => "no completed run",
            })
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, LINE.stroke_width(2)));
    }
    finish(&root, &mut chart, SeriesLabelPosition::UpperLeft)
}

fn sweep_fraction(path: &Path, sweep: &super::SweepStats, max_ticks: u64) -> DrawResult<()> {
    let root = root(path);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Runs completed vs {}", sweep.key), (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x_range(sweep), 0.0..1.05)?;
    chart
        .configure_mesh()
        .x_label_formatter(&short_label)
        .x_desc(sweep.key.as_str())
        .y_desc("fraction of runs")
        .draw()?;
    let by_limit: Vec<(f64, f64)> = sweep
        .points
        .iter()
        .map(|p| (p.value, p.completed as f64 / p.runs.max(1) as f64))
        .collect();
    chart
        .draw_series(LineSeries::new(by_limit.clone(), BAR.stroke_width(2)))?
        .label(format!("completed by the limit ({max_ticks} ticks)"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BAR.stroke_width(2)));
    chart.draw_series(by_limit.iter().map(|p| Circle::new(*p, 4, BAR.filled())))?;
    if max_ticks > HORIZON {
        let by_horizon: Vec<(f64, f64)> = sweep
            .points
            .iter()
            .map(|p| (p.value, p.metrics[1].fraction_within_horizon.unwrap_or(0.0)))
            .collect();
        chart
            .draw_series(LineSeries::new(by_horizon.clone(), LINE.stroke_width(2)))?
            .label("completed by 30,000 ticks")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], LINE.stroke_width(2)));
        chart.draw_series(by_horizon.iter().map(|p| Circle::new(*p, 4, LINE.filled())))?;
    }
    finish(&root, &mut chart, SeriesLabelPosition::LowerRight)
}

fn sweep_ecdf(
    path: &Path,
    sweep: &super::SweepStats,
    rows: &[Row],
    max_ticks: u64,
) -> DrawResult<()> {
    let root = root(path);
    let x_end = max_ticks as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("ECDF of completion time for each {} (all runs)", sweep.key),
            (FONT, 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x_end, 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_label_formatter(&int_label)
        .x_desc("ticks (10 per second)")
        .y_desc("fraction of all runs")
        .draw()?;
    for (i, p) in sweep.points.iter().enumerate() {
        let values: Vec<f64> = rows
            .iter()
            .filter(|r| r.sweep_value == Some(p.value))
            .filter_map(|r| r.completion_tick.map(|t| t as f64))
            .collect();
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                staircase(&values, p.runs, x_end),
                colour.stroke_width(2),
            ))?
            .label(format!("{} = {} ({} runs)", sweep.key, p.label, p.runs))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    finish(&root, &mut chart, SeriesLabelPosition::LowerRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_staircase_of_censored_times_stops_below_one() {
        // 3 events among 4 runs: the curve ends at 0.75.
        let pts = staircase(&[30.0, 10.0, 10.0], 4, 100.0);
        assert_eq!(
            pts,
            vec![
                (10.0, 0.0),
                (10.0, 0.0),
                (10.0, 0.5),
                (30.0, 0.5),
                (30.0, 0.75),
                (100.0, 0.75)
            ]
        );
    }

    #[test]
    fn bin_widths_are_round() {
        assert_eq!(nice_width(12_000.0), 1000.0);
        assert_eq!(nice_width(50_000.0), 5000.0);
        assert_eq!(nice_width(0.0), 1.0);
    }
}
