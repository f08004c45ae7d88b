//! `world --run RUN`: the world server of a distributed run. It owns the ground truth, creates
//! every service of the run, waits for one robot-agent per robot, then drives the lockstep
//! (see `world::server`). Started by `launch run`, or by hand (`launch/scripts/run-50-agents.sh`).

use std::error::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use clap::{Parser, ValueEnum};
use protocol::services;
use world::latency::LatencySummary;
use world::server::progress::{self, Progress, Sink};
use world::server::{ServerOptions, ShmTransport, raise_fd_limit};
use world::session::{RunResult, SessionConfig, StopAt};
use world::{FailureMode, Scenario, World};

#[derive(Parser, Debug)]
#[command(
    name = "world",
    version,
    about = "World server of a distributed chain-formation run"
)]
struct Args {
    /// Run id: every service and shared-memory file of the run is named with it.
    #[arg(long)]
    run: String,
    /// Scenario file (TOML), or `-` for standard input; the study's arena when omitted.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override a scenario value, e.g. `--set rab.range=1.2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Number of robots (same as `--set robots.count=N`).
    #[arg(long, alias = "agents")]
    robots: Option<u32>,
    /// The variant's name, for the report (its settings come with the scenario).
    #[arg(long, default_value = "reference")]
    variant: String,
    /// Run seed: placement, and every controller's random stream (handed to the agents).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Tick limit (1 or more).
    #[arg(long, default_value_t = 60_000, value_parser = clap::value_parser!(u64).range(1..))]
    max_ticks: u64,
    #[arg(long, value_enum, default_value_t = Until::Completion)]
    until: Until,
    #[arg(long, value_enum, default_value_t = OnFailure::Inert)]
    on_failure: OnFailure,
    /// Threads the world senses a tick on (0: one per CPU; at most 64, `World::MAX_THREADS`).
    /// The run is the same bit for bit whatever the count; on one thread (the default) each
    /// group of frames goes out as soon as it is sensed, which overlaps the agents' thinking
    /// with the world's step.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new()
              .range(0..=World::MAX_THREADS as u64))]
    threads: usize,
    /// Robots per doorbell group: the world wakes each group's agents as soon as that group's
    /// frames are out, and senses the next group meanwhile.
    #[arg(long, value_name = "N", default_value_t = protocol::control::DEFAULT_BELL_GROUP,
          value_parser = clap::value_parser!(u32).range(1..))]
    bell_group: u32,
    /// Seconds to wait for every agent to join (more than 0, at most a day).
    #[arg(long, value_name = "SECS", default_value = "20",
          value_parser = protocol::args::positive_seconds)]
    join_timeout: Duration,
    /// Seconds a tick waits for an agent before declaring it unresponsive (more than 0, at
    /// most a day).
    #[arg(long, value_name = "SECS", default_value = "2",
          value_parser = protocol::args::positive_seconds)]
    deadline: Duration,
    /// Write the result as one JSON object.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Record the run into this trace file (for `launch snapshot` and `launch replay`): the
    /// world server records, since it holds the world.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    /// Record only every K-th tick (placement and the final tick are always recorded).
    #[arg(long, value_name = "K", default_value_t = 1, requires = "trace",
          value_parser = clap::value_parser!(u64).range(1..))]
    trace_every: u64,
    /// Progress lines on stderr, once a second.
    #[arg(long)]
    progress: bool,
    /// Machine-readable lines on stdout (`ready`, `progress {..}`, `result {..}`): for the
    /// launcher.
    #[arg(long, hide = true)]
    events: bool,
    /// Measure latencies: a `latency {..}` event for the launcher, and the summary
    /// as JSON with `--latency-json`.
    #[arg(long)]
    latency: bool,
    /// Write the latency summary (`world::latency::LatencySummary`) as JSON.
    #[arg(long, value_name = "PATH", requires = "latency")]
    latency_json: Option<PathBuf>,
    /// Run the lockstep alone: empty frames out, answers in and dropped, no world behind
    /// them (`world::bare`). With null agents this is what the transport and the operating
    /// system cost by themselves, the rate no simulation can beat here. The result's digest
    /// is empty: nothing was simulated.
    #[arg(long, conflicts_with = "trace")]
    bare: bool,
    /// Faults to inject; `--deadline` above is the hang deadline.
    #[command(flatten)]
    faults: world::faults::FaultFlags,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Until {
    Completion,
    Connected,
    Never,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum OnFailure {
    Inert,
    Remove,
}

fn main() -> ExitCode {
    let args = Args::parse();
    protocol::logging::init_stderr("warn");
    let outcome = serve(&args);
    clean_up(&args.run);
    match outcome {
        Ok((result, latency)) => match report(&args, &result, latency.as_ref()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(&*e),
        },
        Err(e) => fail(&*e),
    }
}

/// Checks every output path before the run, so that a result is never lost to a folder that
/// does not exist.
fn check_outputs(args: &Args) -> Result<(), String> {
    use protocol::args::check_output_file;
    for (flag, path) in [
        ("--json", &args.json),
        ("--trace", &args.trace),
        ("--latency-json", &args.latency_json),
    ] {
        if let Some(p) = path {
            check_output_file(flag, p)?;
        }
    }
    Ok(())
}

/// How long the world waits, at its end, for the nodes of agents still leaving to be gone, so
/// that it can remove the run's last file. After a launcher's death no one else cleans up.
const CLEANUP_WAIT: Duration = Duration::from_secs(1);

/// Whatever happened, removes what this run's dead processes left (ours included): again
/// while agents still leave, for at most [`CLEANUP_WAIT`].
fn clean_up(run: &str) {
    let until = std::time::Instant::now() + CLEANUP_WAIT;
    loop {
        match services::clean_run(run) {
            Ok(c) if c.alive_nodes > 0 && std::time::Instant::now() < until => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Ok(_) => return,
            Err(e) => {
                tracing::warn!("cleanup of run {run}: {e}");
                return;
            }
        }
    }
}

fn serve(args: &Args) -> Result<(RunResult, Option<LatencySummary>), Box<dyn Error>> {
    let stop = protocol::signals::stop_on_signals(protocol::signals::Interrupt::Wake);
    die_with_launcher();
    check_outputs(args)?;
    raise_fd_limit()?;
    let scenario = load_scenario(args)?;
    let mut world = World::new(&scenario, args.seed)?;
    world.set_threads(args.threads)?;
    let options = ServerOptions {
        join_timeout: args.join_timeout,
        deadline: args.deadline,
        bell_group: args.bell_group,
    };
    let robots = world.robot_count() as u32;
    let schedule =
        world::faults::FaultSchedule::parse(&args.faults.specs(options.deadline), robots)?;
    if args.bare && !schedule.is_empty() {
        return Err("--bare runs no world, so it injects no faults: drop the fault flags".into());
    }
    let transport =
        ShmTransport::create(&args.run, robots, args.seed, &scenario.controller, options)?;
    if stop.load(Ordering::Relaxed) {
        // Stopped (or orphaned) while the services were created: no agent has joined yet.
        return Err("stopped before the run started".into());
    }
    let mut transport = world::faults::FaultyShm::new(transport, schedule, args.seed, args.events);
    if args.events {
        progress::emit("ready", &std::process::id());
    }
    transport.inner_mut().await_agents(stop)?;
    if args.latency {
        transport.inner_mut().enable_latency();
    }
    if args.bare {
        let result = bare(args, &world, transport.inner_mut())?;
        let latency = transport.inner_mut().latency_summary();
        transport.finish();
        return Ok((result, latency));
    }
    let config = SessionConfig {
        seed: args.seed,
        max_ticks: args.max_ticks,
        until: match args.until {
            Until::Completion => StopAt::Completion,
            Until::Connected => StopAt::Connected,
            Until::Never => StopAt::Never,
        },
        failure_mode: match args.on_failure {
            OnFailure::Inert => FailureMode::Inert,
            OnFailure::Remove => FailureMode::Remove,
        },
    };
    let sink = match (args.events, args.progress) {
        (true, _) => Sink::Events,
        (false, true) => Sink::Stderr,
        (false, false) => Sink::Off,
    };
    let trace = args
        .trace
        .as_ref()
        .map(|p| world::trace::TraceOptions::new(p, args.trace_every));
    let result = world::trace::run_session(
        trace.as_ref(),
        &mut world,
        &mut transport,
        &config,
        &args.variant,
        &mut Progress::new(sink),
        stop,
    )?;
    let latency = transport.inner_mut().latency_summary();
    transport.finish();
    Ok((result, latency))
}

/// `--bare`: the lockstep alone, reported as a run in which nothing happened.
fn bare(
    args: &Args,
    world: &World,
    transport: &mut ShmTransport,
) -> Result<RunResult, Box<dyn Error>> {
    let stop = protocol::signals::stop_on_signals(protocol::signals::Interrupt::Wake);
    let run = world::bare::run(transport, world.robot_count(), args.max_ticks, stop)?;
    Ok(RunResult {
        transport: world::session::Transport::name(transport).to_string(),
        scenario: world.scenario().name.clone(),
        variant: args.variant.clone(),
        seed: args.seed,
        robots: world.robot_count() as u32,
        ticks: run.ticks,
        max_ticks: args.max_ticks,
        completed: false,
        completion_tick: None,
        connected_completion_tick: None,
        first_target_tick: None,
        robots_in_chain: 0,
        failed_robots: run.lost,
        failed_in_chain: Vec::new(),
        faults: Vec::new(),
        command_issues: Default::default(),
        interrupted: run.ticks < args.max_ticks,
        digest: String::new(),
        wall_s: run.wall_s,
        ticks_per_s: run.ticks as f64 / run.wall_s.max(1e-9),
    })
}

fn load_scenario(args: &Args) -> Result<Scenario, Box<dyn Error>> {
    let mut overrides = Vec::new();
    if let Some(n) = args.robots {
        overrides.push(format!("robots.count={n}"));
    }
    overrides.extend(args.overrides.iter().cloned());
    // `-` is standard input, read with the same size limit as a file.
    Ok(Scenario::load_or_default(
        args.scenario.as_deref(),
        &overrides,
    )?)
}

fn report(
    args: &Args,
    result: &RunResult,
    latency: Option<&LatencySummary>,
) -> Result<(), Box<dyn Error>> {
    if let (Some(path), Some(l)) = (&args.latency_json, latency) {
        protocol::args::write_atomic(path, (serde_json::to_string_pretty(l)? + "\n").as_bytes())?;
    }
    if let (true, Some(l)) = (args.events, latency) {
        // Before the result: the launcher stops reading once it has the result.
        progress::emit("latency", l);
    }
    if let Some(path) = &args.json {
        protocol::args::write_atomic(
            path,
            (serde_json::to_string_pretty(result)? + "\n").as_bytes(),
        )?;
    }
    if args.events {
        progress::emit("result", result);
    } else if args.bare {
        println!(
            "lockstep alone (--bare) for {} ticks ({} robots, {} agents lost): {:.0} ticks/s",
            result.ticks, result.robots, result.failed_robots, result.ticks_per_s
        );
    } else {
        println!(
            "{} after {} ticks ({} robots, seed {}): digest {}, {:.0} ticks/s",
            if result.completed {
                "completed"
            } else {
                "not completed"
            },
            result.ticks,
            result.robots,
            result.seed,
            result.digest,
            result.ticks_per_s
        );
    }
    Ok(())
}

fn fail(e: &dyn Error) -> ExitCode {
    eprintln!("world: error: {e}");
    ExitCode::from(2)
}

/// When the launcher started us, its death is ours: an orderly stop, so that the agents are
/// told and the run's files removed ([`protocol::launcher`]).
fn die_with_launcher() {
    protocol::launcher::watch_launcher(protocol::signals::request_stop);
}
