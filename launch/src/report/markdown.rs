//! `report.md`: the numbers in tables, the figures, and each of the study's published claims
//! checked against this batch in a plain sentence.

use std::fmt::Write;

use super::plots::Plot;
use super::{
    CorrelationStats, DigestComparison, HORIZON, Kind, MetricStats, RepairStats, Report,
    STUDY_CHAIN_MAX, STUDY_CHAIN_MIN, StudyComparison, SweepStats,
};
use crate::stats::Correlation;
use world::experiment::ExperimentKind;

fn num(v: f64, kind: Kind) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    match kind {
        Kind::Ticks => format!("{v:.0}"),
        Kind::Count => {
            if v.fract() == 0.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.2}")
            }
        }
    }
}

/// Means and sds of ticks to the tick, of counts to two decimals.
fn mean_sd(v: f64, kind: Kind) -> String {
    match kind {
        Kind::Ticks => format!("{v:.0}"),
        Kind::Count => format!("{v:.2}"),
    }
}

fn pct(f: f64) -> String {
    format!("{:.0} %", 100.0 * f)
}

fn p_value(p: f64) -> String {
    if p == 0.0 {
        "< 1e-300".into()
    } else if p < 1e-3 {
        format!("{p:.2e}")
    } else {
        format!("{p:.4}")
    }
}

/// "> 60000" for a quantile hidden among censored runs.
fn all_runs(v: Option<f64>, s: &MetricStats) -> String {
    match (v, s.kind) {
        (Some(v), k) => num(v, k),
        (None, Kind::Ticks) if s.censoring_is_late && s.censored > 0 => {
            format!("> {}", s.censored_at_least.unwrap_or(0))
        }
        _ => "-".into(),
    }
}

pub fn render(r: &Report, plots: &[Plot]) -> String {
    let mut md = String::new();
    let p = &r.manifest.params;
    let _ = writeln!(md, "# Batch report: {}\n", r.dir);
    let _ = writeln!(
        md,
        "Made by `launch report {}` from `runs.jsonl` ({} runs; the same rows are in `runs.csv`, \
         every figure below is in `report.json`).\n",
        r.dir, r.rows
    );
    configuration(&mut md, r);
    if let Some(d) = &r.digests {
        digests(&mut md, d);
    }
    let (Some(repair_stats), Some(correlation_stats)) = (&r.repair, &r.correlation) else {
        if !r.loop_metrics.is_empty() || !r.loop_faults.is_empty() {
            loop_metrics(&mut md, r);
            notes(&mut md, r);
            return md;
        }
        let _ = writeln!(
            md,
            "## No metric\n\nThe runs' experiment is `{}`, which measures nothing: each ran to \
             its tick limit, and the digests are the runs' whole record.\n",
            r.experiment.name()
        );
        notes(&mut md, r);
        return md;
    };
    match &r.sweep {
        None => {
            if let Some(s) = &r.study {
                let _ = writeln!(md, "## Compared with the study\n");
                study(&mut md, s, None);
            }
            metrics_table(&mut md, &r.metrics);
            repair(&mut md, repair_stats);
            correlation(&mut md, correlation_stats);
            figures(&mut md, plots);
            notes(&mut md, r);
        }
        Some(sw) => {
            sweep(&mut md, sw, p.max_ticks);
            if let (Some(v), Some(s)) = (sw.study_value, &sw.study) {
                let _ = writeln!(md, "## Compared with the study, at {} = {v}\n", sw.key);
                study(&mut md, s, Some(&format!("{} = {v}", sw.key)));
            }
            figures(&mut md, plots);
            notes(&mut md, r);
        }
    }
    md
}

