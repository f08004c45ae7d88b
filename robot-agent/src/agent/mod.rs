//! The agent's side of the distributed lockstep (the world's side is `world::server`, the
//! shared layout `protocol::ipc::control`), and the runner that puts a [`Controller`] into it: a
//! user's agent binary is a `main` that calls [`run`] (or [`run_with`]), and `launch run
//! --agent-bin PATH` starts it as every robot's agent.
//!
//! ```no_run
//! use robot_agent::{Controller, ControllerError, Setup};
//! use protocol::{Command, SensorFrame};
//!
//! struct Still;
//!
//! impl Controller for Still {
//!     fn new(_: &Setup<'_>) -> Result<Self, ControllerError> {
//!         Ok(Still)
//!     }
//!     fn restore(_: &Setup<'_>, _: &[u8]) -> Result<Self, ControllerError> {
//!         Ok(Still)
//!     }
//!     fn step(&mut self, _: &SensorFrame, out: &mut Command) -> Result<(), ControllerError> {
//!         (out.wheels.left_cm_s, out.wheels.right_cm_s) = (0.0, 0.0);
//!         Ok(())
//!     }
//!     fn snapshot(&self, _: &mut Vec<u8>) -> Result<(), ControllerError> {
//!         Ok(())
//!     }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     robot_agent::agent::run::<Still>()
//! }
//! ```
//!
//! An agent joins through its robot's slot in the run's control block, receives everything it
//! needs from the world (controller parameters, run seed, a Lua controller's settings, a
//! snapshot to resume from), then
//! answers one frame per tick: it sleeps on the doorbell, drains its frame subscriber, runs
//! the controller, publishes the command, and only then counts itself in. It never reads a
//! scenario file, so it cannot disagree with the world.
//!
//! It never outlives its run by more than a second: the world's `ENDED`/`ABORTED` phase rings
//! it awake at once; a world that dies without saying so is found by the control block's lock
//! after at most one [`IDLE_CHECK`]; a dead launcher takes it along (`protocol::ipc::launcher`).
//!
//! Other agents can write the control block too, so an end is believed only when the world
//! proves it ([`ControlBlock::world_said`]): a forged `ENDED` is logged once and ignored, and
//! the agent goes on answering. Everything else it uses from the block's header (robot count,
//! layout, parameters, seed, Lua settings) is the copy it took when it opened the block.

mod misbehave;
mod run;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::ipc::control::{self, ControlBlock, OpenError, Said, Wake};
use protocol::ipc::services;
use protocol::{Command, SNAPSHOT_BYTES, SensorFrame, monotonic_ns};

use crate::{Controller, ControllerError};

/// The `clap` this crate's [`AgentArgs`] derive with, for a `main` that flattens them into
/// its own flags.
pub use clap;
pub use misbehave::Misbehave;
pub use protocol::agent::Scheduling;
pub use run::{AgentArgs, Resume, boxed, run, run_with, try_run_with};

/// How long an agent sleeps before it checks that the world still lives.
pub const IDLE_CHECK: Duration = Duration::from_millis(200);
/// How often an agent looks for a world that is not there yet.
const APPEAR_POLL: Duration = Duration::from_millis(20);

/// Why an agent ended before its run did.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    #[error("{0}")]
    Setup(String),
    /// The controller failed to build, step or snapshot.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The controller could not be restored from the world's snapshot.
    #[error("cannot resume robot {robot} at tick {tick}: {source}")]
    Resume {
        robot: u32,
        tick: u64,
        source: ControllerError,
    },
    #[error("iceoryx2: {0}")]
    Ipc(String),
    #[error("the world refused robot {robot}: {reason}")]
    Refused { robot: u32, reason: String },
    #[error("the world of run {0} is gone")]
    WorldGone(String),
    #[error("the world of run {0} aborted the run")]
    WorldAborted(String),
}

impl AgentError {
    /// The exit status an agent process ends with: 1 when the world went away or gave up (the
    /// agent did nothing wrong), 2 for everything else.
    pub fn exit_status(&self) -> u8 {
        match self {
            AgentError::WorldGone(_) | AgentError::WorldAborted(_) => 1,
            _ => 2,
        }
    }
}

fn ipc_err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> AgentError + '_ {
    move |e| AgentError::Ipc(format!("{what}: {e:?}"))
}

/// How to join: [`AgentArgs`] without the controller's side.
#[derive(Clone, Debug)]
pub struct AgentOptions {
    pub run: String,
    pub robot: u32,
    /// The protocol version announced at join (a test overrides it to be refused).
    pub protocol_version: u32,
    /// How long to wait for the world to appear and to answer the join.
    pub connect_timeout: Duration,
}

/// How the agent's run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// The world finished the run.
    Finished,
    /// A signal asked this agent to stop.
    Stopped,
}

