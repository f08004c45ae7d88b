//! `robot-agent --run RUN --robot ID`: one robot's controller in its own process. It joins the
//! run's world, then answers one sensor frame per tick with a command (see
//! `robot_agent::agent`). A user's agent is the same few lines with its own controller.

use std::process::ExitCode;

use clap::Parser;
use protocol::agent::ControllerKind;
use robot_agent::agent::{self, AgentArgs};
use robot_agent::{ChainFormation, NullController};

#[derive(Parser, Debug)]
#[command(
    name = "robot-agent",
    version,
    about = "One robot's controller, as its own process"
)]
struct Args {
    #[command(flatten)]
    agent: AgentArgs,
    /// What answers the frames: `null` does nothing (the IPC floor of `launch bench`).
    #[arg(long, value_enum, default_value_t = ControllerKind::Chain)]
    controller: ControllerKind,
}

fn main() -> ExitCode {
    let args = Args::parse();
    agent::run_with(&args.agent, |setup, resume| match args.controller {
        ControllerKind::Chain => agent::boxed::<ChainFormation>(setup, resume),
        ControllerKind::Null => agent::boxed::<NullController>(setup, resume),
    })
}
