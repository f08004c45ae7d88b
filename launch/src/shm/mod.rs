//! The launcher's side of a distributed run: it starts the world server, waits until every
//! service exists, starts one robot-agent per robot, shows the world's progress, takes its
//! result, and leaves nothing behind.
//!
//! The world reports on its stdout, one event per line (`ready`, `progress {..}`,
//! `result {..}`, `respawn {..}`), because only it knows the metrics and the result; the
//! launcher renders them. The scenario goes to the world fully resolved (overrides and variant
//! applied) on its stdin, so both sides cannot read a file differently.
//!
//! Cleanup is the launcher's last duty whatever happened: reap every child, give agents a
//! second after the world ends, kill stragglers, then remove what dead processes of this run
//! left, through iceoryx2 (`protocol::services::clean_run`) and the control block's own stale
//! check. Children run in their own process groups, so a Ctrl-C reaches the launcher alone,
//! which turns it into an orderly stop of the world (SIGTERM: it still reports).

use std::collections::HashMap;
use std::error::Error;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use clap::Args;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use protocol::agent::{ControllerKind, Misbehave, Scheduling, flag_value};
use protocol::control::ControlBlock;
use protocol::services;
use serde::Deserialize;
use world::Scenario;
use world::latency::LatencySummary;
use world::server::progress::ProgressEvent;
use world::session::RunResult;

use crate::binaries::Binaries;
use crate::cli::ScenarioArgs;

/// How long the world may take to create the run's services.
const READY_TIMEOUT: Duration = Duration::from_secs(60);
/// Agents get this long to leave once the world is gone, then they are killed.
const AGENT_GRACE: Duration = Duration::from_millis(1500);

/// Flags of the distributed transport on `launch run`.
#[derive(Args, Clone, Debug, Default)]
pub struct ShmArgs {
    /// Run id, naming every service and shared-memory file of the run (default: a fresh one).
    #[arg(long)]
    pub run_id: Option<String>,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// What the agents run (`null`: the IPC floor).
    #[arg(long, value_enum, hide = true)]
    pub controller: Option<ControllerKind>,
    /// Robots per doorbell group: the world wakes each group's agents as soon as their frames
    /// are out (the number of robots: one ring per tick, after the world's whole step).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub bell_group: Option<u32>,
    /// Scheduling class of the agents: `batch` (default) never preempts the world.
    #[arg(long, value_enum)]
    pub agent_scheduling: Option<Scheduling>,
    /// Make robot ID's agent send bad commands: `ID:wrong-tick|nan-wheels|huge-wheels|
    /// wrong-robot|bad-snapshot` (repeatable; for tests).
    #[arg(long, value_name = "ID:KIND", hide = true)]
    pub misbehave: Vec<String>,
}

/// Everything `run_shm_with` needs besides the scenario and seed.
#[derive(Clone, Debug, Default)]
pub struct ShmOptions {
    pub run_id: Option<String>,
    /// The agents' program and extra arguments (`robot-agent` when no `--agent-bin`).
    pub agents: crate::cli::AgentBinArgs,
    pub progress: bool,
    pub controller: Option<ControllerKind>,
    /// Robot id to a `robot-agent --misbehave` kind.
    pub misbehave: HashMap<u32, Misbehave>,
    /// More flags for the world (fault schedules).
    pub world_args: Vec<String>,
    /// Have the world measure latencies ([`run_shm_measured`] returns them).
    pub latency: bool,
    /// Robots per doorbell group (the world's default when `None`).
    pub bell_group: Option<u32>,
    /// The agents' scheduling class (the agent's default when `None`).
    pub agent_scheduling: Option<Scheduling>,
}

