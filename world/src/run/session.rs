//! A run: the lockstep loop that drives the world through a transport, until completion, a
//! tick limit or a stop request.
//!
//! The loop is the same for every transport. The in-process oracle and the distributed run
//! differ only in how frames reach controllers and commands come back, which is what makes
//! their digests comparable bit for bit.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use protocol::{Command, SensorFrame};

use crate::experiment::LoopFunctions;
pub use crate::experiment::chain::StopRule;
use crate::run::Variant;
use crate::run::result::{FaultRecord, RunResult};
use crate::run::transport::{RobotLoss, Transport, TransportError};
use crate::sim::body::FailureMode;
use crate::sim::{World, WorldError};

/// What the loop itself needs of a run's spec ([`crate::run::RunSpec::session`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SessionConfig {
    pub seed: u64,
    pub max_ticks: u64,
    pub stop: StopRule,
    pub on_failure: FailureMode,
    /// Named in the result; its settings are already in the world's scenario.
    pub variant: Variant,
}

/// Sees every tick, for progress lines and trace recording. Never changes the run.
pub trait Observer {
    fn on_tick(&mut self, _world: &World, _frames: &[SensorFrame]) {}
}

/// An observer that watches nothing.
pub struct Unobserved;
impl Observer for Unobserved {}

#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    World(#[from] WorldError),
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// Runs `world` to the end. `stop` is polled once per tick: set it (from a signal handler) for
/// an orderly stop that still returns every figure computed so far.
pub fn run(
    world: &mut World,
    transport: &mut dyn Transport,
    config: &SessionConfig,
    observer: &mut dyn Observer,
    stop: &AtomicBool,
) -> Result<RunResult, SessionError> {
    let started = Instant::now();
    let n = world.robot_count();
    let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
    let mut frames: Vec<SensorFrame> = (1..=n as u32)
        .map(|robot_id| SensorFrame {
            robot_id,
            ..SensorFrame::EMPTY
        })
        .collect();
    let mut live = vec![true; n];
    let mut faults = Vec::new();
    let mut interrupted = false;
    // Frame 0, before the world's first step, is answered with what each controller's
    // initialisation set (a Lua script's `init`), which then acts during tick 1 as in ARGoS.
    // No fault is scheduled for it: the schedule's ticks are the world's steps.
    if world.tick() == protocol::INIT_TICK {
        mark_live(world, &mut live);
        match transport.exchange(protocol::INIT_TICK, &frames, &live, &mut commands) {
            Err(TransportError::Interrupted) => interrupted = true,
            other => {
                let lost = other?;
                record_losses(world, config, protocol::INIT_TICK, lost, &mut faults)?;
            }
        }
    }
    while !interrupted {
        mark_live(world, &mut live);
        let next = world.tick() + 1;
        let mut early: Result<(), TransportError> = Ok(());
        world.step_with(&commands, &mut frames, &mut |ready| {
            if early.is_ok() {
                early = transport.early_frames(next, ready, &live);
            }
        })?;
        early?;
        observer.on_tick(world, &frames);
        let tick = world.tick();
        let done = world.experiment().done(config.stop);
        let last = done || tick >= config.max_ticks;
        if !last && stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        // Robots lost to injected faults fail before the exchange, so no frame goes to (and
        // no answer is awaited from) an agent that was just killed.
        let injected = transport.before_exchange(tick);
        let mut failed = record_losses(world, config, tick, injected, &mut faults)?;
        mark_live(world, &mut live);
        let lost = match transport.exchange(tick, &frames, &live, &mut commands) {
            Err(TransportError::Interrupted) => {
                interrupted = true;
                break;
            }
            other => other?,
        };
        failed += record_losses(world, config, tick, lost, &mut faults)?;
        if last {
            // The controllers' answers to the last tick move nothing, but they count: a
            // robot that fails in its last step is a fault, and what it reports (a chain
            // flag it sets) is in the final figures.
            world.settle(&commands)?;
            break;
        }
        if failed > 0 && none_alive(world) {
            // No pose or state can change any more: the ticks left would only repeat this
            // one.
            break;
        }
    }
    // The tick of the last failure, when no robot is left.
    let all_failed_tick = if none_alive(world) {
        faults.iter().map(|f: &FaultRecord| f.tick).max()
    } else {
        None
    };
    let wall_s = started.elapsed().as_secs_f64();
    faults.extend(transport.fault_notes());
    faults.sort_by_key(|f| f.tick);
    // The chain study's figures; an experiment without them reports none (null, 0 and
    // empty: the keys stay, for the scripts that read them).
    let chain = world.experiment().chain();
    let metrics = chain.map(|c| c.metrics().clone()).unwrap_or_default();
    let failed_in_chain: Vec<u32> = world
        .bodies()
        .iter()
        .zip(chain.map_or(&[][..], |c| c.in_chain()))
        .filter(|(b, c)| **c && !b.is_alive())
        .map(|(b, _)| b.id)
        .collect();
    Ok(RunResult {
        transport: transport.name().to_string(),
        scenario: world.scenario().name.clone(),
        variant: config.variant.name().to_string(),
        seed: config.seed,
        robots: n as u32,
        ticks: world.tick(),
        max_ticks: config.max_ticks,
        experiment: world.scenario().experiment,
        completed: metrics.completion_tick.is_some(),
        completion_tick: metrics.completion_tick,
        connected_completion_tick: metrics.connected_completion_tick,
        first_target_tick: metrics.first_target_tick,
        robots_in_chain: metrics
            .robots_in_chain_at_completion
            .unwrap_or(metrics.robots_in_chain),
        failed_robots: world.bodies().iter().filter(|b| !b.is_alive()).count() as u32,
        failed_in_chain,
        outages: metrics.outages,
        faults,
        command_issues: world.command_issues(),
        network_issues: transport.network_issues(),
        interrupted,
        all_failed_tick,
        digest: world.digest_hex(),
        loop_functions: world.experiment().lua().map(|l| l.output().clone()),
        wall_s,
        ticks_per_s: world.tick() as f64 / wall_s.max(1e-9),
    })
}

