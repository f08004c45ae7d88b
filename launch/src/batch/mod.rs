//! `launch batch`: many runs of one configuration (or of a swept parameter), in parallel,
//! each recorded the moment it finishes, so that a batch can be interrupted and resumed
//! without losing or repeating a run.
//!
//! Seeds: `--seeds 1,2,3` as given, or `--runs N` consecutive seeds from `--seed S`
//! (S, S+1, ..., S+N-1). Consecutive seeds are as good as random ones here because every
//! stream in a run is derived from the seed through a hash, and they make a batch easy to
//! extend and to reproduce. A sweep runs every seed at every value (common random numbers:
//! value-to-value differences are not blurred by different seed sets), seed-major, so that an
//! interrupted sweep has covered every value about equally.
//!
//! Interruption: the first SIGINT/SIGTERM stops launching runs and lets those running finish
//! and be recorded; a second one stops them too, and those runs are not recorded (their
//! figures are partial), so a resume runs them again.

mod plan;
mod pool;
mod progress;
pub mod store;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use world::run::TransportKind;

use crate::scenario_flags::ScenarioArgs;
use plan::Plan;
use pool::{Pool, Tally};
use progress::Progress;
use store::{Manifest, Params, Row, RunKey, Session};

#[derive(Args, Debug)]
pub struct BatchArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Number of seeds, consecutive from `--seed` (seeds times sweep values: at most 100000,
    /// `MAX_RUNS`).
    #[arg(long, default_value_t = 50)]
    pub runs: u64,
    /// First seed of `--runs`.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Explicit seeds instead of `--runs`/`--seed`, e.g. `--seeds 1,7,42`.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["runs", "seed"])]
    pub seeds: Vec<u64>,
    /// Runs at once (threads for inproc; each shm run also starts its own agent processes);
    /// 1 to 64 (`MAX_JOBS`).
    #[arg(long, default_value_t = 1,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_JOBS as u64))]
    pub jobs: usize,
    #[arg(long, value_enum, default_value_t = TransportKind::Inproc)]
    pub transport: TransportKind,
    #[command(flatten)]
    pub agents: crate::agent_flags::AgentBinArgs,
    /// The batch's folder: created if missing, resumed if it holds the same batch.
    #[arg(long)]
    pub out: PathBuf,
    /// Sweep one parameter: `rab.range=0.8,1.0,1.5` (d_chain scaled with the range unless
    /// `--set controller.d_chain=...` is given), `robots=20,30,50`, or any scenario key.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub sweep: Option<String>,
    /// Behave as if interrupted once this many runs have been recorded (for tests).
    #[arg(long, hide = true)]
    pub stop_after: Option<usize>,
}

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// The most runs one invocation plans (seeds times sweep values). Checked before anything is
/// planned, so that a typo (`--runs 18446744073709551615`) is an error at once rather than
/// gigabytes of plan; a resume may add up to as many again.
pub const MAX_RUNS: u64 = 100_000;
/// The most runs at once: each is a thread, and with `--transport shm` a world and one
/// process per robot.
pub const MAX_JOBS: usize = 64;

/// Says which parameters differ, since "different parameters" alone would leave the user
/// diffing JSON by eye.
pub fn describe_difference(old: &Params, new: &Params) -> String {
    let a = serde_json::to_value(old).unwrap_or_default();
    let b = serde_json::to_value(new).unwrap_or_default();
    let mut diffs = Vec::new();
    if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
        for (k, va) in a {
            let vb = b.get(k).cloned().unwrap_or_default();
            if *va != vb {
                diffs.push(format!("{k}: folder has {va}, command has {vb}"));
            }
        }
    }
    diffs.join("; ")
}

fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

pub fn main(args: BatchArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    batch(args).map_err(|e| e as Box<dyn std::error::Error>)
}

fn batch(args: BatchArgs) -> Result<ExitCode, BoxError> {
    let plan = Plan::new(&args)?;
    let dir = args.out.as_path();
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create the batch folder {}: {e}", dir.display()))?;
    let _lock = store::lock(dir)?;
    let (mut manifest, rows, notes) = open_folder(dir, &args, &plan)?;
    let done: HashSet<RunKey> = rows.iter().map(Row::key).collect();
    let (jobs, already) = plan.remaining(&done);
    let mut appender = store::Appender::open(dir, &rows, &notes)?;
    let session_index = manifest.sessions.len();
    manifest.sessions.push(Session {
        // `launch`, not this machine's path to it, so the command can be copied.
        command: std::iter::once("launch".to_string())
            .chain(std::env::args().skip(1))
            .collect(),
        started_unix_s: unix_now(),
        jobs: args.jobs,
        planned: jobs.len(),
        recorded: 0,
        failed: 0,
        wall_s: None,
        interrupted: false,
    });
    store::write_manifest(dir, &manifest)?;

    let total = (already + jobs.len()) as u64;
    let mut progress = Progress::new(total, already as u64);
    if already > 0 {
        progress.say(format!(
            "batch: resuming {}: {already} of {total} runs already recorded",
            dir.display()
        ));
    }
    if jobs.is_empty() {
        progress.say(format!(
            "batch: all {total} runs are recorded in {}",
            dir.display()
        ));
    }

    crate::signals::stop_on_signals();
    let started = Instant::now();
    let pool = Pool {
        jobs: args.jobs,
        stop_after: args.stop_after,
        already,
        total,
    };
    let tally = pool.run(&plan, &jobs, &mut appender, &mut progress);
    progress.finish();
    let planned = jobs.len();
    finish(
        dir,
        &mut manifest,
        session_index,
        &pool,
        planned,
        started,
        tally,
    )
}

