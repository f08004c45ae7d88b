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

pub mod store;

use std::collections::HashSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use world::session::RunResult;

use crate::cli::ScenarioArgs;
use crate::run::TransportKind;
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
    pub agents: crate::cli::AgentBinArgs,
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

/// A parsed `--sweep`.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The key as a scenario path (`robots` becomes `robots.count`).
    pub key: String,
    pub values: Vec<(String, f64)>,
    pub scales_d_chain: bool,
}

const RAB_RANGE: &str = "rab.range";
const D_CHAIN: &str = "controller.d_chain";
const ROBOTS_COUNT: &str = "robots.count";

fn override_key(ov: &str) -> &str {
    ov.split_once('=').map_or(ov, |(k, _)| k).trim()
}

impl Sweep {
    pub fn parse(spec: &str, base: &ScenarioArgs) -> Result<Sweep, BoxError> {
        let Some((key, list)) = spec.split_once('=') else {
            return Err(format!(
                "--sweep {spec:?}: expected KEY=V1,V2,..., e.g. rab.range=0.8,1.0,1.5"
            )
            .into());
        };
        let key = match key.trim() {
            "robots" => ROBOTS_COUNT.to_string(),
            k => k.to_string(),
        };
        let mut values = Vec::new();
        let mut seen = HashSet::new();
        for raw in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let v: f64 = raw.parse().map_err(|_| {
                format!("--sweep {key}: value {raw:?} is not a number (a sweep must be numeric)")
            })?;
            if !v.is_finite() {
                return Err(format!("--sweep {key}: value {raw:?} is not finite").into());
            }
            if !seen.insert(v.to_bits()) {
                return Err(format!("--sweep {key}: value {raw} is given twice").into());
            }
            values.push((raw.to_string(), v));
        }
        if values.is_empty() {
            return Err(format!("--sweep {key}: no values").into());
        }
        let user_keys: Vec<&str> = base.overrides.iter().map(|o| override_key(o)).collect();
        if user_keys.contains(&key.as_str()) || (key == ROBOTS_COUNT && base.robots.is_some()) {
            return Err(
                format!("--sweep {key} conflicts with a --set/--robots of the same key").into(),
            );
        }
        if key == ROBOTS_COUNT {
            for (raw, v) in &values {
                if v.fract() != 0.0 || *v < 1.0 {
                    return Err(format!("--sweep robots: {raw} is not a robot count").into());
                }
            }
        }
        let scales_d_chain = key == RAB_RANGE && !user_keys.contains(&D_CHAIN);
        Ok(Sweep {
            key,
            values,
            scales_d_chain,
        })
    }

    /// The run's arguments at one value. `d_chain` keeps the base scenario's ratio to the
    /// range (130 cm / 150 cm in the study's arena): the controller needs d_chain < range,
    /// and the ratio is what the study tuned, so it is the natural thing to hold fixed.
    fn apply(&self, base: &ScenarioArgs, raw: &str, value: f64) -> Result<ScenarioArgs, BoxError> {
        let mut args = base.clone();
        if self.key == ROBOTS_COUNT {
            args.robots = Some(value as u32);
            return Ok(args);
        }
        args.overrides.push(format!("{}={raw}", self.key));
        if self.scales_d_chain {
            let s = base.scenario()?;
            let d_chain = s.controller.d_chain * value / s.rab.range;
            args.overrides.push(format!("{D_CHAIN}={d_chain:?}"));
        }
        Ok(args)
    }
}

/// The seeds a command asks for, in order, for a batch of `values` sweep values (1 without a
/// sweep): at most [`MAX_RUNS`] runs in all.
fn seeds(args: &BatchArgs, values: usize) -> Result<Vec<u64>, BoxError> {
    let count = if args.seeds.is_empty() {
        args.runs
    } else {
        args.seeds.len() as u64
    };
    let total = count.saturating_mul(values as u64);
    if total > MAX_RUNS {
        let asked = if args.seeds.is_empty() {
            format!("--runs {}", args.runs)
        } else {
            format!("{} --seeds", args.seeds.len())
        };
        let swept = if values > 1 {
            format!(" times {values} sweep values: {total} runs,")
        } else {
            ":".to_string()
        };
        return Err(format!(
            "{asked}{swept} more than the {MAX_RUNS} runs (MAX_RUNS) one invocation may plan; \
             split the batch (a resume with more seeds adds to the folder)"
        )
        .into());
    }
    let seeds: Vec<u64> = if args.seeds.is_empty() {
        if args.runs == 0 {
            return Err("--runs must be at least 1".into());
        }
        (0..args.runs)
            .map(|i| args.seed.checked_add(i))
            .collect::<Option<_>>()
            .ok_or("--seed + --runs overflows a 64-bit seed")?
    } else {
        args.seeds.clone()
    };
    let mut seen = HashSet::new();
    for s in &seeds {
        if !seen.insert(*s) {
            return Err(format!("--seeds: seed {s} is given twice").into());
        }
    }
    Ok(seeds)
}

