//! `robot-agent --run RUN --robot ID`: one robot's controller in its own process. It joins the
//! run's world, then answers one sensor frame per tick with a command (see
//! `robot_agent::agent`). A user's agent is the same few lines with its own controller.
//!
//! Its command line says which run and robot it is, and which of its built-in controllers
//! answers; everything the controller is made from comes from the world at the join: the
//! controller parameters and, for a Lua controller, the run's Lua settings
//! (`protocol::lua::LuaSettings`), both in the run's control block. The Lua engine is the
//! program's own: `robot-agent` links Lua 5.3, `robot-agent-luajit` LuaJIT.

use std::io::Read;
use std::process::ExitCode;

use clap::Parser;
use protocol::agent::ControllerKind;
use protocol::lua::{self, LuaSettings};
use robot_agent::agent::{self, AgentArgs};
use robot_agent::lua::{LuaConfig, LuaRobot};
use robot_agent::{ChainFormation, NullController};

/// A Lua controller's step allocates and frees a few hundred small objects; mimalloc serves
/// them in about a third of glibc malloc's instructions (docs/performance.md, "Lua controllers").
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser, Debug)]
#[command(
    name = "robot-agent",
    version,
    about = "One robot's controller, as its own process"
)]
struct Cli {
    #[command(flatten)]
    agent: AgentArgs,
    /// What answers the frames: `null` does nothing (the IPC floor of `launch bench`), `lua`
    /// runs the script of the run's Lua settings, which the world hands over at the join.
    #[arg(long, value_enum, default_value_t = ControllerKind::Chain)]
    controller: ControllerKind,
    /// Only load each Lua program as the controller of its first robot and run its `init`,
    /// then exit: 0 when all load, 2 with the reason on stderr when one does not (the
    /// launcher's check before a run on this program's engine). The run's Lua settings come
    /// on standard input, as the record the control block would hold.
    #[arg(long)]
    lua_check: bool,
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.lua_check {
        return check();
    }
    agent::run_with(&cli.agent, |setup, resume| match cli.controller {
        ControllerKind::Chain => agent::boxed::<ChainFormation>(setup, resume),
        ControllerKind::Null => agent::boxed::<NullController>(setup, resume),
        ControllerKind::Lua => agent::boxed::<LuaRobot>(setup, resume),
    })
}

/// The Lua settings on standard input: at most the longest record, checked as the control
/// block's are.
fn settings_from_stdin() -> Result<LuaSettings, String> {
    let mut record = Vec::new();
    std::io::stdin()
        .take(lua::MAX_ENCODED_BYTES as u64 + 1)
        .read_to_end(&mut record)
        .map_err(|e| format!("--lua-check: cannot read the Lua settings on standard input: {e}"))?;
    LuaSettings::decode(&record)
        .map_err(|e| format!("--lua-check: the Lua settings on standard input: {e}"))
}

/// `--lua-check`: each program of the settings loaded once, as its first robot.
fn check() -> ExitCode {
    let loaded = settings_from_stdin().and_then(|settings| {
        // No signal handler is installed in a check: SIGINT and SIGTERM end it at once.
        let never = std::sync::atomic::AtomicBool::new(false);
        for robot in settings.first_robots() {
            let mut cfg = LuaConfig::from_settings(&settings, robot)?;
            // The agent cannot know the run's scenario here: every device has its table.
            cfg.rig = protocol::devices::Rig::every_device();
            robot_agent::lua::check(&cfg, &never).map_err(|e| {
                format!(
                    "the Lua controller of robot {robot} ({}) does not load: {e}",
                    cfg.script.display()
                )
            })?;
        }
        Ok(())
    });
    match loaded {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(2)
        }
    }
}
