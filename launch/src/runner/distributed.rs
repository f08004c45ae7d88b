//! The launcher's side of a distributed run: it starts the world server, waits until every
//! service exists, starts one robot-agent per robot, shows the world's progress, takes its
//! result, and leaves nothing behind.
//!
//! The world gets the run's spec on its stdin ([`RunSpec`], the scenario fully resolved), so
//! that both sides run the very same experiment, and reports on its stdout, one
//! [`WorldEvent`] per line, because only it knows the metrics and the result; the launcher
//! renders them.
//!
//! Cleanup is the launcher's last duty whatever happened: reap every child, give agents a
//! second after the world ends, kill stragglers, then remove what dead processes of this run
//! left, through iceoryx2 (`protocol::ipc::services::clean_run`) and the control block's own stale
//! check. Children run in their own process groups, so a Ctrl-C reaches the launcher alone,
//! which turns it into an orderly stop of the world (SIGTERM: it still reports).

use std::error::Error;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, ChildStderr, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill, killpg};
use nix::unistd::Pid;
use protocol::agent::flag_value;
use protocol::ipc::control::{ControlBlock, join, phase};
use protocol::ipc::services;
use robot_agent::inproc::{Detail, attach_details};
use world::run::latency::LatencySummary;
use world::run::result::RunResult;
use world::run::{AgentKind, RunSpec};
use world::server::WorldEvent;

use super::Outcome;
use crate::binaries::Binaries;

/// How long the world may take to create the run's services, beside [`READY_PER_ROBOT`].
const READY_TIMEOUT: Duration = Duration::from_secs(60);
/// How much longer for each robot: the world creates two iceoryx2 services per robot, 20 ms a
/// robot measured at 1,000 robots on the loaded 2-core machine (docs/limits.md), so 50 ms
/// leaves room for a slower one and lets 10,000 robots start within ten minutes.
const READY_PER_ROBOT: Duration = Duration::from_millis(50);

/// How long the world of `robots` robots may take to be ready.
fn ready_timeout(robots: u32) -> Duration {
    READY_TIMEOUT + READY_PER_ROBOT * robots
}
/// Agents get this long to leave once the world is gone, then they are killed.
const AGENT_GRACE: Duration = Duration::from_millis(1500);
/// The most of an agent's error message kept for the fault log (a deep Lua traceback).
const MAX_DETAIL_BYTES: usize = 16 << 10;
/// What the agent runner prints before its error (`robot-agent 3: error: ...`).
const ERROR_MARK: &str = ": error: ";

/// One distributed run of `spec` under run id `run_id` (a fresh one when `None`), with the
/// world's progress on stderr when `progress`. `stop` (set by a signal handler) stops it in
/// order: the world finishes its tick and reports what it computed.
pub fn run(
    spec: &RunSpec,
    run_id: Option<&str>,
    progress: bool,
    stop: &AtomicBool,
) -> Result<Outcome, Box<dyn Error>> {
    let run = run_id.map_or_else(fresh_run_id, str::to_string);
    services::validate_run_id(&run)?;
    // The launcher holds a pipe per agent, and its agents and world inherit its limit; a
    // limit that cannot serve the world's files is refused here, before anything starts.
    let agents = if spec.hosts.is_none() {
        spec.robots()
    } else {
        0
    };
    world::server::raise_fd_limit(agents)?;
    let mut procs = Procs::new(&run, Binaries::locate()?.for_spec(spec)?, spec, progress);
    procs.start_world(&spec.to_json()?)?;
    procs.await_ready(stop)?;
    // Across hosts, each host's bridge starts its own agents.
    if spec.hosts.is_none() {
        procs.open_control()?;
        for id in 1..=spec.robots() {
            procs.start_agent(id)?;
        }
    }
    let mut result = procs.supervise(stop)?;
    let details = procs.agent_errors();
    attach_details(&mut result, details);
    Ok(Outcome {
        result,
        latency: procs.latency.take().map(|l| *l),
    })
}

/// Unique on this machine for as long as it matters: pid and time.
fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("r{}-{:x}", std::process::id(), nanos % (1 << 40))
}

/// What the reader of the world's stdout passes on.
enum Event {
    World(WorldEvent),
    Closed,
}

