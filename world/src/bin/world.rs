//! `world --run RUN < SPEC`: the world server of a distributed run. It reads the run's spec
//! (`world::run::RunSpec`, JSON) on standard input, owns the ground truth, creates every
//! service of the run, waits for one robot-agent per robot, then drives the lockstep (see
//! `world::server`). Started by `launch run`, or by hand (`launch spec ... | world --run RUN`,
//! as `launch/scripts/run-50-agents.sh` does).

use std::error::Error;
use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use world::World;
use world::run::latency::LatencySummary;
use world::run::result::RunResult;
use world::run::{RunSpec, TransportKind};
use world::server::hosts::HostsTransport;
use world::server::progress::{Progress, Sink};
use world::server::{FaultyShm, ServerOptions, ShmTransport, WorldEvent, cleanup, raise_fd_limit};

/// Only what a spec cannot carry: the run id names every process, service and file of the
/// run (the leftover checks find them by it), and whether a launcher reads the output.
#[derive(Parser, Debug)]
#[command(
    name = "world",
    version,
    about = "World server of a distributed chain-formation run; reads its run spec (JSON, as \
             `launch spec` writes it) on standard input"
)]
struct Args {
    /// Run id: every service and shared-memory file of the run is named with it.
    #[arg(long)]
    run: String,
    /// Machine-readable events on stdout, one JSON object a line
    /// (`world::server::WorldEvent`), for the launcher; otherwise progress on stderr and the
    /// result as a line of text.
    #[arg(long, hide = true)]
    events: bool,
    /// Only clean up what dead processes of the run left, then exit: the cleanup child of
    /// `world::server::cleanup` (0 clean, 3 processes of the run still live, 1 failed).
    #[arg(long, hide = true)]
    clean: bool,
    /// With `--clean`: what dead runs of any id left too.
    #[arg(long, hide = true, requires = "clean")]
    clean_dead_runs: bool,
    /// With `--clean`: wait a moment for the nodes of agents still leaving.
    #[arg(long, hide = true, requires = "clean")]
    clean_await: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    protocol::logging::init_stderr("warn");
    if args.clean {
        return cleanup::clean_here(&args.run, args.clean_dead_runs, args.clean_await);
    }
    let spec = match read_spec() {
        Ok(spec) => spec,
        Err(e) => {
            eprintln!("world: error: {e}");
            return ExitCode::from(2);
        }
    };
    // The result goes out first (`serve` reports it before it lets go of the run's
    // services); the cleanup, which reads files any agent could write, comes after.
    let served = serve(&args, &spec);
    clean_up(&args.run);
    match served {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("world: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The spec on standard input, read and checked before anything is created.
fn read_spec() -> Result<RunSpec, Box<dyn Error>> {
    let stdin = std::io::stdin();
    if stdin.is_terminal() {
        return Err(
            "the run spec comes on standard input (`launch spec [FLAGS] | world --run \
                    RUN`), not from a terminal"
                .into(),
        );
    }
    Ok(RunSpec::read(stdin.lock(), "standard input")?)
}

/// Whatever happened, removes what this run's dead processes left (ours included), waiting a
/// moment for agents still leaving, in a cleanup child (`world::server::cleanup`). After a
/// launcher's death no one else cleans up.
fn clean_up(run: &str) {
    match cleanup::clean_isolated(run, false, true) {
        Ok(_) => {}
        Err(e) => tracing::warn!("cleanup of run {run}: {e}"),
    }
}

/// Runs the world of `spec` and reports its result (before the run's services are let go:
/// dropping a port reads shared memory that agents can write).
fn serve(args: &Args, spec: &RunSpec) -> Result<(), Box<dyn Error>> {
    let stop = protocol::ipc::signals::stop_on_signals(protocol::ipc::signals::Interrupt::Wake);
    die_with_launcher();
    if let Some(t) = &spec.trace {
        // The world records, since it holds the world: checked before the run, so that a
        // result is never lost to a folder that does not exist.
        protocol::args::check_output_file("--trace", &t.path)?;
    }
    let transport = if spec.hosts.is_some() {
        TransportKind::Hosts
    } else {
        TransportKind::Shm
    };
    transport.check_robots(spec.scenario.robots.count)?;
    // Across hosts the agents' files are their bridges'; the world holds a link per host.
    let local = spec.hosts.is_none().then_some(spec.scenario.robots.count);
    raise_fd_limit(local.unwrap_or(0))?;
    let mut world = World::new(&spec.scenario, spec.seed)?;
    world.set_threads(spec.world_threads)?;
    if let Some(plan) = &spec.hosts {
        return serve_hosts(args, spec, plan, &mut world, stop);
    }
    let robots = world.robot_count() as u32;
    let transport = ShmTransport::create(
        &args.run,
        robots,
        spec.seed,
        &spec.scenario.controller,
        &spec.scenario.rigs(),
        spec.lua_settings().as_ref(),
        ServerOptions::of(spec),
    )?;
    if stop.load(Ordering::Relaxed) {
        // Stopped (or orphaned) while the services were created: no agent has joined yet.
        return Err("stopped before the run started".into());
    }
    let mut transport = FaultyShm::new(transport, spec.faults.clone(), spec.seed, args.events);
    if args.events {
        WorldEvent::Ready {
            pid: std::process::id(),
        }
        .emit();
    }
    transport.inner_mut().await_agents(stop)?;
    if args.events {
        WorldEvent::Running.emit();
    }
    if spec.latency {
        transport.inner_mut().enable_latency();
    }
    let result = if spec.lockstep.bare {
        bare(spec, &world, transport.inner_mut(), stop)?
    } else {
        let sink = if args.events {
            Sink::Events
        } else {
            Sink::Stderr
        };
        world::run::trace::run_session(
            spec.trace.as_ref(),
            &mut world,
            &mut transport,
            &spec.session(),
            &mut Progress::new(sink),
            stop,
        )?
    };
    let latency = transport.inner_mut().latency_summary();
    report(args, spec, result, latency);
    transport.finish();
    Ok(())
}

/// A run whose agents are on other hosts, behind their bridges (`world::server::hosts`).
fn serve_hosts(
    args: &Args,
    spec: &RunSpec,
    plan: &world::run::hosts::HostsPlan,
    world: &mut World,
    stop: &AtomicBool,
) -> Result<(), Box<dyn Error>> {
    let mut transport = HostsTransport::create(&args.run, spec, plan)?;
    if args.events {
        WorldEvent::Ready {
            pid: std::process::id(),
        }
        .emit();
    }
    transport.await_hosts(stop)?;
    let sink = if args.events {
        Sink::Events
    } else {
        Sink::Stderr
    };
    let result = world::run::trace::run_session(
        spec.trace.as_ref(),
        world,
        &mut transport,
        &spec.session(),
        &mut Progress::new(sink),
        stop,
    )?;
    let latency = spec.latency.then(|| transport.latency_summary());
    report(args, spec, result, latency);
    transport.finish();
    Ok(())
}

/// The lockstep alone, reported as a run in which nothing happened.
fn bare(
    spec: &RunSpec,
    world: &World,
    transport: &mut ShmTransport,
    stop: &AtomicBool,
) -> Result<RunResult, Box<dyn Error>> {
    let run = world::run::bare::run(transport, world.robot_count(), spec.max_ticks, stop)?;
    Ok(RunResult {
        transport: world::run::transport::Transport::name(transport).to_string(),
        scenario: world.scenario().name.clone(),
        variant: spec.variant.name().to_string(),
        seed: spec.seed,
        robots: world.robot_count() as u32,
        ticks: run.ticks,
        max_ticks: spec.max_ticks,
        experiment: world.scenario().experiment,
        completed: false,
        completion_tick: None,
        connected_completion_tick: None,
        first_target_tick: None,
        robots_in_chain: 0,
        failed_robots: run.lost,
        failed_in_chain: Vec::new(),
        outages: Vec::new(),
        faults: Vec::new(),
        command_issues: Default::default(),
        network_issues: None,
        interrupted: run.ticks < spec.max_ticks,
        all_failed_tick: None,
        digest: String::new(),
        loop_functions: None,
        wall_s: run.wall_s,
        ticks_per_s: run.ticks as f64 / run.wall_s.max(1e-9),
    })
}

fn report(args: &Args, spec: &RunSpec, result: RunResult, latency: Option<LatencySummary>) {
    if args.events {
        if let Some(l) = latency {
            // Before the result: the launcher stops reading once it has the result.
            WorldEvent::Latency(Box::new(l)).emit();
        }
        WorldEvent::Result(Box::new(result)).emit();
    } else if spec.lockstep.bare {
        println!(
            "lockstep alone (bare) for {} ticks ({} robots, {} agents lost): {:.0} ticks/s",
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
}

/// When the launcher started us, its death is ours: an orderly stop, so that the agents are
/// told and the run's files removed ([`protocol::ipc::launcher`]).
fn die_with_launcher() {
    protocol::ipc::launcher::watch_launcher(protocol::ipc::signals::request_stop);
}