impl ShmArgs {
    pub fn options(&self) -> Result<ShmOptions, String> {
        let mut misbehave = HashMap::new();
        for m in &self.misbehave {
            let (id, kind) = m
                .split_once(':')
                .ok_or_else(|| format!("--misbehave {m:?}: expected ID:KIND"))?;
            let id: u32 = id
                .parse()
                .map_err(|_| format!("--misbehave {m:?}: {id:?} is not a robot id"))?;
            let kind = <Misbehave as clap::ValueEnum>::from_str(kind, false)
                .map_err(|e| format!("--misbehave {m:?}: {e}"))?;
            misbehave.insert(id, kind);
        }
        Ok(ShmOptions {
            run_id: self.run_id.clone(),
            progress: !self.quiet,
            controller: self.controller,
            misbehave,
            agents: Default::default(),
            world_args: Vec::new(),
            latency: false,
            bell_group: self.bell_group,
            agent_scheduling: self.agent_scheduling,
        })
    }
}

/// One distributed run with default options (a fresh run id unless given, progress on) and
/// `agents` as every robot's agent. Shared with `launch batch --transport shm`.
pub fn run_shm(
    args: &ScenarioArgs,
    seed: u64,
    run_id: Option<String>,
    agents: &crate::cli::AgentBinArgs,
    stop: &AtomicBool,
) -> Result<RunResult, Box<dyn Error>> {
    let options = ShmOptions {
        run_id,
        agents: agents.clone(),
        ..ShmOptions::default()
    };
    run_shm_with(args, seed, &options, stop)
}

/// One distributed run. `stop` (set by a signal handler) stops it in order: the world finishes
/// its tick and reports what it computed.
pub fn run_shm_with(
    args: &ScenarioArgs,
    seed: u64,
    options: &ShmOptions,
    stop: &AtomicBool,
) -> Result<RunResult, Box<dyn Error>> {
    run_shm_measured(args, seed, options, stop).map(|(r, _)| r)
}

/// One distributed run, with the world's latency summary when `options.latency` is set.
pub fn run_shm_measured(
    args: &ScenarioArgs,
    seed: u64,
    options: &ShmOptions,
    stop: &AtomicBool,
) -> Result<(RunResult, Option<LatencySummary>), Box<dyn Error>> {
    run_shm_scenario(args, &args.scenario()?, seed, options, stop)
}

/// [`run_shm_measured`] of a scenario already resolved (the bench's scaled arenas): the world
/// gets `scenario` instead of `args`' own, and `args` give only the tick limit, the variant's
/// name, the stop condition and the failure mode.
pub fn run_shm_scenario(
    args: &ScenarioArgs,
    scenario: &Scenario,
    seed: u64,
    options: &ShmOptions,
    stop: &AtomicBool,
) -> Result<(RunResult, Option<LatencySummary>), Box<dyn Error>> {
    let run = options.run_id.clone().unwrap_or_else(fresh_run_id);
    services::validate_run_id(&run)?;
    let mut procs = Procs::new(&run, Binaries::locate()?, options);
    procs.start_world(args, seed, &scenario.to_toml_string())?;
    procs.await_ready(stop)?;
    for id in 1..=scenario.robots.count {
        procs.start_agent(id)?;
    }
    let result = procs.supervise(stop)?;
    Ok((result, procs.latency.take().map(|l| *l)))
}

/// Unique on this machine for as long as it matters: pid and time.
fn fresh_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("r{}-{:x}", std::process::id(), nanos % (1 << 40))
}

/// A line the world wrote on its stdout.
enum Event {
    Ready,
    Progress(ProgressEvent),
    Result(Box<RunResult>),
    Latency(Box<LatencySummary>),
    Respawn { robot: u32 },
    Closed,
}

#[derive(Deserialize)]
struct RespawnEvent {
    robot: u32,
}