fn read_events(stdout: ChildStdout) -> Receiver<Event> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut input = BufReader::new(stdout);
        loop {
            let event = match WorldEvent::read(&mut input) {
                Ok(Some(e)) => Event::World(e),
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!("world: {e}");
                    continue;
                }
            };
            if tx.send(event).is_err() {
                return;
            }
        }
        let _ = tx.send(Event::Closed);
    });
    rx
}

/// The run's processes. Dropping it (after an error too) kills and reaps whatever still runs
/// and removes the run's leftovers.
struct Procs {
    run: String,
    bins: Binaries,
    spec: RunSpec,
    progress: bool,
    world: Option<Child>,
    events: Option<Receiver<Event>>,
    agents: Vec<(u32, Child)>,
    /// Every agent's standard error, passed on line by line; each reader ends with what the
    /// launcher keeps of it.
    stderr: Vec<(u32, JoinHandle<StderrTail>)>,
    latency: Option<Box<LatencySummary>>,
    /// The world said every agent joined ([`WorldEvent::Running`]): from then on an agent
    /// that exits is the world's to report, as a fault. Before, the control block decides
    /// ([`joined`]).
    running: bool,
    /// The run's control block, mapped once the world is ready and before any agent starts,
    /// when this launcher starts the agents: its phase and join slots say whether an agent
    /// that exited had joined, whatever the world's stdout has delivered so far.
    control: Option<ControlBlock>,
    /// Agents that exited before `running`, whose slot the world has still to settle
    /// ([`Joined::Pending`]): robot, exit status, pid, and until when the launcher waits.
    unsettled: Vec<(u32, ExitStatus, u32, Instant)>,
}

/// Whether an agent that exited had joined the run, as the control block tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Joined {
    /// The world started the run (or gave up): the exit is the world's to report, as a
    /// fault or in its own error.
    Yes,
    /// It never became the robot's agent: no other agent will take its robot, so the run
    /// stops at once instead of waiting out the world's join timeout.
    No,
    /// Its claim is still open while the world awaits agents: asked and not yet answered, or
    /// accepted and then dead before the start. The world either starts the run with it
    /// (then [`Joined::Yes`]) or frees or refuses its slot (then [`Joined::No`]).
    Pending,
}

/// Whether robot `robot`'s agent of pid `pid`, which exited, had joined: from the control
/// block's phase, then the robot's join state and the pid its slot claims, read in that order
/// after the exit was seen.
///
/// Why no interleaving gives the wrong verdict: the world accepts every robot's agent in its
/// slot, then stores phase `RUNNING` (Release), then publishes the first frame, and prints
/// `Running` on its stdout last. An agent that fails during the run exits after it read a
/// frame, so after `RUNNING` was stored; the launcher sees the exit (`waitid`) after it
/// happened and only then loads the phase (Acquire), which therefore says `RUNNING` (or a
/// later phase), however far behind the reader of the world's stdout is. An agent that
/// exits while the phase is still `JOINING` left its slot empty or refused (it never claimed
/// it, or read its refusal and freed it), or claimed by its pid; such a claim stays pending
/// until the world refuses it, frees the slot of the dead agent (then it had not joined), or
/// starts the run with it (then the phase says so), and the launcher reads phase and slot
/// again. After `ABORTED` the world has given up and reports why itself. The slot's pid is
/// agent-written and only ever compared.
fn joined(control: &ControlBlock, robot: u32, pid: u32) -> Joined {
    let Some(index) = (robot as usize)
        .checked_sub(1)
        .filter(|&i| i < control.robots() as usize)
    else {
        return Joined::No;
    };
    let phase = control.phase();
    judge_exit(
        phase,
        control.join_state(index),
        control.agent_pid(index),
        pid,
    )
}

/// [`joined`]'s verdict from the `phase`, join `state` and `claimed` pid it read.
fn judge_exit(phase: u32, state: u32, claimed: u32, pid: u32) -> Joined {
    match phase {
        phase::RUNNING | phase::ENDED | phase::ABORTED => Joined::Yes,
        phase::JOINING
            if claimed == pid && pid != 0 && matches!(state, join::REQUESTED | join::ACCEPTED) =>
        {
            Joined::Pending
        }
        // No claim of its own, or no phase the world writes.
        _ => Joined::No,
    }
}