/// What the world handed over at join.
pub struct Welcome {
    /// The run's controller parameters, with this robot's own rig.
    pub params: protocol::ControllerParams,
    pub run_seed: u64,
    /// The run's Lua settings, for a run with a Lua controller.
    pub lua: Option<protocol::lua::LuaSettings>,
    /// The tick and snapshot to resume from, for a restarted agent (checked against the
    /// checksum the dead agent's command carried).
    pub resume: Option<(u64, Vec<u8>)>,
}

/// A joined agent. Ports are declared before the node: they must go first.
pub struct Agent {
    frames: Subscriber<ipc::Service, SensorFrame, ()>,
    commands: Publisher<ipc::Service, Command, ()>,
    _node: Node<ipc::Service>,
    control: ControlBlock,
    run: String,
    robot: u32,
    welcome: Welcome,
}

impl Agent {
    /// Finds the run's world, opens this robot's services and asks to join. Refuses a world
    /// of another protocol version, and reports the world's refusal in its own words.
    pub fn join(opts: &AgentOptions, stop: &AtomicBool) -> Result<Agent, AgentError> {
        services::validate_run_id(&opts.run).map_err(AgentError::Setup)?;
        let started = Instant::now();
        let control = find_world(opts, started, stop)?;
        if opts.robot == 0 || opts.robot > control.robots() {
            return Err(AgentError::Setup(format!(
                "robot {} does not exist: run {} has robots 1 to {}",
                opts.robot,
                opts.run,
                control.robots()
            )));
        }
        let index = opts.robot as usize - 1;
        if let Some(own) = control.incompatibility() {
            // The layouts may differ: ask only through the frozen part of the slot, so that
            // the world logs the refusal too, then stop.
            return match control.request_join(index, opts.protocol_version, std::process::id()) {
                Ok(()) => Err(await_answer(&control, opts, started, stop).err().unwrap_or(
                    AgentError::Refused {
                        robot: opts.robot,
                        reason: own,
                    },
                )),
                Err(_) => Err(AgentError::Refused {
                    robot: opts.robot,
                    reason: own,
                }),
            };
        }
        let (node, frames, commands) = open_ports(opts)?;
        if let Err(holder) = control.request_join(index, opts.protocol_version, std::process::id())
        {
            return Err(AgentError::Setup(format!(
                "robot {} already has an agent (pid {holder})",
                opts.robot
            )));
        }
        await_answer(&control, opts, started, stop)?;
        let resume = control.resume(index).transpose().map_err(|e| {
            AgentError::Setup(format!(
                "the world's snapshot for robot {} cannot be resumed from: {e}",
                opts.robot
            ))
        })?;
        // The robot's own rig in place of the run's (robots of one run may differ).
        let mut params = control.params();
        params.rig = control.rig(index).unwrap_or(params.rig);
        let welcome = Welcome {
            params,
            run_seed: control.run_seed(),
            lua: control.lua_settings().cloned(),
            resume,
        };
        tracing::debug!(robot = opts.robot, run = %opts.run, "joined");
        Ok(Agent {
            frames,
            commands,
            _node: node,
            control,
            run: opts.run.clone(),
            robot: opts.robot,
            welcome,
        })
    }

    pub fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// Answers frames with `controller` until the run ends: per frame one step, then the
    /// snapshot into this robot's snapshot buffer of the tick, then the command (spoiled by
    /// `misbehave`, for tests). Blocks on the doorbell between frames; never spins.
    pub fn serve(
        self,
        controller: &mut dyn Controller,
        misbehave: Option<Misbehave>,
        stop: &AtomicBool,
    ) -> Result<Ending, AgentError> {
        let index = self.robot as usize - 1;
        // None before frame 0, which is answered like any other.
        let mut last_tick: Option<u64> = None;
        let mut command = Command::idle(self.robot);
        let mut snapshot = Vec::new();
        let mut forged_end_logged = false;
        let report = self.welcome.params.report;
        loop {
            let bell = self.control.frame_bell(index);
            let mut newest = None;
            while let Some(s) = self.frames.receive().map_err(ipc_err("receive a frame"))? {
                if last_tick.is_none_or(|t| s.payload().tick > t) {
                    newest = Some(s);
                }
            }
            if let Some(frame) = newest {
                let frame_received_ns = monotonic_ns();
                let tick = frame.payload().tick;
                command.tick = tick;
                command.robot_id = self.robot;
                controller.answer(frame.payload(), &report, &mut command)?;
                drop(frame);
                snapshot.clear();
                controller.snapshot(&mut snapshot)?;
                if snapshot.len() > SNAPSHOT_BYTES {
                    return Err(ControllerError::SnapshotTooLarge {
                        len: snapshot.len(),
                    }
                    .into());
                }
                command.snapshot = self
                    .control
                    .write_snapshot(index, tick, &snapshot)
                    .map_err(AgentError::Setup)?;
                if let Some(m) = misbehave {
                    misbehave::apply(m, self.robot, &mut command);
                }
                let published = monotonic_ns();
                command.timing.frame_received_ns = frame_received_ns;
                command.timing.compute_ns = published - frame_received_ns;
                command.timing.command_published_ns = published;
                let sample = self
                    .commands
                    .loan_uninit()
                    .map_err(ipc_err("loan a command"))?;
                sample
                    .write_payload(command)
                    .send()
                    .map_err(ipc_err("send a command"))?;
                // Publish first, count in second: a complete count means every command is in.
                self.control.arrive(index, tick);
                last_tick = Some(tick);
                continue;
            }
            match self.control.world_said() {
                Said::Ended => return Ok(Ending::Finished),
                Said::Aborted => return Err(AgentError::WorldAborted(self.run.clone())),
                Said::Unproven(phase) if !forged_end_logged => {
                    forged_end_logged = true;
                    tracing::warn!(
                        robot = self.robot,
                        phase,
                        "the control block says the run ended, but not with the world's \
                         secret: ignored (another process wrote it)"
                    );
                }
                Said::Unproven(_) | Said::Going => {}
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(Ending::Stopped);
            }
            if self.control.wait_frame_bell(index, bell, IDLE_CHECK) == Wake::TimedOut
                && !self.control.world_alive()
            {
                return Err(AgentError::WorldGone(self.run.clone()));
            }
        }
    }
}

