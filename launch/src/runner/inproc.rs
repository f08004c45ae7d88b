//! A run in this process: the world and every controller, called in robot-id order (the
//! oracle), with the spec's fault schedule injected as a distributed run injects it.
//!
//! The schedule's meaning is documented once, in [`world::run::faults`].

use std::sync::atomic::AtomicBool;

use protocol::agent::{ControllerKind, flag_value};
use protocol::{Command, ControllerParams, SensorFrame};
use robot_agent::lua::LuaSwarm;
use robot_agent::lua::swarm::{Failure, StepError};
use world::World;
use world::run::faults::{FaultAction, FaultInjector, FaultSchedule};
use world::run::latency::TimedTransport;
use world::run::result::{FaultRecord, LossCause};
use world::run::session::Unobserved;
use world::run::trace::run_session;
use world::run::transport::{RobotLoss, Transport, TransportError};
use world::run::{AgentKind, RunSpec};

use super::{Detail, Outcome};
use crate::inproc::InprocTransport;

/// What answers the frames in process.
pub enum Controllers {
    /// The chain controller, every robot in turn.
    Chain(InprocTransport),
    /// A Lua script, every robot's state on the worker threads that own them.
    Lua(LuaSwarm),
}

/// The in-process transport with a fault schedule: what a distributed run with the same
/// schedule must equal.
///
/// - a kill fails the robot at its tick (cause `killed`); with `--respawn` the controller is
///   replaced by one restored from its own snapshot (the last committed tick's, as in a
///   distributed run) and the robot carries on;
/// - a hang fails the robot as unresponsive at its tick when its predicted outcome says so
///   ([`world::run::faults::Hang::fails`]), and changes nothing otherwise;
/// - `--kill-world` ends the run with an error at its tick;
/// - a controller that fails (a Lua script's error, its instruction budget, a snapshot it
///   cannot take, a respawn it cannot restore) fails its robot at that tick as a dead agent
///   (`died`), with the controller's words as the fault's detail, as a distributed run's
///   agent would print them;
/// - a Lua call that does not return within the deadline fails its robot at that tick as
///   unresponsive, as the world fails an agent that does not answer (the swarm's watchdog);
/// - a stop (a signal) while such a call is under way ends the run as interrupted after the
///   last tick computed.
pub struct FaultyInproc<'s> {
    inner: Controllers,
    stop: &'s AtomicBool,
    injector: FaultInjector,
    params: ControllerParams,
    notes: Vec<FaultRecord>,
    details: Vec<Detail>,
    world_killed: Option<u64>,
}

impl<'s> FaultyInproc<'s> {
    pub fn new(
        inner: Controllers,
        schedule: FaultSchedule,
        seed: u64,
        robots: u32,
        params: &ControllerParams,
        stop: &'s AtomicBool,
    ) -> FaultyInproc<'s> {
        FaultyInproc {
            inner,
            stop,
            injector: FaultInjector::new(schedule, seed, robots),
            params: *params,
            notes: Vec::new(),
            details: Vec::new(),
            world_killed: None,
        }
    }

    /// What the controllers said as their robots failed.
    pub fn take_details(&mut self) -> Vec<Detail> {
        std::mem::take(&mut self.details)
    }

    /// A robot lost to its controller: no more faults strike it (the chaos draw depends on
    /// who is live, as in a distributed run, whose injector hears of every loss).
    fn died(&mut self, robot: u32, error: impl ToString) -> RobotLoss {
        self.lost(robot, LossCause::Died, error)
    }

    fn lost(&mut self, robot: u32, cause: LossCause, error: impl ToString) -> RobotLoss {
        self.injector.note_lost(robot);
        self.details.push(Detail {
            robot,
            text: error.to_string(),
        });
        RobotLoss {
            robot,
            cause,
            detection_ms: None,
        }
    }

    /// A Lua robot's failure as the loss an agent's would be.
    fn failed(&mut self, robot: u32, failure: Failure) -> RobotLoss {
        match failure {
            Failure::Controller(e) => self.died(robot, e),
            Failure::Unanswered(why) => self.lost(robot, LossCause::Unresponsive, why),
        }
    }
}