/// What an agent printed on its standard error that the launcher keeps.
#[derive(Debug, Default)]
struct StderrTail {
    /// What follows the agent runner's error mark (the error and, for a Lua script, its
    /// traceback), if it printed one.
    error: Option<String>,
    /// Its last line that is not blank, if any.
    last: Option<String>,
}

/// Passes an agent's standard error on to the launcher's, and keeps its error message and its
/// last line ([`StderrTail`]).
fn read_stderr(stderr: ChildStderr) -> StderrTail {
    let mut tail = StderrTail::default();
    for line in BufReader::new(stderr).lines() {
        let Ok(line) = line else { break };
        eprintln!("{line}");
        match (&mut tail.error, line.find(ERROR_MARK)) {
            (None, Some(at)) => tail.error = Some(line[at + ERROR_MARK.len()..].to_string()),
            (Some(e), _) if e.len() < MAX_DETAIL_BYTES => {
                e.push('\n');
                e.push_str(&line);
            }
            _ => {}
        }
        if !line.trim().is_empty() {
            tail.last = Some(cut(line.trim_end().to_string()));
        }
    }
    tail.error = tail.error.map(cut);
    tail
}

/// `text` cut to at most [`MAX_DETAIL_BYTES`], on a character boundary.
fn cut(mut text: String) -> String {
    if text.len() > MAX_DETAIL_BYTES {
        let mut at = MAX_DETAIL_BYTES;
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        text.truncate(at);
    }
    text
}

impl Procs {
    fn new(run: &str, bins: Binaries, spec: &RunSpec, progress: bool) -> Procs {
        Procs {
            run: run.to_string(),
            bins,
            spec: spec.clone(),
            progress,
            world: None,
            events: None,
            agents: Vec::new(),
            stderr: Vec::new(),
            latency: None,
            running: false,
            control: None,
            unsettled: Vec::new(),
        }
    }

    /// Maps the run's control block, which the world created before it said it was ready.
    fn open_control(&mut self) -> Result<(), String> {
        let path = services::control_path(&self.run);
        let control = ControlBlock::open(&path).map_err(|e| {
            format!(
                "cannot open the world's control block {}: {e}",
                path.display()
            )
        })?;
        // The world is this build's own program: one of another layout is a stale build.
        if let Some(why) = control.incompatibility() {
            return Err(format!(
                "the world's control block {} cannot be read: {why}",
                path.display()
            ));
        }
        self.control = Some(control);
        Ok(())
    }

    /// The first agent, by robot id, that exited before the run started without having
    /// joined, among those that exited while the world's `Running` was not seen yet; the
    /// others are settled as the world's, or kept for a later look while their claim is
    /// open, at most the world's join timeout.
    fn unjoined(&mut self) -> Option<(u32, ExitStatus)> {
        if self.running {
            self.unsettled.clear();
            return None;
        }
        let now = Instant::now();
        let verdicts = self
            .unsettled
            .iter()
            .map(|&(robot, _, pid, until)| {
                match self.control.as_ref().map(|c| joined(c, robot, pid)) {
                    Some(Joined::Pending) if now >= until => Joined::No,
                    Some(j) => j,
                    // The agents are the hosts' bridges': none of them is judged here.
                    None => Joined::No,
                }
            })
            .collect::<Vec<_>>();
        let failed = self
            .unsettled
            .iter()
            .zip(&verdicts)
            .filter(|(_, j)| **j == Joined::No)
            .map(|(&(robot, status, _, _), _)| (robot, status))
            .min_by_key(|(robot, _)| *robot);
        let mut verdicts = verdicts.into_iter();
        self.unsettled
            .retain(|_| verdicts.next() == Some(Joined::Pending));
        failed
    }

    /// What the agents that printed an error said, once every agent has ended. A reader
    /// whose pipe stays open (a child the agent left behind holds it) is not waited for
    /// longer than [`AGENT_GRACE`].
    fn agent_errors(&mut self) -> Vec<Detail> {
        self.finish_agents();
        let until = Instant::now() + AGENT_GRACE;
        while Instant::now() < until && self.stderr.iter().any(|(_, r)| !r.is_finished()) {
            std::thread::sleep(Duration::from_millis(5));
        }
        self.stderr
            .drain(..)
            .filter(|(_, reader)| reader.is_finished())
            .filter_map(|(robot, reader)| {
                let text = reader.join().ok()?.error?;
                Some(Detail { robot, text })
            })
            .collect()
    }