fn read_events(stdout: ChildStdout) -> Receiver<Event> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let (kind, body) = line.split_once(' ').unwrap_or((line.as_str(), ""));
            let event = match kind {
                "ready" => Some(Event::Ready),
                "progress" => serde_json::from_str(body).ok().map(Event::Progress),
                "result" => serde_json::from_str(body)
                    .ok()
                    .map(|r| Event::Result(Box::new(r))),
                "latency" => serde_json::from_str(body)
                    .ok()
                    .map(|l| Event::Latency(Box::new(l))),
                "respawn" => serde_json::from_str::<RespawnEvent>(body)
                    .ok()
                    .map(|r| Event::Respawn { robot: r.robot }),
                _ => {
                    tracing::debug!("world: {line}");
                    None
                }
            };
            if let Some(e) = event
                && tx.send(e).is_err()
            {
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
    options: ShmOptions,
    world: Option<Child>,
    events: Option<Receiver<Event>>,
    agents: Vec<(u32, Child)>,
    latency: Option<Box<LatencySummary>>,
}

impl Procs {
    fn new(run: &str, bins: Binaries, options: &ShmOptions) -> Procs {
        Procs {
            run: run.to_string(),
            bins,
            options: options.clone(),
            world: None,
            events: None,
            agents: Vec::new(),
            latency: None,
        }
    }

    fn start_world(&mut self, args: &ScenarioArgs, seed: u64, toml: &str) -> Result<(), String> {
        let mut cmd = Command::new(&self.bins.world);
        cmd.args(["--run", &self.run, "--scenario", "-", "--events"])
            .args(["--seed", &seed.to_string()])
            .args(["--max-ticks", &args.max_ticks.to_string()])
            .args(["--variant", args.variant.name()])
            .args(["--until", until_flag(args)])
            .args(["--on-failure", on_failure_flag(args)])
            .args(["--threads", &args.world_threads.to_string()])
            .args(&self.options.world_args)
            .args(
                self.options
                    .bell_group
                    .map(|g| ["--bell-group".to_string(), g.to_string()])
                    .into_iter()
                    .flatten(),
            )
            .args(self.options.latency.then_some("--latency"))
            .env(
                protocol::launcher::PARENT_PID_ENV,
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
            stdin
                .write_all(toml.as_bytes())
                .map_err(|e| format!("cannot hand the scenario to the world: {e}"))?;
        }
        self.events = stdout.map(read_events);
        Ok(())
    }

