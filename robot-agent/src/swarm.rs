//! Every robot's controller in one process, answering one tick's frames at a time: what the
//! in-process runner ([`crate::inproc`]) steps. Two kinds of controller do it: Rust
//! controllers, stepped on the caller's thread or on a pool of worker threads
//! ([`RustSwarm`]), and Lua scripts, stepped on worker threads under a watchdog
//! ([`crate::lua::LuaSwarm`]). Both give
//! the commands one agent process per robot would, so the runner need not know which it has.
//!
//! A robot whose controller fails (an error, a snapshot it cannot take, a respawn it cannot
//! restore) is reported once, at that tick, as its agent process would end; the runner fails
//! the robot and never steps it again.

use std::sync::atomic::AtomicBool;

use protocol::devices::Rig;
use protocol::{Command, ControllerParams, SensorFrame};

use crate::{Controller, ControllerError, Setup};

/// Why a robot failed at a tick.
#[derive(Debug)]
pub enum Failure {
    /// Its controller said why (it ends as its agent would: `died`).
    Controller(ControllerError),
    /// Its call did not return within the deadline (as an agent that does not answer:
    /// `unresponsive`); a Lua worker thread stuck in it is abandoned.
    Unanswered(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Controller(e) => e.fmt(f),
            Failure::Unanswered(what) => f.write_str(what),
        }
    }
}

/// Why a tick could not be stepped.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// A stop was asked for while a call was under way.
    #[error("interrupted while the controllers stepped")]
    Interrupted,
    /// A worker thread is gone (it cannot be, short of a bug).
    #[error("{0}")]
    Gone(String),
}

/// Every robot's controller, robots 1..=[`Swarm::robots`].
pub trait Swarm {
    fn robots(&self) -> u32;

    /// One tick: steps every robot with `live[i]` on `frames[i]` and writes its command into
    /// `commands[i]` (tick and robot id set as the agent runner sets them). Returns the
    /// robots that failed at this tick, in id order; their commands are not to be applied.
    /// `stop` set while a call is under way may end the tick unfinished.
    fn step(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
        stop: &AtomicBool,
    ) -> Result<Vec<(u32, Failure)>, StepError>;

    /// What a respawned agent does: robot `robot`'s controller is replaced by one restored
    /// from its snapshot after its last step (the last committed tick's, as in a distributed
    /// run).
    fn respawn(&mut self, robot: u32, stop: &AtomicBool) -> Result<(), Failure>;
}

/// A swarm chosen at run time (the chain controller or a Lua script, as the scenario says).
impl<S: Swarm + ?Sized> Swarm for Box<S> {
    fn robots(&self) -> u32 {
        (**self).robots()
    }

    fn step(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
        stop: &AtomicBool,
    ) -> Result<Vec<(u32, Failure)>, StepError> {
        (**self).step(tick, frames, live, commands, stop)
    }

    fn respawn(&mut self, robot: u32, stop: &AtomicBool) -> Result<(), Failure> {
        (**self).respawn(robot, stop)
    }
}

/// Every robot's Rust controller `C`, stepped on the caller's thread in robot-id order, or
/// shared among worker threads ([`RustSwarm::set_threads`]). A Rust step always returns, so a
/// stop waits for the tick to end.
pub struct RustSwarm<C> {
    controllers: Vec<C>,
    /// Boxed: with the robots' rig the parameters are some hundred bytes.
    params: Box<ControllerParams>,
    /// Each robot's own rig, robot 1 first; empty when every robot has `params.rig`.
    rigs: Vec<Rig>,
    run_seed: u64,
    /// Threads that share a tick's steps; `None` steps on the caller's thread.
    pool: Option<rayon::ThreadPool>,
}

/// Below this many robots a tick is stepped on the caller's thread: handing a few
/// microseconds of work to another thread costs more than it saves.
const PARALLEL_MIN: usize = 64;

impl<C: Controller> RustSwarm<C> {
    /// Controllers for robots 1..=`robots` of a run seeded with `run_seed`, built from
    /// `params` (and rebuilt from them at a respawn).
    pub fn new(
        robots: u32,
        params: &ControllerParams,
        run_seed: u64,
    ) -> Result<RustSwarm<C>, ControllerError> {
        Self::build(robots, params, Vec::new(), run_seed)
    }

