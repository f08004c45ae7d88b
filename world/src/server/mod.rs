//! The world server's side of the distributed lockstep: one world process, one robot-agent
//! process per robot, frames and commands over iceoryx2, wake-ups through the run's control
//! block ([`protocol::ipc::control`]).
//!
//! Why it looks like this (figures in `docs/transport.md`, measured on the 2-core machine):
//! - Every service is created here, before any agent exists, and agents only open them: QoS
//!   given at open is a minimum, so an agent that created a service first would fix its limits
//!   too low for everyone else.
//! - One frame service and one command service per robot: a shared frame service would copy
//!   all 50 frames into all 50 queues, and a per-robot command service tells the world who
//!   sent a command even when the command itself claims another robot (which the world then
//!   counts as `wrong_robot`, via [`crate::World`]'s own checks).
//! - Wake-ups are not iceoryx2 events: an event costs one syscall per listener, which capped
//!   the lockstep near 2,000 ticks/s. One futex doorbell wakes every agent with one syscall and
//!   the last arrival alone wakes the world, which roughly doubled the rate.
//! - Every wait is bounded. A tick waits in slices ([`SLICE`]); after each slice the server
//!   looks for dead agents among the missing ones, and after the deadline it gives up on the
//!   rest as unresponsive. The run goes on without them, and their late answers are not
//!   counted.
//! - A command is taken only if its agent's slot says it answered this tick, so the commands
//!   the session applies are exactly one per live robot per tick, in robot-id order: the same
//!   inputs as the in-process oracle, hence the same digest.
//! - The control block is agent-writable, so the world reads it as untrusted input (see
//!   [`protocol::ipc::control`]'s "Trust"): the layout is its own copy, a pid is believed only once
//!   it checks out ([`procs::AgentProc`]), and a slot holding what no agent of the protocol
//!   writes (a join state other than accepted, another pid than the one accepted, a tick the
//!   world has not reached) fails its robot as [`LossCause::CorruptSlot`], with the value in
//!   the log. A forged end or a replaced path cannot stop the run; a truncation through the
//!   path fails.
//!
//! Fault injection plugs in at [`ShmTransport::before_exchange`] and at the two places
//! marked "fault hooks" (loss detection, slot release for a restarted agent); latency
//! measurement reads the timestamps the frames and commands already carry.

pub mod cleanup;
pub mod events;
pub mod faults;
pub mod hosts;
mod join;
pub(crate) mod procs;
pub mod progress;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::ipc::control::{self, ControlBlock, Handover, Wake};
use protocol::ipc::services;
use protocol::lua::LuaSettings;
use protocol::{Command, ControllerParams, SensorFrame};

use crate::run::latency::{AgentSample, LatencyRecorder, LatencySummary};
use crate::run::result::LossCause;
use crate::run::transport::{RobotLoss, Transport, TransportError};
use crate::run::{RunSpec, TransportKind};

pub use events::{RespawnRequest, WorldEvent};
pub use faults::FaultyShm;
pub use procs::{AgentProc, raise_fd_limit};
pub use protocol::monotonic_ns;

/// How often a waiting world looks for dead agents among the missing ones.
pub const SLICE: Duration = Duration::from_millis(10);

/// Agents get this long to leave after the world ends, before the world cleans up.
const LEAVE_GRACE: Duration = Duration::from_millis(1000);

#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("{0}")]
    Setup(String),
    #[error("iceoryx2: {0}")]
    Ipc(String),
    #[error("{0}")]
    Join(String),
    #[error("interrupted while waiting for agents")]
    Interrupted,
}

fn ipc_err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> ServerError + '_ {
    move |e| ServerError::Ipc(format!("{what}: {e:?}"))
}

#[derive(Clone, Debug)]
pub struct ServerOptions {
    /// How long the world waits for the next agent to join (each first join starts the wait
    /// again).
    pub join_timeout: Duration,
    /// How long a tick waits for an agent before declaring it unresponsive.
    pub deadline: Duration,
    /// Robots per doorbell group: each group is woken as soon as its frames are out. Raised
    /// to `robots / 32` (rounded up) when smaller, so that no two groups share a futex bit.
    pub bell_group: u32,
}

