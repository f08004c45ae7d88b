//! Every robot's Lua controller in one process, stepped on worker threads: the in-process
//! transport of a Lua run.
//!
//! A Lua state belongs to the thread that made it (mlua's `Lua` is not `Send`), so each
//! worker thread creates and owns the states of a fixed, contiguous range of robots, and
//! never hands them over. Per tick the caller's frames go to every worker, each steps its
//! robots in id order, and the commands come back into their robots' places. The states share
//! nothing, so the commands (and the run's digest) are the same whatever the number of
//! threads and whichever finishes first: the same as one agent process per robot.
//!
//! A robot whose script fails (an error, the instruction budget, the memory limit, a snapshot
//! it cannot take) is reported once at that tick and its state dropped, as its agent process
//! would end; the caller fails the robot.

use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;

use protocol::{Command, SensorFrame};

use super::{LuaConfig, LuaController};
use crate::ControllerError;

/// The worker threads of a run and the robots each owns.
pub struct LuaSwarm {
    workers: Vec<Worker>,
    robots: u32,
}

struct Worker {
    /// Robots `first..first + count`, 1-based.
    first: u32,
    count: u32,
    jobs: Option<Sender<Job>>,
    replies: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
}

enum Job {
    Step {
        tick: u64,
        frames: Vec<SensorFrame>,
        live: Vec<bool>,
        commands: Vec<Command>,
    },
    Respawn {
        robot: u32,
    },
}

enum Reply {
    Stepped {
        commands: Vec<Command>,
        failures: Vec<(u32, ControllerError)>,
    },
    Respawned(Result<(), ControllerError>),
}

/// A robot as its worker holds it.
struct Robot {
    cfg: LuaConfig,
    /// `Err` until the first step reports it, when the controller could not be made (an
    /// agent process would fail at the same tick: it builds its controller after joining).
    lua: Option<Result<LuaController, ControllerError>>,
    /// The snapshot after the last step, when the swarm takes them.
    snapshot: Vec<u8>,
}

impl LuaSwarm {
    /// Controllers for robots 1..=`robots` from `template` (robot id and seed replaced per
    /// robot), on `threads` worker threads (at least one, at most one per robot). With
    /// `snapshots`, every robot's state is captured after every step, as an agent process
    /// does for a run that restarts agents: [`LuaSwarm::respawn`] needs them.
    pub fn new(template: &LuaConfig, robots: u32, threads: usize, snapshots: bool) -> LuaSwarm {
        let threads = threads.clamp(1, robots.max(1) as usize) as u32;
        let mut workers = Vec::with_capacity(threads as usize);
        let mut first = 1;
        for w in 0..threads {
            let count = robots / threads + u32::from(w < robots % threads);
            let cfgs: Vec<LuaConfig> = (first..first + count)
                .map(|id| template.for_robot(id, template.seed))
                .collect();
            let (jobs, job_rx) = mpsc::channel();
            let (reply_tx, replies) = mpsc::channel();
            let thread = std::thread::Builder::new()
                .name(format!("lua-{first}-{}", first + count - 1))
                .spawn(move || serve(cfgs, snapshots, job_rx, reply_tx))
                .ok();
            workers.push(Worker {
                first,
                count,
                jobs: Some(jobs),
                replies,
                thread,
            });
            first += count;
        }
        LuaSwarm { workers, robots }
    }

    pub fn robots(&self) -> u32 {
        self.robots
    }

    /// One tick: steps every robot with `live[i]` on `frames[i]` and writes its command into
    /// `commands[i]` (tick and robot id set as the agent runner sets them). Returns the
    /// robots that failed at this tick, with their errors, in id order; their commands are
    /// left as they were. `Err` when a worker thread is gone (it cannot be, short of a bug).
    pub fn step(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<(u32, ControllerError)>, String> {
        for w in &self.workers {
            let range = w.range();
            w.send(Job::Step {
                tick,
                frames: frames[range.clone()].to_vec(),
                live: live[range.clone()].to_vec(),
                commands: commands[range].to_vec(),
            })?;
        }
        let mut failed = Vec::new();
        for w in &self.workers {
            match w.receive()? {
                Reply::Stepped {
                    commands: theirs,
                    failures,
                } => {
                    commands[w.range()].copy_from_slice(&theirs);
                    failed.extend(failures);
                }
                Reply::Respawned(_) => return Err(w.confused()),
            }
        }
        Ok(failed)
    }

    /// What a respawned agent does: robot `robot`'s state is replaced by one restored from
    /// its snapshot after its last step. Needs a swarm made with `snapshots`.
    pub fn respawn(&mut self, robot: u32) -> Result<(), ControllerError> {
        let w = self
            .workers
            .iter()
            .find(|w| w.range().contains(&(robot as usize - 1)))
            .ok_or_else(|| ControllerError::Setup(format!("robot {robot} does not exist")))?;
        w.send(Job::Respawn { robot })
            .map_err(ControllerError::Setup)?;
        match w.receive().map_err(ControllerError::Setup)? {
            Reply::Respawned(r) => r,
            Reply::Stepped { .. } => Err(ControllerError::Setup(w.confused())),
        }
    }
}

impl Worker {
    /// The worker's robots as indices into a tick's frames.
    fn range(&self) -> std::ops::Range<usize> {
        self.first as usize - 1..(self.first + self.count) as usize - 1
    }

