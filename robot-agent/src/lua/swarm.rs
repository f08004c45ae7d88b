//! Every robot's Lua controller in one process, stepped on worker threads: the [`Swarm`] the
//! in-process runner steps for a Lua run.
//!
//! Each worker thread steps a fixed, contiguous range of robots, in id order; per tick the
//! caller's frames go into every robot's slot, the workers step their robots, and the
//! commands come back from the slots. The states share nothing, so the commands (and the
//! run's digest) are the same whatever the number of threads and whichever finishes first:
//! the same as one agent process per robot.
//!
//! A robot whose script fails (an error, the instruction budget, the memory limit, a snapshot
//! it cannot take) is reported once at that tick and its state dropped, as its agent process
//! would end; the caller fails the robot.
//!
//! # The watchdog
//!
//! Some calls never come back to the instruction budget: a library function that runs long
//! in C (a pathological `string.find`, `string.rep` of empty strings, `table.move` over a
//! huge range). While the workers step, the caller's thread watches each worker's call under
//! way; one that has run longer than the deadline (the run's `--deadline`, as the world waits
//! for an agent) fails its robot as unanswered at that tick, and its worker thread is
//! abandoned where it is (a thread stuck in C cannot be stopped; it is lowered to the least
//! CPU priority and the process's exit ends it). A new worker takes over the rest of its
//! robots, whose states wait in their slots (a state is `Send`), so the run goes on with
//! every other robot exactly as it would have. A stop (a signal) while a call is under way
//! ends the wait at once ([`StepError::Interrupted`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use protocol::{Command, SensorFrame};

use super::{LuaConfig, LuaController};
use crate::ControllerError;
use crate::swarm::{Failure, StepError, Swarm};

/// How often the caller's thread looks at the workers and the stop flag while they step.
const WATCH_INTERVAL: Duration = Duration::from_millis(20);

/// The worker threads of a run and the robots' slots.
pub struct LuaSwarm {
    slots: Arc<[Mutex<Slot>]>,
    workers: Vec<Worker>,
    snapshots: bool,
    robots: u32,
    /// How long one call may run before the watchdog fails its robot.
    deadline: Duration,
}

/// One robot: its controller (absent while a worker steps it) and its tick's frame and
/// command.
struct Slot {
    robot: Option<Robot>,
    frame: SensorFrame,
    command: Command,
    /// The tick whose step is asked for, and the last tick stepped (frame 0, `init`'s
    /// answer, is a tick like any other).
    due: Option<u64>,
    done: Option<u64>,
    failure: Option<ControllerError>,
}

/// A robot as its worker holds it.
struct Robot {
    cfg: LuaConfig,
    life: Life,
    /// The snapshot after the last step, when the swarm takes them.
    snapshot: Vec<u8>,
}

enum Life {
    /// Made at its first step (an agent process builds its controller after joining, so a
    /// failing `init` fails the robot at tick 1 in both transports).
    Unborn,
    /// Boxed: a controller, with its devices' rig, is some hundred bytes.
    Ready(Box<LuaController>),
    /// Failed, and reported.
    Gone,
}

/// What a worker is doing, for the watchdog.
#[derive(Default)]
struct Watch {
    /// The robot whose call is under way, since when.
    current: Option<(u32, Instant)>,
    /// Set by the caller's thread: the worker must not touch another robot.
    abandoned: bool,
    /// The worker thread's id, for its priority once abandoned.
    tid: libc::pid_t,
}

struct Worker {
    /// Robots `first..first + count`, 1-based.
    first: u32,
    count: u32,
    watch: Arc<Mutex<Watch>>,
    jobs: Option<Sender<Job>>,
    replies: Receiver<()>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Clone, Copy, PartialEq)]
