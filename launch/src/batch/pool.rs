//! Running a batch's jobs: up to `--jobs` runs at once, one thread each, and every finished
//! run recorded by the main thread the moment it arrives.
//!
//! The main thread launches every run itself, and only after it has recorded the runs before:
//! a stop request (signal, `--stop-after`, a write error) then takes effect before the next
//! launch, never after a worker has raced ahead.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use world::run::result::RunResult;

use super::BoxError;
use super::plan::{Job, Plan};
use super::progress::{Progress, outcome_text};
use super::store::Appender;
use crate::runner::{self, Exec};

/// What the runs of one invocation came to.
#[derive(Default)]
pub struct Tally {
    pub recorded: usize,
    /// One line per failed run, naming it.
    pub failures: Vec<String>,
    /// Recording failed: the batch stopped launching runs.
    pub write_error: Option<BoxError>,
    /// The batch stopped launching runs before the last (`--stop-after`, a write error, every
    /// run failing).
    pub drained: bool,
}

/// How the pool runs.
pub struct Pool {
    /// Runs at once.
    pub jobs: usize,
    /// Behave as if interrupted once this many runs are recorded.
    pub stop_after: Option<usize>,
    /// Runs recorded before this invocation, and the batch's total, for the progress lines.
    pub already: usize,
    pub total: u64,
}

/// A run's outcome, sent from its thread to the main thread, which alone writes records.
struct Finished(usize, Result<Box<RunResult>, String>);

/// One run on a worker thread. A panic is the run's failure, not the batch's.
fn run_one(plan: &Plan, job: &Job, stop: &AtomicBool) -> Result<RunResult, String> {
    // A fresh run id per run, so parallel runs never share iceoryx2 services.
    let exec = Exec::quiet(plan.transport);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        runner::run(&job.spec(plan), &exec, stop)
            .map(|o| o.result)
            .map_err(|e| e.to_string())
    }));
    match outcome {
        Ok(r) => r,
        Err(panic) => Err(format!(
            "the run panicked: {}",
            panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into())
        )),
    }
}

impl Pool {
    /// Runs `jobs` of `plan`, appending each finished run to `appender`.
    pub fn run(
        &self,
        plan: &Plan,
        jobs: &[Job],
        appender: &mut Appender,
        progress: &mut Progress,
    ) -> Tally {
        let drain = AtomicBool::new(false);
        let mut tally = Tally::default();
        let (tx, rx) = mpsc::channel::<Finished>();
        std::thread::scope(|scope| {
            let mut next = 0usize;
            let mut in_flight = 0usize;
            loop {
                let draining = crate::signals::count() > 0 || drain.load(Ordering::SeqCst);
                while !draining && in_flight < self.jobs && next < jobs.len() {
                    let (i, tx, job) = (next, tx.clone(), &jobs[next]);
                    scope.spawn(move || {
                        let r = run_one(plan, job, crate::signals::abandon()).map(Box::new);
                        let _ = tx.send(Finished(i, r));
                    });
                    progress.started(&job.label);
                    next += 1;
                    in_flight += 1;
                }
                if in_flight == 0 {
                    break;
                }
                progress.announce_stop(in_flight);
                progress.tick();
                let Finished(i, result) = match rx.recv_timeout(Duration::from_millis(200)) {
                    Ok(f) => f,
                    Err(_) => continue,
                };
                // Said before the run's own line, so the log reads in the order things
                // happened.
                progress.announce_stop(in_flight);
                in_flight -= 1;
                self.record(&jobs[i], result, appender, progress, &drain, &mut tally);
            }
        });
        tally.drained = drain.load(Ordering::SeqCst);
        tally
    }

    /// Takes one finished run into the tally and, unless it is partial or recording already
    /// failed, into the folder.
    fn record(
        &self,
        job: &Job,
        result: Result<Box<RunResult>, String>,
        appender: &mut Appender,
        progress: &mut Progress,
        drain: &AtomicBool,
        tally: &mut Tally,
    ) {
        match result {
            Ok(r) if r.interrupted => {
                progress.say(format!(
                    "batch: {} abandoned at tick {} (not recorded)",
                    job.label, r.ticks
                ));
            }
            Ok(_) if tally.write_error.is_some() => {}
            Ok(r) => match appender.append(job.sweep_value, &r) {
                Ok(_) => {
                    tally.recorded += 1;
                    progress.recorded();
                    progress.say(format!(
                        "[{}/{}] {}: {}",
                        self.already + tally.recorded,
                        self.total,
                        job.label,
                        outcome_text(&r)
                    ));
                    if self.stop_after.is_some_and(|n| tally.recorded >= n) {
                        drain.store(true, Ordering::SeqCst);
                    }
                }
                Err(e) => {
                    drain.store(true, Ordering::SeqCst);
                    tally.write_error = Some(e.into());
                }
            },
            Err(e) => {
                progress.say(format!("batch: {} failed: {e}", job.label));
                tally.failures.push(format!("{}: {e}", job.label));
                // Three failures before any success is a setup problem (a missing binary, a
                // bad scenario), not bad luck: stop rather than fail every run.
                if tally.recorded == 0 && tally.failures.len() >= 3 && !drain.load(Ordering::SeqCst)
                {
                    drain.store(true, Ordering::SeqCst);
                    progress.say("batch: stopping: every run so far has failed".into());
                }
            }
        }
    }
}
