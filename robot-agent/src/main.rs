//! `robot-agent --run RUN --robot ID`: one robot's controller in its own process. It joins the
//! run's world, then answers one sensor frame per tick with a command (see `agent`).

mod agent;

use std::process::ExitCode;
use std::time::Duration;

use agent::{Agent, AgentOptions, Brain};
use clap::Parser;
use protocol::agent::{ControllerKind, Misbehave, Scheduling};

#[derive(Parser, Debug)]
#[command(
    name = "robot-agent",
    version,
    about = "One robot's controller, as its own process"
)]
struct Args {
    /// The run to join (the world's `--run`).
    #[arg(long)]
    run: String,
    /// This agent's robot id, 1..=N.
    #[arg(long)]
    robot: u32,
    /// Seconds to wait for the world to appear and accept the join (more than 0, at most a
    /// day).
    #[arg(long, value_name = "SECS", default_value = "10",
          value_parser = protocol::args::positive_seconds)]
    connect_timeout: Duration,
    /// What answers the frames: `null` does nothing (the IPC floor of `launch bench`).
    #[arg(long, value_enum, default_value_t = ControllerKind::Chain)]
    controller: ControllerKind,
    /// Send bad commands on purpose (for tests of the world's input checks).
    #[arg(long, value_enum, hide = true)]
    misbehave: Option<Misbehave>,
    /// Linux scheduling class of this agent. `batch` (the default) never preempts the world
    /// when the world wakes it: the world wakes the first agents while it still senses the
    /// others, and an agent that took the world's core would hold up every other agent.
    #[arg(long, value_enum, default_value_t = Scheduling::Batch)]
    scheduling: Scheduling,
    /// Announce another protocol version at join (for the refusal test).
    #[arg(long, hide = true, default_value_t = protocol::PROTOCOL_VERSION)]
    protocol_version: u32,
}

/// Moves this process to SCHED_BATCH (no privilege needed); on failure it stays as it was.
fn be_batch() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscall on this process with a parameter we own.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_BATCH, &param) } != 0 {
        tracing::warn!(
            "cannot switch to SCHED_BATCH: {}",
            std::io::Error::last_os_error()
        );
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    protocol::logging::init_stderr("warn");
    match run(&args) {
        Ok(agent::Ending::Finished) | Ok(agent::Ending::Stopped) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("robot-agent {}: error: {e}", args.robot);
            ExitCode::from(match e {
                agent::AgentError::WorldGone(_) | agent::AgentError::WorldAborted(_) => 1,
                _ => 2,
            })
        }
    }
}

fn run(args: &Args) -> Result<agent::Ending, agent::AgentError> {
    // When the launcher started us, its death is ours, so that no agent outlives a crashed
    // launcher: the agent leaves at its next wake-up, as on SIGTERM. A world started by hand
    // is watched through the control block's lock instead.
    protocol::launcher::watch_launcher(protocol::signals::request_stop);
    // SIGINT or SIGTERM: the agent leaves cleanly at its next wake-up.
    let stop = protocol::signals::stop_on_signals(protocol::signals::Interrupt::Wake);
    if args.scheduling == Scheduling::Batch {
        be_batch();
    }
    let options = AgentOptions {
        run: args.run.clone(),
        robot: args.robot,
        protocol_version: args.protocol_version,
        connect_timeout: args.connect_timeout,
    };
    let agent = Agent::join(&options, stop)?;
    let mut brain = Brain::new(args.robot, args.controller, agent.welcome(), args.misbehave)?;
    agent.serve(&mut brain, stop)
}