    /// The error of a run that cannot start: robot `robot`'s agent exited with `status`
    /// before the world said every agent joined. Names the program, the status and what
    /// the agent said last (its error message, else its last line), waiting at most
    /// [`AGENT_GRACE`] for its standard error to close.
    fn exited_before_joining(&mut self, robot: u32, status: ExitStatus, others: usize) -> String {
        let program = agent_program(&self.spec, &self.bins);
        let until = Instant::now() + AGENT_GRACE;
        let said = match self.stderr.iter().position(|(r, _)| *r == robot) {
            Some(at) => {
                while Instant::now() < until && !self.stderr[at].1.is_finished() {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if self.stderr[at].1.is_finished() {
                    let (_, reader) = self.stderr.remove(at);
                    reader.join().ok().and_then(|t| t.error.or(t.last))
                } else {
                    None
                }
            }
            None => None,
        };
        let said = said.map_or_else(
            || ", and printed nothing".to_string(),
            |s| format!("; its last words: {s}"),
        );
        let others = match others {
            0 => String::new(),
            n => format!(" ({n} more agents ended as well)"),
        };
        format!(
            "robot {robot}'s agent {} exited before it joined the run ({status}){said}{others}",
            program.display()
        )
    }

    fn start_world(&mut self, spec: &str) -> Result<(), String> {
        let mut cmd = Command::new(&self.bins.world);
        cmd.args(["--run", &self.run, "--events"])
            .env(
                protocol::ipc::launcher::PARENT_PID_ENV,
                std::process::id().to_string(),
            )
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .process_group(0);
        let mut child = cmd
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", self.bins.world.display()))?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take();
        self.world = Some(child);
        if let Some(mut stdin) = stdin {
            // Closed at the end of this block: the world reads the spec to its end.
            stdin
                .write_all(spec.as_bytes())
                .map_err(|e| format!("cannot hand the run spec to the world: {e}"))?;
        }
        self.events = stdout.map(read_events);
        Ok(())
    }

    /// Agents start only once the world has created every service: QoS given at open is a
    /// minimum, so the world's limits must be in place first.
    fn await_ready(&mut self, stop: &AtomicBool) -> Result<(), String> {
        let timeout = ready_timeout(self.spec.robots());
        let until = Instant::now() + timeout;
        let events = self.events.as_ref().ok_or("no events from the world")?;
        loop {
            match events.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::World(WorldEvent::Ready { .. })) => return Ok(()),
                Ok(Event::Closed) => {
                    let status = self.world.as_mut().and_then(|w| w.wait().ok());
                    return Err(format!(
                        "the world exited before it was ready ({})",
                        status.map_or("unknown status".into(), |s| s.to_string())
                    ));
                }
                Ok(_) | Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Err("the world went silent".into()),
            }
            if stop.load(Ordering::Relaxed) {
                return Err("interrupted before the run started".into());
            }
            if Instant::now() >= until {
                return Err(format!(
                    "the world was not ready within {:.0} s: it had not created the iceoryx2 \
                     services of its {} robots ({} s and {} ms a robot allowed)",
                    timeout.as_secs_f64(),
                    self.spec.robots(),
                    READY_TIMEOUT.as_secs(),
                    READY_PER_ROBOT.as_millis()
                ));
            }
        }
    }

    fn start_agent(&mut self, robot: u32) -> Result<(), String> {
        let mut child = spawn_agent(&self.spec, &self.bins, &self.run, robot, Stdio::piped())?;
        let stderr = child.stderr.take();
        self.agents.push((robot, child));
        if let Some(stderr) = stderr {
            let reader = std::thread::Builder::new()
                .name(format!("agent-{robot}-stderr"))
                .spawn(move || read_stderr(stderr))
                .map_err(|e| format!("cannot read the stderr of robot {robot}'s agent: {e}"))?;
            self.stderr.push((robot, reader));
        }
        Ok(())
    }

    /// Until the world exits: progress lines, respawn requests, an orderly stop on `stop`,
    /// and reaping of agents as they exit. An agent that exits without having joined
    /// ([`joined`]) ends the run at once with an error naming it: no other agent will take
    /// its robot, and the world would wait out its join timeout.
    fn supervise(&mut self, stop: &AtomicBool) -> Result<RunResult, Box<dyn Error>> {
        let mut result = None;
        let mut stopping = false;
        let status = loop {
            for event in self.next_events() {
                match event {
                    Event::World(WorldEvent::Progress(p)) if self.progress => {
                        eprintln!("[{}] {}", self.run, p.line())
                    }
                    Event::World(WorldEvent::Running) => self.running = true,
                    Event::World(WorldEvent::Result(r)) => result = Some(r),
                    Event::World(WorldEvent::Latency(l)) => self.latency = Some(l),
                    Event::World(WorldEvent::Respawn(r)) => {
                        let robot = r.robot;
                        // Fault hook: the world freed the robot's slot for a new agent.
                        self.reap_agent(robot);
                        self.start_agent(robot)?;
                    }
                    Event::Closed => self.events = None,
                    Event::World(_) => {}
                }
            }
            if stop.load(Ordering::Relaxed) && !stopping {
                stopping = true;
                self.signal_world(Signal::SIGTERM);
            }
            let until = Instant::now() + self.spec.lockstep.join_timeout;
            let mut ended = Vec::new();
            self.agents.retain_mut(|(robot, c)| {
                let pid = c.id();
                match reap_if_ended(c) {
                    Some(status) => {
                        ended.push((*robot, status, pid, until));
                        false
                    }
                    None => true,
                }
            });
            if !self.running {
                self.unsettled.extend(ended);
            }
            let others = self.unsettled.len().saturating_sub(1);
            if let Some((robot, status)) = self.unjoined() {
                return Err(self.exited_before_joining(robot, status, others).into());
            }
            if let Some(status) = self
                .world
                .as_mut()
                .and_then(|w| w.try_wait().ok().flatten())
            {
                break status;
            }
            if self.events.is_none() {
                // Stdout closed: the world is exiting; wait for it without spinning.
                std::thread::sleep(Duration::from_millis(10));
            }
        };
        self.world = None;
        self.control = None;
        // The result line may still be in the pipe.
        if let Some(rx) = self.events.take() {
            while let Ok(e) = rx.recv_timeout(Duration::from_millis(500)) {
                match e {
                    Event::World(WorldEvent::Result(r)) => result = Some(r),
                    Event::World(WorldEvent::Latency(l)) => self.latency = Some(l),
                    Event::Closed => break,
                    Event::World(_) => {}
                }
            }
        }
        self.finish_agents();
        match result {
            Some(r) if status.success() => Ok(*r),
            Some(r) if status.signal().is_some() => {
                // After its result: the crash was in letting go of the run's shared memory,
                // which agents can write (docs/limits.md); the result stands.
                tracing::warn!(run = self.run, "{} after it reported", world_failed(status));
                Ok(*r)
            }
            _ => Err(world_failed(status).into()),
        }
    }

    /// The world's events: the first within 100 ms, then every one already there, so that
    /// an agent's exit is judged against everything the world said before it was seen.
    fn next_events(&mut self) -> Vec<Event> {
        let Some(rx) = self.events.as_ref() else {
            return Vec::new();
        };
        let mut events = Vec::new();
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(e) => events.push(e),
            Err(RecvTimeoutError::Timeout) => return events,
            Err(RecvTimeoutError::Disconnected) => return vec![Event::Closed],
        }
        while let Ok(e) = rx.try_recv() {
            events.push(e);
        }
        events
    }

    fn signal_world(&self, sig: Signal) {
        if let Some(w) = &self.world {
            let _ = kill(Pid::from_raw(w.id() as i32), sig);
        }
    }

    fn reap_agent(&mut self, robot: u32) {
        reap_agent(&mut self.agents, robot);
    }

    /// Agents leave on their own within a second of the world's end; stragglers are killed.
    fn finish_agents(&mut self) {
        finish_agents(&mut self.agents);
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        if let Some(mut w) = self.world.take() {
            let _ = kill(Pid::from_raw(w.id() as i32), Signal::SIGTERM);
            let until = Instant::now() + AGENT_GRACE;
            while Instant::now() < until && matches!(w.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = w.kill();
            let _ = w.wait();
        }
        self.finish_agents();
        self.control = None;
        clean_up(&self.run);
    }
}