/// Waits (bounded, sleeping) for the run's control block: an agent may start before its world
/// is ready. A stale block of a crashed world is not a world.
fn find_world(
    opts: &AgentOptions,
    started: Instant,
    stop: &AtomicBool,
) -> Result<ControlBlock, AgentError> {
    let path = services::control_path(&opts.run);
    loop {
        match ControlBlock::open(&path) {
            Ok(cb) if cb.world_alive() => {
                if cb.run_id() != opts.run {
                    return Err(AgentError::Setup(format!(
                        "{} belongs to run {:?}, not {:?}",
                        path.display(),
                        cb.run_id(),
                        opts.run
                    )));
                }
                return Ok(cb);
            }
            Ok(_) | Err(OpenError::NotReady) => {}
            Err(e) => return Err(AgentError::Setup(e.to_string())),
        }
        if stop.load(Ordering::Relaxed) || started.elapsed() >= opts.connect_timeout {
            return Err(AgentError::Setup(format!(
                "no world serves run {:?}: {} did not appear within {:.1} s (wrong run id?)",
                opts.run,
                path.display(),
                opts.connect_timeout.as_secs_f64()
            )));
        }
        std::thread::sleep(APPEAR_POLL);
    }
}

fn await_answer(
    control: &ControlBlock,
    opts: &AgentOptions,
    started: Instant,
    stop: &AtomicBool,
) -> Result<(), AgentError> {
    let index = opts.robot as usize - 1;
    loop {
        let bell = control.doorbell();
        match control.join_state(index) {
            control::join::ACCEPTED => return Ok(()),
            control::join::REFUSED => {
                let reason = control.refusal(index);
                control.release_slot(index);
                return Err(AgentError::Refused {
                    robot: opts.robot,
                    reason,
                });
            }
            _ => {}
        }
        if !control.world_alive() {
            return Err(AgentError::WorldGone(opts.run.clone()));
        }
        if stop.load(Ordering::Relaxed) || started.elapsed() >= opts.connect_timeout * 2 {
            control.release_slot(index);
            return Err(AgentError::Setup(format!(
                "the world of run {} did not answer robot {}'s join",
                opts.run, opts.robot
            )));
        }
        control.wait_doorbell(bell, IDLE_CHECK);
    }
}

type Ports = (
    Node<ipc::Service>,
    Subscriber<ipc::Service, SensorFrame, ()>,
    Publisher<ipc::Service, Command, ()>,
);

/// Opens (never creates) this robot's services: the world created them with the limits the
/// whole run needs.
fn open_ports(opts: &AgentOptions) -> Result<Ports, AgentError> {
    let cfg = services::agent_config(&opts.run).map_err(AgentError::Setup)?;
    let node = NodeBuilder::new()
        .name(&NodeName::new(&format!("agent-{}", opts.robot)).map_err(ipc_err("node name"))?)
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc_err("cannot create the agent's node"))?;
    let frames_name = services::frames(&opts.run, opts.robot);
    let frames = node
        .service_builder(
            &frames_name
                .as_str()
                .try_into()
                .map_err(ipc_err("service name"))?,
        )
        .publish_subscribe::<SensorFrame>()
        .open()
        .map_err(ipc_err(&frames_name))?
        .subscriber_builder()
        .buffer_size(2)
        .create()
        .map_err(ipc_err(&format!("subscriber of {frames_name}")))?;
    let commands_name = services::commands(&opts.run, opts.robot);
    let commands = node
        .service_builder(
            &commands_name
                .as_str()
                .try_into()
                .map_err(ipc_err("service name"))?,
        )
        .publish_subscribe::<Command>()
        .open()
        .map_err(ipc_err(&commands_name))?
        .publisher_builder()
        .create()
        .map_err(ipc_err(&format!("publisher of {commands_name}")))?;
    Ok((node, frames, commands))
}