/// Fails the robots of `losses` at `tick` and logs each once; returns how many failed now.
fn record_losses(
    world: &mut World,
    config: &SessionConfig,
    tick: u64,
    mut losses: Vec<RobotLoss>,
    faults: &mut Vec<FaultRecord>,
) -> Result<usize, WorldError> {
    let before = faults.len();
    // In robot order, not in the order the transport noticed them: two agents that fail in
    // one tick are found in whichever order their processes ended, and the result must not
    // depend on it.
    losses.sort_by_key(|l| l.robot);
    for loss in losses {
        // One record per robot: a loss found again (say, killed and then seen dead) is not a
        // second fault.
        let already_failed = world
            .bodies()
            .get((loss.robot as usize).wrapping_sub(1))
            .is_some_and(|b| !b.is_alive());
        if already_failed {
            continue;
        }
        world.fail(loss.robot, config.on_failure)?;
        faults.push(FaultRecord {
            tick,
            robot: loss.robot,
            kind: loss.cause,
            detection_ms: loss.detection_ms,
            detail: None,
        });
    }
    Ok(faults.len() - before)
}

/// Whether every robot of `world` has failed (a world has at least one robot).
fn none_alive(world: &World) -> bool {
    world.bodies().iter().all(|b| !b.is_alive())
}