/// Kills and reaps robot `robot`'s agent among `agents` (before a respawn starts a new one),
/// with its whole process group ([`kill_agent`]).
pub fn reap_agent(agents: &mut Vec<(u32, Child)>, robot: u32) {
    agents.retain_mut(|(r, c)| {
        if *r != robot {
            return true;
        }
        kill_agent(c);
        false
    });
}

/// Waits up to [`AGENT_GRACE`] for `agents` to leave on their own, then kills and reaps the
/// stragglers; the launcher and the host bridge end their agents with it. Whatever an agent
/// started and left in its process group is killed with it.
pub fn finish_agents(agents: &mut Vec<(u32, Child)>) {
    let until = Instant::now() + AGENT_GRACE;
    while !agents.is_empty() && Instant::now() < until {
        agents.retain_mut(|(_, c)| reap_if_ended(c).is_none());
        std::thread::sleep(Duration::from_millis(10));
    }
    for (robot, mut c) in agents.drain(..) {
        tracing::warn!(
            robot,
            pid = c.id(),
            "agent still running after the run ended: killed"
        );
        kill_agent(&mut c);
    }
}

/// Kills agent `c` and its whole process group (agents start in groups of their own,
/// [`spawn_agent`]), so that what it started goes too (a script's `sleep 1000 &`), then reaps
/// it. The signal goes before the reaping: until then the agent, alive or a zombie, holds its
/// pid, so the group id cannot name anyone else's group. A process that left the group
/// (`setsid`) is out of reach.
fn kill_agent(c: &mut Child) {
    let _ = killpg(Pid::from_raw(c.id() as i32), Signal::SIGKILL);
    let _ = c.kill();
    let _ = c.wait();
}

