//! The in-process runner (feature `inproc`): the world and every robot's controller in the
//! calling process, through the world library's lockstep loop (`world::run::session`). It is
//! the oracle a distributed run of the same controller and fault schedule must equal bit for
//! bit. `launch run --transport inproc`, `batch`, `bench` and `soak` run through it (the
//! chain controller or a Lua script), and so can a controller of your own: `launch` cannot
//! load your code, so your crate calls [`run`] (or drives [`InprocTransport`] itself).
//!
//! The controllers are a [`Swarm`]: Rust controllers ([`RustSwarm`]) or Lua scripts
//! ([`crate::lua::LuaSwarm`]). The runner injects the run's fault schedule as a distributed
//! run injects it (the schedule's meaning is documented once, in [`world::run::faults`]):
//!
//! - a kill fails the robot at its tick (cause `killed`); with `--respawn` the controller is
//!   replaced by one restored from its own snapshot (the last committed tick's, as in a
//!   distributed run) and the robot carries on;
//! - a hang fails the robot as unresponsive at its tick when its predicted outcome says so
//!   ([`world::run::faults::Hang::fails`]), and changes nothing otherwise;
//! - `--kill-world` ends the run with an error at its tick;
//! - a controller that fails (an error, a Lua script's instruction budget, a snapshot it
//!   cannot take, a respawn it cannot restore) fails its robot at that tick as a dead agent
//!   (`died`), with the controller's words as the fault's detail, as a distributed run's
//!   agent would print them;
//! - a Lua call that does not return within the deadline fails its robot at that tick as
//!   unresponsive, as the world fails an agent that does not answer (the swarm's watchdog);
//! - a stop (a signal) while such a call is under way ends the run as interrupted after the
//!   last tick computed.
//!
//! What it does not do: latency measurement from inside (the launcher times the exchanges from
//! outside), misbehaving agents and agent programs, which need processes (`launch run
//! --agent-bin`).

use std::sync::atomic::AtomicBool;

use protocol::{Command, SensorFrame};
use world::run::TransportKind;
use world::run::faults::{FaultAction, FaultInjector, FaultSchedule};
use world::run::result::{FaultRecord, LossCause, RunResult};
use world::run::session::{SessionConfig, Unobserved};
use world::run::trace::TraceOptions;
use world::run::transport::{RobotLoss, Transport, TransportError};
use world::{Scenario, World};

use crate::swarm::{Failure, StepError};
pub use crate::swarm::{RustSwarm, Swarm};
use crate::{Controller, ControllerError};

/// A swarm of controllers stepped in lockstep with the world, with a fault schedule.
pub struct InprocTransport<'s, S> {
    swarm: S,
    stop: &'s AtomicBool,
    injector: FaultInjector,
    notes: Vec<FaultRecord>,
    details: Vec<Detail>,
    world_killed: Option<u64>,
}

impl<'s, S: Swarm> InprocTransport<'s, S> {
    /// `swarm` under the fault schedule `faults` of a run seeded with `seed` (the chaos
    /// draw's); `stop` (a signal handler's flag) ends a Lua call under way.
    pub fn new(
        swarm: S,
        faults: FaultSchedule,
        seed: u64,
        stop: &'s AtomicBool,
    ) -> InprocTransport<'s, S> {
        let robots = swarm.robots();
        InprocTransport {
            swarm,
            stop,
            injector: FaultInjector::new(faults, seed, robots),
            notes: Vec::new(),
            details: Vec::new(),
            world_killed: None,
        }
    }

    /// The controllers.
    pub fn swarm(&self) -> &S {
        &self.swarm
    }

    /// What the controllers said as their robots failed, for [`attach_details`].
    pub fn take_details(&mut self) -> Vec<Detail> {
        std::mem::take(&mut self.details)
    }

    /// A robot lost to its controller: no more faults strike it (the chaos draw depends on
    /// who is live, as in a distributed run, whose injector hears of every loss).
    fn lost(&mut self, robot: u32, failure: Failure) -> RobotLoss {
        let cause = match failure {
            Failure::Controller(_) => LossCause::Died,
            Failure::Unanswered(_) => LossCause::Unresponsive,
        };
        self.injector.note_lost(robot);
        self.details.push(Detail {
            robot,
            text: failure.to_string(),
        });
        RobotLoss {
            robot,
            cause,
            detection_ms: None,
        }
    }
}