impl Transport for FaultyInproc<'_> {
    fn name(&self) -> &'static str {
        "inproc"
    }

    fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
        let mut losses = Vec::new();
        for action in self.injector.at_tick(tick) {
            match action {
                FaultAction::KillWorld => self.world_killed = Some(tick),
                FaultAction::Kill {
                    robot,
                    respawn: false,
                    ..
                } => losses.push(RobotLoss {
                    robot,
                    cause: LossCause::Killed,
                    detection_ms: None,
                }),
                FaultAction::Kill {
                    robot,
                    respawn: true,
                    ..
                } => {
                    let restored = match &mut self.inner {
                        Controllers::Chain(c) => {
                            c.respawn(robot, &self.params);
                            Ok(())
                        }
                        Controllers::Lua(swarm) => swarm.respawn(robot, self.stop),
                    };
                    match restored {
                        Ok(()) => self.notes.push(FaultRecord {
                            tick,
                            robot,
                            kind: LossCause::Respawned,
                            detection_ms: None,
                            detail: None,
                        }),
                        Err(failure) => {
                            let loss = self.failed(robot, failure);
                            losses.push(loss);
                        }
                    }
                }
                FaultAction::Stop {
                    robot, fails: true, ..
                } => losses.push(RobotLoss {
                    robot,
                    cause: LossCause::Unresponsive,
                    detection_ms: None,
                }),
                FaultAction::Stop { fails: false, .. } | FaultAction::Continue { .. } => {}
            }
        }
        losses
    }

    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        if let Some(t) = self.world_killed {
            return Err(TransportError::Failed(format!(
                "the world was killed at tick {t} (--kill-world)"
            )));
        }
        match &mut self.inner {
            Controllers::Chain(c) => c.exchange(tick, frames, live, commands),
            Controllers::Lua(swarm) => {
                let failed = swarm
                    .step(tick, frames, live, commands, self.stop)
                    .map_err(|e| match e {
                        StepError::Interrupted => TransportError::Interrupted,
                        StepError::Gone(why) => TransportError::Failed(why),
                    })?;
                Ok(failed
                    .into_iter()
                    .map(|(robot, f)| self.failed(robot, f))
                    .collect())
            }
        }
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        std::mem::take(&mut self.notes)
    }
}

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
    let inner = match super::lua_template(spec) {
        Some(template) => Controllers::Lua(LuaSwarm::new(
            &template.for_robot(0, spec.seed),
            robots,
            lua_threads(),
            spec.faults.respawn,
            spec.faults.deadline,
        )),
        None => Controllers::Chain(InprocTransport::new(
            robots,
            &scenario.controller,
            spec.seed,
        )),
    };
    let faulty = FaultyInproc::new(
        inner,
        spec.faults.clone(),
        spec.seed,
        robots,
        &scenario.controller,
        stop,
    );
    let session = spec.session();
    let trace = spec.trace.as_ref();
    if spec.latency {
        let mut timed = TimedTransport::new(faulty, robots as usize);
        let mut result = run_session(
            trace,
            &mut world,
            &mut timed,
            &session,
            &mut Unobserved,
            stop,
        )?;
        let latency = Some(timed.recorder().summary());
        let (mut faulty, _) = timed.into_parts();
        super::attach_details(&mut result, faulty.take_details());
        Ok(Outcome { result, latency })
    } else {
        let mut faulty = faulty;
        let mut result = run_session(
            trace,
            &mut world,
            &mut faulty,
            &session,
            &mut Unobserved,
            stop,
        )?;
        super::attach_details(&mut result, faulty.take_details());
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

#[cfg(test)]
mod tests {
    use super::*;
    use world::run::faults::FaultSpecs;

    static NO_STOP: AtomicBool = AtomicBool::new(false);

    fn transport(specs: FaultSpecs, robots: u32) -> FaultyInproc<'static> {
        let params = ControllerParams::default();
        let schedule = FaultSchedule::parse(&specs, robots).unwrap();
        FaultyInproc::new(
            Controllers::Chain(InprocTransport::new(robots, &params, 5)),
            schedule,
            5,
            robots,
            &params,
            &NO_STOP,
        )
    }

    #[test]
    fn kills_and_failing_hangs_are_losses_at_their_tick() {
        let mut t = transport(
            FaultSpecs {
                kills: vec!["2@3".into()],
                hangs: vec!["4@3".into(), "5@6:0.1".into(), "6@6:2.5".into()],
                resumes: vec!["4@9".into()],
                ..FaultSpecs::default()
            },
            8,
        );
        let mut seen = Vec::new();
        for tick in 1..=10 {
            for l in t.before_exchange(tick) {
                seen.push((tick, l.robot, l.cause));
            }
        }
        assert_eq!(
            seen,
            vec![
                (3, 2, LossCause::Killed),
                (3, 4, LossCause::Unresponsive),
                (6, 6, LossCause::Unresponsive),
            ]
        );
        assert!(t.fault_notes().is_empty());
    }

    #[test]
    fn respawned_kills_are_notes_not_losses() {
        let mut t = transport(
            FaultSpecs {
                kills: vec!["2@3".into(), "2@7".into()],
                respawn: true,
                ..FaultSpecs::default()
            },
            4,
        );
        for tick in 1..=10 {
            assert!(t.before_exchange(tick).is_empty());
        }
        let notes: Vec<_> = t
            .fault_notes()
            .iter()
            .map(|f| (f.tick, f.robot, f.kind))
            .collect();
        assert_eq!(
            notes,
            vec![(3, 2, LossCause::Respawned), (7, 2, LossCause::Respawned)]
        );
    }

    #[test]
    fn killing_the_world_fails_the_exchange() {
        let mut t = transport(
            FaultSpecs {
                kill_world: Some(2),
                ..FaultSpecs::default()
            },
            2,
        );
        let frames = [SensorFrame::EMPTY; 2];
        let mut commands = [Command::idle(1), Command::idle(2)];
        assert!(t.before_exchange(1).is_empty());
        assert!(t.before_exchange(2).is_empty());
        let e = t
            .exchange(2, &frames, &[true, true], &mut commands)
            .unwrap_err();
        assert!(e.to_string().contains("killed at tick 2"), "{e}");
    }
}
