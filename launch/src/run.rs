//! `launch run`: one experiment, printed as a summary and optionally written as JSON.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::{Args, ValueEnum};
use world::session::{self, RunResult, Unobserved};

use crate::cli::ScenarioArgs;
use crate::inproc::InprocTransport;
use crate::summary;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportKind {
    /// Every controller in this process (the oracle).
    Inproc,
    /// A world server and one robot-agent process per robot over iceoryx2 shared memory.
    Shm,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Run seed: placement and every controller's random stream derive from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = TransportKind::Shm)]
    pub transport: TransportKind,
    /// Write the result as one JSON object.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub faults: crate::faults::FaultArgs,
    #[command(flatten)]
    pub trace: crate::trace_cmd::TraceArgs,
    #[command(flatten)]
    pub shm: crate::shm::ShmArgs,
    #[command(flatten)]
    pub agents: crate::cli::AgentBinArgs,
    #[command(flatten)]
    pub latency: crate::latency_report::LatencyArgs,
}

/// Every file the run will write, checked before it starts: a result is never lost to a
/// folder that does not exist at the end of a long run.
fn check_outputs(args: &RunArgs) -> Result<(), String> {
    use protocol::args::{check_output_dir, check_output_file};
    if let Some(p) = &args.json {
        check_output_file("--json", p)?;
    }
    if let Some(p) = &args.trace.trace {
        check_output_file("--trace", p)?;
    }
    if args.transport == TransportKind::Shm && args.latency.enabled() {
        if let Some(d) = &args.latency.latency_out {
            check_output_dir("--latency-out", d)?;
        } else if let Some(out) = crate::latency_report::outputs(None, args.json.as_deref()) {
            for p in [&out.json, &out.csv, &out.svg] {
                check_output_file("--json (the latency files beside it)", p)?;
            }
        }
    }
    Ok(())
}

pub fn main(args: RunArgs) -> Result<ExitCode, Box<dyn std::error::Error>> {
    check_outputs(&args)?;
    args.agents
        .check_transport(args.transport == TransportKind::Shm)?;
    let mut latency = None;
    let result = match args.transport {
        TransportKind::Inproc => crate::faults::run_inproc(
            &args.scenario,
            args.seed,
            &args.faults,
            args.trace.options().as_ref(),
            crate::signals::stop_on_signals(),
        )?,
        TransportKind::Shm => {
            // The world checks the schedule too; checked here, a typo is named before any
            // process starts.
            args.faults
                .schedule(args.scenario.scenario()?.robots.count)?;
            let mut options = args.shm.options()?;
            options.agents = args.agents.clone();
            options.world_args = args.faults.to_args();
            options.world_args.extend(args.trace.to_args());
            options.latency = args.latency.enabled();
            let (result, l) = crate::shm::run_shm_measured(
                &args.scenario,
                args.seed,
                &options,
                crate::signals::stop_on_signals(),
            )?;
            latency = l;
            result
        }
    };
    summary::print(&result);
    if let Some(path) = &args.json {
        summary::write_json(path, &result)?;
    }
    if let Some(l) = &latency {
        print!("{}", crate::latency_report::table(l));
        let out = crate::latency_report::outputs(
            args.latency.latency_out.as_deref(),
            args.json.as_deref(),
        );
        if let Some(out) = out {
            crate::latency_report::write_all(l, &out)?;
            println!(
                "latency written to {}, {} and {}",
                out.json.display(),
                out.csv.display(),
                out.svg.display()
            );
        }
    }
    if result.interrupted {
        return Ok(crate::signals::interrupted_exit_code());
    }
    Ok(ExitCode::SUCCESS)
}

/// One in-process run. Shared by `run` and `batch`.
pub fn run_inproc(
    args: &ScenarioArgs,
    seed: u64,
    stop: &AtomicBool,
) -> Result<RunResult, Box<dyn std::error::Error>> {
    run_inproc_through(args, &args.scenario()?, seed, stop, |t| t).map(|(r, _)| r)
}

/// One in-process run of `scenario` through `wrap(controllers)`, which is handed back (the
/// bench wraps them in a timer).
pub fn run_inproc_through<T: session::Transport>(
    args: &ScenarioArgs,
    scenario: &world::Scenario,
    seed: u64,
    stop: &AtomicBool,
    wrap: impl FnOnce(InprocTransport) -> T,
) -> Result<(RunResult, T), Box<dyn std::error::Error>> {
    let mut world = args.world(scenario, seed)?;
    let mut transport = wrap(InprocTransport::new(
        world.robot_count() as u32,
        &scenario.controller,
        seed,
    ));
    let config = args.session_config(seed);
    let result = session::run(
        &mut world,
        &mut transport,
        &config,
        args.variant.name(),
        &mut Unobserved,
        stop,
    )?;
    Ok((result, transport))
}
