//! The in-process runner (feature `inproc`): every robot's controller in the calling process,
//! called in robot-id order through the world library's lockstep loop (`world::session`). It
//! is the oracle a distributed run of the same controller must equal bit for bit, and the way
//! to run a controller of your own without processes: `launch` cannot load your code, so your
//! crate calls [`run`] (or drives [`InprocTransport`] itself).
//!
//! What it does not do: fault injection (kills, hangs, chaos) and latency measurement belong to
//! the launcher's runs; a user controller gets them with `launch run --agent-bin`.
//! [`InprocTransport::respawn`] is what a respawn does in process, for a caller's own tests.

use std::sync::atomic::AtomicBool;

use protocol::{Command, ControllerParams, SensorFrame};
use world::run::result::RunResult;
use world::run::session::{SessionConfig, Unobserved};
use world::run::trace::TraceOptions;
use world::run::transport::{RobotLoss, Transport, TransportError};
use world::{Scenario, World};

use crate::{Controller, ControllerError, Setup};

/// Every robot's controller `C`, stepped in robot-id order.
pub struct InprocTransport<C> {
    controllers: Vec<C>,
    /// Boxed: with the robots' rig the parameters are some hundred bytes, and a transport
    /// is moved into its runner's enum.
    params: Box<ControllerParams>,
    run_seed: u64,
}

impl<C: Controller> InprocTransport<C> {
    /// Controllers for robots 1..=`robots` of a run seeded with `run_seed`.
    pub fn new(
        robots: u32,
        params: &ControllerParams,
        run_seed: u64,
    ) -> Result<InprocTransport<C>, ControllerError> {
        let controllers = (1..=robots)
            .map(|robot| {
                C::new(&Setup {
                    robot,
                    params,
                    run_seed,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(InprocTransport {
            controllers,
            params: Box::new(*params),
            run_seed,
        })
    }

    /// What a respawned agent does: robot `id`'s controller is replaced by one restored from
    /// its snapshot after the last step (the last committed tick's, as in a distributed run).
    pub fn respawn(&mut self, id: u32) -> Result<(), ControllerError> {
        let i = id as usize - 1;
        let mut snapshot = Vec::new();
        self.controllers[i].snapshot(&mut snapshot)?;
        if snapshot.len() > protocol::SNAPSHOT_BYTES {
            return Err(ControllerError::SnapshotTooLarge {
                len: snapshot.len(),
            });
        }
        let setup = Setup {
            robot: id,
            params: &self.params,
            run_seed: self.run_seed,
        };
        self.controllers[i] = C::restore(&setup, &snapshot)?;
        Ok(())
    }

    /// The controllers, robot 1 first.
    pub fn controllers(&self) -> &[C] {
        &self.controllers
    }
}

impl<C: Controller> Transport for InprocTransport<C> {
    fn name(&self) -> &'static str {
        "inproc"
    }

    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            if live[i] {
                // As the agent runner does: the tick and the robot are the runner's, and no
                // snapshot is taken (a respawn takes the controller's own).
                commands[i].tick = tick;
                commands[i].robot_id = i as u32 + 1;
                controller
                    .step_reporting(&frames[i], &self.params.report, &mut commands[i])
                    .map_err(|e| TransportError::Failed(format!("robot {}: {e}", i + 1)))?;
            }
        }
        Ok(Vec::new())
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
/// handler's flag, say) ends the run after the tick under way; the result says so.
///
/// The digest equals that of `launch run --agent-bin` with an agent of the same controller,
/// the same scenario and the same seed.
pub fn run<C: Controller>(
    scenario: &Scenario,
    config: &SessionConfig,
    trace: Option<&TraceOptions>,
    stop: &AtomicBool,
) -> Result<RunResult, InprocError> {
    let mut world = World::new(scenario, config.seed)?;
    let mut transport = InprocTransport::<C>::new(
        world.robot_count() as u32,
        &scenario.controller,
        config.seed,
    )?;
    Ok(world::run::trace::run_session(
        trace,
        &mut world,
        &mut transport,
        config,
        &mut Unobserved,
        stop,
    )?)
}
