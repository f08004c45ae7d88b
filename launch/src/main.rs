//! `launch`: runs chain-formation experiments, in one process or as a world server with one
//! process per robot, and turns batches of runs into the study's statistics.

mod agent_flags;
mod argos;
mod batch;
mod bench;
mod binaries;
mod cli;
mod conformance;
mod faults;
mod host;
mod hosts_keys;
mod latency_report;
mod report;
mod run;
mod runner;
mod scenario_flags;
mod signals;
mod soak;
mod stats;
mod summary;
mod trace_cmd;

use std::process::ExitCode;

use clap::Parser;

/// Lua states allocate and free a few hundred small objects per robot step; mimalloc serves
/// them in about a third of glibc malloc's instructions (docs/performance.md, "Lua controllers").
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    protocol::logging::init_stderr("info");
    let outcome = match cli.command {
        cli::Command::Run(args) => run::main(args),
        cli::Command::Host(args) => host::main(args),
        cli::Command::HostsKeys(args) => hosts_keys::main(args),
        cli::Command::Spec(args) => run::print_spec(args),
        cli::Command::Soak(args) => soak::main(args),
        cli::Command::Snapshot(args) => protocol::args::check_output_file("--out", &args.out)
            .map_err(Into::into)
            .and_then(|()| trace_cmd::snapshot(args)),
        cli::Command::Replay(args) => protocol::args::check_output_file("--out", &args.out)
            .map_err(Into::into)
            .and_then(|()| trace_cmd::replay(args)),
        cli::Command::Batch(args) => batch::main(args),
        cli::Command::Report(args) => report::main(args),
        cli::Command::Bench(args) => bench::main(args),
        cli::Command::Conformance(args) => Ok(conformance::main(args)),
        cli::Command::ImportArgos(args) => argos::main(args),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("launch: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
