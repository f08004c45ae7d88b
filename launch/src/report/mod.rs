//! `launch report DIR`: the study's statistics and plots from a batch folder, set beside what
//! the study published.
//!
//! Runs that did not reach an event before the tick limit are censored observations, not
//! missing data: they are counted in every table, the ECDFs are over all runs (so they stop
//! short of 1), and medians that would need a censored value are reported as "> limit"
//! rather than computed from the runs that happened to finish.

mod markdown;
mod plots;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;

use crate::batch::store::{Manifest, Row};
use crate::stats::{self, Correlation, LinearFit, Summary};
use world::experiment::ExperimentKind;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// A folder written by `launch batch`.
    pub dir: PathBuf,
    /// Another batch folder of the same runs (typically the other transport): every run
    /// recorded in both must have the same digest, since the in-process run is the oracle
    /// that a distributed run must equal bit for bit. Exit status 1 when one differs.
    #[arg(long, value_name = "DIR")]
    pub against: Option<PathBuf>,
}

/// Runs recorded in both folders, compared digest by digest.
#[derive(Clone, Debug, Serialize)]
pub struct DigestComparison {
    pub other_dir: String,
    pub other_transport: String,
    /// Parameters that differ besides the transport (the comparison means little then).
    pub parameter_differences: Option<String>,
    pub common_runs: usize,
    pub equal: usize,
    /// (run, digest here, digest there).
    pub differing: Vec<(String, String, String)>,
}

fn run_label(r: &Row) -> String {
    match r.sweep_value {
        Some(v) => format!("value {v} seed {}", r.seed),
        None => format!("seed {}", r.seed),
    }
}

pub fn compare_digests(
    manifest: &Manifest,
    rows: &[Row],
    other_dir: &Path,
    other: &Manifest,
    other_rows: &[Row],
) -> DigestComparison {
    let mut theirs = other.params.clone();
    theirs.transport = manifest.params.transport.clone();
    let diff = crate::batch::describe_difference(&manifest.params, &theirs);
    let by_key: BTreeMap<_, &Row> = other_rows.iter().map(|r| (r.key(), r)).collect();
    let mut common = 0;
    let mut equal = 0;
    let mut differing = Vec::new();
    for r in rows {
        if let Some(o) = by_key.get(&r.key()) {
            common += 1;
            if o.digest == r.digest {
                equal += 1;
            } else {
                differing.push((run_label(r), r.digest.clone(), o.digest.clone()));
            }
        }
    }
    DigestComparison {
        other_dir: other_dir.display().to_string(),
        other_transport: other.params.transport.clone(),
        parameter_differences: (!diff.is_empty()).then_some(diff),
        common_runs: common,
        equal,
        differing,
    }
}

/// The study's horizon for "completed within": about 75 % of its runs finished by then.
pub const HORIZON: u64 = 30_000;

/// What the study (SPEC section 5) published, for the comparison.
pub const STUDY_CHAIN_MIN: u32 = 30;
pub const STUDY_CHAIN_MAX: u32 = 41;
pub const STUDY_FRACTION_WITHIN: f64 = 0.75;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A count, defined only for completed runs.
    Count,
    /// A tick at which an event happened; censored at the run's last tick when it did not.
    Ticks,
}

pub struct Metric {
    pub id: &'static str,
    pub title: &'static str,
    pub kind: Kind,
    pub value: fn(&Row) -> Option<f64>,
}

pub const METRICS: [Metric; 4] = [
    Metric {
        id: "robots_in_chain",
        title: "Robots in chain at completion",
        kind: Kind::Count,
        value: |r| r.completed.then_some(r.robots_in_chain as f64),
    },
    Metric {
        id: "completion_tick",
        title: "Completion time (ticks)",
        kind: Kind::Ticks,
        value: |r| r.completion_tick.map(|t| t as f64),
    },
    Metric {
        id: "connected_completion_tick",
        title: "Connected completion time (ticks)",
        kind: Kind::Ticks,
        value: |r| r.connected_completion_tick.map(|t| t as f64),
    },
    Metric {
        id: "first_target_tick",
        title: "Time to first target (ticks)",
        kind: Kind::Ticks,
        value: |r| r.first_target_tick.map(|t| t as f64),
    },
];

