//! The one runner: executes a [`RunSpec`] in this process or as a world server with one agent
//! process per robot. `launch run`, `batch`, `soak` and `bench` all run their experiments
//! through [`run`], so that a spec means the same whichever command built it.

pub mod distributed;
pub mod inproc;

use std::error::Error;
use std::sync::atomic::AtomicBool;

use protocol::agent::LuaEngine;
use protocol::lua::LuaSettings;
use world::run::latency::LatencySummary;
use world::run::result::RunResult;
use world::run::{RunSpec, TransportKind};

/// How a spec is executed: its transport, and what a distributed run is named and shows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exec {
    /// In process, or a world server and agent processes (on this host, or on the hosts of
    /// the spec's plan).
    pub transport: TransportKind,
    /// A distributed run's id, naming every service and file of the run (a fresh one when
    /// `None`).
    pub run_id: Option<String>,
    /// A distributed world's progress line on stderr, once a second.
    pub progress: bool,
}

impl Exec {
    /// `transport` with a distributed run's defaults: a fresh run id, no progress line.
    pub fn quiet(transport: TransportKind) -> Exec {
        Exec {
            transport,
            run_id: None,
            progress: false,
        }
    }
}

/// What a run gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub result: RunResult,
    /// When the spec asks for latencies.
    pub latency: Option<LatencySummary>,
}

/// Runs `spec` as `exec` says. `stop` (set by a signal handler) stops it in order after the
/// current tick, with every figure computed so far (`interrupted` in the result).
///
/// A Lua script is loaded once first, as robot 1's controller: one that does not load (a
/// syntax error, a missing file, an error in `init`) is refused before anything starts.
pub fn run(spec: &RunSpec, exec: &Exec, stop: &AtomicBool) -> Result<Outcome, Box<dyn Error>> {
    check_transport(spec, exec.transport)?;
    check_lua(spec, stop)?;
    match exec.transport {
        TransportKind::Inproc => inproc::run(spec, stop),
        TransportKind::Shm | TransportKind::Hosts => {
            distributed::run(spec, exec.run_id.as_deref(), exec.progress, stop)
        }
    }
}

/// Refuses what the transport cannot run: more robots than it holds (the run's hosts decide
/// which distributed limit is named), LuaJIT in process.
pub fn check_transport(spec: &RunSpec, transport: TransportKind) -> Result<(), String> {
    let kind = match transport {
        TransportKind::Shm if spec.hosts.is_some() => TransportKind::Hosts,
        kind => kind,
    };
    kind.check_robots(spec.scenario.robots.count)?;
    if !transport.distributed() && lua_engine(spec) == Some(LuaEngine::Luajit) {
        return Err(
            "--lua-engine luajit runs in agent processes only (--transport shm): in \
                    process, LuaJIT's compiled code would escape the instruction budget that \
                    stops an endless loop, and the launcher links Lua 5.3 (docs/controllers.md)"
                .into(),
        );
    }
    Ok(())
}

/// The engine of `spec`'s Lua script, if it has one.
fn lua_engine(spec: &RunSpec) -> Option<LuaEngine> {
    spec.scenario.lua.as_ref().map(|l| l.engine)
}

/// Loads each of `spec`'s Lua programs as the controller of its first robot, if it has any
/// (on LuaJIT, in the LuaJIT agent program): a script that does not load stops the run before
/// it starts.
fn check_lua(spec: &RunSpec, stop: &AtomicBool) -> Result<(), Box<dyn Error>> {
    let Some(settings) = spec.lua_settings() else {
        return Ok(());
    };
    if lua_engine(spec) == Some(LuaEngine::Luajit) {
        return distributed::check_lua_agent(spec);
    }
    // Each program once, as its first robot.
    for robot in settings.first_robots().into_iter().filter(|&r| r != 1) {
        let cfg = lua_config(spec, &settings, robot)?;
        robot_agent::lua::check(&cfg, stop)
            .map_err(|e| format!("the Lua controller of robot {robot} does not load: {e}"))?;
    }
    let cfg = lua_config(spec, &settings, 1)?;
    robot_agent::lua::check(&cfg, stop)
        .map_err(|e| format!("the Lua controller does not load: {e}"))?;
    Ok(())
}

/// Robot `robot`'s Lua controller in process, from its entry in the run's Lua settings
/// (`settings`, [`RunSpec::lua_settings`]: its group's program and `robot.id` number), as
/// every agent's is from its entry in the same record in the control block.
pub fn lua_config(
    spec: &RunSpec,
    settings: &LuaSettings,
    robot: u32,
) -> Result<robot_agent::lua::LuaConfig, String> {
    let mut cfg = robot_agent::lua::LuaConfig::from_settings(settings, robot)?;
    cfg.seed = spec.seed;
    cfg.rig = spec.scenario.rig_of(robot);
    cfg.report = spec.scenario.controller.report;
    Ok(cfg)
}