/// The exit status of agent `c` if it has exited, then reaped with its process group killed
/// ([`kill_agent`]; the exit is seen without reaping, `WNOWAIT`); `None` while it runs.
fn reap_if_ended(c: &mut Child) -> Option<ExitStatus> {
    use nix::sys::wait::{Id, WaitPidFlag, WaitStatus, waitid};
    let peek = waitid(
        Id::Pid(Pid::from_raw(c.id() as i32)),
        WaitPidFlag::WEXITED | WaitPidFlag::WNOHANG | WaitPidFlag::WNOWAIT,
    );
    match peek {
        Ok(WaitStatus::StillAlive) => None,
        Ok(_) => {
            let _ = killpg(Pid::from_raw(c.id() as i32), Signal::SIGKILL);
            c.wait().ok()
        }
        // Reaped already (ECHILD): the status std kept.
        Err(_) => c.try_wait().ok().flatten(),
    }
}

/// The program robot agents of `spec` run: the run's own agent for its built-in
/// controllers, or the user's (`--agent-bin`).
fn agent_program(spec: &RunSpec, bins: &Binaries) -> std::path::PathBuf {
    match &spec.agents.kind {
        AgentKind::Builtin(_) => bins.agent.clone(),
        AgentKind::Program { path, .. } => path.clone(),
    }
}

/// The command line of robot `robot`'s agent in run `run`: the program the spec's agent kind
/// names (for a Lua controller, the one that links the run's engine) and the flags every
/// agent takes (controller, scheduling, misbehaviour, a user program's own arguments). The
/// launcher and the host bridge both start agents with it, so that an agent starts the same
/// wherever it runs. A Lua controller's settings are not on it: the world hands them over
/// in the control block with the controller parameters.
pub fn agent_command(
    spec: &RunSpec,
    bins: &Binaries,
    run: &str,
    robot: u32,
) -> (std::path::PathBuf, Command) {
    let agents = &spec.agents;
    let program = agent_program(spec, bins);
    let mut cmd = Command::new(&program);
    cmd.args(["--run", run, "--robot", &robot.to_string()]);
    if let AgentKind::Builtin(controller) = agents.kind {
        cmd.args(["--controller", &flag_value(&controller)]);
    }
    cmd.args(["--scheduling", &flag_value(&agents.scheduling)]);
    if let Some(kind) = agents.misbehave.get(&robot) {
        cmd.args(["--misbehave", &flag_value(kind)]);
    }
    if let AgentKind::Program { args, .. } = &agents.kind {
        cmd.args(args);
    }
    (program, cmd)
}

