//! Fault injection in a distributed run (the schedule's meaning is [`crate::run::faults`]):
//! real signals to the agents' processes, sent by the world server at the start of the
//! scheduled tick (it knows every agent's pid from the join).
//!
//! - A kill is SIGKILL, then a wait (bounded) until the process is gone or a zombie; the
//!   robot fails at the scheduled tick whatever that wait measured, which is the detection
//!   latency in the fault log.
//! - With `--respawn`, the world frees the robot's slot, stores the snapshot of the last
//!   committed tick in it, asks the launcher for a new agent (a [`WorldEvent::Respawn`] on
//!   stdout), and waits for it to join before the tick's frames go out: the new agent
//!   answers this tick's frame from the snapshot, so nothing of the robot is lost.
//! - A hang is SIGSTOP (and a wait until the process is stopped); the exchange's deadline
//!   decides whether the robot fails. `ID@TICK:SECS` hangs are resumed by a timer thread,
//!   `--resume` ones at their tick; every agent still stopped is resumed when the run ends,
//!   so that it sees the end and exits.
//! - `--kill-world` is the world sending itself SIGKILL at the start of that tick.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use protocol::{Command, SensorFrame, SnapshotRef};

use super::ShmTransport;
use super::events::{RespawnRequest, WorldEvent};
use crate::run::faults::{FaultAction, FaultInjector, FaultSchedule};
use crate::run::result::{FaultRecord, LossCause};
use crate::run::transport::{RobotLoss, Transport, TransportError};

/// How long a killed process may take to disappear before the world stops watching (it
/// fails the robot at the scheduled tick either way).
const KILL_WAIT: Duration = Duration::from_secs(1);
/// How long a SIGSTOPped process may take to stop.
const STOP_WAIT: Duration = Duration::from_millis(200);
/// How long the world waits for a respawned agent to join.
pub(crate) const RESPAWN_TIMEOUT: Duration = Duration::from_secs(10);