enum Job {
    /// Step every robot of the range that is due at this tick and not done.
    Step { tick: u64 },
    /// Replace the robot's controller by one restored from its last snapshot.
    Respawn { robot: u32 },
    /// Run every robot's `destroy`, then end.
    Finish,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A worker that panicked leaves its data as it was; nothing in it is half-written.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl LuaSwarm {
    /// Controllers for robots 1..=`robots` from `template` (robot id and seed replaced per
    /// robot), on `threads` worker threads (at least one, at most one per robot). With
    /// `snapshots`, every robot's state is captured after every step, as an agent process
    /// does for a run that restarts agents: [`LuaSwarm::respawn`] needs them. A call into a
    /// script that runs longer than `deadline` fails its robot (the watchdog).
    pub fn new(
        template: &LuaConfig,
        robots: u32,
        threads: usize,
        snapshots: bool,
        deadline: Duration,
    ) -> LuaSwarm {
        let configs = (1..=robots)
            .map(|id| template.for_robot(id, template.seed))
            .collect();
        LuaSwarm::of_robots(configs, threads, snapshots, deadline)
    }

    /// [`LuaSwarm::new`] with each robot's own controller: `configs[i]` is robot i + 1's
    /// (robots of one run may run different scripts, as an ARGoS file's groups do).
    pub fn of_robots(
        configs: Vec<LuaConfig>,
        threads: usize,
        snapshots: bool,
        deadline: Duration,
    ) -> LuaSwarm {
        let robots = configs.len() as u32;
        let slots: Arc<[Mutex<Slot>]> = (1..=robots)
            .zip(configs)
            .map(|(id, cfg)| {
                Mutex::new(Slot {
                    robot: Some(Robot {
                        cfg: LuaConfig {
                            robot_id: id,
                            ..cfg
                        },
                        life: Life::Unborn,
                        snapshot: Vec::new(),
                    }),
                    frame: SensorFrame::EMPTY,
                    command: Command::idle(id),
                    due: None,
                    done: None,
                    failure: None,
                })
            })
            .collect();
        let threads = threads.clamp(1, robots.max(1) as usize) as u32;
        let mut swarm = LuaSwarm {
            slots,
            workers: Vec::with_capacity(threads as usize),
            snapshots,
            robots,
            deadline,
        };
        let mut first = 1;
        for w in 0..threads {
            let count = robots / threads + u32::from(w < robots % threads);
            let worker = swarm.spawn(first, count);
            swarm.workers.push(worker);
            first += count;
        }
        swarm
    }

    fn spawn(&self, first: u32, count: u32) -> Worker {
        let (jobs, job_rx) = mpsc::channel();
        let (reply_tx, replies) = mpsc::channel();
        let watch = Arc::new(Mutex::new(Watch::default()));
        let theirs = Serve {
            slots: self.slots.clone(),
            first,
            count,
            snapshots: self.snapshots,
            watch: watch.clone(),
        };
        let thread = std::thread::Builder::new()
            .name(format!("lua-{first}-{}", first + count.max(1) - 1))
            .spawn(move || theirs.serve(job_rx, reply_tx))
            .ok();
        Worker {
            first,
            count,
            watch,
            jobs: Some(jobs),
            replies,
            thread,
        }
    }

    /// Sends `job` to the workers it concerns and waits for them, watching the calls under
    /// way: a worker stuck past the deadline is abandoned, its robot returned as unanswered,
    /// and a new worker does the rest of the job.
    fn run_job(&mut self, job: Job, stop: &AtomicBool) -> Result<Vec<(u32, Failure)>, StepError> {
        let deadline = self.deadline;
        let mut pending: Vec<usize> = Vec::new();
        for (w, worker) in self.workers.iter().enumerate() {
            if job.concerns(worker) {
                worker.send(job)?;
                pending.push(w);
            }
        }
        let mut failed = Vec::new();
        while let Some(&w) = pending.first() {
            match self.workers[w].replies.recv_timeout(WATCH_INTERVAL) {
                Ok(()) => {
                    pending.remove(0);
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(StepError::Gone(self.workers[w].gone()));
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
            if stop.load(Ordering::Relaxed) {
                return Err(StepError::Interrupted);
            }
            for &w in &pending {
                if let Some((robot, ran)) = self.workers[w].stuck(deadline) {
                    failed.push((
                        robot,
                        Failure::Unanswered(format!(
                            "robot {robot}: its Lua call did not return within the deadline \
                             ({} s; it ran {:.1} s): a library call or a finalizer that never \
                             comes back to the instruction budget; its thread is abandoned",
                            deadline.as_secs_f64(),
                            ran.as_secs_f64()
                        )),
                    ));
                    let (first, count) = (self.workers[w].first, self.workers[w].count);
                    let fresh = self.spawn(first, count);
                    let old = std::mem::replace(&mut self.workers[w], fresh);
                    old.abandon();
                    self.workers[w].send(job)?;
                }
            }
        }
        Ok(failed)
    }
}

impl Swarm for LuaSwarm {
    fn robots(&self) -> u32 {
        self.robots
    }

    /// A call that runs longer than the deadline fails its robot ([`Failure::Unanswered`]);
    /// `stop` set while the workers step ends the tick unfinished. A failed robot's command
    /// is left as it was.
    fn step(
        &mut self,
        tick: u64,
        frames: &[SensorFrame],
        live: &[bool],
        commands: &mut [Command],
        stop: &AtomicBool,
    ) -> Result<Vec<(u32, Failure)>, StepError> {
        for (i, slot) in self.slots.iter().enumerate() {
            let mut s = lock(slot);
            if live[i] {
                s.frame = frames[i];
                s.command = commands[i];
                s.command.tick = tick;
                s.command.robot_id = i as u32 + 1;
                s.due = Some(tick);
            }
        }
        let mut failed = self.run_job(Job::Step { tick }, stop)?;
        for (i, slot) in self.slots.iter().enumerate() {
            if !live[i] {
                continue;
            }
            let mut s = lock(slot);
            if s.done == Some(tick) {
                commands[i] = s.command;
            }
            if let Some(e) = s.failure.take() {
                failed.push((i as u32 + 1, Failure::Controller(e)));
            }
        }
        failed.sort_by_key(|(robot, _)| *robot);
        Ok(failed)
    }

    /// Needs a swarm made with `snapshots`.
    fn respawn(&mut self, robot: u32, stop: &AtomicBool) -> Result<(), Failure> {
        let i = robot as usize;
        if i == 0 || i > self.slots.len() {
            return Err(Failure::Controller(ControllerError::Setup(format!(
                "robot {robot} does not exist"
            ))));
        }
        let failed = self
            .run_job(Job::Respawn { robot }, stop)
            .map_err(|e| Failure::Controller(ControllerError::Setup(e.to_string())))?;
        if let Some((_, f)) = failed.into_iter().next() {
            return Err(f);
        }
        match lock(&self.slots[i - 1]).failure.take() {
            Some(e) => Err(Failure::Controller(e)),
            None => Ok(()),
        }
    }
}

impl Job {
    fn concerns(&self, w: &Worker) -> bool {
        match self {
            Job::Step { .. } | Job::Finish => true,
            Job::Respawn { robot } => (w.first..w.first + w.count).contains(robot),
        }
    }
}

impl Worker {
    fn send(&self, job: Job) -> Result<(), StepError> {
        self.jobs
            .as_ref()
            .and_then(|j| j.send(job).ok())
            .ok_or_else(|| StepError::Gone(self.gone()))
    }

    /// The robot whose call has run past `deadline` (any call under way, for a zero
    /// deadline), and how long it ran; the worker is then marked abandoned, so that it
    /// touches no other robot if the call ever returns.
    fn stuck(&self, deadline: Duration) -> Option<(u32, Duration)> {
        let mut watch = lock(&self.watch);
        let (robot, since) = watch.current?;
        let ran = since.elapsed();
        if ran <= deadline && !deadline.is_zero() {
            return None;
        }
        watch.abandoned = true;
        Some((robot, ran))
    }

    /// Lets the thread go: it is stuck in a call, which nothing can stop; it keeps running at
    /// the least CPU priority until the process exits.
    fn abandon(mut self) {
        self.jobs = None;
        let tid = lock(&self.watch).tid;
        // SAFETY: setpriority on one thread of this process; a failure changes nothing.
        if tid > 0 && unsafe { libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, 19) } != 0 {
            tracing::debug!(
                "cannot lower a stuck Lua thread's priority: {}",
                std::io::Error::last_os_error()
            );
        }
        if let Some(t) = self.thread.take() {
            tracing::warn!(
                "the Lua worker thread {} is stuck in a call and is abandoned",
                t.thread().name().unwrap_or("?")
            );
        }
    }

    fn gone(&self) -> String {
        format!(
            "the Lua worker thread of robots {} to {} is gone",
            self.first,
            self.first + self.count.max(1) - 1
        )
    }
}

impl Drop for LuaSwarm {
    /// Every robot's `destroy` runs on its worker, watched as a step is (a stop no longer
    /// matters: the run is over); then the workers end.
    fn drop(&mut self) {
        // A call still under way is one a stop interrupted: its worker is let go at once.
        for w in 0..self.workers.len() {
            if self.workers[w].stuck(Duration::ZERO).is_some() {
                let (first, count) = (self.workers[w].first, self.workers[w].count);
                let fresh = self.spawn(first, count);
                std::mem::replace(&mut self.workers[w], fresh).abandon();
            }
        }
        let never = AtomicBool::new(false);
        if let Err(e) = self.run_job(Job::Finish, &never) {
            tracing::warn!("{e}");
        }
        for w in &mut self.workers {
            w.jobs = None;
            if let Some(t) = w.thread.take() {
                let _ = t.join();
            }
        }
    }
}

/// A worker thread's share of the swarm.
struct Serve {
    slots: Arc<[Mutex<Slot>]>,
    first: u32,
    count: u32,
    snapshots: bool,
    watch: Arc<Mutex<Watch>>,
}

/// What a worker does to one robot, outside its slot's lock. One lives at a time, on the
/// worker's stack, so the frame's size costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
enum Work {
    Step {
        tick: u64,
        frame: SensorFrame,
        command: Command,
    },
    Respawn,
    Destroy,
}

impl Serve {
    /// Answers jobs until the channel closes, the run ends, or the worker is abandoned.
    fn serve(self, jobs: Receiver<Job>, replies: Sender<()>) {
        // SAFETY: gettid has no preconditions.
        lock(&self.watch).tid = unsafe { libc::gettid() };
        while let Ok(job) = jobs.recv() {
            let finished = matches!(job, Job::Finish);
            let carried_on = self.each(|slot, robot| match job {
                Job::Step { tick } => (slot.due == Some(tick) && slot.done != Some(tick))
                    .then_some(Work::Step {
                        tick,
                        frame: slot.frame,
                        command: slot.command,
                    }),
                Job::Respawn { robot: id } => (robot.cfg.robot_id == id).then_some(Work::Respawn),
                Job::Finish => Some(Work::Destroy),
            });
            if !carried_on || replies.send(()).is_err() || finished {
                return;
            }
        }
    }

    /// For each robot of the range, in id order: `pick` looks at its slot and says what to do
    /// with it; the robot is taken out of its slot for that, under the watch, and put back.
    /// `false` when the worker was abandoned meanwhile: the robot under way is then dropped
    /// where it is (it has been failed), and no other is touched.
    fn each(&self, pick: impl Fn(&Slot, &Robot) -> Option<Work>) -> bool {
        for i in self.first..self.first + self.count {
            let slot = &self.slots[i as usize - 1];
            let (mut robot, work) = {
                let mut s = lock(slot);
                // Absent: the robot of an abandoned call.
                let Some(robot) = s.robot.take() else {
                    continue;
                };
                match pick(&s, &robot) {
                    Some(work) => (robot, work),
                    None => {
                        s.robot = Some(robot);
                        continue;
                    }
                }
            };
            {
                let mut watch = lock(&self.watch);
                if watch.abandoned {
                    lock(slot).robot = Some(robot);
                    return false;
                }
                watch.current = Some((i, Instant::now()));
            }
            let done = match work {
                Work::Step {
                    tick,
                    frame,
                    mut command,
                } => {
                    let result = robot.step(&frame, &mut command, self.snapshots);
                    Some((tick, command, result.err()))
                }
                Work::Respawn => {
                    let result = robot.respawn();
                    lock(slot).failure = result.err();
                    None
                }
                Work::Destroy => {
                    robot.destroy();
                    None
                }
            };
            let mut watch = lock(&self.watch);
            if watch.abandoned {
                return false;
            }
            watch.current = None;
            let mut s = lock(slot);
            s.robot = Some(robot);
            if let Some((tick, command, failure)) = done {
                s.command = command;
                s.done = Some(tick);
                s.failure = failure;
            }
        }
        true
    }
}

impl Robot {
    /// One answer, frame 0's ([`LuaController::first`]) or a step's, and its snapshot; a
    /// failure drops the state, so it is reported once.
    fn step(
        &mut self,
        frame: &SensorFrame,
        out: &mut Command,
        snapshots: bool,
    ) -> Result<(), ControllerError> {
        let mut lua = match std::mem::replace(&mut self.life, Life::Gone) {
            Life::Unborn => Box::new(LuaController::new(&self.cfg)?),
            Life::Ready(lua) => lua,
            Life::Gone => return Ok(()),
        };
        if protocol::is_step(frame.tick) {
            lua.step(frame, out)?;
        } else {
            lua.first(frame, out)?;
        }
        if snapshots {
            self.snapshot = lua.snapshot()?;
            if self.snapshot.len() > protocol::SNAPSHOT_BYTES {
                return Err(ControllerError::SnapshotTooLarge {
                    len: self.snapshot.len(),
                });
            }
        }
        self.life = Life::Ready(lua);
        Ok(())
    }

    /// Before the first step there is nothing to resume from, and the new state starts
    /// afresh, as an agent that the world hands no snapshot.
    fn respawn(&mut self) -> Result<(), ControllerError> {
        let lua = Box::new(if self.snapshot.is_empty() {
            LuaController::new(&self.cfg)?
        } else {
            LuaController::restore(&self.cfg, &self.snapshot)?
        });
        self.life = Life::Ready(lua);
        Ok(())
    }

    /// ARGoS calls `destroy` when the robot goes; so does the end of the run.
    fn destroy(&mut self) {
        if let Life::Ready(lua) = &mut self.life
            && let Err(e) = lua.destroy()
        {
            tracing::warn!(robot = self.cfg.robot_id, "{e}");
        }
        self.life = Life::Gone;
    }
}