/// One metric over a set of runs.
#[derive(Clone, Debug, Serialize)]
pub struct MetricStats {
    pub id: &'static str,
    pub title: &'static str,
    pub kind: Kind,
    /// Every run, censored ones included.
    pub runs: usize,
    pub observed: usize,
    pub censored: usize,
    /// Over the observed values only (conditional on the event having happened).
    pub summary: Option<Summary>,
    /// Runs whose event happened by tick 30,000, and their fraction of all runs (ticks only).
    pub within_horizon: Option<usize>,
    pub fraction_within_horizon: Option<f64>,
    /// Some censored run stopped before tick 30,000 (e.g. connected completion when runs end
    /// at completion), so the fraction is only a lower bound.
    pub within_horizon_is_lower_bound: bool,
    /// Quantiles over all runs with censored ones above every observed value; `None` when
    /// the quantile falls among censored runs, or when censoring happened before some
    /// observed event (then the ordering assumption fails and no honest value exists).
    pub all_runs_q1: Option<f64>,
    pub all_runs_median: Option<f64>,
    pub all_runs_q3: Option<f64>,
    /// Whether every censored run ran at least as long as the latest observed event.
    pub censoring_is_late: bool,
    /// Largest tick a censored run reached (what "> limit" means).
    pub censored_at_most: Option<u64>,
    pub censored_at_least: Option<u64>,
}

pub fn metric_stats(m: &Metric, rows: &[Row]) -> MetricStats {
    let observed: Vec<f64> = rows.iter().filter_map(m.value).collect();
    let censored_rows: Vec<&Row> = rows.iter().filter(|r| (m.value)(r).is_none()).collect();
    let censored = censored_rows.len();
    let (within, fraction) = match m.kind {
        Kind::Ticks => {
            let k = observed.iter().filter(|&&t| t <= HORIZON as f64).count();
            let f = (!rows.is_empty()).then(|| k as f64 / rows.len() as f64);
            (Some(k), f)
        }
        Kind::Count => (None, None),
    };
    let max_observed = observed.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let censoring_is_late =
        m.kind == Kind::Ticks && censored_rows.iter().all(|r| r.ticks as f64 >= max_observed);
    let q = |p| {
        if m.kind == Kind::Count {
            // Over completed runs: the count is not defined for the others.
            let mut s = observed.clone();
            s.sort_by(f64::total_cmp);
            (!s.is_empty()).then(|| stats::quantile_sorted(&s, p))
        } else if censoring_is_late {
            stats::censored_quantile(&observed, censored, p)
        } else {
            None
        }
    };
    MetricStats {
        id: m.id,
        title: m.title,
        kind: m.kind,
        runs: rows.len(),
        observed: observed.len(),
        censored,
        summary: stats::summary(&observed),
        within_horizon: within,
        fraction_within_horizon: fraction,
        within_horizon_is_lower_bound: m.kind == Kind::Ticks
            && censored_rows.iter().any(|r| r.ticks < HORIZON),
        all_runs_q1: q(0.25),
        all_runs_median: q(0.5),
        all_runs_q3: q(0.75),
        censoring_is_late,
        censored_at_most: censored_rows.iter().map(|r| r.ticks).max(),
        censored_at_least: censored_rows.iter().map(|r| r.ticks).min(),
    }
}

/// Robots in chain against completion time over the completed runs.
#[derive(Clone, Debug, Serialize)]
pub struct CorrelationStats {
    pub pairs: usize,
    /// Runs left out because they never completed (no completion time to pair with).
    pub omitted_incomplete: usize,
    pub pearson: Option<Correlation>,
    pub spearman: Option<Correlation>,
    pub kendall_tau_b: Option<Correlation>,
    pub fit: Option<LinearFit>,
}

pub fn completed_pairs(rows: &[Row]) -> (Vec<f64>, Vec<f64>) {
    rows.iter()
        .filter_map(|r| {
            let t = r.completion_tick?;
            r.completed.then_some((r.robots_in_chain as f64, t as f64))
        })
        .unzip()
}