/// The folder's manifest (the one there, checked against the plan, or a new one), extended by
/// the plan's seeds and sweep values, and the runs it holds.
fn open_folder(
    dir: &Path,
    args: &BatchArgs,
    plan: &Plan,
) -> Result<(Manifest, Vec<Row>, store::ReadNotes), BoxError> {
    let params = &plan.params;
    let old = store::read_manifest(dir)?;
    let has_runs = std::fs::metadata(dir.join(store::RUNS_JSONL)).is_ok_and(|m| m.len() > 0);
    if old.is_none() && has_runs {
        return Err(format!(
            "{} holds runs but no {}: not a batch folder this command can resume",
            dir.display(),
            store::MANIFEST
        )
        .into());
    }
    let (rows, notes) = store::read_rows(dir)?;
    let mut manifest = match old {
        Some(m) => {
            if m.params != *params {
                return Err(format!(
                    "{} holds a batch with different parameters ({}); use another --out",
                    dir.display(),
                    describe_difference(&m.params, params)
                )
                .into());
            }
            m
        }
        None => Manifest {
            format: store::FORMAT,
            params: params.clone(),
            scenario_file: args
                .scenario
                .scenario
                .as_ref()
                .map(|p| p.display().to_string()),
            seeds: Vec::new(),
            sweep_values: Vec::new(),
            sessions: Vec::new(),
        },
    };
    if let Some((line, _)) = notes.truncated_tail {
        eprintln!(
            "batch: {}: line {line} was cut short (a crash while writing); its run will be done again",
            dir.join(store::RUNS_JSONL).display()
        );
    }
    let known: HashSet<u64> = manifest.seeds.iter().copied().collect();
    manifest
        .seeds
        .extend(plan.seeds.iter().filter(|s| !known.contains(s)));
    if let Some(sw) = &plan.sweep {
        let known: HashSet<String> = manifest.sweep_values.iter().cloned().collect();
        manifest.sweep_values.extend(
            sw.values
                .iter()
                .map(|(raw, _)| raw)
                .filter(|raw| !known.contains(*raw))
                .cloned(),
        );
    }
    Ok((manifest, rows, notes))
}

/// Closes the invocation's session in the manifest and says how the batch stands: `planned`
/// runs were to be done by `pool`, started at `started`.
fn finish(
    dir: &Path,
    manifest: &mut Manifest,
    session_index: usize,
    pool: &Pool,
    planned: usize,
    started: Instant,
    tally: Tally,
) -> Result<ExitCode, BoxError> {
    let (already, total) = (pool.already, pool.total);
    let wall = started.elapsed().as_secs_f64();
    let Tally {
        recorded,
        failures,
        write_error,
        drained,
    } = tally;
    let interrupted = crate::signals::count() > 0 || drained;
    let left = planned - recorded - failures.len();
    {
        let s = &mut manifest.sessions[session_index];
        s.recorded = recorded;
        s.failed = failures.len();
        s.wall_s = Some(wall);
        s.interrupted = interrupted && left > 0;
    }
    store::write_manifest(dir, manifest)?;
    if let Some(e) = write_error {
        return Err(format!("batch: cannot record a run: {e}").into());
    }
    eprintln!(
        "batch: {recorded} runs recorded in {wall:.1} s ({} of {total} in {})",
        already + recorded,
        dir.display()
    );
    if !failures.is_empty() {
        return Err(format!(
            "{} runs failed (not recorded; rerun the command to retry them): {}",
            failures.len(),
            failures.join("; ")
        )
        .into());
    }
    if left > 0 {
        eprintln!("batch: stopped with {left} runs to do; rerun the same command to resume");
        return Ok(crate::signals::interrupted_exit_code());
    }
    Ok(ExitCode::SUCCESS)
}