fn configuration(md: &mut String, r: &Report) {
    let m = &r.manifest;
    let p = &m.params;
    let _ = writeln!(md, "## Configuration\n");
    let _ = writeln!(md, "| parameter | value |\n|---|---|");
    let scenario = match &m.scenario_file {
        Some(f) => format!("{} (`{f}`)", p.scenario_name),
        None => format!("{} (built in)", p.scenario_name),
    };
    let rows = [
        ("scenario", scenario),
        (
            "scenario digest",
            format!(
                "`{}`",
                &p.scenario_digest[..16.min(p.scenario_digest.len())]
            ),
        ),
        ("variant", p.variant.clone()),
        (
            "overrides",
            if p.overrides.is_empty() {
                "none".into()
            } else {
                format!("`{}`", p.overrides.join(" "))
            },
        ),
        (
            "robots",
            p.robots
                .map_or("scenario's count".into(), |n| n.to_string()),
        ),
        ("tick limit", p.max_ticks.to_string()),
        (
            "run ends at",
            if r.experiment == ExperimentKind::Chain {
                p.until.clone()
            } else {
                format!("the tick limit (experiment `{}`)", r.experiment.name())
            },
        ),
        ("transport", p.transport.clone()),
        ("seeds", seed_list(&m.seeds)),
        (
            "sweep",
            match &p.sweep_key {
                None => "none".into(),
                Some(k) => format!(
                    "`{k}` = {}{}",
                    m.sweep_values.join(", "),
                    if p.sweep_scales_d_chain {
                        " (controller.d_chain scaled with the range)"
                    } else {
                        ""
                    }
                ),
            },
        ),
        ("runs recorded", r.rows.to_string()),
    ];
    for (k, v) in rows {
        let _ = writeln!(md, "| {k} | {v} |");
    }
    md.push('\n');
    if r.missing_runs > 0 {
        let _ = writeln!(
            md,
            "**Incomplete batch:** {} of the runs asked for are not recorded (interrupted or \
             failed); rerun the batch command to finish it. Every figure below is over the {} \
             recorded runs.\n",
            r.missing_runs, r.rows
        );
    }
    let _ = writeln!(md, "Commands that wrote this folder:\n");
    for s in &m.sessions {
        let wall = s
            .wall_s
            .map_or("did not finish".into(), |w| format!("{w:.1} s wall"));
        let _ = writeln!(
            md,
            "- `{}` ({} runs recorded, {}, {} jobs{})",
            s.command.join(" "),
            s.recorded,
            wall,
            s.jobs,
            if s.interrupted { ", interrupted" } else { "" }
        );
    }
    md.push('\n');
}