    /// Agents start only once the world has created every service: QoS given at open is a
    /// minimum, so the world's limits must be in place first.
    fn await_ready(&mut self, stop: &AtomicBool) -> Result<(), String> {
        let until = Instant::now() + READY_TIMEOUT;
        let events = self.events.as_ref().ok_or("no events from the world")?;
        loop {
            match events.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Ready) => return Ok(()),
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
                return Err(format!("the world was not ready within {READY_TIMEOUT:?}"));
            }
        }
    }

    fn start_agent(&mut self, robot: u32) -> Result<(), String> {
        let program = self
            .options
            .agents
            .agent_bin
            .as_ref()
            .unwrap_or(&self.bins.agent);
        let mut cmd = Command::new(program);
        cmd.args(["--run", &self.run, "--robot", &robot.to_string()]);
        if let Some(c) = self.options.controller {
            cmd.args(["--controller", &flag_value(&c)]);
        }
        if let Some(s) = self.options.agent_scheduling {
            cmd.args(["--scheduling", &flag_value(&s)]);
        }
        if let Some(kind) = self.options.misbehave.get(&robot) {
            cmd.args(["--misbehave", &flag_value(kind)]);
        }
        cmd.args(&self.options.agents.agent_args);
        cmd.env(
            protocol::launcher::PARENT_PID_ENV,
            std::process::id().to_string(),
        )
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .process_group(0);
        let child = cmd.spawn().map_err(|e| {
            format!(
                "cannot start the agent of robot {robot} ({}): {e}",
                program.display()
            )
        })?;
        self.agents.push((robot, child));
        Ok(())
    }

    /// Until the world exits: progress lines, respawn requests, an orderly stop on `stop`,
    /// and reaping of agents as they exit.
    fn supervise(&mut self, stop: &AtomicBool) -> Result<RunResult, Box<dyn Error>> {
        let mut result = None;
        let mut stopping = false;
        let status = loop {
            let event = match self.events.as_ref() {
                Some(rx) => rx.recv_timeout(Duration::from_millis(100)),
                None => Err(RecvTimeoutError::Disconnected),
            };
            match event {
                Ok(Event::Progress(p)) if self.options.progress => {
                    eprintln!("[{}] {}", self.run, p.line())
                }
                Ok(Event::Result(r)) => result = Some(r),
                Ok(Event::Latency(l)) => self.latency = Some(l),
                Ok(Event::Respawn { robot }) => {
                    // Fault hook: the world freed the robot's slot for a new agent.
                    self.reap_agent(robot);
                    self.start_agent(robot)?;
                }
                Ok(Event::Closed) | Err(RecvTimeoutError::Disconnected) => self.events = None,
                Ok(_) | Err(RecvTimeoutError::Timeout) => {}
            }
            if stop.load(Ordering::Relaxed) && !stopping {
                stopping = true;
                self.signal_world(Signal::SIGTERM);
            }
            self.agents
                .retain_mut(|(_, c)| !matches!(c.try_wait(), Ok(Some(_))));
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
        // The result line may still be in the pipe.
        if let Some(rx) = self.events.take() {
            while let Ok(e) = rx.recv_timeout(Duration::from_millis(500)) {
                match e {
                    Event::Result(r) => result = Some(r),
                    Event::Latency(l) => self.latency = Some(l),
                    Event::Closed => break,
                    _ => {}
                }
            }
        }
        self.finish_agents();
        match result {
            Some(r) if status.success() => Ok(*r),
            _ => Err(world_failed(status).into()),
        }
    }

    fn signal_world(&self, sig: Signal) {
        if let Some(w) = &self.world {
            let _ = kill(Pid::from_raw(w.id() as i32), sig);
        }
    }

    fn reap_agent(&mut self, robot: u32) {
        self.agents.retain_mut(|(r, c)| {
            if *r != robot {
                return true;
            }
            let _ = c.kill();
            let _ = c.wait();
            false
        });
    }

    /// Agents leave on their own within a second of the world's end; stragglers are killed.
    fn finish_agents(&mut self) {
        let until = Instant::now() + AGENT_GRACE;
        while !self.agents.is_empty() && Instant::now() < until {
            self.agents
                .retain_mut(|(_, c)| !matches!(c.try_wait(), Ok(Some(_))));
            std::thread::sleep(Duration::from_millis(10));
        }
        for (robot, mut c) in self.agents.drain(..) {
            tracing::warn!(
                robot,
                pid = c.id(),
                "agent still running after the world ended: killed"
            );
            let _ = c.kill();
            let _ = c.wait();
        }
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
        clean_up(&self.run);
    }
}

/// Removes what dead processes of run `run` left: iceoryx2 resources through iceoryx2, and a
/// crashed world's control block.
pub fn clean_up(run: &str) {
    match services::clean_run(run) {
        Ok(c) if c.alive_nodes > 0 => {
            tracing::warn!(
                run,
                nodes = c.alive_nodes,
                "processes of the run are still alive"
            )
        }
        Ok(_) => {}
        Err(e) => tracing::warn!(run, "cleanup: {e}"),
    }
    if let Err(e) = ControlBlock::remove_stale(&services::control_path(run)) {
        tracing::warn!(run, "cleanup of the control block: {e}");
    }
}

fn world_failed(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (_, Some(sig)) => format!("the world server was killed by signal {sig}"),
        (Some(code), _) => {
            format!("the world server failed (exit code {code}; see its error above)")
        }
        _ => "the world server failed".to_string(),
    }
}

fn until_flag(args: &ScenarioArgs) -> &'static str {
    match args.until {
        crate::cli::Until::Completion => "completion",
        crate::cli::Until::Connected => "connected",
        crate::cli::Until::Never => "never",
    }
}

fn on_failure_flag(args: &ScenarioArgs) -> &'static str {
    match args.on_failure {
        crate::cli::OnFailure::Inert => "inert",
        crate::cli::OnFailure::Remove => "remove",
    }
}
