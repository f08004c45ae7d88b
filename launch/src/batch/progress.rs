//! What a batch tells the user while it runs: a progress bar on a terminal (plain lines
//! otherwise), one line per recorded run, and each stage of a stop once.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{HumanDuration, ProgressBar, ProgressDrawTarget, ProgressStyle};
use world::experiment::ExperimentKind;
use world::run::result::RunResult;

pub struct Progress {
    bar: ProgressBar,
    tty: bool,
    /// Stop stages told so far (1: no new runs, 2: running runs abandoned).
    told: usize,
    pace: Pace,
    /// The run started last, shown after the pace.
    label: String,
}

/// This invocation's own pace: how many runs it recorded and when. A resumed batch's earlier
/// runs count for nothing (they took no time here), and the estimate is the mean wall time per
/// recorded run, counted down between records: runs of a large swarm take minutes to hours,
/// and an estimator of recent steps, as the bar's own, would swing from nothing to days
/// between two records.
#[derive(Clone, Copy, Debug)]
struct Pace {
    started: Instant,
    /// Runs recorded by this invocation, and the time since `started` of the last one.
    done: u64,
    last: Duration,
    remaining: u64,
}

impl Pace {
    /// Wall time per recorded run over the jobs running side by side, once a run has ended.
    fn per_run(&self) -> Option<Duration> {
        (self.done > 0).then(|| self.last.div_f64(self.done as f64))
    }

    /// What is left, at `now`: the runs to go at the pace so far, less the time since the
    /// last record (never below zero).
    fn eta(&self, now: Instant) -> Option<Duration> {
        let since = now
            .saturating_duration_since(self.started)
            .saturating_sub(self.last);
        self.per_run()
            .map(|p| p.mul_f64(self.remaining as f64).saturating_sub(since))
    }

    fn text(&self, now: Instant) -> String {
        match (self.per_run(), self.eta(now)) {
            _ if self.remaining == 0 => String::new(),
            (Some(p), Some(eta)) => {
                format!("{:#} a run, ETA {:#}", HumanDuration(p), HumanDuration(eta))
            }
            _ => "ETA after the first run".into(),
        }
    }
}

impl Progress {
    /// A bar of `total` runs, `already` of them recorded before.
    pub fn new(total: u64, already: u64) -> Progress {
        let pace = Pace {
            started: Instant::now(),
            done: 0,
            last: Duration::ZERO,
            remaining: total.saturating_sub(already),
        };
        let tty = std::io::stderr().is_terminal();
        let bar = if tty {
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40.cyan/blue}] {pos}/{len} runs, {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b.set_position(already);
            b.enable_steady_tick(Duration::from_millis(500));
            b
        } else {
            ProgressBar::hidden()
        };
        Progress {
            bar,
            tty,
            told: 0,
            pace,
            label: String::new(),
        }
    }

    /// One line, above the bar on a terminal.
    pub fn say(&self, msg: String) {
        if self.tty {
            self.bar.println(msg);
        } else {
            eprintln!("{msg}");
        }
    }

    /// A run started.
    pub fn started(&mut self, label: &str) {
        self.label = label.to_string();
        self.tick();
    }

    /// A run was recorded.
    pub fn recorded(&mut self) {
        let p = &mut self.pace;
        p.done += 1;
        p.remaining = p.remaining.saturating_sub(1);
        p.last = p.started.elapsed();
        self.bar.inc(1);
        self.tick();
    }

    /// Brings the pace and the estimate on the bar up to date.
    pub fn tick(&self) {
        if self.tty {
            let pace = self.pace.text(Instant::now());
            self.bar.set_message(match pace.is_empty() {
                true => self.label.clone(),
                false => format!("{pace}; {}", self.label),
            });
        }
    }

    /// Tells the user once about each stop stage the signals have reached.
    pub fn announce_stop(&mut self, in_flight: usize) {
        let signals = crate::signals::count();
        if signals >= 1 && self.told < 1 {
            self.told = 1;
            self.say(format!(
                "batch: stopping: no new runs; waiting for {in_flight} running (signal again to abandon them)"
            ));
        }
        if signals >= 2 && self.told < 2 {
            self.told = 2;
            self.say("batch: abandoning the running runs (they will not be recorded)".into());
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A run's outcome in one line.
pub fn outcome_text(r: &RunResult) -> String {
    if let Some(lf) = &r.loop_functions {
        let metrics: Vec<String> = lf.metrics.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let outcome = format!(
            "ran {} ticks (experiment {}: {}), {:.1} s",
            r.ticks,
            r.experiment.name(),
            metrics.join(", "),
            r.wall_s
        );
        return match crate::summary::loop_fault(r).or_else(|| crate::summary::all_failed(r)) {
            Some(e) => format!("{outcome}; {e}"),
            None => outcome,
        };
    }
    if r.experiment != ExperimentKind::Chain {
        let outcome = format!(
            "ran {} ticks (experiment {}: no metric), {:.1} s",
            r.ticks,
            r.experiment.name(),
            r.wall_s
        );
        return match crate::summary::all_failed(r) {
            Some(e) => format!("{outcome}; {e}"),
            None => outcome,
        };
    }
    let chain = format!("{} robots in chain", r.robots_in_chain);
    let outcome = match r.completion_tick {
        Some(t) => format!("completed at tick {t}, {chain}, {:.1} s", r.wall_s),
        None => format!(
            "not completed by tick {}, {chain}, {:.1} s",
            r.ticks, r.wall_s
        ),
    };
    match crate::summary::all_failed(r) {
        Some(e) => format!("{outcome}; {e}"),
        None => outcome,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pace(done: u64, last_s: u64, remaining: u64) -> Pace {
        Pace {
            started: Instant::now(),
            done,
            last: Duration::from_secs(last_s),
            remaining,
        }
    }

    /// Until a run of this invocation ends there is no pace, whatever a resumed batch holds
    /// already; then each run costs the mean wall time so far.
    #[test]
    fn the_estimate_waits_for_a_run_of_its_own() {
        let p = pace(0, 0, 10);
        assert_eq!(p.eta(p.started + Duration::from_secs(600)), None);
        assert_eq!(p.text(p.started), "ETA after the first run");
        // Two jobs side by side: two 10-minute runs recorded after 10 minutes, 8 to go.
        let p = pace(2, 600, 8);
        assert_eq!(p.per_run(), Some(Duration::from_secs(300)));
        assert_eq!(
            p.eta(p.started + Duration::from_secs(600)),
            Some(Duration::from_secs(2400))
        );
    }

    /// Between two records of slow runs the estimate counts down rather than growing, and it
    /// never goes below zero.
    #[test]
    fn the_estimate_counts_down_between_records() {
        let p = pace(1, 100, 3);
        let at = |s| p.eta(p.started + Duration::from_secs(s));
        assert_eq!(at(100), Some(Duration::from_secs(300)));
        assert_eq!(at(250), Some(Duration::from_secs(150)));
        assert_eq!(at(1000), Some(Duration::ZERO));
        assert_eq!(pace(5, 50, 0).text(Instant::now()), "");
    }

    /// The bar's steps follow the records of this invocation only.
    #[test]
    fn recording_moves_the_pace() {
        let mut progress = Progress::new(10, 4);
        assert_eq!(progress.pace.remaining, 6);
        progress.recorded();
        assert_eq!((progress.pace.done, progress.pace.remaining), (1, 5));
        assert!(progress.pace.per_run().is_some());
    }
}