fn transport_name(t: TransportKind) -> &'static str {
    match t {
        TransportKind::Inproc => "inproc",
        TransportKind::Shm => "shm",
    }
}

fn params(args: &BatchArgs, sweep: Option<&Sweep>) -> Result<Params, BoxError> {
    let base = args.scenario.scenario()?;
    let digest = blake3::hash(base.to_toml_string().as_bytes())
        .to_hex()
        .to_string();
    Ok(Params {
        scenario_digest: digest,
        scenario_name: base.name.clone(),
        overrides: args.scenario.overrides.clone(),
        robots: args.scenario.robots,
        variant: args.scenario.variant.name().to_string(),
        max_ticks: args.scenario.max_ticks,
        until: format!("{:?}", args.scenario.until).to_lowercase(),
        on_failure: format!("{:?}", args.scenario.on_failure).to_lowercase(),
        transport: transport_name(args.transport).to_string(),
        agent: args.agents.identity()?,
        sweep_key: sweep.map(|s| s.key.clone()),
        sweep_scales_d_chain: sweep.is_some_and(|s| s.scales_d_chain),
    })
}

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

/// One run to do.
struct Job {
    seed: u64,
    sweep_value: Option<f64>,
    /// `seed 3` or `rab.range=1.2 seed 3`, for progress lines.
    label: String,
    /// Index of the run's arguments among the batch's configurations.
    config: usize,
}

/// Tells the user once about each stop stage reached (`told` counts the stages told).
fn announce(told: &mut usize, in_flight: usize, say: &dyn Fn(String)) {
    let signals = crate::signals::count();
    if signals >= 1 && *told < 1 {
        *told = 1;
        say(format!(
            "batch: stopping: no new runs; waiting for {in_flight} running (signal again to abandon them)"
        ));
    }
    if signals >= 2 && *told < 2 {
        *told = 2;
        say("batch: abandoning the running runs (they will not be recorded)".into());
    }
}

/// A run's outcome, sent from its thread to the main thread, which alone writes records.
struct Finished(usize, Result<Box<RunResult>, String>);

