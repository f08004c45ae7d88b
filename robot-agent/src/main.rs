//! `robot-agent --run RUN --robot ID`: one robot's controller in its own process. It joins the
//! run's world, then answers one sensor frame per tick with a command (see
//! `robot_agent::agent`). A user's agent is the same few lines with its own controller.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser};
use protocol::agent::{ControllerKind, LuaEngine, flag_value};
use robot_agent::agent::{self, AgentArgs};
use robot_agent::lua::{LuaConfig, LuaRobot};
use robot_agent::{ChainFormation, ControllerError, NullController};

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
    /// runs the script `--lua-script` names.
    #[arg(long, value_enum, default_value_t = ControllerKind::Chain)]
    controller: ControllerKind,
    #[command(flatten)]
    lua: LuaArgs,
}

/// The script of `--controller lua` and what ARGoS gives it; the launcher passes the values
/// of the scenario's `[lua]` table.
#[derive(Args, Debug)]
struct LuaArgs {
    /// The controller script.
    #[arg(long, value_name = "PATH")]
    lua_script: Option<PathBuf>,
    /// The folder `dofile` and `require` resolve relative paths against (the script's folder
    /// by default).
    #[arg(long, value_name = "DIR")]
    lua_work_dir: Option<PathBuf>,
    /// `robot.id` is this prefix followed by the robot's number.
    #[arg(long, value_name = "PREFIX", default_value = robot_agent::lua::DEFAULT_ID_PREFIX)]
    lua_id_prefix: String,
    /// The number `robot.id` ends in, when it is not the robot's (an ARGoS file's `base_num`).
    #[arg(long, value_name = "N")]
    lua_id_number: Option<u32>,
    /// One of `robot.params` (repeatable).
    #[arg(long = "lua-param", value_name = "KEY=VALUE", value_parser = param)]
    lua_params: Vec<(String, String)>,
    /// Ticks per simulated second, for the script's `os.clock` and `os.time`.
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    lua_tick_rate: f64,
    /// The Lua engine the run asks for; a program that links another refuses the run.
    #[arg(long, value_enum, default_value_t = LuaEngine::Lua53)]
    lua_engine: LuaEngine,
    /// Only load the script as robot 1's controller and run its `init`, then exit: 0 when it
    /// loads, 2 with the reason on stderr when it does not (the launcher's check before a run
    /// on this program's engine).
    #[arg(long)]
    lua_check: bool,
    /// Capture the script's state after every step, for a run that restarts agents (the
    /// world resumes a new agent from it); without it no snapshot is taken.
    #[arg(long)]
    lua_snapshots: bool,
}

fn param(text: &str) -> Result<(String, String), String> {
    text.split_once('=')
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .ok_or_else(|| format!("{text:?}: expected KEY=VALUE"))
}

impl LuaArgs {
    /// The run's configuration, robot and seed left to the build.
    fn template(&self) -> Result<LuaConfig, ControllerError> {
        let script = self.lua_script.as_ref().ok_or_else(|| {
            ControllerError::Setup("--controller lua needs --lua-script PATH".into())
        })?;
        if self.lua_engine != robot_agent::lua::ENGINE {
            return Err(ControllerError::Setup(format!(
                "the run asks for the Lua engine {}, and this program links {}: the {} engine's \
                 agent is `{}`",
                flag_value(&self.lua_engine),
                flag_value(&robot_agent::lua::ENGINE),
                flag_value(&self.lua_engine),
                self.lua_engine.agent_program()
            )));
        }
        let mut cfg = LuaConfig::new(script, 0, 0);
        if let Some(dir) = &self.lua_work_dir {
            cfg.work_dir = dir.clone();
        }
        cfg.id_prefix = self.lua_id_prefix.clone();
        cfg.id_number = self.lua_id_number;
        cfg.params = self.lua_params.iter().cloned().collect::<BTreeMap<_, _>>();
        if !(self.lua_tick_rate.is_finite() && self.lua_tick_rate > 0.0) {
            return Err(ControllerError::Setup(format!(
                "--lua-tick-rate {}: must be a positive number",
                self.lua_tick_rate
            )));
        }
        cfg.tick_rate = self.lua_tick_rate;
        Ok(cfg)
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.lua.lua_check {
        return check(&cli.lua);
    }
    agent::run_with(&cli.agent, |setup, resume| match cli.controller {
        ControllerKind::Chain => agent::boxed::<ChainFormation>(setup, resume),
        ControllerKind::Null => agent::boxed::<NullController>(setup, resume),
        ControllerKind::Lua => {
            let template = cli.lua.template()?;
            let robot = LuaRobot::build(
                &template,
                setup,
                resume.map(|r| r.snapshot),
                cli.lua.lua_snapshots,
            )?;
            Ok(Box::new(robot))
        }
    })
}

/// `--lua-check`.
fn check(lua: &LuaArgs) -> ExitCode {
    let loaded = match lua.template() {
        // The agent cannot know the run's scenario here: every device has its table.
        Ok(t) => {
            // No signal handler is installed in a check: SIGINT and SIGTERM end it at once.
            let never = std::sync::atomic::AtomicBool::new(false);
            let mut cfg = t.for_robot(1, 0);
            cfg.rig = protocol::devices::Rig::every_device();
            robot_agent::lua::check(&cfg, &never)
                .map(drop)
                .map_err(|e| e.to_string())
        }
        Err(e) => Err(e.to_string()),
    };
    match loaded {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(2)
        }
    }
}
