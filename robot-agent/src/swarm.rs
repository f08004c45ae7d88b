//! Every robot's controller in one process, answering one tick's frames at a time: what the
//! in-process runner ([`crate::inproc`]) steps. Two kinds of controller do it: Rust
//! controllers, stepped in robot-id order on the caller's thread ([`RustSwarm`]), and Lua
//! scripts, stepped on worker threads under a watchdog ([`crate::lua::LuaSwarm`]). Both give
//! the commands one agent process per robot would, so the runner need not know which it has.
//!
//! A robot whose controller fails (an error, a snapshot it cannot take, a respawn it cannot
//! restore) is reported once, at that tick, as its agent process would end; the runner fails
//! the robot and never steps it again.

use std::sync::atomic::AtomicBool;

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

/// Every robot's Rust controller `C`, stepped in robot-id order on the caller's thread. A
/// Rust step always returns, so a stop waits for the tick to end.
pub struct RustSwarm<C> {
    controllers: Vec<C>,
    /// Boxed: with the robots' rig the parameters are some hundred bytes.
    params: Box<ControllerParams>,
    run_seed: u64,
}

impl<C: Controller> RustSwarm<C> {
    /// Controllers for robots 1..=`robots` of a run seeded with `run_seed`, built from
    /// `params` (and rebuilt from them at a respawn).
    pub fn new(
        robots: u32,
        params: &ControllerParams,
        run_seed: u64,
    ) -> Result<RustSwarm<C>, ControllerError> {
        let controllers = (1..=robots)
            .map(|robot| {
                C::new(&Setup {
                    robot,
                    params,
                    run_seed,
                    lua: None,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(RustSwarm {
            controllers,
            params: Box::new(*params),
            run_seed,
        })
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
        let setup = Setup {
            robot,
            params: &self.params,
            run_seed: self.run_seed,
            lua: None,
        };
        C::restore(&setup, &snapshot)
    }
}

impl<C: Controller> Swarm for RustSwarm<C> {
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
        let mut failed = Vec::new();
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            if live[i] {
                // As the agent runner does: the tick and the robot are the runner's, and no
                // snapshot is taken (a respawn takes the controller's own).
                commands[i].tick = tick;
                commands[i].robot_id = i as u32 + 1;
                if let Err(e) =
                    controller.step_reporting(&frames[i], &self.params.report, &mut commands[i])
                {
                    failed.push((i as u32 + 1, Failure::Controller(e)));
                }
            }
        }
        Ok(failed)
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