    /// As [`RustSwarm::new`], for robots of their own rigs (`rigs[i]` is robot i + 1's, as
    /// `world::Scenario::rigs` lists them): each controller is handed `params` with its own.
    pub fn with_rigs(
        params: &ControllerParams,
        rigs: Vec<Rig>,
        run_seed: u64,
    ) -> Result<RustSwarm<C>, ControllerError> {
        Self::build(rigs.len() as u32, params, rigs, run_seed)
    }

    fn build(
        robots: u32,
        params: &ControllerParams,
        rigs: Vec<Rig>,
        run_seed: u64,
    ) -> Result<RustSwarm<C>, ControllerError> {
        let mut swarm = RustSwarm {
            controllers: Vec::with_capacity(robots as usize),
            params: Box::new(*params),
            rigs,
            run_seed,
            pool: None,
        };
        for robot in 1..=robots {
            let params = swarm.params_of(robot);
            let c = C::new(&Setup {
                robot,
                params: &params,
                run_seed,
                lua: None,
            })?;
            swarm.controllers.push(c);
        }
        Ok(swarm)
    }

    /// Robot `robot`'s parameters: the run's, with its own rig.
    fn params_of(&self, robot: u32) -> ControllerParams {
        let mut params = *self.params;
        if let Some(rig) = self.rigs.get((robot as usize).wrapping_sub(1)) {
            params.rig = *rig;
        }
        params
    }

    /// Steps each tick on `threads` threads (0 or 1: on the caller's own). The commands are
    /// the same bit for bit whatever the count: each controller reads only its own frame and
    /// draws only from its own seeded stream, so which thread steps it changes nothing. The
    /// in-process runner gives it the world's sensing thread count: the two never run at
    /// once, each waits for the other in the lockstep.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), ControllerError> {
        self.pool = match threads {
            0 | 1 => None,
            t => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .thread_name(|k| format!("controllers-{k}"))
                    .build()
                    .map_err(|e| {
                        ControllerError::Setup(format!("cannot start {t} controller threads: {e}"))
                    })?,
            ),
        };
        Ok(())
    }

    /// Threads a tick's steps run on.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// The controllers, robot 1 first.
    pub fn controllers(&self) -> &[C] {
        &self.controllers
    }

    /// Robot `robot`'s controller from the snapshot of the one it replaces, as an agent
    /// restarted with it would be built.
    fn restored(&self, robot: u32) -> Result<C, ControllerError> {
        let mut snapshot = Vec::new();
        self.controllers[robot as usize - 1].snapshot(&mut snapshot)?;
        if snapshot.len() > protocol::SNAPSHOT_BYTES {
            return Err(ControllerError::SnapshotTooLarge {
                len: snapshot.len(),
            });
        }
        let params = self.params_of(robot);
        let setup = Setup {
            robot,
            params: &params,
            run_seed: self.run_seed,
            lua: None,
        };
        C::restore(&setup, &snapshot)
    }
}

/// Robot index `i`'s step, as the agent runner does it: the tick and the robot are the
/// runner's, and no snapshot is taken (a respawn takes the controller's own).
fn step_one<C: Controller>(
    i: usize,
    controller: &mut C,
    tick: u64,
    frame: &SensorFrame,
    report: &protocol::ReportNames,
    command: &mut Command,
) -> Option<(u32, Failure)> {
    command.tick = tick;
    command.robot_id = i as u32 + 1;
    controller
        .answer(frame, report, command)
        .err()
        .map(|e| (i as u32 + 1, Failure::Controller(e)))
}

impl<C: Controller + Send> Swarm for RustSwarm<C> {
    fn robots(&self) -> u32 {
        self.controllers.len() as u32
    }

    fn step(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
        _stop: &AtomicBool,
    ) -> Result<Vec<(u32, Failure)>, StepError> {
        let report = &self.params.report;
        let n = self.controllers.len();
        let (frames, live, commands) = (&frames[..n], &live[..n], &mut commands[..n]);
        let Some(pool) = self.pool.as_ref().filter(|_| n >= PARALLEL_MIN) else {
            let mut failed = Vec::new();
            for (i, controller) in self.controllers.iter_mut().enumerate() {
                if live[i] {
                    failed.extend(step_one(
                        i,
                        controller,
                        tick,
                        &frames[i],
                        report,
                        &mut commands[i],
                    ));
                }
            }
            return Ok(failed);
        };
        let controllers = &mut self.controllers;
        // `collect` keeps the robots' order, so the failures come in id order as above.
        Ok(pool.install(|| {
            use rayon::prelude::*;
            controllers
                .par_iter_mut()
                .zip(commands.par_iter_mut())
                .enumerate()
                .filter(|(i, _)| live[*i])
                .filter_map(|(i, (controller, command))| {
                    step_one(i, controller, tick, &frames[i], report, command)
                })
                .collect()
        }))
    }