pub fn correlation_stats(rows: &[Row]) -> CorrelationStats {
    let (x, y) = completed_pairs(rows);
    CorrelationStats {
        pairs: x.len(),
        omitted_incomplete: rows.len() - x.len(),
        pearson: stats::pearson(&x, &y),
        spearman: stats::spearman(&x, &y),
        kendall_tau_b: stats::kendall_tau_b(&x, &y),
        fit: stats::linear_fit(&x, &y),
    }
}

/// The figures the study's prose gives, measured on our runs.
#[derive(Clone, Debug, Serialize)]
pub struct StudyComparison {
    /// Whether this set of runs has the study's configuration (otherwise why not).
    pub same_configuration: Result<(), String>,
    pub chain_min: Option<u32>,
    pub chain_max: Option<u32>,
    /// Completed runs with robots in chain inside 30..=41.
    pub chain_inside_study_range: usize,
    pub completed: usize,
    pub runs: usize,
    pub within_horizon: usize,
    pub within_horizon_ci95: Option<(f64, f64)>,
    pub horizon_reachable: bool,
    pub cv_completion: Option<f64>,
    pub cv_chain: Option<f64>,
    pub correlation: CorrelationStats,
}

fn study_comparison(rows: &[Row], same: Result<(), String>, max_ticks: u64) -> StudyComparison {
    let chains: Vec<u32> = rows
        .iter()
        .filter(|r| r.completed)
        .map(|r| r.robots_in_chain)
        .collect();
    let within = rows
        .iter()
        .filter(|r| r.completion_tick.is_some_and(|t| t <= HORIZON))
        .count();
    let cv = |i: usize| {
        let s = metric_stats(&METRICS[i], rows).summary?;
        (s.n > 1).then_some(s.cv)
    };
    StudyComparison {
        same_configuration: same,
        chain_min: chains.iter().copied().min(),
        chain_max: chains.iter().copied().max(),
        chain_inside_study_range: chains
            .iter()
            .filter(|c| (STUDY_CHAIN_MIN..=STUDY_CHAIN_MAX).contains(*c))
            .count(),
        completed: chains.len(),
        runs: rows.len(),
        within_horizon: within,
        within_horizon_ci95: stats::wilson_interval(within, rows.len()),
        horizon_reachable: max_ticks >= HORIZON,
        cv_completion: cv(1),
        cv_chain: cv(0),
        correlation: correlation_stats(rows),
    }
}

/// How the chains repaired: every loss of the connection after connected completion (an
/// outage) over the runs, and how long each took to connect again. Only runs that go on
/// after connected completion (`--until never`, say) can have outages.
#[derive(Clone, Debug, Serialize)]
pub struct RepairStats {
    /// Runs that reached connected completion.
    pub runs_connected: usize,
    pub runs_with_outage: usize,
    pub outages: usize,
    pub regained: usize,
    /// Ticks from loss to reconnection, over the regained outages.
    pub repair_ticks: Option<Summary>,
    /// Outages open at their run's end: (seed, ticks they had lasted by then).
    pub open: Vec<(u64, u64)>,
}

pub fn repair_stats(rows: &[Row]) -> RepairStats {
    let repairs: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.outages.iter().filter_map(|o| o.repair_ticks()))
        .map(|t| t as f64)
        .collect();
    let open = rows
        .iter()
        .flat_map(|r| {
            r.outages
                .iter()
                .filter(|o| o.regained_tick.is_none())
                .map(|o| (r.seed, r.ticks + 1 - o.lost_tick))
        })
        .collect();
    RepairStats {
        runs_connected: rows
            .iter()
            .filter(|r| r.connected_completion_tick.is_some())
            .count(),
        runs_with_outage: rows.iter().filter(|r| !r.outages.is_empty()).count(),
        outages: rows.iter().map(|r| r.outages.len()).sum(),
        regained: repairs.len(),
        repair_ticks: stats::summary(&repairs),
        open,
    }
}