/// How long the LuaJIT agent's check of a script may take (the same as Lua 5.3's in process):
/// LuaJIT's compiled code escapes the instruction budget, so an endless loop in `init` is
/// stopped by this.
use robot_agent::lua::LUA_CHECK_TIMEOUT;

/// Loads each of `spec`'s Lua programs, as its first robot, in the agent program of its
/// engine (`--lua-check`), for an engine the launcher does not link: a script that does not
/// load there is refused with the agent's reason. No world exists yet, so the run's Lua
/// settings go to the check on its standard input, the same record a run's control block
/// holds.
pub fn check_lua_agent(spec: &RunSpec) -> Result<(), Box<dyn Error>> {
    let Some(settings) = spec.lua_settings() else {
        return Ok(());
    };
    let record = settings.encode()?;
    let bins = Binaries::locate()?.for_spec(spec)?;
    let (program, mut cmd) = agent_command(spec, &bins, &fresh_run_id(), 1);
    let mut child = cmd
        .arg("--lua-check")
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", program.display()))?;
    if let Some(mut stdin) = child.stdin.take() {
        // On a thread of its own, so that a check that never reads cannot hold the launcher
        // past the timeout below; the pipe closes once the record is written, and the check
        // reads to its end. One that exits first says why on its standard error.
        std::thread::spawn(move || {
            let _ = stdin.write_all(&record);
        });
    }
    let stderr = child.stderr.take().map(|mut s| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = std::io::Read::read_to_string(&mut s, &mut text);
            text
        })
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if started.elapsed() > LUA_CHECK_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!(
                "the Lua controller does not load: robot 1's loading and init ran longer than \
                 {} s in {} (an endless loop? LuaJIT's compiled code escapes the instruction \
                 budget)",
                LUA_CHECK_TIMEOUT.as_secs(),
                program.display()
            )
            .into());
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    if status.success() {
        return Ok(());
    }
    let said = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    Err(format!(
        "the Lua controller does not load in {} ({status}): {}",
        program.display(),
        said.trim_end()
    )
    .into())
}

/// Starts robot `robot`'s agent in run `run` ([`agent_command`]) in a process group of its own,
/// told its parent's pid, with no stdin or stdout and `stderr` as given: the launcher reads
/// it, a host bridge lets it through.
pub fn spawn_agent(
    spec: &RunSpec,
    bins: &Binaries,
    run: &str,
    robot: u32,
    stderr: Stdio,
) -> Result<Child, String> {
    let (program, mut cmd) = agent_command(spec, bins, run, robot);
    cmd.env(
        protocol::ipc::launcher::PARENT_PID_ENV,
        std::process::id().to_string(),
    )
    .stdin(Stdio::null())
    .stdout(Stdio::null())
    .stderr(stderr)
    .process_group(0);
    cmd.spawn().map_err(|e| {
        format!(
            "cannot start the agent of robot {robot} ({}): {e}",
            program.display()
        )
    })
}

/// Removes what dead processes of run `run` left: iceoryx2 resources through iceoryx2, and a
/// crashed world's control block, in a cleanup child whose crash on damaged files costs
/// nothing, else by name (`world::server::cleanup`).
pub fn clean_up(run: &str) {
    match world::server::cleanup::clean_isolated(run, false, false) {
        Ok(world::server::cleanup::Cleaned::InUse) => {
            tracing::warn!(run, "processes of the run are still alive")
        }
        Ok(_) => {}
        Err(e) => tracing::warn!(run, "cleanup: {e}"),
    }
}

fn world_failed(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (_, Some(sig)) => format!("the world server was killed by signal {sig}"),
        (Some(code), _) => {
            format!("the world server failed (exit code {code}; see its error above)")
        }
        _ => "the world server failed".to_string(),
    }
}