fn seed_list(seeds: &[u64]) -> String {
    let consecutive = seeds.windows(2).all(|w| w[1] == w[0] + 1);
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if consecutive && seeds.len() > 3 => {
            format!("{a}..={b} ({} seeds)", seeds.len())
        }
        _ => seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// `subset` names the runs compared when they are part of a sweep.
fn study(md: &mut String, s: &StudyComparison, subset: Option<&str>) {
    let what = subset.map_or_else(String::new, |w| format!(" at {w}"));
    let _ = writeln!(
        md,
        "The study (50 robots, RAB range 1.5 m, 50 runs, no tick limit) reports, in its \
         prose (its figures are lost): robots in chain between 30 and 41; about 75 % of runs \
         complete within 30,000 ticks, with a large spread in time; completion time \
         correlates positively and significantly with robots in chain.\n"
    );
    if let Err(why) = &s.same_configuration {
        let _ = writeln!(
            md,
            "**Not the study's configuration** ({why}): the comparison below is context, not a \
             check.\n"
        );
    }
    match (s.chain_min, s.chain_max) {
        (Some(lo), Some(hi)) => {
            let relation = if lo >= STUDY_CHAIN_MIN && hi <= STUDY_CHAIN_MAX {
                "lies inside the study's 30-41"
            } else if hi < STUDY_CHAIN_MIN || lo > STUDY_CHAIN_MAX {
                "does not overlap the study's 30-41 at all"
            } else if lo <= STUDY_CHAIN_MIN && hi >= STUDY_CHAIN_MAX {
                "contains the study's 30-41 and is wider"
            } else {
                "overlaps the study's 30-41 only in part"
            };
            let _ = writeln!(
                md,
                "- **Robots in chain:** from {lo} to {hi} over the {} completed runs{what}, \
                 a range that {relation}; {} of the {} completed runs ({}) fall within 30-41.",
                s.completed,
                s.chain_inside_study_range,
                s.completed,
                pct(s.chain_inside_study_range as f64 / s.completed.max(1) as f64)
            );
        }
        _ => {
            let _ = writeln!(
                md,
                "- **Robots in chain:** no run completed, so there is nothing to compare with \
                 the study's 30-41."
            );
        }
    }
    if s.runs > 0 {
        let frac = s.within_horizon as f64 / s.runs as f64;
        let ci = s
            .within_horizon_ci95
            .map(|(lo, hi)| format!(" (95 % Wilson interval {}-{})", pct(lo), pct(hi)))
            .unwrap_or_default();
        let verdict = match s.within_horizon_ci95 {
            _ if !s.horizon_reachable => {
                "the tick limit is below 30,000, so this is only a lower bound and no \
                 comparison can be made"
                    .to_string()
            }
            Some((lo, hi)) if lo <= 0.75 && 0.75 <= hi => {
                "compatible with the study's about 75 %".to_string()
            }
            Some((_, hi)) if hi < 0.75 => "clearly below the study's about 75 %".to_string(),
            Some(_) => "clearly above the study's about 75 %".to_string(),
            None => String::new(),
        };
        let _ = writeln!(
            md,
            "- **Completed within 30,000 ticks:** {} of {} runs = {}{ci}: {verdict}.",
            s.within_horizon,
            s.runs,
            pct(frac)
        );
    }
    match (s.cv_completion, s.cv_chain) {
        (Some(t), Some(c)) => {
            let verdict = if t > c {
                "as in the study, the seed moves completion time far more than the chain's size"
            } else {
                "unlike the study's account, completion time varies no more than the chain's size"
            };
            let _ = writeln!(
                md,
                "- **Spread:** coefficient of variation {t:.2} for completion time against \
                 {c:.2} for robots in chain (completed runs): {verdict}. The study gives no \
                 number for its CV."
            );
        }
        _ => {
            let _ = writeln!(md, "- **Spread:** too few completed runs for a CV.");
        }
    }
    let c = &s.correlation;
    let tests = [
        ("Pearson r", &c.pearson),
        ("Spearman rho", &c.spearman),
        ("Kendall tau-b", &c.kendall_tau_b),
    ]
    .iter()
    .filter_map(|(name, c)| {
        c.map(|c| format!("{name} = {:.3} (p = {})", c.coefficient, p_value(c.p_value)))
    })
    .collect::<Vec<_>>()
    .join(", ");
    let _ = writeln!(
        md,
        "- **Correlation of completion time with robots in chain** ({} completed runs): {}{}.",
        c.pairs,
        if tests.is_empty() {
            String::new()
        } else {
            format!("{tests}: ")
        },
        correlation_verdict(c)
    );
    md.push('\n');
}

fn correlation_verdict(c: &CorrelationStats) -> String {
    match (&c.pearson, &c.spearman, &c.kendall_tau_b) {
        (Some(p), Some(s), Some(k)) => {
            let all_pos = p.coefficient > 0.0 && s.coefficient > 0.0 && k.coefficient > 0.0;
            let all_sig = p.p_value < 0.05 && s.p_value < 0.05 && k.p_value < 0.05;
            let any_sig = p.p_value < 0.05 || s.p_value < 0.05 || k.p_value < 0.05;
            match (all_pos, all_sig, any_sig) {
                (true, true, _) => {
                    "positive and significant at 0.05 in all three tests, as the study reports"
                        .to_string()
                }
                (true, false, true) => {
                    "positive, but significant at 0.05 in only some of the tests".to_string()
                }
                (true, false, false) => {
                    "positive but not significant at 0.05, unlike the study".to_string()
                }
                _ => "not positive in every test, unlike the study".to_string(),
            }
        }
        _ => "not computable (fewer than 3 completed runs, or a constant variable)".to_string(),
    }
}

fn metrics_table(md: &mut String, metrics: &[MetricStats]) {
    let _ = writeln!(md, "## Summary statistics\n");
    let _ = writeln!(
        md,
        "Mean, sd, median, min, max and CV are over the runs in which the event happened \
         (\"observed\"); \"censored\" runs never reached it before they stopped. \"median, all \
         runs\" counts censored runs as later than every observed one (\"> T\" when the median \
         is among them). Robots in chain is taken at completion, so it is defined for \
         completed runs only.\n"
    );
    let _ = writeln!(
        md,
        "| metric | runs | observed | censored | mean | sd | median | min | max | CV | median, all runs | within 30,000 ticks |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for s in metrics {
        let (mean, sd, med, min, max, cv) = match &s.summary {
            Some(x) => (
                mean_sd(x.mean, s.kind),
                mean_sd(x.sd, s.kind),
                num(x.median, s.kind),
                num(x.min, s.kind),
                num(x.max, s.kind),
                format!("{:.3}", x.cv),
            ),
            None => Default::default(),
        };
        let within = match (s.within_horizon, s.fraction_within_horizon) {
            (Some(k), Some(f)) if s.within_horizon_is_lower_bound => {
                format!("≥ {k} (≥ {}; some runs stopped earlier)", pct(f))
            }
            (Some(k), Some(f)) => format!("{k} ({})", pct(f)),
            _ => "-".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {mean} | {sd} | {med} | {min} | {max} | {cv} | {} | {within} |",
            s.title,
            s.runs,
            s.observed,
            s.censored,
            all_runs(s.all_runs_median, s)
        );
    }
    md.push('\n');
}

fn repair(md: &mut String, r: &RepairStats) {
    if r.outages == 0 {
        return;
    }
    let _ = writeln!(
        md,
        "## Repair
"
    );
    let _ = writeln!(
        md,
        "An outage is a stretch of ticks after connected completion in which the nest is not \
         connected to every target; its repair time is the ticks until it is again.\n"
    );
    let _ = writeln!(
        md,
        "{} of {} connected runs lost the connection at least once: {} outages, {} repaired.\n",
        r.runs_with_outage, r.runs_connected, r.outages, r.regained
    );
    if let Some(t) = &r.repair_ticks {
        let _ = writeln!(
            md,
            "Repair time (ticks): median {}, quartiles {} to {}, min {}, max {}.\n",
            num(t.median, Kind::Ticks),
            num(t.q1, Kind::Ticks),
            num(t.q3, Kind::Ticks),
            num(t.min, Kind::Ticks),
            num(t.max, Kind::Ticks)
        );
    }
    if !r.open.is_empty() {
        let open: Vec<String> = r
            .open
            .iter()
            .map(|(seed, t)| format!("seed {seed}: {t} ticks"))
            .collect();
        let _ = writeln!(
            md,
            "Not repaired by the run's end (and how long they had lasted): {}.\n",
            open.join(", ")
        );
    }
}

fn corr_row(md: &mut String, name: &str, c: &Option<Correlation>, stat: &str) {
    match c {
        Some(c) => {
            let _ = writeln!(
                md,
                "| {name} | {:.4} | {stat} = {:.3} | {} | {} |",
                c.coefficient,
                c.statistic,
                p_value(c.p_value),
                c.n
            );
        }
        None => {
            let _ = writeln!(md, "| {name} | - | - | - | - |");
        }
    }
}

fn correlation(md: &mut String, c: &CorrelationStats) {
    let _ = writeln!(md, "## Robots in chain and completion time\n");
    let _ = writeln!(
        md,
        "Over the {} completed runs{}. Two-sided p-values: Pearson and Spearman from the t \
         distribution with n - 2 degrees of freedom (t = r sqrt(n-2) / sqrt(1-r²), as SciPy's \
         pearsonr and spearmanr); Kendall's tau-b from the normal approximation of S with the \
         variance corrected for ties in both variables (SciPy's kendalltau, \
         method=\"asymptotic\").\n",
        c.pairs,
        if c.omitted_incomplete > 0 {
            format!(
                "; {} that never completed {} no completion time and {} left out",
                if c.omitted_incomplete == 1 {
                    "1 run".to_string()
                } else {
                    format!("{} runs", c.omitted_incomplete)
                },
                if c.omitted_incomplete == 1 {
                    "has"
                } else {
                    "have"
                },
                if c.omitted_incomplete == 1 {
                    "is"
                } else {
                    "are"
                },
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        md,
        "| test | coefficient | statistic | p (two-sided) | n |\n|---|---|---|---|---|"
    );
    corr_row(md, "Pearson r", &c.pearson, "t");
    corr_row(md, "Spearman rho", &c.spearman, "t");
    corr_row(md, "Kendall tau-b", &c.kendall_tau_b, "z");
    md.push('\n');
    if let Some(f) = &c.fit {
        let _ = writeln!(
            md,
            "Least-squares line: completion tick = {:.1} + {:.1} x robots in chain (slope \
             standard error {:.1}, R² = {:.3}).\n",
            f.intercept, f.slope, f.slope_stderr, f.r_squared
        );
    }
    let verdict = correlation_verdict(c);
    let _ = writeln!(md, "**Correlation:** {verdict}.\n");
}

fn figures(md: &mut String, plots: &[Plot]) {
    let _ = writeln!(md, "## Figures\n");
    for p in plots {
        let _ = writeln!(md, "![{}](plots/{})\n", p.alt, p.file);
    }
}

fn notes(md: &mut String, r: &Report) {
    let chain = r.correlation.is_some();
    if !chain && r.truncated_last_line.is_none() && r.duplicates_ignored == 0 {
        return;
    }
    let _ = writeln!(md, "## Notes\n");
    if chain {
        chain_notes(md, r);
    }
    if let Some(l) = r.truncated_last_line {
        let _ = writeln!(
            md,
            "- `runs.jsonl` line {l} was cut short (a crash while writing) and is not counted."
        );
    }
    if r.duplicates_ignored > 0 {
        let _ = writeln!(
            md,
            "- {} duplicate run records were ignored (the first record of each run is used).",
            r.duplicates_ignored
        );
    }
    md.push('\n');
}

/// What the chain study's figures do not say by themselves: censoring and the ECDFs.
fn chain_notes(md: &mut String, r: &Report) {
    let p = &r.manifest.params;
    let _ = writeln!(
        md,
        "- The study ran without a tick limit; these runs stop at {} ticks, so a run that \
         would have completed later counts as censored here, never as a completion time.",
        p.max_ticks
    );
    if p.until == "completion" {
        let _ = writeln!(
            md,
            "- Runs stop at the reference criterion (`--until completion`), so connected \
             completion is observed only when it happened by then; otherwise it is censored at \
             the completion tick, not at the limit. `--until connected` measures it fully."
        );
    }
    let _ = writeln!(
        md,
        "- The ECDFs of times are over all runs, so a curve that stops below 1 shows the \
         censored runs; the chain-size histogram and ECDF are over completed runs."
    );
}

fn sweep(md: &mut String, sw: &SweepStats, max_ticks: u64) {
    let _ = writeln!(md, "## Sweep of `{}`\n", sw.key);
    if sw.key == "rab.range" {
        let _ = writeln!(
            md,
            "The study notes that it never measured the effect of the communication range. \
             {}\n",
            if sw.scales_d_chain {
                "Here `controller.d_chain` is scaled with the range, keeping the base \
                 scenario's ratio (130 cm at 1.5 m in the study's arena), since the controller \
                 needs d_chain < range."
            } else {
                "Here `controller.d_chain` was set explicitly and is the same at every range."
            }
        );
    }
    let _ = writeln!(
        md,
        "Medians with interquartile ranges in brackets. Times are over all runs of a value, \
         censored runs counting as later than any completion (\"> T\" where a quantile falls \
         among them); robots in chain is over completed runs.\n"
    );
    let within_col = max_ticks >= HORIZON;
    let _ = write!(
        md,
        "| {} | runs | completed by {} | {}robots in chain | completion tick | connected completion | first target |\n|---|---|---|{}---|---|---|---|\n",
        sw.key,
        max_ticks,
        if within_col { "within 30,000 | " } else { "" },
        if within_col { "---|" } else { "" }
    );
    for p in &sw.points {
        let cell = |i: usize| {
            let s = &p.metrics[i];
            let med = all_runs(s.all_runs_median, s);
            if med == "-" {
                return "-".to_string();
            }
            format!(
                "{med} [{}, {}]",
                all_runs(s.all_runs_q1, s),
                all_runs(s.all_runs_q3, s)
            )
        };
        let within = if within_col {
            let s = &p.metrics[1];
            format!(
                "{} ({}) | ",
                s.within_horizon.unwrap_or(0),
                pct(s.fraction_within_horizon.unwrap_or(0.0))
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} ({}) | {within}{} | {} | {} | {} |",
            p.label,
            p.runs,
            p.completed,
            pct(p.completed as f64 / p.runs.max(1) as f64),
            cell(0),
            cell(1),
            cell(2),
            cell(3)
        );
    }
    md.push('\n');
    let _ = writeln!(
        md,
        "Monotone trends against `{}` (Spearman's rho over every run's value, two-sided p from \
         the t distribution; times only over runs in which the event happened):\n",
        sw.key
    );
    let line = |name: &str, c: &Option<Correlation>| match c {
        Some(c) => format!(
            "- {name}: rho = {:.3}, p = {} (n = {}): {}.",
            c.coefficient,
            p_value(c.p_value),
            c.n,
            if c.p_value >= 0.05 {
                "no significant trend"
            } else if c.coefficient > 0.0 {
                "rises significantly with the value"
            } else {
                "falls significantly with the value"
            }
        ),
        None => format!("- {name}: not computable."),
    };
    let _ = writeln!(
        md,
        "{}",
        line("completed by the limit (0/1)", &sw.completion_trend)
    );
    for ((id, c), m) in sw.trends.iter().zip(super::METRICS.iter()) {
        debug_assert_eq!(id, m.id);
        let _ = writeln!(md, "{}", line(m.title, c));
    }
    md.push('\n');
}

fn digests(md: &mut String, d: &DigestComparison) {
    let _ = writeln!(
        md,
        "## Digests against `{}` ({})\n",
        d.other_dir, d.other_transport
    );
    if let Some(diff) = &d.parameter_differences {
        let _ = writeln!(
            md,
            "**The two folders differ in more than the transport** ({diff}), so equal digests \
             are not expected.\n"
        );
    }
    let verdict = if d.common_runs == 0 {
        "No run is recorded in both folders, so nothing was compared".to_string()
    } else if d.differing.is_empty() {
        format!(
            "All {} runs recorded in both folders have the same final-state digest: the runs \
             are identical bit for bit",
            d.common_runs
        )
    } else {
        format!(
            "{} of {} runs recorded in both folders have different digests",
            d.differing.len(),
            d.common_runs
        )
    };
    let _ = writeln!(md, "{verdict}.\n");
    if !d.differing.is_empty() {
        let _ = writeln!(md, "| run | digest here | digest there |\n|---|---|---|");
        for (run, a, b) in &d.differing {
            let _ = writeln!(md, "| {run} | `{a}` | `{b}` |");
        }
        md.push('\n');
    }
}

/// The metrics the runs' loop functions wrote, and the runs they stopped with a fault.
fn loop_metrics(md: &mut String, r: &Report) {
    let _ = writeln!(
        md,
        "## Loop functions' metrics\n\nExperiment `{}`: each metric over the runs that wrote it.\n\n\
         | metric | runs | mean | sd | median | min | max |\n|---|---|---|---|---|---|---|",
        r.experiment.name()
    );
    for (name, s) in &r.loop_metrics {
        match s {
            Some(s) => {
                let _ = writeln!(
                    md,
                    "| {name} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                    s.n, s.mean, s.sd, s.median, s.min, s.max
                );
            }
            None => {
                let _ = writeln!(md, "| {name} | 0 | - | - | - | - | - |");
            }
        }
    }
    md.push('\n');
    if !r.loop_faults.is_empty() {
        let _ = writeln!(md, "Runs stopped by their loop functions:\n");
        for (seed, f) in &r.loop_faults {
            let _ = writeln!(md, "- seed {seed}: {f}");
        }
        md.push('\n');
    }
}