impl ServerOptions {
    /// The options a run spec asks for.
    pub fn of(spec: &RunSpec) -> ServerOptions {
        ServerOptions {
            join_timeout: spec.lockstep.join_timeout,
            deadline: spec.faults.deadline,
            bell_group: spec
                .lockstep
                .bell_group
                .unwrap_or(control::DEFAULT_BELL_GROUP),
        }
    }
}

type FramePub = Publisher<ipc::Service, SensorFrame, ()>;
type CommandSub = Subscriber<ipc::Service, Command, ()>;

/// Bad input seen from one robot, logged once per kind so that a misbehaving agent cannot
/// flood the log (the world counts every occurrence in `command_issues`).
#[derive(Default, Clone, Copy)]
struct Logged {
    wrong_tick: bool,
    wrong_robot: bool,
    wheels: bool,
    scanner: bool,
    snapshot: bool,
}

/// The world server's transport. Created before any agent starts; [`ShmTransport::await_agents`]
/// waits for all of them; then `session::run` drives it tick by tick.
pub struct ShmTransport {
    // Ports before the node: fields drop in order, and a node must outlive its ports.
    frames: Vec<FramePub>,
    commands: Vec<CommandSub>,
    _node: Node<ipc::Service>,
    control: ControlBlock,
    run: String,
    robots: usize,
    /// Per robot: its agent, once its claimed pid checked out.
    agents: Vec<Option<AgentProc>>,
    /// Per robot: why its slot or its new agent did not check out outside an exchange (a
    /// respawn), reported as a loss at the next exchange.
    corrupt: Vec<Option<String>>,
    options: ServerOptions,
    logged: Vec<Logged>,
    finished: bool,
    /// Latency measurement, when enabled.
    latency: Option<Latency>,
    /// The tick whose frames are going out while the world still senses the rest.
    outgoing: Option<Outgoing>,
    /// The robots whose agents join here, when not all of them (a host bridge serves the
    /// robots of its host only).
    served: Option<Vec<bool>>,
}

/// How far the frames of one tick have gone out: published up to `sent`, doorbell groups rung
/// up to `rung` (robot indices).
#[derive(Clone, Copy, Debug)]
struct Outgoing {
    tick: u64,
    sent: usize,
    rung: usize,
    first_publish_ns: u64,
}

/// The world's side of latency measurement: the recorder, and per robot the publish time of
/// its current frame.
struct Latency {
    recorder: LatencyRecorder,
    published_ns: Vec<u64>,
    /// When the previous exchange ended: the gap to the next one is the world's own work.
    last_end_ns: Option<u64>,
}

impl ShmTransport {
    /// Creates the run's iceoryx2 services and control block, which hands every agent the
    /// controller parameters, its robot's own rig (`rigs`, robot 1 first: the scenario's
    /// `Scenario::rigs`) and, for a run with a Lua controller, its Lua settings
    /// ([`RunSpec::lua_settings`]). What crashed runs left on the machine (any run id,
    /// [`services::clean_dead_runs`]) and stale resources of a crashed earlier run with the
    /// same id are removed first, through iceoryx2.
    pub fn create(
        run: &str,
        robots: u32,
        run_seed: u64,
        params: &ControllerParams,
        rigs: &[protocol::devices::Rig],
        lua: Option<&LuaSettings>,
        options: ServerOptions,
    ) -> Result<ShmTransport, ServerError> {
        let cfg = services::run_config(run).map_err(ServerError::Setup)?;
        // In a child process: iceoryx2's cleanup trusts the files it cleans, which any agent
        // of a dead run may have damaged (`cleanup`).
        match cleanup::clean_isolated(run, true, false).map_err(ServerError::Setup)? {
            cleanup::Cleaned::Clean => {}
            cleanup::Cleaned::InUse => {
                return Err(ServerError::Setup(format!(
                    "run id {run} is in use: live iceoryx2 nodes belong to it"
                )));
            }
        }
        let path = services::control_path(run);
        let node = NodeBuilder::new()
            .name(&NodeName::new("world").map_err(ipc_err("node name"))?)
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(ipc_err("cannot create the world's node"))?;
        let mut frames = Vec::with_capacity(robots as usize);
        let mut commands = Vec::with_capacity(robots as usize);
        for id in 1..=robots {
            frames.push(create_frames(&node, run, id)?);
            commands.push(create_commands(&node, run, id)?);
        }
        // Last: agents look for the control block and find everything else ready.
        // At most 32 groups, one futex bit each: a shared bit would wake another group early.
        let bell_group = options.bell_group.max(robots.div_ceil(32));
        let handed = Handover {
            run_seed,
            params,
            rigs,
            lua,
        };
        let control = ControlBlock::create_grouped(&path, run, robots, &handed, bell_group)
            .map_err(|e| ServerError::Setup(format!("control block {}: {e}", path.display())))?;
        Ok(ShmTransport {
            frames,
            commands,
            _node: node,
            control,
            run: run.to_string(),
            robots: robots as usize,
            agents: (0..robots).map(|_| None).collect(),
            corrupt: vec![None; robots as usize],
            options,
            logged: vec![Logged::default(); robots as usize],
            finished: false,
            latency: None,
            outgoing: None,
            served: None,
        })
    }

