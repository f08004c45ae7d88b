//! A run of a spec in this process: the controllers the spec asks for (the chain controller
//! or its Lua script) in the one in-process runner ([`robot_agent::inproc`]), the oracle, with
//! the spec's fault schedule.

use std::sync::atomic::AtomicBool;

use protocol::agent::{ControllerKind, flag_value};
use robot_agent::ChainFormation;
use robot_agent::inproc::{InprocTransport, RustSwarm, Swarm, attach_details};
use robot_agent::lua::LuaSwarm;
use world::World;
use world::run::latency::TimedTransport;
use world::run::session::Unobserved;
use world::run::trace::run_session;
use world::run::{AgentKind, RunSpec};

use super::Outcome;

/// One in-process run of `spec`; with `spec.latency`, the exchanges are timed from outside
/// ([`TimedTransport`]).
pub fn run(spec: &RunSpec, stop: &AtomicBool) -> Result<Outcome, Box<dyn std::error::Error>> {
    match &spec.agents.kind {
        AgentKind::Builtin(ControllerKind::Chain | ControllerKind::Lua) => {}
        AgentKind::Builtin(other) => {
            return Err(format!(
                "the {} controller runs in agent processes only: use --transport shm",
                flag_value(other)
            )
            .into());
        }
        AgentKind::Program { path, .. } => {
            return Err(format!(
                "--agent-bin {}: agent programs run only in distributed runs (--transport shm); \
                 in process, only the chain controller and Lua scripts run (docs/controllers.md)",
                path.display()
            )
            .into());
        }
    }
    if !spec.agents.misbehave.is_empty() || spec.lockstep.bare {
        return Err("--misbehave and --bare need agent processes: use --transport shm".into());
    }
    let scenario = &spec.scenario;
    let mut world = World::new(scenario, spec.seed)?;
    world.set_threads(spec.world_threads)?;
    let robots = world.robot_count() as u32;
    let swarm: Box<dyn Swarm> = match spec.lua_settings() {
        Some(settings) => Box::new(LuaSwarm::of_robots(
            (1..=robots)
                .map(|robot| super::lua_config(spec, &settings, robot))
                .collect::<Result<_, _>>()?,
            lua_threads(),
            spec.faults.respawn,
            spec.faults.deadline,
        )),
        None => {
            let mut swarm = RustSwarm::<ChainFormation>::with_rigs(
                &scenario.controller,
                scenario.rigs(),
                spec.seed,
            )?;
            // The controllers step on as many threads as the world senses on: the two take
            // turns in the lockstep, so each has the cores while the other waits.
            swarm.set_threads(world.threads())?;
            Box::new(swarm)
        }
    };
    let runner = InprocTransport::new(swarm, spec.faults.clone(), spec.seed, stop);
    let session = spec.session();
    let trace = spec.trace.as_ref();
    if spec.latency {
        let mut timed = TimedTransport::new(runner, robots as usize);
        let mut result = run_session(
            trace,
            &mut world,
            &mut timed,
            &session,
            &mut Unobserved,
            stop,
        )?;
        let latency = Some(timed.recorder().summary());
        let (mut runner, _) = timed.into_parts();
        attach_details(&mut result, runner.take_details());
        Ok(Outcome { result, latency })
    } else {
        let mut runner = runner;
        let mut result = run_session(
            trace,
            &mut world,
            &mut runner,
            &session,
            &mut Unobserved,
            stop,
        )?;
        attach_details(&mut result, runner.take_details());
        Ok(Outcome {
            result,
            latency: None,
        })
    }
}

/// Worker threads for a swarm of Lua states: one per core (the world waits while they step).
fn lua_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