fn mark_live(world: &World, live: &mut [bool]) {
    for (l, b) in live.iter_mut().zip(world.bodies()) {
        *l = b.is_alive();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;
    use crate::experiment::ExperimentKind;
    use crate::experiment::chain::IN_CHAIN;
    use crate::run::result::LossCause;

    /// Losses found in one tick are logged in robot order, whichever order the transport
    /// noticed them in (two agents ending in the same tick race each other), and a robot
    /// already failed is not logged twice.
    #[test]
    fn losses_are_logged_in_robot_order_once_each() {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 4;
        let mut world = World::new(&s, 1).unwrap();
        let config = SessionConfig {
            seed: 1,
            max_ticks: 10,
            stop: StopRule::Never,
            on_failure: FailureMode::Inert,
            variant: Variant::Reference,
        };
        let loss = |robot| RobotLoss {
            robot,
            cause: LossCause::Died,
            detection_ms: None,
        };
        let mut faults = Vec::new();
        record_losses(&mut world, &config, 1, vec![loss(3), loss(1)], &mut faults).unwrap();
        record_losses(&mut world, &config, 2, vec![loss(4), loss(3)], &mut faults).unwrap();
        let logged: Vec<(u64, u32)> = faults.iter().map(|f| (f.tick, f.robot)).collect();
        assert_eq!(logged, vec![(1, 1), (1, 3), (2, 4)]);
    }

    /// Answers every frame with the chain flag set from tick `joins` on, and loses robot 1 at
    /// tick `fails`.
    struct Scripted {
        joins: u64,
        fails: u64,
        seen: Vec<u64>,
    }

    impl Transport for Scripted {
        fn name(&self) -> &'static str {
            "scripted"
        }

        fn exchange(
            &mut self,
            tick: u64,
            _frames: &[SensorFrame],
            live: &[bool],
            commands: &mut [Command],
        ) -> Result<Vec<RobotLoss>, TransportError> {
            self.seen.push(tick);
            for (i, c) in commands.iter_mut().enumerate() {
                if live[i] {
                    *c = Command::idle(i as u32 + 1);
                    c.tick = tick;
                    c.report.values[IN_CHAIN] = f64::from(u8::from(tick >= self.joins));
                }
            }
            Ok(if tick == self.fails && live[0] {
                vec![RobotLoss {
                    robot: 1,
                    cause: LossCause::Died,
                    detection_ms: None,
                }]
            } else {
                Vec::new()
            })
        }
    }

    fn config(max_ticks: u64) -> SessionConfig {
        SessionConfig {
            seed: 1,
            max_ticks,
            stop: StopRule::Never,
            on_failure: FailureMode::Inert,
            variant: Variant::Reference,
        }
    }

    /// A run of N ticks asks its controllers for frame 0 (their initialisation's answer) and
    /// then steps them N times, ARGoS's loop: a failure and a chain flag of the last step
    /// count in the result, and the digest is the one of N steps with the answers to ticks 0
    /// to N - 1, which is all that moves anything.
    #[test]
    fn the_last_ticks_answers_count_and_leave_the_digest_alone() {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 3;
        for n in [1u64, 5] {
            let mut world = World::new(&s, 1).unwrap();
            let mut t = Scripted {
                joins: n,
                fails: n,
                seen: Vec::new(),
            };
            let stop = AtomicBool::new(false);
            let r = run(&mut world, &mut t, &config(n), &mut Unobserved, &stop).unwrap();
            assert_eq!(
                t.seen,
                (0..=n).collect::<Vec<_>>(),
                "frame 0, then one step per tick"
            );
            assert_eq!(r.ticks, n);
            let logged: Vec<(u64, u32)> = r.faults.iter().map(|f| (f.tick, f.robot)).collect();
            assert_eq!(logged, vec![(n, 1)]);
            assert_eq!(r.failed_robots, 1);
            // Robot 1's flag came with its failed answer: only the live robots' count.
            assert_eq!(r.robots_in_chain, 2);
            assert_eq!(r.all_failed_tick, None);

            let mut alone = World::new(&s, 1).unwrap();
            let mut commands: Vec<Command> = (1..=3).map(Command::idle).collect();
            let mut frames = vec![SensorFrame::EMPTY; 3];
            for tick in 1..=n {
                alone.step(&commands, &mut frames).unwrap();
                for (i, c) in commands.iter_mut().enumerate() {
                    *c = Command::idle(i as u32 + 1);
                    c.tick = tick;
                    c.report.values[IN_CHAIN] = f64::from(u8::from(tick >= n));
                }
            }
            assert_eq!(r.digest, alone.digest_hex(), "{n} ticks");
        }
    }

    /// Once every robot has failed the run stops at that tick and says so.
    #[test]
    fn a_run_stops_when_its_last_robot_fails() {
        let mut s = Scenario::default_landmarks();
        s.robots.count = 1;
        let mut world = World::new(&s, 1).unwrap();
        let mut t = Scripted {
            joins: 100,
            fails: 3,
            seen: Vec::new(),
        };
        let stop = AtomicBool::new(false);
        let r = run(&mut world, &mut t, &config(1000), &mut Unobserved, &stop).unwrap();
        assert_eq!(
            (r.ticks, r.all_failed_tick, r.failed_robots),
            (3, Some(3), 1)
        );
        assert_eq!(t.seen, vec![0, 1, 2, 3]);
    }

    /// Robots placed on every target: the chain study completes at once and stops there;
    /// the experiment `none`, on the same world with the same answers, runs to the tick
    /// limit whatever `--until` says and reports no metric.
    #[test]
    fn none_runs_to_the_tick_limit_and_measures_nothing() {
        let chain = Scenario::default_landmarks();
        let none = Scenario::load_or_default(None, &["experiment=none".into()]).unwrap();
        let poses: Vec<crate::Pose> = chain
            .targets
            .iter()
            .map(|t| crate::Pose {
                x: t.centre[0],
                y: t.centre[1],
                yaw: 0.0,
            })
            .collect();
        let result = |s: &Scenario, stop: StopRule| {
            let mut world = World::with_poses(s, &poses);
            let mut t = Scripted {
                joins: 1,
                fails: u64::MAX,
                seen: Vec::new(),
            };
            let config = SessionConfig { stop, ..config(20) };
            run(
                &mut world,
                &mut t,
                &config,
                &mut Unobserved,
                &AtomicBool::new(false),
            )
            .unwrap()
        };
        let c = result(&chain, StopRule::Completion);
        assert_eq!((c.ticks, c.completion_tick), (1, Some(1)));
        assert_eq!(c.experiment, ExperimentKind::Chain);
        assert_eq!(
            c.robots_in_chain, 0,
            "frozen at completion, before the flags came"
        );
        let c = result(&chain, StopRule::Never);
        assert_eq!(
            (c.ticks, c.completion_tick, c.first_target_tick),
            (20, Some(1), Some(1))
        );
        assert_eq!(c.robots_in_chain, 0, "frozen at completion");
        for stop in [StopRule::Completion, StopRule::Connected, StopRule::Never] {
            let n = result(&none, stop);
            assert_eq!(
                (n.ticks, n.experiment),
                (20, ExperimentKind::None),
                "{stop:?}"
            );
            assert!(!n.completed);
            assert_eq!(
                (
                    n.completion_tick,
                    n.connected_completion_tick,
                    n.first_target_tick
                ),
                (None, None, None)
            );
            assert_eq!((n.robots_in_chain, n.failed_in_chain.len()), (0, 0));
            assert!(n.outages.is_empty());
        }
    }
}