    fn respawn(&mut self, robot: u32, _stop: &AtomicBool) -> Result<(), Failure> {
        if robot == 0 || robot > self.robots() {
            return Err(Failure::Controller(ControllerError::Setup(format!(
                "robot {robot} does not exist"
            ))));
        }
        let fresh = self.restored(robot).map_err(Failure::Controller)?;
        self.controllers[robot as usize - 1] = fresh;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use protocol::{Command, SensorFrame};
    use world::{Scenario, World};

    use super::*;
    use crate::ChainFormation;

    /// Runs `robots` chain controllers against the world for `ticks` ticks with the
    /// controllers on `threads` threads, robot 7 failing half way; returns every tick's
    /// commands as text (Debug tells -0.0 from 0.0) and the digest.
    fn run(threads: usize, robots: u32, ticks: u64) -> (Vec<String>, String) {
        let mut s = Scenario::default_landmarks().scaled((robots as f64 / 50.0).sqrt());
        s.robots.count = robots;
        let mut world = World::new(&s, 3).unwrap();
        let mut swarm = RustSwarm::<ChainFormation>::new(robots, &s.controller, 3).unwrap();
        swarm.set_threads(threads).unwrap();
        assert_eq!(swarm.threads(), threads.max(1));
        let n = robots as usize;
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut commands: Vec<Command> = (1..=robots).map(Command::idle).collect();
        let mut live = vec![true; n];
        let stop = AtomicBool::new(false);
        let mut seen = Vec::new();
        for t in 0..ticks {
            world.step(&commands, &mut frames).unwrap();
            if t == ticks / 2 {
                live[6] = false;
                world.fail(7, world::FailureMode::Inert).unwrap();
            }
            let failed = swarm
                .step(world.tick(), &frames, &live, &mut commands, &stop)
                .unwrap();
            assert!(failed.is_empty());
            seen.push(format!("{commands:?}"));
        }
        (seen, world.digest_hex())
    }

    #[test]
    fn controller_threads_change_nothing() {
        // Above PARALLEL_MIN, so that two threads do share the robots.
        let (one, d1) = run(1, 120, 80);
        let (two, d2) = run(2, 120, 80);
        for (t, (a, b)) in one.iter().zip(&two).enumerate() {
            assert!(a == b, "commands differ at tick {}", t + 1);
        }
        assert_eq!(d1, d2);
    }

    #[test]
    fn failures_come_in_id_order_on_any_thread_count() {
        /// Fails every even robot at every step.
        struct Odd(u32);
        impl Controller for Odd {
            fn new(setup: &Setup<'_>) -> Result<Self, ControllerError> {
                Ok(Odd(setup.robot))
            }
            fn restore(setup: &Setup<'_>, _: &[u8]) -> Result<Self, ControllerError> {
                Ok(Odd(setup.robot))
            }
            fn step(&mut self, _: &SensorFrame, _: &mut Command) -> Result<(), ControllerError> {
                if self.0.is_multiple_of(2) {
                    Err(ControllerError::Setup(format!("robot {}", self.0)))
                } else {
                    Ok(())
                }
            }
            fn snapshot(&self, _: &mut Vec<u8>) -> Result<(), ControllerError> {
                Ok(())
            }
        }
        let n = 200;
        let frames = vec![SensorFrame::EMPTY; n];
        let mut live = vec![true; n];
        live[3] = false;
        let stop = AtomicBool::new(false);
        for threads in [1, 2, 3] {
            let mut swarm =
                RustSwarm::<Odd>::new(n as u32, &ControllerParams::default(), 1).unwrap();
            swarm.set_threads(threads).unwrap();
            let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
            let failed = swarm.step(1, &frames, &live, &mut commands, &stop).unwrap();
            let ids: Vec<u32> = failed.iter().map(|(r, _)| *r).collect();
            let want: Vec<u32> = (1..=n as u32)
                .filter(|r| r.is_multiple_of(2) && *r != 4)
                .collect();
            assert_eq!(ids, want, "{threads} threads");
        }
    }
}