/// Waits until `pid` is gone or a zombie; returns how long that took.
pub(crate) fn await_gone(pid: u32, sent: Instant) -> Option<Duration> {
    while sent.elapsed() < KILL_WAIT {
        match crate::server::procs::state(pid) {
            None | Some('Z') | Some('X') => return Some(sent.elapsed()),
            _ => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    None
}

/// Sends `pid` SIGKILL and waits until it is gone; how long that took, `None` if it was still
/// there after [`KILL_WAIT`] (the robot fails, or is replaced, at its tick either way).
pub(crate) fn kill_and_await(pid: u32) -> Option<Duration> {
    let sent = Instant::now();
    signal(pid, Signal::SIGKILL);
    let took = await_gone(pid, sent);
    if took.is_none() {
        tracing::warn!(pid, "a killed agent is still there after {KILL_WAIT:?}");
    }
    took
}

/// Per robot, the snapshot of its last committed command: what a new agent resumes from.
/// The world's [`FaultyShm`] and a host's bridge both keep one.
pub(crate) struct Committed(Vec<SnapshotRef>);

impl Committed {
    pub(crate) fn new(robots: usize) -> Committed {
        Committed(vec![SnapshotRef::NONE; robots])
    }

    /// Records the snapshots of tick `tick`'s commands of live robots.
    pub(crate) fn record(&mut self, tick: u64, live: &[bool], commands: &[Command]) {
        for (i, c) in commands.iter().enumerate() {
            // A malformed snapshot (counted by the world) is no state to restart from.
            if live[i] && c.tick == tick && c.snapshot.in_bounds() {
                self.0[i] = c.snapshot;
            }
        }
    }

    /// Frees robot `robot`'s slot in `shm` for a new agent that resumes at tick `tick` from
    /// the last committed snapshot (tick 1 has none: the new agent starts fresh). The dead
    /// agent must be gone.
    pub(crate) fn free_slot(
        &self,
        shm: &ShmTransport,
        robot: u32,
        tick: u64,
    ) -> Result<(), String> {
        let i = robot as usize - 1;
        let (from, snapshot) = if tick > 1 {
            (tick - 1, self.0[i])
        } else {
            (0, SnapshotRef::NONE)
        };
        let control = shm.control();
        // Bytes that changed since their tick was committed are no state to restart from.
        let resumable = control.set_resume(i, from, &snapshot);
        control.release_slot(i);
        resumable.map_err(|e| format!("robot {robot} cannot be resumed: {e}"))
    }
}

fn await_stopped(pid: u32) -> bool {
    let sent = Instant::now();
    while sent.elapsed() < STOP_WAIT {
        match crate::server::procs::state(pid) {
            Some('T') | Some('t') => return true,
            None | Some('Z') | Some('X') => return false,
            _ => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    false
}

fn signal(pid: u32, sig: Signal) {
    if pid == 0 {
        return;
    }
    if let Err(e) = kill(Pid::from_raw(pid as i32), sig) {
        tracing::warn!(pid, "cannot send {sig}: {e}");
    }
}

/// The world server's transport with a fault schedule.
pub struct FaultyShm {
    /// `None` only once finished. Dropped after our own Drop has resumed stopped agents.
    inner: Option<ShmTransport>,
    injector: FaultInjector,
    committed: Committed,
    /// Per robot: its agent is SIGSTOPped and not resumed yet.
    stopped: Vec<bool>,
    timers: Vec<JoinHandle<()>>,
    cancel: Arc<AtomicBool>,
    notes: Vec<FaultRecord>,
    /// Whether a launcher reads our event lines (and so can respawn agents).
    events: bool,
    /// The last tick asked about early frames, and whether it may bring a fault.
    quiet_tick: Option<(u64, bool)>,
}

impl FaultyShm {
    pub fn new(inner: ShmTransport, schedule: FaultSchedule, seed: u64, events: bool) -> FaultyShm {
        let robots = inner.robot_count();
        if schedule.respawn && !events {
            tracing::warn!(
                "--respawn needs a launcher to start new agents; without one a killed robot fails"
            );
        }
        FaultyShm {
            inner: Some(inner),
            injector: FaultInjector::new(schedule, seed, robots as u32),
            committed: Committed::new(robots),
            stopped: vec![false; robots],
            timers: Vec::new(),
            cancel: Arc::new(AtomicBool::new(false)),
            notes: Vec::new(),
            events,
            quiet_tick: None,
        }
    }

    pub fn inner_mut(&mut self) -> &mut ShmTransport {
        self.inner
            .as_mut()
            .expect("the transport lives until finish")
    }

    /// Ends the run: resumes every stopped agent (so it sees the end), then lets the
    /// inner transport tell the agents and wait for them.
    pub fn finish(mut self) {
        self.release();
        if let Some(inner) = self.inner.take() {
            inner.finish();
        }
    }

    fn inner(&self) -> &ShmTransport {
        self.inner
            .as_ref()
            .expect("the transport lives until finish")
    }

    fn release(&mut self) {
        self.cancel.store(true, Ordering::SeqCst);
        for t in self.timers.drain(..) {
            let _ = t.join();
        }
        let Some(inner) = self.inner.as_ref() else {
            return;
        };
        for i in 0..self.stopped.len() {
            if std::mem::take(&mut self.stopped[i]) {
                signal(inner.agent_pid(i), Signal::SIGCONT);
            }
        }
    }

    fn kill_agent(&mut self, robot: u32) -> Option<Duration> {
        let i = robot as usize - 1;
        self.stopped[i] = false;
        kill_and_await(self.inner().agent_pid(i))
    }

    /// Replaces robot `robot`'s dead agent: frees its slot with the last committed
    /// snapshot, asks the launcher for a new agent, and waits for it to join.
    fn respawn(&mut self, robot: u32, tick: u64) -> Result<u32, String> {
        let i = robot as usize - 1;
        self.committed.free_slot(self.inner(), robot, tick)?;
        if !self.events {
            return Err("no launcher to start a new agent".to_string());
        }
        WorldEvent::Respawn(RespawnRequest { robot, tick }).emit();
        self.inner_mut().rejoin(i, RESPAWN_TIMEOUT)
    }
}

impl Drop for FaultyShm {
    fn drop(&mut self) {
        // An error or a panic: resume stopped agents before the inner transport tells
        // them the run is over.
        self.release();
    }
}

impl Transport for FaultyShm {
    fn name(&self) -> &'static str {
        self.inner().name()
    }

    fn early_frames(
        &mut self,
        tick: u64,
        ready: &[SensorFrame],
        live: &[bool],
    ) -> Result<(), TransportError> {
        let acts = match self.quiet_tick {
            Some((t, acts)) if t == tick => acts,
            _ => {
                let acts = self.injector.may_act_at(tick);
                self.quiet_tick = Some((tick, acts));
                acts
            }
        };
        if acts {
            return Ok(());
        }
        self.inner_mut().early_frames(tick, ready, live)
    }

    fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
        let mut losses = self.inner_mut().before_exchange(tick);
        for action in self.injector.at_tick(tick) {
            match action {
                FaultAction::KillWorld => {
                    tracing::warn!(tick, "--kill-world: the world kills itself");
                    let _ = nix::sys::signal::raise(Signal::SIGKILL);
                }
                FaultAction::Kill {
                    robot,
                    chaos,
                    respawn,
                } => {
                    let took = self.kill_agent(robot);
                    let detection_ms = took.map(|d| d.as_secs_f64() * 1e3);
                    tracing::info!(robot, tick, chaos, ?detection_ms, "killed an agent");
                    if respawn {
                        let started = Instant::now();
                        match self.respawn(robot, tick) {
                            Ok(pid) => {
                                tracing::info!(
                                    robot,
                                    tick,
                                    pid,
                                    ms = started.elapsed().as_secs_f64() * 1e3,
                                    "a new agent took over"
                                );
                                self.notes.push(FaultRecord {
                                    tick,
                                    robot,
                                    kind: LossCause::Respawned,
                                    detection_ms,
                                    detail: None,
                                });
                                continue;
                            }
                            Err(e) => {
                                tracing::warn!(robot, tick, "respawn failed: {e}");
                                self.injector.note_lost(robot);
                            }
                        }
                    }
                    losses.push(RobotLoss {
                        robot,
                        cause: LossCause::Killed,
                        detection_ms,
                    });
                }
                FaultAction::Stop {
                    robot,
                    resume_after,
                    ..
                } => {
                    let i = robot as usize - 1;
                    let pid = self.inner().agent_pid(i);
                    signal(pid, Signal::SIGSTOP);
                    self.stopped[i] = true;
                    if !await_stopped(pid) {
                        tracing::warn!(robot, pid, "a hung agent did not stop in {STOP_WAIT:?}");
                    }
                    tracing::info!(robot, tick, pid, ?resume_after, "hung an agent");
                    if let Some(after) = resume_after {
                        let cancel = self.cancel.clone();
                        self.timers.push(std::thread::spawn(move || {
                            let until = Instant::now() + after;
                            while Instant::now() < until && !cancel.load(Ordering::SeqCst) {
                                std::thread::sleep(
                                    (until - Instant::now()).min(Duration::from_millis(5)),
                                );
                            }
                            signal(pid, Signal::SIGCONT);
                        }));
                    }
                }
                FaultAction::Continue { robot } => {
                    let i = robot as usize - 1;
                    if std::mem::take(&mut self.stopped[i]) {
                        signal(self.inner().agent_pid(i), Signal::SIGCONT);
                        tracing::info!(robot, tick, "resumed an agent");
                    }
                }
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
        let losses = self.inner_mut().exchange(tick, frames, live, commands)?;
        for l in &losses {
            self.injector.note_lost(l.robot);
        }
        self.committed.record(tick, live, commands);
        Ok(losses)
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        let mut notes = self.inner_mut().fault_notes();
        notes.append(&mut self.notes);
        notes
    }
}