impl<S: Swarm> Transport for InprocTransport<'_, S> {
    fn name(&self) -> &'static str {
        TransportKind::Inproc.name()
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
                } => match self.swarm.respawn(robot, self.stop) {
                    Ok(()) => self.notes.push(FaultRecord {
                        tick,
                        robot,
                        kind: LossCause::Respawned,
                        detection_ms: None,
                        detail: None,
                    }),
                    Err(failure) => {
                        let loss = self.lost(robot, failure);
                        losses.push(loss);
                    }
                },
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
        let failed = self
            .swarm
            .step(tick, frames, live, commands, self.stop)
            .map_err(|e| match e {
                StepError::Interrupted => TransportError::Interrupted,
                StepError::Gone(why) => TransportError::Failed(why),
            })?;
        Ok(failed
            .into_iter()
            .map(|(robot, f)| self.lost(robot, f))
            .collect())
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        std::mem::take(&mut self.notes)
    }
}

/// What a robot's controller said as it failed: the text of its error, multi-line for a Lua
/// traceback (in process, the runner's; in a distributed run, the agent's last words).
#[derive(Clone, Debug, PartialEq)]
pub struct Detail {
    pub robot: u32,
    pub text: String,
}

/// Gives each fault of a robot that failed (not a respawn) what its controller said, when it
/// said something.
pub fn attach_details(result: &mut RunResult, details: Vec<Detail>) {
    for d in details {
        if let Some(f) = result
            .faults
            .iter_mut()
            .find(|f| f.robot == d.robot && f.kind != LossCause::Respawned && f.detail.is_none())
        {
            f.detail = Some(d.text);
        }
    }
}

