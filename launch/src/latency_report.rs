//! `launch run --latency`: the world's latency summary ([`world::run::latency`]) as a printed
//! table, JSON, CSV and an SVG plot of the latency CDFs.
//!
//! Files go beside `--json` (`<stem>.latency.json`, `.csv`, `.svg`) or into `--latency-out
//! DIR` (`latency.json`, `latency.csv`, `latency.svg`).

use std::error::Error;
use std::path::{Path, PathBuf};

use clap::Args;
use plotters::prelude::*;
use world::run::latency::{LatencySummary, Metric, Percentiles};

/// Latency flags of `launch run`.
#[derive(Args, Clone, Debug, Default)]
pub struct LatencyArgs {
    /// Measure latencies (distributed runs): round trip, compute, transport, wake, answer,
    /// barrier and world step, per agent and overall. On by default; it costs well under 2 %.
    #[arg(long, overrides_with = "no_latency")]
    pub latency: bool,
    /// Do not measure latencies (the last of `--latency` and `--no-latency` wins).
    #[arg(long, overrides_with = "latency")]
    pub no_latency: bool,
    /// Write latency.json, latency.csv and latency.svg into this folder (default: beside
    /// `--json`, when given).
    #[arg(long, value_name = "DIR")]
    pub latency_out: Option<PathBuf>,
}

impl LatencyArgs {
    /// Whether to measure: on unless `--no-latency` came last.
    pub fn enabled(&self) -> bool {
        !self.no_latency
    }
}

/// The three output files of a summary.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outputs {
    pub json: PathBuf,
    pub csv: PathBuf,
    pub svg: PathBuf,
}

/// Where the files go: into `dir`, else beside the run's JSON; nowhere when neither is given.
pub fn outputs(dir: Option<&Path>, run_json: Option<&Path>) -> Option<Outputs> {
    if let Some(d) = dir {
        return Some(Outputs {
            json: d.join("latency.json"),
            csv: d.join("latency.csv"),
            svg: d.join("latency.svg"),
        });
    }
    let j = run_json?;
    let stem = j.file_stem()?.to_string_lossy().into_owned();
    let beside = |ext: &str| j.with_file_name(format!("{stem}.latency.{ext}"));
    Some(Outputs {
        json: beside("json"),
        csv: beside("csv"),
        svg: beside("svg"),
    })
}

/// Writes the JSON, CSV and SVG files; an error names the file.
pub fn write_all(s: &LatencySummary, out: &Outputs) -> Result<(), Box<dyn Error>> {
    if let Some(dir) = out.json.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    protocol::args::write_atomic(
        &out.json,
        (serde_json::to_string_pretty(s)? + "\n").as_bytes(),
    )?;
    write_csv(s, &out.csv).map_err(|e| format!("{}: {e}", out.csv.display()))?;
    write_svg(s, &out.svg).map_err(|e| format!("{}: {e}", out.svg.display()))?;
    Ok(())
}

fn fmt_us(v: f64) -> String {
    if v >= 100.0 {
        format!("{:.0}", v)
    } else {
        format!("{:.1}", v)
    }
}

/// The printed table: one row per metric, then the slowest agents.
pub fn table(s: &LatencySummary) -> String {
    let mut out = format!(
        "latency ({}, {} robots, {} ticks, {} agent samples), microseconds:\n",
        s.transport, s.robots, s.ticks, s.samples
    );
    out += &format!(
        "  {:<11} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}  {}\n",
        "metric", "p50", "p90", "p99", "p99.9", "max", "count", "what"
    );
    for m in &s.metrics {
        let p = &m.stats;
        if p.count == 0 {
            continue;
        }
        out += &format!(
            "  {:<11} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}  {}\n",
            m.metric.name(),
            fmt_us(p.p50_us),
            fmt_us(p.p90_us),
            fmt_us(p.p99_us),
            fmt_us(p.p999_us),
            fmt_us(p.max_us),
            p.count,
            m.metric.meaning()
        );
    }
    if !s.hosts.is_empty() {
        out += "  per host: the network's share of each tick, and the whole round trip to it:\n";
        for h in &s.hosts {
            out += &format!(
                "    host {:<16} network p50 {} p99 {}, round trip p50 {} p99 {} ({} ticks)\n",
                h.host,
                fmt_us(h.network.p50_us),
                fmt_us(h.network.p99_us),
                fmt_us(h.round_trip.p50_us),
                fmt_us(h.round_trip.p99_us),
                h.network.count
            );
        }
    }
    if !s.slowest.is_empty() {
        out += "  slowest agents (answer p99; wake and compute p99; ticks it was the last):\n";
        for a in &s.slowest {
            out += &format!(
                "    robot {:>3}: answer {} us (wake {}, compute {}), last in {} ticks\n",
                a.robot,
                fmt_us(a.answer_p99_us),
                fmt_us(a.wake_p99_us),
                fmt_us(a.compute_p99_us),
                a.last_arrivals
            );
        }
    }
    out
}

const CSV_HEADER: [&str; 11] = [
    "scope",
    "robot",
    "metric",
    "count",
    "mean_us",
    "p50_us",
    "p90_us",
    "p99_us",
    "p999_us",
    "max_us",
    "last_arrivals",
];