    pub fn run_id(&self) -> &str {
        &self.run
    }

    pub fn robot_count(&self) -> usize {
        self.robots
    }

    /// The pid of robot index `i`'s agent while it lives (0 before it joined and once it
    /// exited, so that no signal reaches whoever gets the pid next). Fault injection signals
    /// it.
    pub fn agent_pid(&self, i: usize) -> u32 {
        self.agents[i]
            .as_ref()
            .filter(|a| a.alive())
            .map_or(0, |a| a.pid())
    }

    /// Fault hook: waits, at most `timeout`, for a restarted agent to take over robot index
    /// `i`, whose slot the caller freed. The claim goes through the join desk, as at the
    /// start; returns the new agent's pid, or why no agent took over.
    pub fn rejoin(&mut self, i: usize, timeout: Duration) -> Result<u32, String> {
        self.agents[i] = None;
        self.logged[i] = Logged::default();
        let mut desk = join::Desk::for_one(self.robots, i);
        let until = Instant::now() + timeout;
        loop {
            let bell = self.control.world_bell();
            if desk.serve(&self.control, &mut self.agents) {
                self.control.ring();
            }
            if let Some(agent) = self.agents[i].as_ref() {
                self.corrupt[i] = None;
                return Ok(agent.pid());
            }
            if let Some(reason) = desk.refusal(i) {
                return Err(format!("the new agent was refused: {reason}"));
            }
            let now = Instant::now();
            if now >= until {
                return Err(format!("no new agent joined within {timeout:?}"));
            }
            self.control
                .wait_world_bell(bell, (until - now).min(Duration::from_millis(20)));
        }
    }

    /// The run's control block, for fault hooks that re-run the join handshake of one robot.
    pub fn control(&self) -> &ControlBlock {
        &self.control
    }

    /// Awaits agents for `robots` (ids) alone: the others are served elsewhere, and the
    /// exchanges that follow never have them live.
    pub fn serve_only(&mut self, robots: &[u32]) {
        let mut served = vec![false; self.robots];
        for &r in robots {
            if let Some(s) = served.get_mut((r as usize).wrapping_sub(1)) {
                *s = true;
            }
        }
        self.served = Some(served);
    }