/// The folder's rows and manifest, for `launch report`.
pub fn load(dir: &Path) -> Result<(Manifest, Vec<Row>, store::ReadNotes), BoxError> {
    if !dir.is_dir() {
        return Err(format!("{}: no such batch folder", dir.display()).into());
    }
    let manifest = store::read_manifest(dir)?.ok_or_else(|| {
        format!(
            "{}: no {} here; is this a folder made by `launch batch`?",
            dir.display(),
            store::MANIFEST
        )
    })?;
    let (rows, notes) = store::read_rows(dir)?;
    Ok((manifest, rows, notes))
}

#[cfg(test)]
mod tests {
    use super::plan::{Sweep, seeds};
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        args: BatchArgs,
    }

    fn parse(argv: &[&str]) -> BatchArgs {
        Wrap::try_parse_from(std::iter::once("batch").chain(argv.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn seeds_are_consecutive_from_seed_or_explicit() {
        let a = parse(&["--out", "x", "--runs", "3", "--seed", "10"]);
        assert_eq!(seeds(&a, 1).unwrap(), [10, 11, 12]);
        let a = parse(&["--out", "x", "--seeds", "5,1,9"]);
        assert_eq!(seeds(&a, 1).unwrap(), [5, 1, 9]);
        let a = parse(&["--out", "x", "--seeds", "5,5"]);
        assert!(seeds(&a, 1).is_err());
        assert!(
            Wrap::try_parse_from(["batch", "--out", "x", "--seeds", "1", "--runs", "2"]).is_err()
        );
    }

    #[test]
    fn a_range_sweep_scales_d_chain_unless_it_is_set() {
        let a = parse(&["--out", "x"]);
        let sw = Sweep::parse("rab.range=0.75,3", &a.scenario).unwrap();
        assert!(sw.scales_d_chain);
        let s = sw
            .apply(&a.scenario, "0.75", 0.75)
            .unwrap()
            .scenario()
            .unwrap();
        assert_eq!(s.devices.range_and_bearing.unwrap().range, 0.75);
        assert!(
            (s.controller.d_chain - 65.0).abs() < 1e-9,
            "{}",
            s.controller.d_chain
        );
        let s = sw.apply(&a.scenario, "3", 3.0).unwrap().scenario().unwrap();
        assert!((s.controller.d_chain - 260.0).abs() < 1e-9);

        let a = parse(&["--out", "x", "--set", "controller.d_chain=50"]);
        let sw = Sweep::parse("rab.range=0.8,3", &a.scenario).unwrap();
        assert!(!sw.scales_d_chain);
        let s = sw.apply(&a.scenario, "3", 3.0).unwrap().scenario().unwrap();
        assert_eq!(s.controller.d_chain, 50.0);
    }

    #[test]
    fn a_robot_sweep_sets_the_count_and_bad_sweeps_are_refused() {
        let a = parse(&["--out", "x"]);
        let sw = Sweep::parse("robots=20,30", &a.scenario).unwrap();
        assert_eq!(sw.key, "robots.count");
        let s = sw
            .apply(&a.scenario, "20", 20.0)
            .unwrap()
            .scenario()
            .unwrap();
        assert_eq!(s.robots.count, 20);
        assert!(Sweep::parse("robots=2.5", &a.scenario).is_err());
        assert!(Sweep::parse("rab.range=1,x", &a.scenario).is_err());
        assert!(Sweep::parse("rab.range=1,1.0", &a.scenario).is_err());
        assert!(Sweep::parse("rab.range", &a.scenario).is_err());
        let a = parse(&["--out", "x", "--robots", "30"]);
        assert!(Sweep::parse("robots=20,30", &a.scenario).is_err());
    }

    #[test]
    fn runs_and_jobs_are_bounded_before_anything_is_planned() {
        let a = parse(&["--out", "x", "--runs", "18446744073709551615"]);
        let e = seeds(&a, 1).unwrap_err().to_string();
        assert!(
            e.contains("--runs 18446744073709551615:") && e.contains("100000 runs (MAX_RUNS)"),
            "{e}"
        );
        let a = parse(&["--out", "x", "--runs", "100000"]);
        assert_eq!(seeds(&a, 1).unwrap().len(), 100_000);
        let e = seeds(&a, 2).unwrap_err().to_string();
        assert!(e.contains("times 2 sweep values: 200000 runs"), "{e}");
        let a = parse(&[
            "--out",
            "x",
            "--seed",
            "18446744073709551615",
            "--runs",
            "2",
        ]);
        assert!(seeds(&a, 1).unwrap_err().to_string().contains("overflows"));
        for jobs in ["0", "65", "100000"] {
            let e = Wrap::try_parse_from(["batch", "--out", "x", "--jobs", jobs])
                .err()
                .unwrap()
                .to_string();
            assert!(e.contains("--jobs") && e.contains(jobs), "{e}");
        }
    }
}