/// One value of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub value: f64,
    pub label: String,
    pub runs: usize,
    pub completed: usize,
    pub metrics: Vec<MetricStats>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SweepStats {
    pub key: String,
    pub scales_d_chain: bool,
    pub points: Vec<SweepPoint>,
    /// Spearman's rho of each metric's observed values against the swept value (a monotone
    /// trend test; for times it is conditional on the event, see the completion fractions).
    pub trends: Vec<(String, Option<Correlation>)>,
    /// Spearman's rho of "completed by the tick limit" (0/1) against the swept value.
    pub completion_trend: Option<Correlation>,
    /// The study's configuration, when it is one of the values.
    pub study_value: Option<f64>,
    pub study: Option<StudyComparison>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub dir: String,
    pub manifest: Manifest,
    pub rows: usize,
    /// Runs asked for (seeds x values in the manifest) but not recorded yet.
    pub missing_runs: usize,
    pub duplicates_ignored: usize,
    pub truncated_last_line: Option<usize>,
    /// What the runs studied: the figures below are the chain study's, and an experiment
    /// without metrics (`none`) has none of them (empty and absent).
    #[serde(skip_serializing_if = "ExperimentKind::is_default")]
    pub experiment: ExperimentKind,
    pub metrics: Vec<MetricStats>,
    /// Loop functions in Lua: each metric their runs wrote, by name, over the runs that
    /// wrote it; and the runs their loop functions stopped with a fault.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub loop_metrics: Vec<(String, Option<Summary>)>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub loop_faults: Vec<(u64, String)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub correlation: Option<CorrelationStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub repair: Option<RepairStats>,
    pub study: Option<StudyComparison>,
    pub sweep: Option<SweepStats>,
    pub digests: Option<DigestComparison>,
}

/// Each metric the runs' loop functions wrote, over the runs that wrote it.
fn loop_metrics(rows: &[Row]) -> Vec<(String, Option<Summary>)> {
    let mut by_name: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for lf in rows.iter().filter_map(|r| r.loop_functions.as_ref()) {
        for (name, v) in &lf.metrics {
            by_name.entry(name).or_default().push(*v);
        }
    }
    by_name
        .into_iter()
        .map(|(name, values)| (name.to_string(), stats::summary(&values)))
        .collect()
}

/// The experiment of a folder's runs: the chain study unless every recorded run names
/// another one and the same (a folder's runs share their scenario, so they agree).
fn experiment_of(rows: &[Row]) -> ExperimentKind {
    match rows.first() {
        Some(first) if rows.iter().all(|r| r.experiment == first.experiment) => first.experiment,
        _ => ExperimentKind::Chain,
    }
}

/// Why a configuration is not the study's, or Ok when it is: only then is the comparison a
/// like-for-like check rather than context.
fn study_configuration(m: &Manifest, robots: Option<u32>, extra: &[String]) -> Result<(), String> {
    let p = &m.params;
    let mut why = Vec::new();
    if p.scenario_name != "landmarks" || m.scenario_file.is_some() {
        why.push(format!("scenario {}", p.scenario_name));
    }
    if p.variant != "reference" {
        why.push(format!("variant {}", p.variant));
    }
    if !p.overrides.is_empty() {
        why.push(format!("overrides {}", p.overrides.join(" ")));
    }
    why.extend(extra.iter().cloned());
    if robots.is_some_and(|n| n != 50) {
        why.push(format!("{} robots", robots.unwrap_or(0)));
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why.join(", "))
    }
}