    /// Waits until every robot's agent has joined. Refuses agents of another protocol
    /// version, with a message both sides log. Fails once the join timeout passes without a
    /// robot joining for the first time, naming the missing robots: a launcher starts its
    /// agents one after another (about 70 ms each on a loaded 2-core machine, so 1,000 take
    /// more than a minute), and what the timeout is to catch is a start that stalls, not a
    /// long one. Each robot extends the wait once, so it stays bounded.
    pub fn await_agents(&mut self, stop: &AtomicBool) -> Result<(), ServerError> {
        let mut desk = match &self.served {
            Some(served) => join::Desk::for_some(served),
            None => join::Desk::new(self.robots),
        };
        let mut deadline = Instant::now() + self.options.join_timeout;
        let mut most_joined = 0;
        loop {
            let bell = self.control.world_bell();
            if desk.serve(&self.control, &mut self.agents) {
                self.control.ring();
            }
            if desk.all_joined() {
                break;
            }
            if desk.joined() > most_joined {
                most_joined = desk.joined();
                deadline = Instant::now() + self.options.join_timeout;
            }
            if stop.load(Ordering::Relaxed) {
                return Err(ServerError::Interrupted);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ServerError::Join(
                    desk.missing_report(&self.control, self.options.join_timeout),
                ));
            }
            if self
                .control
                .wait_world_bell(bell, (deadline - now).min(SLICE * 10))
                == Wake::TimedOut
            {
                desk.forget_dead(&self.control, &mut self.agents);
            }
        }
        tracing::info!(robots = self.robots, "every agent joined");
        self.control.set_phase(control::phase::RUNNING);
        Ok(())
    }

    /// Ends the run: agents see the phase and exit, then the world removes the run's
    /// resources through iceoryx2 once they are gone.
    pub fn finish(mut self) {
        self.finished = true;
        self.warn_if_replaced();
        self.control.set_phase(control::phase::ENDED);
        self.await_agents_gone();
    }

    fn await_agents_gone(&self) {
        let until = Instant::now() + LEAVE_GRACE;
        while Instant::now() < until && self.agents.iter().flatten().any(|a| a.alive()) {
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn warn_if_replaced(&self) {
        if !self.control.still_published() {
            tracing::warn!(
                path = %self.control.path().display(),
                "the control block's path was replaced or removed during the run: the world \
                 served on through its own mapping, but new agents could not find it"
            );
        }
    }

    /// Why robot index `i`'s slot cannot be an answer to tick `tick` from the agent the world
    /// accepted; `None` when it may be.
    fn slot_fault(&self, i: usize, tick: u64) -> Option<String> {
        slot_fault(
            &self.control,
            i,
            self.agents[i].as_ref().map(|a| a.pid()),
            tick,
        )
    }

    /// Measures latencies from now on (see [`crate::run::latency`]). Only timestamps the
    /// frames and commands carry anyway are read; the simulation never sees any of it.
    pub fn enable_latency(&mut self) {
        self.latency = Some(Latency {
            recorder: LatencyRecorder::new(self.name(), self.robots),
            published_ns: vec![0; self.robots],
            last_end_ns: None,
        });
    }

    /// The latencies measured so far, if enabled.
    pub fn latency_summary(&mut self) -> Option<LatencySummary> {
        self.latency.as_mut().map(|l| l.recorder.summary())
    }

    /// Publishes robot index `i`'s frame; returns its publish timestamp.
    fn publish(&mut self, i: usize, frame: &SensorFrame) -> Result<u64, TransportError> {
        let sample = self.frames[i]
            .loan_uninit()
            .map_err(|e| TransportError::Failed(format!("loan for robot {}: {e:?}", i + 1)))?;
        let mut sample = sample.write_payload(*frame);
        let now = monotonic_ns();
        sample.payload_mut().timing.world_publish_ns = now;
        sample
            .send()
            .map_err(|e| TransportError::Failed(format!("frame to robot {}: {e:?}", i + 1)))?;
        Ok(now)
    }

    /// Publishes the live robots' frames in `frames[from..]` of tick `tick`, opening the tick
    /// first if this is its first frame out, and rings every doorbell group whose frames are
    /// all out (all of them when `last`).
    fn send_frames(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        last: bool,
    ) -> Result<Outgoing, TransportError> {
        let mut out = match self.outgoing {
            Some(o) if o.tick == tick => o,
            _ => {
                let expected = live.iter().take(self.robots).filter(|&&l| l).count();
                self.control.arm(tick, expected as u32);
                Outgoing {
                    tick,
                    sent: 0,
                    rung: 0,
                    first_publish_ns: 0,
                }
            }
        };
        let end = frames.len().min(self.robots);
        for i in out.sent..end {
            if !live[i] {
                continue;
            }
            let at = self.publish(i, &frames[i])?;
            if out.first_publish_ns == 0 {
                out.first_publish_ns = at;
            }
            if let Some(l) = self.latency.as_mut() {
                l.published_ns[i] = at;
            }
        }
        out.sent = out.sent.max(end);
        let group = self.control.bell_group() as usize;
        let ring_to = if last {
            self.robots
        } else {
            out.sent / group * group
        };
        if ring_to > out.rung {
            if out.rung == 0 && ring_to == self.robots {
                self.control.ring();
            } else {
                self.control.ring_robots(out.rung, ring_to);
            }
            out.rung = ring_to;
        }
        self.outgoing = Some(out);
        Ok(out)
    }

    /// Robot index `i`'s answer to `tick`: the first sample for this tick if there is one,
    /// else the newest (a wrong-tick answer, which the world counts and refuses). Reading
    /// stops at the answer: anything an agent sent after it is older than the next tick's
    /// answer, so the next look passes over it, and a well-behaved agent costs one receive.
    fn take_command(&mut self, i: usize, tick: u64) -> Result<Option<Command>, TransportError> {
        let mut chosen: Option<Command> = None;
        while let Some(s) = self.commands[i]
            .receive()
            .map_err(|e| TransportError::Failed(format!("command of robot {}: {e:?}", i + 1)))?
        {
            let c = *s.payload();
            chosen = Some(c);
            if c.tick == tick {
                break;
            }
        }
        Ok(chosen)
    }

    /// Takes robot index `i`'s answer to `tick` into `commands[i]`, checked; `received_ns` is
    /// when the world saw its arrival (0 when not measuring).
    fn collect(
        &mut self,
        i: usize,
        tick: u64,
        received_ns: u64,
        commands: &mut [Command],
    ) -> Result<(), TransportError> {
        let Some(mut c) = self.take_command(i, tick)? else {
            // Counted in without a command: leave the previous one, which the world refuses
            // as an answer to another tick.
            tracing::warn!(robot = i + 1, tick, "arrival without a command");
            return Ok(());
        };
        self.inspect(i, tick, &mut c);
        // Latency counts steps, not frame 0's answer (the controllers' initialisation).
        if protocol::is_step(tick)
            && let Some(l) = self.latency.as_mut()
        {
            l.recorder.record_agent(
                i,
                &AgentSample {
                    world_publish_ns: l.published_ns[i],
                    frame_received_ns: c.timing.frame_received_ns,
                    compute_ns: c.timing.compute_ns,
                    command_published_ns: c.timing.command_published_ns,
                    world_received_ns: received_ns,
                },
            );
        }
        commands[i] = c;
        Ok(())
    }

    /// Logs, once per kind and robot, what the world's checks of this command
    /// ([`Command::issues`]) find wrong in it; the world counts every occurrence.
    fn inspect(&mut self, i: usize, tick: u64, c: &mut Command) {
        let id = i as u32 + 1;
        let log = &mut self.logged[i];
        let found = c.issues(tick, id);
        if found.wrong_tick > 0 && !log.wrong_tick {
            log.wrong_tick = true;
            tracing::warn!(
                robot = id,
                tick,
                got = c.tick,
                "command for another tick: refused and counted"
            );
        }
        if found.wrong_robot > 0 && !log.wrong_robot {
            log.wrong_robot = true;
            tracing::warn!(
                robot = id,
                got = c.robot_id,
                "command names another robot: refused and counted"
            );
        }
        if found.non_finite_wheels + found.clamped_wheels > 0 && !log.wheels {
            log.wheels = true;
            tracing::warn!(
                robot = id,
                left = c.wheels.left_cm_s,
                right = c.wheels.right_cm_s,
                "impossible wheel speeds: repaired and counted"
            );
        }
        if found.bad_scanner > 0 && !log.scanner {
            log.scanner = true;
            tracing::warn!(
                robot = id,
                drive = c.distance_scanner.drive,
                value = c.distance_scanner.value,
                "impossible distance-scanner drive: ignored and counted"
            );
        }
        if found.malformed_snapshots > 0 && !log.snapshot {
            log.snapshot = true;
            tracing::warn!(
                robot = id,
                len = c.snapshot.len,
                "malformed snapshot: never stored for a restart, and counted"
            );
        }
    }
}

impl ShmTransport {
    fn corrupt_loss(&self, i: usize, tick: u64, reason: &str, since: Option<Instant>) -> RobotLoss {
        tracing::warn!(
            robot = i + 1,
            tick,
            "robot {} fails: its slot in the control block is corrupt: {reason}",
            i + 1
        );
        RobotLoss {
            robot: i as u32 + 1,
            cause: LossCause::CorruptSlot,
            detection_ms: since.map(|s| s.elapsed().as_secs_f64() * 1e3),
        }
    }
}

/// Why robot index `i`'s slot, as it stands, cannot come from the agent the world accepted
/// (pid `accepted`) during tick `tick`: a join state other than accepted, another pid, or an
/// arrival at a tick the world has not reached. `None` when it may.
pub fn slot_fault(
    control: &ControlBlock,
    i: usize,
    accepted: Option<u32>,
    tick: u64,
) -> Option<String> {
    let state = control.join_state(i);
    if state != control::join::ACCEPTED {
        return Some(format!(
            "join state {state} where the world accepted the agent ({})",
            control::join::ACCEPTED
        ));
    }
    let pid = control.agent_pid(i);
    if let Some(accepted) = accepted
        && pid != accepted
    {
        return Some(format!(
            "agent pid {pid} where the world accepted pid {accepted}"
        ));
    }
    let arrived = control.arrived(i);
    if arrived != u64::MAX && arrived > tick {
        return Some(format!(
            "arrived at tick {arrived} while the world is at tick {tick}"
        ));
    }
    None
}

impl Transport for ShmTransport {
    fn name(&self) -> &'static str {
        TransportKind::Shm.name()
    }

    /// Sends each doorbell group's frames as soon as the world has them: the group's agents
    /// then think on the other core while the world senses the next group.
    fn early_frames(
        &mut self,
        tick: u64,
        ready: &[SensorFrame],
        live: &[bool],
    ) -> Result<(), TransportError> {
        self.send_frames(tick, ready, live, false).map(|_| ())
    }

    fn exchange(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<RobotLoss>, TransportError> {
        let mut losses = Vec::new();
        let mut pending: Vec<usize> = Vec::with_capacity(self.robots);
        for i in (0..self.robots).filter(|&i| live[i]) {
            match self.corrupt[i].take() {
                Some(reason) => losses.push(self.corrupt_loss(i, tick, &reason, None)),
                None => pending.push(i),
            }
        }
        let measuring = self.latency.is_some();
        let out = self.send_frames(tick, frames, live, true)?;
        self.outgoing = None;
        let first_publish_ns = out.first_publish_ns;
        let published = Instant::now();
        let mut answered = Vec::with_capacity(pending.len());
        // When the world saw the last arrival (one clock read per look, not per
        // robot).
        let mut last_received_ns = None;
        loop {
            let bell = self.control.world_bell();
            let seen = answered.len();
            pending.retain(|&i| {
                if let Some(reason) = self.slot_fault(i, tick) {
                    losses.push(self.corrupt_loss(i, tick, &reason, Some(published)));
                    false
                } else if self.control.arrived(i) == tick {
                    answered.push(i);
                    false
                } else {
                    true
                }
            });
            if answered.len() > seen {
                // Taken at once: the agents of the first doorbell groups answered while the
                // world was still stepping, and draining them now keeps their share of the
                // work out of the wait for the last one.
                let now = if measuring { monotonic_ns() } else { 0 };
                last_received_ns = Some(now);
                for &i in &answered[seen..] {
                    self.collect(i, tick, now, commands)?;
                }
            }
            if pending.is_empty() {
                break;
            }
            let waited = published.elapsed();
            if waited >= self.options.deadline {
                // Fault hook: unresponsive agents.
                for &i in &pending {
                    tracing::warn!(
                        robot = i + 1,
                        tick,
                        "no answer within the deadline: unresponsive"
                    );
                    losses.push(RobotLoss {
                        robot: i as u32 + 1,
                        cause: LossCause::Unresponsive,
                        detection_ms: Some(waited.as_secs_f64() * 1e3),
                    });
                }
                break;
            }
            let slice = SLICE.min(self.options.deadline - waited);
            if self.control.wait_world_bell(bell, slice) == Wake::TimedOut {
                // Fault hook: dead agents.
                let agents = &self.agents;
                pending.retain(|&i| {
                    let Some(agent) = agents[i].as_ref().filter(|a| !a.alive()) else {
                        return true;
                    };
                    tracing::warn!(robot = i + 1, tick, pid = agent.pid(), "agent died");
                    losses.push(RobotLoss {
                        robot: i as u32 + 1,
                        cause: LossCause::Died,
                        detection_ms: Some(published.elapsed().as_secs_f64() * 1e3),
                    });
                    false
                });
            }
        }
        // The barrier ends with the last receipt (or the give-up), and the world's
        // own work is the gap since the previous exchange ended.
        // A tick without a frame out (every robot failed) has no barrier to measure.
        let tick_times = self
            .latency
            .as_mut()
            .filter(|_| first_publish_ns != 0 && protocol::is_step(tick))
            .map(|l| {
                let end = last_received_ns.unwrap_or_else(monotonic_ns);
                let step = l.last_end_ns.map(|e| first_publish_ns.saturating_sub(e));
                l.last_end_ns = Some(end);
                (step, end.saturating_sub(first_publish_ns))
            });
        if let (Some(l), Some((step, barrier))) = (self.latency.as_mut(), tick_times) {
            l.recorder.record_tick(step, barrier);
        }
        Ok(losses)
    }
}

impl Drop for ShmTransport {
    fn drop(&mut self) {
        if !self.finished {
            // An error or a panic: tell the agents at once instead of letting them time out.
            self.warn_if_replaced();
            self.control.set_phase(control::phase::ABORTED);
            self.await_agents_gone();
        }
        self.frames.clear();
        self.commands.clear();
        // The node itself goes with the struct; what it leaves is cleaned by the next start
        // or by the launcher (`services::clean_run`), which also sees the agents' nodes.
    }
}

fn create_frames(node: &Node<ipc::Service>, run: &str, id: u32) -> Result<FramePub, ServerError> {
    let name = services::frames(run, id);
    let svc = node
        .service_builder(&name.as_str().try_into().map_err(ipc_err("service name"))?)
        .publish_subscribe::<SensorFrame>()
        .max_publishers(1)
        // Room for a restarted agent while the dead one's port is not yet reclaimed.
        .max_subscribers(4)
        .max_nodes(6)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .enable_safe_overflow(true)
        .create()
        .map_err(ipc_err(&name))?;
    svc.publisher_builder()
        .create()
        .map_err(ipc_err(&format!("publisher of {name}")))
}

fn create_commands(
    node: &Node<ipc::Service>,
    run: &str,
    id: u32,
) -> Result<CommandSub, ServerError> {
    let name = services::commands(run, id);
    let svc = node
        .service_builder(&name.as_str().try_into().map_err(ipc_err("service name"))?)
        .publish_subscribe::<Command>()
        .max_publishers(4)
        .max_subscribers(1)
        .max_nodes(6)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(true)
        .create()
        .map_err(ipc_err(&name))?;
    svc.subscriber_builder()
        .buffer_size(4)
        .create()
        .map_err(ipc_err(&format!("subscriber of {name}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use protocol::ipc::control::layout;
    use std::os::unix::fs::FileExt;

    fn block(name: &str, robots: u32) -> ControlBlock {
        let path = std::path::PathBuf::from(format!(
            "/dev/shm/chainsim_unit{name}{}.control",
            std::process::id()
        ));
        ControlBlock::create(&path, name, robots, 1, &ControllerParams::default()).unwrap()
    }

    /// Writes `bytes` at `at` in the block, as any agent could.
    fn scribble(control: &ControlBlock, at: usize, bytes: &[u8]) {
        std::fs::OpenOptions::new()
            .write(true)
            .open(control.path())
            .unwrap()
            .write_all_at(bytes, at as u64)
            .unwrap();
    }

    #[test]
    fn a_slot_is_corrupt_only_when_no_agent_could_have_written_it() {
        let control = block("slotfault", 2);
        let me = std::process::id();
        control
            .request_join(0, protocol::PROTOCOL_VERSION, me)
            .unwrap();
        control.accept(0);
        assert_eq!(
            slot_fault(&control, 0, Some(me), 5),
            None,
            "not arrived yet"
        );
        control.arm(5, 1);
        control.arrive(0, 5);
        assert_eq!(slot_fault(&control, 0, Some(me), 5), None);
        let why = slot_fault(&control, 0, Some(me + 1), 5).unwrap();
        assert!(why.contains(&format!(
            "agent pid {me} where the world accepted pid {}",
            me + 1
        )));
        control.arrive(0, 9);
        let why = slot_fault(&control, 0, Some(me), 5).unwrap();
        assert!(
            why.contains("arrived at tick 9 while the world is at tick 5"),
            "{why}"
        );
        let why = slot_fault(&control, 1, None, 5).unwrap();
        assert!(why.contains("join state 0"), "{why}");
    }

    #[test]
    fn a_claimed_pid_must_check_out_before_the_desk_accepts_it() {
        let control = block("desk", 2);
        let mut agents: Vec<Option<AgentProc>> = vec![None, None];
        let mut desk = join::Desk::new(2);
        // Robot 1 claims the world's own pid, robot 2 the init process's.
        control
            .request_join(0, protocol::PROTOCOL_VERSION, std::process::id())
            .unwrap();
        control
            .request_join(1, protocol::PROTOCOL_VERSION, 1)
            .unwrap();
        assert!(desk.serve(&control, &mut agents));
        assert_eq!(control.join_state(0), control::join::REFUSED);
        assert_eq!(control.join_state(1), control::join::REFUSED);
        assert!(
            control.refusal(1).contains("pid 1"),
            "{}",
            control.refusal(1)
        );
        assert!(agents.iter().all(Option::is_none));
        let report = desk.missing_report(&control, Duration::from_secs(1));
        assert!(report.contains("2 of 2 robots have no agent"), "{report}");
    }

    /// A host's desk awaits its own robots only: a quiet slice (which looks for agents that
    /// died before the start) must not take the robots of other hosts for dead agents, or the
    /// host would wait for them until its join timeout.
    #[test]
    fn a_desk_for_some_robots_never_waits_for_the_others() {
        let control = block("desksome", 3);
        let mut agents: Vec<Option<AgentProc>> = vec![None, None, None];
        let mut desk = join::Desk::for_some(&[false, true, false]);
        desk.forget_dead(&control, &mut agents);
        assert!(!desk.all_joined());
        let report = desk.missing_report(&control, Duration::from_secs(1));
        assert!(
            report.contains("1 of 1 robots have no agent: 2"),
            "{report}"
        );
        control
            .request_join(1, protocol::PROTOCOL_VERSION, std::process::id())
            .unwrap();
        desk.serve(&control, &mut agents);
        // The world's own pid is refused; what matters is that robots 1 and 3 are untouched.
        assert_eq!(control.join_state(0), 0);
        assert_eq!(control.join_state(2), 0);
        desk.forget_dead(&control, &mut agents);
        let report = desk.missing_report(&control, Duration::from_secs(1));
        assert!(report.contains("1 of 1 robots"), "{report}");
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// The world's reads of slots full of arbitrary bytes (join desk, slot checks, loss
        /// reports): never a panic, never an accepted pid that did not check out.
        #[test]
        fn the_world_survives_arbitrary_slots(
            garbage in proptest::collection::vec(any::<u8>(), 3 * layout::SLOT_BYTES),
            tick in any::<u64>(),
        ) {
            let control = block("fuzzslots", 3);
            scribble(&control, layout::SLOTS, &garbage);
            let mut agents: Vec<Option<AgentProc>> = vec![None, None, None];
            let mut desk = join::Desk::new(3);
            desk.serve(&control, &mut agents);
            desk.forget_dead(&control, &mut agents);
            let _ = desk.missing_report(&control, Duration::from_secs(1));
            for (i, a) in agents.iter().enumerate() {
                // Nothing in this test holds the block but the world itself.
                prop_assert!(a.is_none(), "robot {} accepted pid {:?}", i + 1, a);
                let _ = slot_fault(&control, i, Some(std::process::id()), tick);
                let _ = slot_fault(&control, i, None, tick);
            }
        }
    }
}