#[cfg(test)]
mod tests {
    /// A large world gets time to create its services in proportion to its robots.
    #[test]
    fn the_wait_for_the_world_grows_with_its_robots() {
        assert_eq!(ready_timeout(0), READY_TIMEOUT);
        assert_eq!(ready_timeout(1000), Duration::from_secs(110));
        assert!(ready_timeout(world::sim::limits::MAX_AGENT_ROBOTS) <= Duration::from_secs(600));
    }

    use std::path::PathBuf;

    use protocol::{ControllerParams, PROTOCOL_VERSION};

    use super::*;

    /// A control block of `robots` robots as a world creates it, at a path of this test's own.
    fn world_block(name: &str, robots: u32) -> (PathBuf, ControlBlock) {
        let path = PathBuf::from(format!(
            "/dev/shm/chainsim_launchunit{name}{}.control",
            std::process::id()
        ));
        let block =
            ControlBlock::create(&path, name, robots, 7, &ControllerParams::default()).unwrap();
        (path, block)
    }

    /// The race: an agent joined and died at tick 1, the launcher reaped it, and the world's
    /// `Running` is still in the pipe. The block already says the run started, so the exit
    /// is the world's to report, not a join failure.
    #[test]
    fn an_agent_reaped_before_running_is_read_is_judged_joined_by_the_block() {
        let (path, world) = world_block("race", 2);
        let launcher = ControlBlock::open(&path).unwrap();
        let pid = 4242;
        world.request_join(0, PROTOCOL_VERSION, pid).unwrap();
        world.request_join(1, PROTOCOL_VERSION, pid + 1).unwrap();
        // Claimed, not yet answered: the world's to settle.
        assert_eq!(joined(&launcher, 1, pid), Joined::Pending);
        world.accept(0);
        world.accept(1);
        // Accepted, dead before the start: the world may still start the run with it.
        assert_eq!(joined(&launcher, 1, pid), Joined::Pending);
        world.set_phase(phase::RUNNING);
        assert_eq!(joined(&launcher, 1, pid), Joined::Yes);
        assert_eq!(joined(&launcher, 2, pid + 1), Joined::Yes);
        drop(launcher);
        drop(world);
        assert!(!path.exists());
    }

    /// An agent that exited without a claim of its own, or whose claim the world refused or
    /// dropped, had not joined: the run stops at once.
    #[test]
    fn an_agent_without_an_accepted_claim_is_judged_not_joined() {
        let (path, world) = world_block("early", 3);
        let launcher = ControlBlock::open(&path).unwrap();
        // Never claimed its slot (`/bin/false`).
        assert_eq!(joined(&launcher, 1, 100), Joined::No);
        // Its slot claimed by another pid.
        world.request_join(1, PROTOCOL_VERSION, 201).unwrap();
        assert_eq!(joined(&launcher, 2, 200), Joined::No);
        // Refused.
        world.request_join(2, PROTOCOL_VERSION, 300).unwrap();
        world.refuse(2, "wrong protocol");
        assert_eq!(joined(&launcher, 3, 300), Joined::No);
        // Accepted, then forgotten by the world as dead before the start.
        world.accept(1);
        world.release_slot(1);
        assert_eq!(joined(&launcher, 2, 201), Joined::No);
        // No robot of the run.
        assert_eq!(joined(&launcher, 0, 100), Joined::No);
        assert_eq!(joined(&launcher, 4, 100), Joined::No);
    }

    #[test]
    fn once_the_world_started_or_gave_up_every_exit_is_its_own() {
        for p in [phase::RUNNING, phase::ENDED, phase::ABORTED] {
            for state in [
                join::EMPTY,
                join::REQUESTED,
                join::ACCEPTED,
                join::REFUSED,
                99,
            ] {
                assert_eq!(judge_exit(p, state, 0, 5), Joined::Yes, "{p} {state}");
            }
        }
        assert_eq!(judge_exit(0, join::ACCEPTED, 5, 5), Joined::No);
        assert_eq!(judge_exit(77, join::ACCEPTED, 5, 5), Joined::No);
        assert_eq!(judge_exit(phase::JOINING, 99, 5, 5), Joined::No);
        assert_eq!(judge_exit(phase::JOINING, join::ACCEPTED, 0, 0), Joined::No);
    }
}