pub fn analyse(
    dir: &Path,
    manifest: Manifest,
    rows: &[Row],
    notes: &crate::batch::store::ReadNotes,
) -> Report {
    let values: usize = manifest.sweep_values.len().max(1);
    let asked = manifest.seeds.len() * values;
    let experiment = experiment_of(rows);
    if experiment != ExperimentKind::Chain {
        return Report {
            dir: dir.display().to_string(),
            rows: rows.len(),
            missing_runs: asked.saturating_sub(rows.len()),
            duplicates_ignored: notes.duplicates.len(),
            truncated_last_line: notes.truncated_tail.map(|(l, _)| l),
            experiment,
            metrics: Vec::new(),
            loop_metrics: loop_metrics(rows),
            loop_faults: rows
                .iter()
                .filter_map(|r| {
                    let f = r.loop_functions.as_ref()?.fault.as_ref()?;
                    Some((r.seed, f.to_string()))
                })
                .collect(),
            correlation: None,
            repair: None,
            study: None,
            sweep: None,
            digests: None,
            manifest,
        };
    }
    let metrics: Vec<MetricStats> = METRICS.iter().map(|m| metric_stats(m, rows)).collect();
    let correlation = correlation_stats(rows);
    let max_ticks = manifest.params.max_ticks;
    let sweep = manifest
        .params
        .sweep_key
        .clone()
        .map(|key| sweep_stats(&manifest, &key, rows, max_ticks));
    let study = sweep.is_none().then(|| {
        let same = study_configuration(&manifest, manifest.params.robots, &[]);
        study_comparison(rows, same, max_ticks)
    });
    Report {
        dir: dir.display().to_string(),
        rows: rows.len(),
        missing_runs: asked.saturating_sub(rows.len()),
        duplicates_ignored: notes.duplicates.len(),
        truncated_last_line: notes.truncated_tail.map(|(l, _)| l),
        experiment,
        metrics,
        loop_metrics: Vec::new(),
        loop_faults: Vec::new(),
        correlation: Some(correlation),
        repair: Some(repair_stats(rows)),
        study,
        sweep,
        digests: None,
        manifest,
    }
}

fn sweep_stats(manifest: &Manifest, key: &str, rows: &[Row], max_ticks: u64) -> SweepStats {
    let mut groups: BTreeMap<u64, (f64, Vec<Row>)> = BTreeMap::new();
    for r in rows {
        let v = r.sweep_value.unwrap_or(f64::NAN);
        groups
            .entry(order_key(v))
            .or_insert_with(|| (v, Vec::new()))
            .1
            .push(r.clone());
    }
    let label = |v: f64| {
        manifest
            .sweep_values
            .iter()
            .find(|s| s.parse::<f64>().is_ok_and(|x| x == v))
            .cloned()
            .unwrap_or_else(|| format!("{v}"))
    };
    let points: Vec<SweepPoint> = groups
        .values()
        .map(|(v, rs)| SweepPoint {
            value: *v,
            label: label(*v),
            runs: rs.len(),
            completed: rs.iter().filter(|r| r.completed).count(),
            metrics: METRICS.iter().map(|m| metric_stats(m, rs)).collect(),
        })
        .collect();
    let trends = METRICS
        .iter()
        .map(|m| {
            let (x, y): (Vec<f64>, Vec<f64>) = rows
                .iter()
                .filter_map(|r| Some((r.sweep_value?, (m.value)(r)?)))
                .unzip();
            (m.id.to_string(), stats::spearman(&x, &y))
        })
        .collect();
    let (x, y): (Vec<f64>, Vec<f64>) = rows
        .iter()
        .filter_map(|r| Some((r.sweep_value?, if r.completed { 1.0 } else { 0.0 })))
        .unzip();
    let study_value = match key {
        "rab.range" => Some(1.5),
        "robots.count" => Some(50.0),
        _ => None,
    }
    .filter(|v| points.iter().any(|p| p.value == *v));
    let study = study_value.map(|v| {
        let rs: Vec<Row> = rows
            .iter()
            .filter(|r| r.sweep_value == Some(v))
            .cloned()
            .collect();
        let mut extra = Vec::new();
        if key == "rab.range" && !manifest.params.sweep_scales_d_chain {
            extra.push("d_chain set explicitly".to_string());
        }
        let robots = if key == "robots.count" {
            Some(v as u32)
        } else {
            manifest.params.robots
        };
        study_comparison(
            &rs,
            study_configuration(manifest, robots, &extra),
            max_ticks,
        )
    });
    SweepStats {
        key: key.to_string(),
        scales_d_chain: manifest.params.sweep_scales_d_chain,
        points,
        trends,
        completion_trend: stats::spearman(&x, &y),
        study_value,
        study,
    }
}