/// Why an in-process run failed.
#[derive(Debug, thiserror::Error)]
pub enum InprocError {
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(transparent)]
    World(#[from] world::sim::WorldError),
    #[error(transparent)]
    Run(#[from] world::run::trace::RecordedRunError),
}

/// One run of `scenario` with controller `C` for every robot, in this process: seed, tick
/// limit, stop condition and failure mode from `config`, a trace when `trace` is given (as
/// `launch run --trace`; `launch replay` and `launch snapshot` read it). `stop` (a signal
/// handler's flag, say) ends the run after the tick under way; the result says so. A robot
/// whose controller fails is lost as `died`, with the controller's error as its fault's
/// detail, as its agent would be.
///
/// The digest equals that of `launch run --agent-bin` with an agent of the same controller,
/// the same scenario and the same seed.
pub fn run<C: Controller + Send>(
    scenario: &Scenario,
    config: &SessionConfig,
    trace: Option<&TraceOptions>,
    stop: &AtomicBool,
) -> Result<RunResult, InprocError> {
    let mut world = World::new(scenario, config.seed)?;
    let swarm = RustSwarm::<C>::new(
        world.robot_count() as u32,
        &scenario.controller,
        config.seed,
    )?;
    let mut transport = InprocTransport::new(swarm, FaultSchedule::default(), config.seed, stop);
    let mut result = world::run::trace::run_session(
        trace,
        &mut world,
        &mut transport,
        config,
        &mut Unobserved,
        stop,
    )?;
    attach_details(&mut result, transport.take_details());
    Ok(result)
}

#[cfg(test)]
mod tests {
    use protocol::ControllerParams;
    use world::FailureMode;
    use world::run::Variant;
    use world::run::faults::FaultSpecs;
    use world::run::session::StopRule;

    use super::*;
    use crate::{ChainController, ChainFormation};

    static NO_STOP: AtomicBool = AtomicBool::new(false);

    fn chain(robots: u32, params: &ControllerParams, seed: u64) -> RustSwarm<ChainFormation> {
        RustSwarm::new(robots, params, seed).unwrap()
    }

    fn transport(specs: FaultSpecs, robots: u32) -> InprocTransport<'static, impl Swarm> {
        let params = ControllerParams::default();
        let schedule = FaultSchedule::parse(&specs, robots).unwrap();
        InprocTransport::new(chain(robots, &params, 5), schedule, 5, &NO_STOP)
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

    /// A controller that fails at its third step.
    struct Brittle(u32);

    impl Controller for Brittle {
        fn new(_setup: &crate::Setup<'_>) -> Result<Self, ControllerError> {
            Ok(Brittle(0))
        }

        fn restore(_setup: &crate::Setup<'_>, _snapshot: &[u8]) -> Result<Self, ControllerError> {
            Err(ControllerError::Setup("no snapshot here".into()))
        }

        fn step(&mut self, _frame: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
            self.0 += 1;
            if self.0 == 3 {
                return Err(ControllerError::Step {
                    tick: out.tick,
                    reason: "third step".into(),
                });
            }
            Ok(())
        }

        fn snapshot(&self, out: &mut Vec<u8>) -> Result<(), ControllerError> {
            out.push(0);
            Ok(())
        }
    }

    /// A Rust controller that fails loses its robot as an agent's would (`died`, with its
    /// words), and a respawn it cannot restore does too; the run goes on.
    #[test]
    fn a_failing_controller_loses_its_robot() {
        let params = ControllerParams::default();
        let schedule = FaultSchedule::parse(
            &FaultSpecs {
                kills: vec!["1@2".into()],
                respawn: true,
                ..FaultSpecs::default()
            },
            2,
        )
        .unwrap();
        let swarm = RustSwarm::<Brittle>::new(2, &params, 1).unwrap();
        let mut t = InprocTransport::new(swarm, schedule, 1, &NO_STOP);
        let frames = [SensorFrame::EMPTY; 2];
        let mut commands = [Command::idle(1), Command::idle(2)];
        let mut live = [true, true];
        let mut lost = Vec::new();
        for tick in 1..=4 {
            for l in t.before_exchange(tick) {
                live[l.robot as usize - 1] = false;
                lost.push((tick, l.robot, l.cause));
            }
            for l in t.exchange(tick, &frames, &live, &mut commands).unwrap() {
                live[l.robot as usize - 1] = false;
                lost.push((tick, l.robot, l.cause));
            }
        }
        assert_eq!(lost, vec![(2, 1, LossCause::Died), (3, 2, LossCause::Died)]);
        let details = t.take_details();
        assert!(details[0].text.contains("no snapshot here"), "{details:?}");
        assert!(details[1].text.contains("third step"), "{details:?}");
    }

    fn scenario(robots: u32) -> Scenario {
        Scenario::load_or_default(None, &[format!("robots.count={robots}")]).unwrap()
    }

    fn digest(robots: u32, seed: u64, ticks: u64) -> String {
        let s = scenario(robots);
        let cfg = SessionConfig {
            seed,
            max_ticks: ticks,
            stop: StopRule::Never,
            on_failure: FailureMode::Inert,
            variant: Variant::Reference,
        };
        run::<ChainFormation>(&s, &cfg, None, &NO_STOP)
            .unwrap()
            .digest
    }

    #[test]
    fn same_seed_same_digest_other_seed_other_digest() {
        let a = digest(10, 7, 1500);
        assert_eq!(a, digest(10, 7, 1500));
        assert_ne!(a, digest(10, 8, 1500));
    }

    /// The runner with the chain controller is the chain controller stepped by hand, bit for
    /// bit, and a respawn in the middle changes nothing.
    #[test]
    fn the_runner_steps_as_the_controller_does() {
        let (robots, seed) = (10u32, 4u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut by_hand: Vec<ChainController> = (1..=robots)
            .map(|id| ChainController::new(id, &s.controller, seed))
            .collect();
        let mut runner = InprocTransport::new(
            chain(robots, &s.controller, seed),
            FaultSchedule::default(),
            seed,
            &NO_STOP,
        );
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut theirs = commands.clone();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        let live = vec![true; robots as usize];
        for tick in 1..=300u64 {
            world.step(&commands, &mut frames).unwrap();
            if tick == 150 {
                runner.swarm.respawn(3, &NO_STOP).unwrap();
            }
            for i in 0..robots as usize {
                Controller::step_reporting(
                    &mut by_hand[i],
                    &frames[i],
                    &s.controller.report,
                    &mut commands[i],
                )
                .unwrap();
            }
            let lost = runner
                .exchange(world.tick(), &frames, &live, &mut theirs)
                .unwrap();
            assert!(lost.is_empty());
            assert_eq!(commands, theirs, "tick {tick}");
        }
    }

    /// Controllers replaced mid-run by ones restored from their snapshots continue exactly:
    /// the digest equals the uninterrupted run's.
    #[test]
    fn snapshot_restore_mid_run_keeps_the_digest() {
        let (robots, seed, ticks, cut) = (10u32, 3u64, 1500u64, 700u64);
        let s = scenario(robots);
        let mut world = World::new(&s, seed).unwrap();
        let mut controllers: Vec<ChainController> = (1..=robots)
            .map(|id| ChainController::new(id, &s.controller, seed))
            .collect();
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut frames = vec![SensorFrame::EMPTY; robots as usize];
        while world.tick() < ticks {
            world.step(&commands, &mut frames).unwrap();
            if world.tick() == cut {
                controllers = controllers
                    .iter()
                    .zip(1..)
                    .map(|(c, id)| {
                        ChainController::restore(id, &s.controller, &c.snapshot()).unwrap()
                    })
                    .collect();
            }
            if world.tick() < ticks {
                for (i, c) in controllers.iter_mut().enumerate() {
                    Controller::step_reporting(
                        c,
                        &frames[i],
                        &s.controller.report,
                        &mut commands[i],
                    )
                    .unwrap();
                }
            }
        }
        assert_eq!(world.digest_hex(), digest(robots, seed, ticks));
    }
}