fn csv_row(scope: &str, robot: &str, metric: Metric, p: &Percentiles, last: &str) -> Vec<String> {
    vec![
        scope.to_string(),
        robot.to_string(),
        metric.name().to_string(),
        p.count.to_string(),
        format!("{:.3}", p.mean_us),
        format!("{:.3}", p.p50_us),
        format!("{:.3}", p.p90_us),
        format!("{:.3}", p.p99_us),
        format!("{:.3}", p.p999_us),
        format!("{:.3}", p.max_us),
        last.to_string(),
    ]
}

/// One row per overall metric (`scope` = `overall`, no robot), then one per agent and
/// per-agent metric (`scope` = `agent`).
pub fn write_csv(s: &LatencySummary, path: &Path) -> Result<(), Box<dyn Error>> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(CSV_HEADER)?;
    for m in &s.metrics {
        w.write_record(csv_row("overall", "", m.metric, &m.stats, ""))?;
    }
    for a in &s.agents {
        for m in Metric::PER_AGENT {
            if let Some(p) = a.get(m) {
                w.write_record(csv_row(
                    "agent",
                    &a.robot.to_string(),
                    m,
                    p,
                    &a.last_arrivals.to_string(),
                ))?;
            }
        }
    }
    w.flush()?;
    Ok(())
}

/// The CDF of every overall metric on one log-scaled time axis.
pub fn write_svg(s: &LatencySummary, path: &Path) -> Result<(), Box<dyn Error>> {
    let shown: Vec<_> = s
        .metrics
        .iter()
        .filter(|m| !m.cdf.is_empty() && m.stats.count > 0)
        .collect();
    let lo = shown
        .iter()
        .flat_map(|m| m.cdf.iter().map(|p| p.value_us))
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let hi = shown.iter().map(|m| m.stats.max_us).fold(0.0f64, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo * 0.8, hi * 1.25)
    } else {
        (0.1, 10.0)
    };
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Latency CDFs: {} robots, {} ticks ({})",
                s.robots, s.ticks, s.transport
            ),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((lo..hi).log_scale(), 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_desc("microseconds (log scale)")
        .y_desc("fraction of samples at or below")
        .draw()?;
    for (i, m) in shown.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(m.cdf.len() * 2);
        let mut prev = 0.0;
        for p in &m.cdf {
            let x = p.value_us.max(lo);
            pts.push((x, prev));
            pts.push((x, p.fraction));
            prev = p.fraction;
        }
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
            .label(format!(
                "{} (p50 {}, p99 {} us)",
                m.metric.name(),
                fmt_us(m.stats.p50_us),
                fmt_us(m.stats.p99_us)
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    legend_and_write(&root, &mut chart, SeriesLabelPosition::LowerRight)
}

/// Draws the legend at `at` in the style of the latency and bench plots, and writes the file.
pub(crate) fn legend_and_write<'a, CT: CoordTranslate>(
    root: &DrawingArea<SVGBackend<'a>, plotters::coord::Shift>,
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    at: SeriesLabelPosition,
) -> Result<(), Box<dyn Error>> {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::run::latency::{AgentSample, LatencyRecorder};

    fn summary() -> LatencySummary {
        let mut r = LatencyRecorder::new("shm", 3);
        for t in 1..=200u64 {
            let t0 = t * 1_000_000;
            for i in 0..3usize {
                let wake = 20_000 + (t % 7) * 1_000 + i as u64 * 3_000;
                r.record_agent(
                    i,
                    &AgentSample {
                        world_publish_ns: t0,
                        frame_received_ns: t0 + wake,
                        compute_ns: 9_000,
                        command_published_ns: t0 + wake + 9_000,
                        world_received_ns: t0 + 60_000,
                    },
                );
            }
            r.record_tick(Some(150_000), 61_000);
        }
        r.summary()
    }

    #[test]
    fn outputs_go_beside_the_json_or_into_the_folder() {
        let o = outputs(None, Some(Path::new("out/run7.json"))).unwrap();
        assert_eq!(o.csv, PathBuf::from("out/run7.latency.csv"));
        let o = outputs(Some(Path::new("lat")), Some(Path::new("x.json"))).unwrap();
        assert_eq!(o.svg, PathBuf::from("lat/latency.svg"));
        assert_eq!(outputs(None, None), None);
    }

    #[test]
    fn files_are_written_and_the_json_parses_with_every_field() {
        let s = summary();
        let dir = std::env::temp_dir().join(format!("chainsim-latency-{}", std::process::id()));
        let out = outputs(Some(&dir), None).unwrap();
        write_all(&s, &out).unwrap();
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out.json).unwrap()).unwrap();
        let back: LatencySummary = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, s);
        assert_eq!(json["agents"].as_array().unwrap().len(), 3);
        for a in json["agents"].as_array().unwrap() {
            for key in ["robot", "samples", "last_arrivals"] {
                assert!(a.get(key).is_some(), "agent lacks {key}");
            }
            for m in Metric::PER_AGENT {
                for key in ["count", "p50_us", "p90_us", "p99_us", "p999_us", "max_us"] {
                    assert!(a[m.name()].get(key).is_some(), "{} lacks {key}", m.name());
                }
            }
        }
        let csv = std::fs::read_to_string(&out.csv).unwrap();
        assert_eq!(csv.lines().count(), 1 + Metric::ALL.len() + 3 * 5);
        let svg = std::fs::read_to_string(&out.svg).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("barrier"));
        let t = table(&s);
        assert!(t.contains("round_trip") && t.contains("robot   3"), "{t}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