/// A total order on f64 that sorts numerically (for grouping sweep values).
fn order_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

pub fn main(args: ReportArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let (manifest, rows, notes) =
        crate::batch::load(&args.dir).map_err(|e| e as Box<dyn std::error::Error>)?;
    // The report, its JSON and its plots go into the folder itself.
    protocol::args::check_output_dir("DIR", &args.dir)?;
    protocol::args::check_output_dir("DIR (its plots folder)", &args.dir.join("plots"))?;
    if let Some((line, _)) = notes.truncated_tail {
        eprintln!(
            "report: {}: line {line} is cut short (no newline at its end: a crash while writing) and is left out",
            args.dir.join(crate::batch::store::RUNS_JSONL).display()
        );
    }
    if !notes.duplicates.is_empty() {
        eprintln!(
            "report: {} duplicate run records ignored (the first of each is used)",
            notes.duplicates.len()
        );
    }
    let mut report = analyse(&args.dir, manifest, &rows, &notes);
    if let Some(other_dir) = &args.against {
        let (other, other_rows, _) =
            crate::batch::load(other_dir).map_err(|e| e as Box<dyn std::error::Error>)?;
        report.digests = Some(compare_digests(
            &report.manifest,
            &rows,
            other_dir,
            &other,
            &other_rows,
        ));
    }
    let plot_dir = args.dir.join("plots");
    std::fs::create_dir_all(&plot_dir)
        .map_err(|e| format!("cannot create {}: {e}", plot_dir.display()))?;
    let plots = plots::draw_all(&plot_dir, &report, &rows)
        .map_err(|e| format!("cannot draw the plots into {}: {e}", plot_dir.display()))?;
    let md = markdown::render(&report, &plots);
    write(&args.dir.join("report.md"), md.as_bytes())?;
    let mut json = serde_json::to_string_pretty(&report)?;
    json.push('\n');
    write(&args.dir.join("report.json"), json.as_bytes())?;
    eprintln!(
        "report: {} runs; wrote {}, report.json and {} plots",
        report.rows,
        args.dir.join("report.md").display(),
        plots.len()
    );
    if let Some(d) = &report.digests {
        eprintln!(
            "report: digests against {} ({}): {} of {} common runs equal",
            d.other_dir, d.other_transport, d.equal, d.common_runs
        );
        if !d.differing.is_empty() {
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seed: u64, completion: Option<u64>, chain: u32, ticks: u64) -> Row {
        Row {
            sweep_value: None,
            seed,
            experiment: ExperimentKind::Chain,
            completed: completion.is_some(),
            completion_tick: completion,
            connected_completion_tick: None,
            first_target_tick: Some(100),
            robots_in_chain: chain,
            failed_robots: 0,
            ticks,
            max_ticks: 1000,
            robots: 50,
            wall_s: 1.0,
            digest: String::new(),
            transport: "inproc".into(),
            interrupted: false,
            outages: Vec::new(),
            loop_functions: None,
        }
    }

    #[test]
    fn repair_counts_regained_and_open_outages() {
        use world::experiment::chain::Outage;
        let mut a = row(1, Some(200), 10, 1000);
        a.connected_completion_tick = Some(300);
        a.outages = vec![
            Outage {
                lost_tick: 400,
                regained_tick: Some(450),
            },
            Outage {
                lost_tick: 600,
                regained_tick: Some(750),
            },
        ];
        let mut b = row(2, Some(200), 10, 1000);
        b.connected_completion_tick = Some(300);
        b.outages = vec![Outage {
            lost_tick: 901,
            regained_tick: None,
        }];
        let c = row(3, Some(200), 10, 1000);
        let r = repair_stats(&[a, b, c]);
        assert_eq!((r.runs_connected, r.runs_with_outage), (2, 2));
        assert_eq!((r.outages, r.regained), (3, 2));
        let t = r.repair_ticks.expect("two repairs");
        assert_eq!((t.min, t.max, t.median), (50.0, 150.0, 100.0));
        assert_eq!(r.open, vec![(2, 100)]);
    }

    #[test]
    fn censored_runs_are_counted_and_kept_out_of_observed_figures() {
        let rows = vec![
            row(1, Some(200), 30, 200),
            row(2, Some(400), 35, 400),
            row(3, None, 20, 1000),
            row(4, Some(300), 33, 300),
        ];
        let chain = metric_stats(&METRICS[0], &rows);
        assert_eq!((chain.runs, chain.observed, chain.censored), (4, 3, 1));
        assert_eq!(chain.summary.as_ref().unwrap().min, 30.0);
        let t = metric_stats(&METRICS[1], &rows);
        assert_eq!((t.observed, t.censored), (3, 1));
        assert!(t.censoring_is_late);
        // All four runs: 200, 300, 400, >1000: the median is (300 + 400) / 2.
        assert_eq!(t.all_runs_median, Some(350.0));
        assert_eq!(t.all_runs_q3, None);
        assert_eq!(t.fraction_within_horizon, Some(0.75));
        // Connected completion never happened: all censored, nothing made up.
        let c = metric_stats(&METRICS[2], &rows);
        assert_eq!((c.observed, c.censored), (0, 4));
        assert!(c.summary.is_none() && c.all_runs_median.is_none());
        let corr = correlation_stats(&rows);
        assert_eq!((corr.pairs, corr.omitted_incomplete), (3, 1));
    }

    #[test]
    fn early_censoring_gives_no_all_runs_quantiles() {
        // A run stopped at tick 150 without the event, while another had it at 400.
        let mut rows = vec![row(1, Some(400), 30, 400), row(2, Some(100), 30, 100)];
        rows.push(row(3, None, 30, 150));
        let t = metric_stats(&METRICS[1], &rows);
        assert!(!t.censoring_is_late);
        assert_eq!(t.all_runs_median, None);
    }

    #[test]
    fn sweep_values_sort_numerically() {
        let mut v = [3.0, -1.0, 0.8, 1.5, -2.5];
        v.sort_by_key(|x| order_key(*x));
        assert_eq!(v, [-2.5, -1.0, 0.8, 1.5, 3.0]);
    }

    /// Runs of the experiment `none` have no metric: the report holds none, and its text
    /// says so rather than showing zeros or comparing them with the study.
    #[test]
    fn runs_without_metrics_report_none() {
        use crate::batch::store::{FORMAT, Params};
        let manifest = Manifest {
            format: FORMAT,
            params: Params {
                scenario_digest: "ab".into(),
                scenario_name: "landmarks".into(),
                overrides: vec!["experiment=none".into()],
                robots: Some(10),
                density: None,
                variant: "reference".into(),
                max_ticks: 1000,
                until: "completion".into(),
                on_failure: "inert".into(),
                transport: "inproc".into(),
                agent: None,
                sweep_key: None,
                sweep_scales_d_chain: false,
            },
            scenario_file: None,
            seeds: vec![1, 2],
            sweep_values: Vec::new(),
            sessions: Vec::new(),
        };
        let rows: Vec<Row> = (1..=2)
            .map(|seed| Row {
                experiment: ExperimentKind::None,
                first_target_tick: None,
                ..row(seed, None, 0, 1000)
            })
            .collect();
        let notes = crate::batch::store::ReadNotes::default();
        let r = analyse(Path::new("none-runs"), manifest, &rows, &notes);
        assert_eq!(r.experiment, ExperimentKind::None);
        assert!(r.metrics.is_empty() && r.study.is_none() && r.sweep.is_none());
        assert!(r.correlation.is_none() && r.repair.is_none());
        let md = markdown::render(&r, &[]);
        assert!(md.contains("## No metric"), "{md}");
        assert!(
            !md.contains("completion") && !md.contains("in chain"),
            "{md}"
        );
        let json = serde_json::to_string(&r).unwrap();
        assert!(json.contains(r#""experiment":"none""#), "{json}");
        assert!(
            !json.contains("correlation") && !json.contains("repair"),
            "{json}"
        );
        // A folder of chain runs is the chain study's, as before the choice existed.
        assert_eq!(
            experiment_of(&[row(1, Some(5), 3, 1000)]),
            ExperimentKind::Chain
        );
    }
}