    fn send(&self, job: Job) -> Result<(), String> {
        self.jobs
            .as_ref()
            .and_then(|j| j.send(job).ok())
            .ok_or_else(|| self.gone())
    }

    fn receive(&self) -> Result<Reply, String> {
        self.replies.recv().map_err(|_| self.gone())
    }

    fn gone(&self) -> String {
        format!(
            "the Lua worker thread of robots {} to {} is gone",
            self.first,
            self.first + self.count - 1
        )
    }

    fn confused(&self) -> String {
        format!(
            "the Lua worker thread of robots {} to {} answered out of turn",
            self.first,
            self.first + self.count - 1
        )
    }
}

impl Drop for LuaSwarm {
    /// Closing a worker's job channel ends it; its robots' `destroy` runs as it goes.
    fn drop(&mut self) {
        for w in &mut self.workers {
            w.jobs = None;
        }
        for w in &mut self.workers {
            if let Some(t) = w.thread.take() {
                let _ = t.join();
            }
        }
    }
}

/// A worker thread: makes its robots' states, then answers jobs until the channel closes.
fn serve(cfgs: Vec<LuaConfig>, snapshots: bool, jobs: Receiver<Job>, replies: Sender<Reply>) {
    let mut robots: Vec<Robot> = cfgs
        .into_iter()
        .map(|cfg| Robot {
            lua: Some(LuaController::new(&cfg).map_err(ControllerError::from)),
            cfg,
            snapshot: Vec::new(),
        })
        .collect();
    while let Ok(job) = jobs.recv() {
        let reply = match job {
            Job::Step {
                tick,
                frames,
                live,
                mut commands,
            } => {
                let mut failures = Vec::new();
                for (i, r) in robots.iter_mut().enumerate() {
                    if !live[i] {
                        continue;
                    }
                    commands[i].tick = tick;
                    commands[i].robot_id = r.cfg.robot_id;
                    if let Err(e) = r.step(&frames[i], &mut commands[i], snapshots) {
                        failures.push((r.cfg.robot_id, e));
                    }
                }
                Reply::Stepped { commands, failures }
            }
            Job::Respawn { robot } => {
                let r = robots
                    .iter_mut()
                    .find(|r| r.cfg.robot_id == robot)
                    .expect("the swarm sends a robot to the worker that owns it");
                Reply::Respawned(r.respawn())
            }
        };
        if replies.send(reply).is_err() {
            break;
        }
    }
    for r in &mut robots {
        if let Some(Ok(lua)) = &mut r.lua
            && let Err(e) = lua.destroy()
        {
            tracing::warn!(robot = r.cfg.robot_id, "{e}");
        }
    }
}

impl Robot {
    /// One step (and its snapshot); a failure drops the state, so it is reported once.
    fn step(
        &mut self,
        frame: &SensorFrame,
        out: &mut Command,
        snapshots: bool,
    ) -> Result<(), ControllerError> {
        let mut lua = match self.lua.take() {
            Some(Ok(lua)) => lua,
            Some(Err(e)) => return Err(e),
            None => return Ok(()),
        };
        lua.step(frame, out)?;
        if snapshots {
            self.snapshot = lua.snapshot()?;
            if self.snapshot.len() > protocol::SNAPSHOT_BYTES {
                return Err(ControllerError::SnapshotTooLarge {
                    len: self.snapshot.len(),
                });
            }
        }
        self.lua = Some(Ok(lua));
        Ok(())
    }

    /// Before the first step there is nothing to resume from, and the new state starts
    /// afresh, as an agent that the world hands no snapshot.
    fn respawn(&mut self) -> Result<(), ControllerError> {
        let lua = if self.snapshot.is_empty() {
            LuaController::new(&self.cfg)?
        } else {
            LuaController::restore(&self.cfg, &self.snapshot)?
        };
        self.lua = Some(Ok(lua));
        Ok(())
    }
}
