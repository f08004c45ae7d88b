//! What a batch tells the user while it runs: a progress bar on a terminal (plain lines
//! otherwise), one line per recorded run, and each stage of a stop once.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use world::experiment::ExperimentKind;
use world::run::result::RunResult;

pub struct Progress {
    bar: ProgressBar,
    tty: bool,
    /// Stop stages told so far (1: no new runs, 2: running runs abandoned).
    told: usize,
}

impl Progress {
    /// A bar of `total` runs, `already` of them recorded before.
    pub fn new(total: u64, already: u64) -> Progress {
        let tty = std::io::stderr().is_terminal();
        let bar = if tty {
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40.cyan/blue}] {pos}/{len} runs, ETA {eta} {msg}",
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
        Progress { bar, tty, told: 0 }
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
    pub fn started(&self, label: &str) {
        self.bar.set_message(label.to_string());
    }

    /// A run was recorded.
    pub fn recorded(&self) {
        self.bar.inc(1);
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