fn run_one(
    job: &Job,
    args: &ScenarioArgs,
    transport: TransportKind,
    agents: &crate::cli::AgentBinArgs,
    stop: &AtomicBool,
) -> Result<RunResult, String> {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match transport {
        TransportKind::Inproc => {
            crate::run::run_inproc(args, job.seed, stop).map_err(|e| e.to_string())
        }
        // A fresh run id per run, so parallel runs never share iceoryx2 services.
        TransportKind::Shm => {
            crate::shm::run_shm(args, job.seed, None, agents, stop).map_err(|e| e.to_string())
        }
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

fn outcome_text(r: &RunResult) -> String {
    let chain = format!("{} robots in chain", r.robots_in_chain);
    match r.completion_tick {
        Some(t) => format!("completed at tick {t}, {chain}, {:.1} s", r.wall_s),
        None => format!(
            "not completed by tick {}, {chain}, {:.1} s",
            r.ticks, r.wall_s
        ),
    }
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
    args.agents
        .check_transport(args.transport == TransportKind::Shm)?;
    let sweep = args
        .sweep
        .as_deref()
        .map(|s| Sweep::parse(s, &args.scenario))
        .transpose()?;
    let seeds = seeds(&args, sweep.as_ref().map_or(1, |s| s.values.len()))?;
    protocol::args::check_output_dir("--out", &args.out)?;
    let params = params(&args, sweep.as_ref())?;

    // Every configuration is checked before anything runs, so a bad value fails at once
    // instead of after an hour of other runs.
    let mut configs: Vec<(Option<(String, f64)>, ScenarioArgs)> = Vec::new();
    match &sweep {
        None => configs.push((None, args.scenario.clone())),
        Some(sw) => {
            for (raw, v) in &sw.values {
                let a = sw.apply(&args.scenario, raw, *v)?;
                a.scenario()
                    .map_err(|e| format!("--sweep {}={raw}: {e}", sw.key))?;
                configs.push((Some((raw.clone(), *v)), a));
            }
        }
    }

    let dir = args.out.as_path();
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create the batch folder {}: {e}", dir.display()))?;
    let _lock = store::lock(dir)?;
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
            if m.params != params {
                return Err(format!(
                    "{} holds a batch with different parameters ({}); use another --out",
                    dir.display(),
                    describe_difference(&m.params, &params)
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
        .extend(seeds.iter().filter(|s| !known.contains(s)));
    if let Some(sw) = &sweep {
        let known: HashSet<String> = manifest.sweep_values.iter().cloned().collect();
        manifest.sweep_values.extend(
            sw.values
                .iter()
                .map(|(raw, _)| raw)
                .filter(|raw| !known.contains(*raw))
                .cloned(),
        );
    }

    let done: HashSet<RunKey> = rows.iter().map(Row::key).collect();
    let mut jobs = Vec::new();
    let mut already = 0usize;
    for &seed in &seeds {
        for (config, (sv, _)) in configs.iter().enumerate() {
            let key = RunKey::new(sv.as_ref().map(|(_, v)| *v), seed);
            if done.contains(&key) {
                already += 1;
                continue;
            }
            let label = match (&sweep, sv) {
                (Some(sw), Some((raw, _))) => format!("{}={raw} seed {seed}", sw.key),
                _ => format!("seed {seed}"),
            };
            jobs.push(Job {
                seed,
                sweep_value: sv.as_ref().map(|(_, v)| *v),
                label,
                config,
            });
        }
    }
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
        b.set_position(already as u64);
        b.enable_steady_tick(Duration::from_millis(500));
        b
    } else {
        ProgressBar::hidden()
    };
    let say = |msg: String| {
        if tty {
            bar.println(msg);
        } else {
            eprintln!("{msg}");
        }
    };
    if already > 0 {
        say(format!(
            "batch: resuming {}: {already} of {total} runs already recorded",
            dir.display()
        ));
    }
    if jobs.is_empty() {
        say(format!(
            "batch: all {total} runs are recorded in {}",
            dir.display()
        ));
    }

    crate::signals::stop_on_signals();
    let started = Instant::now();
    let drain = AtomicBool::new(false);
    let mut recorded = 0usize;
    let mut failures: Vec<String> = Vec::new();
    let mut write_error: Option<BoxError> = None;
    let (tx, rx) = mpsc::channel::<Finished>();
    // The main thread launches every run itself, one thread per run, and only after it has
    // recorded the runs before: a stop request (signal, --stop-after, a write error) then
    // takes effect before the next launch, never after a worker has raced ahead.
    std::thread::scope(|scope| {
        let mut next = 0usize;
        let mut in_flight = 0usize;
        let mut told = 0usize;
        loop {
            let draining = crate::signals::count() > 0 || drain.load(Ordering::SeqCst);
            while !draining && in_flight < args.jobs && next < jobs.len() {
                let (i, tx, job) = (next, tx.clone(), &jobs[next]);
                let run_args = &configs[job.config].1;
                let (transport, agents) = (args.transport, &args.agents);
                scope.spawn(move || {
                    let r = run_one(job, run_args, transport, agents, crate::signals::abandon())
                        .map(Box::new);
                    let _ = tx.send(Finished(i, r));
                });
                bar.set_message(job.label.clone());
                next += 1;
                in_flight += 1;
            }
            if in_flight == 0 {
                break;
            }
            announce(&mut told, in_flight, &say);
            let Finished(i, result) = match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(f) => f,
                Err(_) => continue,
            };
            // Said before the run's own line, so the log reads in the order things happened.
            announce(&mut told, in_flight, &say);
            in_flight -= 1;
            let job = &jobs[i];
            match result {
                Ok(r) if r.interrupted => {
                    say(format!(
                        "batch: {} abandoned at tick {} (not recorded)",
                        job.label, r.ticks
                    ));
                }
                Ok(_) if write_error.is_some() => {}
                Ok(r) => match appender.append(job.sweep_value, &r) {
                    Ok(_) => {
                        recorded += 1;
                        bar.inc(1);
                        say(format!(
                            "[{}/{total}] {}: {}",
                            already + recorded,
                            job.label,
                            outcome_text(&r)
                        ));
                        if args.stop_after.is_some_and(|n| recorded >= n) {
                            drain.store(true, Ordering::SeqCst);
                        }
                    }
                    Err(e) => {
                        drain.store(true, Ordering::SeqCst);
                        write_error = Some(e.into());
                    }
                },
                Err(e) => {
                    say(format!("batch: {} failed: {e}", job.label));
                    failures.push(format!("{}: {e}", job.label));
                    // Three failures before any success is a setup problem (a missing
                    // binary, a bad scenario), not bad luck: stop rather than fail every run.
                    if recorded == 0 && failures.len() >= 3 && !drain.load(Ordering::SeqCst) {
                        drain.store(true, Ordering::SeqCst);
                        say("batch: stopping: every run so far has failed".into());
                    }
                }
            }
        }
    });
    bar.finish_and_clear();

    let wall = started.elapsed().as_secs_f64();
    let interrupted = crate::signals::count() > 0 || drain.load(Ordering::SeqCst);
    let left = jobs.len() - recorded - failures.len();
    {
        let s = &mut manifest.sessions[session_index];
        s.recorded = recorded;
        s.failed = failures.len();
        s.wall_s = Some(wall);
        s.interrupted = interrupted && left > 0;
    }
    store::write_manifest(dir, &manifest)?;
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
        assert_eq!(s.rab.range, 0.75);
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
