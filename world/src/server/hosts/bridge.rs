//! A host's side of a run across hosts: the bridge between the world (over Zenoh) and the
//! host's agents (over iceoryx2, exactly as on the world's machine).
//!
//! The bridge is a world server without a world: its [`ShmTransport`] is driven by the frames
//! that arrive from the world, one message per tick, instead of by a local simulation, and
//! what the exchange returns (commands, robots lost on this host) goes back as one message.
//! Everything from the network is checked first ([`wire::decode`], then run, host, epochs,
//! tick and robots); what does not fit is counted and dropped, and the world's deadline
//! decides. A bridge serves one run at a time: the first welcome that answers its own hello
//! binds it to that world (its run id and its epoch) until the run ends, and the spec is
//! held to the host's own rules ([`HostPolicy`]) before anything starts; a refusal goes back
//! to the world that asked.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use protocol::{Command, SensorFrame, monotonic_ns};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

use super::link::{self, Incoming, Peer, Role, Security};
use super::policy::HostPolicy;
use super::wire::{self, Answer, Body, Envelope};
use crate::run::RunSpec;
use crate::run::hosts::HostsSecurity;
use crate::run::result::LossCause;
use crate::run::result::NetworkIssues;
use crate::run::transport::{RobotLoss, Transport};
use crate::server::faults::{self, Committed};
use crate::server::{ServerOptions, ShmTransport};

/// How often a joining bridge repeats its hello.
const HELLO_EVERY: Duration = Duration::from_millis(250);
/// Runs a bridge remembers refusing (more are refused again as they come).
const MAX_REFUSED_RUNS: usize = 64;

/// Where a bridge listens and whom it serves.
#[derive(Clone, Debug)]
pub struct BridgeOptions {
    /// The host's name in the run's hosts file.
    pub host: String,
    /// The bridge's own endpoint.
    pub listen: String,
    /// The world's endpoint.
    pub world: String,
    /// How long it waits for the world's welcome.
    pub join_timeout: Duration,
    /// How its session meets the world.
    pub security: HostsSecurity,
    /// What it agrees to run.
    pub policy: HostPolicy,
}

/// What the world's welcome told the bridge.
#[derive(Clone, Debug)]
pub struct Welcome {
    pub run: String,
    pub spec: RunSpec,
    /// This host's robots.
    pub robots: Vec<u32>,
}

/// How a bridge's run ended.
#[derive(Debug, PartialEq, Eq)]
pub enum BridgeEnd {
    /// The world ended the run.
    Finished,
    /// The world refused the bridge, stopped, or went away; the reason.
    Dropped(String),
}

/// A host's bridge (see the module documentation).
pub struct Bridge {
    _messages: Subscriber<()>,
    world_watch: Option<Subscriber<()>>,
    token: Option<LivelinessToken>,
    up: Publisher<'static>,
    session: zenoh::Session,
    inbox: Receiver<Incoming>,
    tx: mpsc::Sender<Incoming>,
    host: String,
    world_endpoint: String,
    security: Security,
    policy: HostPolicy,
    epoch: u64,
    /// The welcoming world's epoch (0 until the welcome).
    world_epoch: u64,
    run: String,
    /// Runs whose spec this bridge refused: their worlds' messages no longer count.
    refused: Vec<String>,
    robots: Vec<u32>,
    issues: NetworkIssues,
    logged: bool,
}

/// Kills robot `robot`'s agent (SIGKILL) and waits, boundedly, until it is gone: the
/// world's kill of a remote robot. How long it took to go, in ms.
fn kill_agent(local: &ShmTransport, robot: u32) -> Option<f64> {
    let pid = local.agent_pid(robot as usize - 1);
    if pid == 0 {
        return None;
    }
    let ms = faults::kill_and_await(pid).map(|took| took.as_secs_f64() * 1e3);
    tracing::info!(robot, pid, ?ms, "killed an agent");
    ms
}

/// Replaces robot `robot`'s agent, which the world killed at `tick` with `--respawn`: kills
/// it, frees its slot with the last committed snapshot, has `start` start a new agent and
/// waits for it to join, as the world does on its own machine ([`faults::FaultyShm`]). The
/// old agent's time to go, in ms; or why the robot is lost.
fn respawn_agent(
    local: &mut ShmTransport,
    committed: &Committed,
    robot: u32,
    tick: u64,
    start: &mut dyn FnMut(u32) -> Result<(), String>,
) -> Result<Option<f64>, (String, Option<f64>)> {
    let ms = kill_agent(local, robot);
    committed
        .free_slot(local, robot, tick)
        .and_then(|()| start(robot))
        .and_then(|()| local.rejoin(robot as usize - 1, faults::RESPAWN_TIMEOUT))
        .map(|pid| {
            tracing::info!(robot, tick, pid, "a new agent took over");
            ms
        })
        .map_err(|e| (e, ms))
}

impl Bridge {
    /// Opens the bridge's session with its keys: listens on its endpoint, connects to the
    /// world's. A bad name, endpoint or key file is named here, before any link.
    pub fn connect(options: &BridgeOptions) -> Result<Bridge, String> {
        crate::run::hosts::check_name(&options.host).map_err(|e| format!("--name: {e}"))?;
        for (flag, endpoint) in [("--listen", &options.listen), ("--world", &options.world)] {
            options.security.check_endpoint(flag, endpoint)?;
            crate::run::hosts::resolve_endpoint(flag, endpoint)?;
        }
        let me = Peer::Host(options.host.clone());
        let security = Security::load(&options.security, &me)?;
        let role = Role {
            me,
            hosts: vec![options.host.clone()],
            run: None,
        };
        let session = link::open(
            &options.listen,
            std::slice::from_ref(&options.world),
            &security,
            &role,
        )?;
        let (tx, inbox) = mpsc::channel();
        let messages = link::subscribe(&session, &link::down_key(&options.host), tx.clone())?;
        let up = link::publisher(&session, link::up_key(&options.host))?;
        let epoch = wire::fresh_epoch();
        // Declared before the first hello, so that a world that welcomes this bridge has its
        // token already, and hears at once if the bridge ends while starting its agents.
        let token = session
            .liveliness()
            .declare_token(link::host_token(&options.host, epoch))
            .wait()
            .map_err(|e| format!("cannot declare the host's token: {e}"))?;
        Ok(Bridge {
            _messages: messages,
            world_watch: None,
            token: Some(token),
            up,
            session,
            inbox,
            tx,
            host: options.host.clone(),
            world_endpoint: options.world.clone(),
            security,
            policy: options.policy.clone(),
            epoch,
            world_epoch: 0,
            run: String::new(),
            refused: Vec::new(),
            robots: Vec::new(),
            issues: NetworkIssues::default(),
            logged: false,
        })
    }

    fn send(&self, tick: u64, body: Body) -> Result<(), String> {
        let m = Envelope {
            run: self.run.clone(),
            host: self.host.clone(),
            epoch: self.epoch,
            world_epoch: 0,
            tick,
            body,
        };
        link::put(&self.up, wire::encode(&m), "to the world")
    }

    fn refuse_input(&mut self, count: fn(&mut NetworkIssues), why: &str) {
        count(&mut self.issues);
        if !self.logged {
            self.logged = true;
            tracing::warn!("refused a message from the network: {why} (further ones are counted)");
        }
    }

    /// Decodes a message on the bridge's key, of at most `limit` bytes, and checks its head.
    fn admit(&mut self, bytes: &[u8], limit: usize) -> Option<Envelope> {
        if bytes.len() > limit {
            self.refuse_input(
                |n| n.too_large += 1,
                &format!("{} bytes, more than {limit}", bytes.len()),
            );
            return None;
        }
        let m = match wire::decode(bytes, limit, self.robots.len().max(1)) {
            Ok(m) => m,
            Err(e) => {
                self.refuse_input(|n| n.undecodable += 1, &e.to_string());
                return None;
            }
        };
        if m.host != self.host {
            self.refuse_input(
                |n| n.unknown_host += 1,
                &format!("a message for host {:?}", m.host),
            );
            return None;
        }
        if m.epoch != self.epoch {
            self.refuse_input(
                |n| n.other_run += 1,
                &format!(
                    "a message of run {:?} for epoch {:x}, not this bridge's",
                    m.run, m.epoch
                ),
            );
            return None;
        }
        if self.refused.contains(&m.run) {
            self.refuse_input(
                |n| n.other_run += 1,
                &format!("a message of run {:?}, whose spec this host refused", m.run),
            );
            return None;
        }
        let bound = !self.run.is_empty();
        if bound && (m.run != self.run || m.world_epoch != self.world_epoch) {
            if matches!(m.body, Body::Welcome { .. }) && m.run != self.run {
                self.refuse_world(&m);
            }
            self.refuse_input(
                |n| n.other_run += 1,
                &format!(
                    "a message of run {:?} (world epoch {:x}) while in run {:?}",
                    m.run, m.world_epoch, self.run
                ),
            );
            return None;
        }
        Some(m)
    }

    /// Tells a second world that welcomed this bridge that it serves another run: one run
    /// at a time.
    fn refuse_world(&self, m: &Envelope) {
        let refusal = Envelope {
            run: m.run.clone(),
            host: self.host.clone(),
            epoch: self.epoch,
            world_epoch: 0,
            tick: 0,
            body: Body::Refused {
                reason: format!(
                    "host {} serves run {} already: one run at a time",
                    self.host, self.run
                ),
            },
        };
        if let Err(e) = link::put(&self.up, wire::encode(&refusal), "a refusal") {
            tracing::warn!("{e}");
        }
    }

    /// Says hello until the world welcomes this bridge; returns the run's spec and this
    /// host's robots. The bridge's liveliness token (declared as it connects) tells the world
    /// it lives.
    pub fn join(&mut self, stop: &AtomicBool, timeout: Duration) -> Result<Welcome, String> {
        let until = Instant::now() + timeout;
        let mut next_hello = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return Err("stopped before the world welcomed this host".into());
            }
            let now = Instant::now();
            if now >= until {
                let why = match link::probe(&self.world_endpoint, &self.security, &Peer::World) {
                    Ok(found) => format!(
                        "{found}: does its hosts file name this host ({}) with this bridge's \
                         --listen endpoint?",
                        self.host
                    ),
                    Err(e) => e,
                };
                return Err(format!(
                    "no welcome from the world within {:.1} s: {why}",
                    timeout.as_secs_f64(),
                ));
            }
            if now >= next_hello {
                self.send(0, Body::Hello)?;
                next_hello = now + HELLO_EVERY;
            }
            let wait = next_hello
                .min(until)
                .saturating_duration_since(Instant::now());
            let bytes = match self.inbox.recv_timeout(wait) {
                Ok(Incoming::Message { bytes, .. }) => bytes,
                Ok(Incoming::Gone { .. }) | Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err("the Zenoh session closed".into());
                }
            };
            let limit = crate::run::MAX_SPEC_BYTES + wire::max_head_bytes();
            let Some(m) = self.admit(&bytes, limit) else {
                continue;
            };
            match m.body {
                Body::Welcome { spec } => {
                    // Bound to this world from here on: a refusal goes back to it.
                    self.run = m.run.clone();
                    self.world_epoch = m.world_epoch;
                    let (spec, robots) = match self.admit_spec(&spec) {
                        Ok(admitted) => admitted,
                        Err(e) => {
                            // That world is told why; this host waits on for another.
                            tracing::warn!(host = %self.host, "refused run {}: {e}", m.run);
                            self.give_up(0, &e);
                            if self.refused.len() < MAX_REFUSED_RUNS {
                                self.refused.push(self.run.clone());
                            }
                            self.run.clear();
                            self.world_epoch = 0;
                            continue;
                        }
                    };
                    self.robots = robots.clone();
                    self.watch_world()?;
                    return Ok(Welcome {
                        run: m.run,
                        spec,
                        robots,
                    });
                }
                Body::Refused { reason } => {
                    return Err(format!("the world refused this host: {reason}"));
                }
                _ => {
                    self.refuse_input(|n| n.malformed += 1, "a message out of place while joining")
                }
            }
        }
    }

    /// Reads a welcome's run id and spec as the untrusted input they are and holds the spec to
    /// the host's policy: this host's robots, or why the host does not run it.
    fn admit_spec(&self, text: &str) -> Result<(RunSpec, Vec<u32>), String> {
        self.local_run()?;
        let spec =
            RunSpec::read(text.as_bytes(), "the world's welcome").map_err(|e| e.to_string())?;
        let robots = spec
            .hosts
            .as_ref()
            .and_then(|p| p.host(&self.host))
            .map(|h| h.robots.clone())
            .ok_or_else(|| format!("the world's spec has no host {:?}", self.host))?;
        self.policy.admit(&spec, &robots)?;
        Ok((spec, robots))
    }

    fn watch_world(&mut self) -> Result<(), String> {
        self.world_watch = Some(link::watch_tokens(
            &self.session,
            &link::world_token(&self.run),
            self.tx.clone(),
        )?);
        Ok(())
    }

    /// The run id of this host's agents: the run's, with the host's name, so that two hosts
    /// on one machine never share a file.
    pub fn local_run(&self) -> Result<String, String> {
        let local = format!("{}-{}", self.run, self.host);
        protocol::ipc::services::validate_run_id(&local)
            .map_err(|e| format!("the run id and the host name together: {e}"))?;
        Ok(local)
    }

    /// The local side's options: the spec's, with a deadline a fifth shorter than the world's,
    /// so that a silent agent is reported by the bridge before the world gives up on the host.
    pub fn local_options(spec: &RunSpec) -> ServerOptions {
        let mut o = ServerOptions::of(spec);
        o.deadline = spec.faults.deadline.mul_f64(0.8);
        o
    }

    /// Every agent joined: the run may start.
    pub fn ready(&self) -> Result<(), String> {
        self.send(0, Body::Ready)
    }

    /// This bridge cannot take part, and why; the world stops the run (while joining) or loses
    /// the host (during it).
    pub fn give_up(&self, tick: u64, reason: &str) {
        if let Err(e) = self.send(
            tick,
            Body::Refused {
                reason: reason.to_string(),
            },
        ) {
            tracing::warn!("{e}");
        }
    }

    /// Messages from the network this bridge refused.
    pub fn issues(&self) -> NetworkIssues {
        self.issues
    }

    /// Serves the run: each frames message through `local`, each answer back, until the world
    /// ends the run or drops the bridge. `start` starts a new agent for a robot (a respawn).
    pub fn serve(
        &mut self,
        local: &mut ShmTransport,
        start: &mut dyn FnMut(u32) -> Result<(), String>,
        stop: &AtomicBool,
    ) -> Result<BridgeEnd, String> {
        let n = local.robot_count();
        let mut committed = Committed::new(n);
        let mut frames = vec![SensorFrame::EMPTY; n];
        let mut live = vec![false; n];
        let mut commands: Vec<Command> = (1..=n as u32).map(Command::idle).collect();
        let mut killed = vec![false; n];
        // None before frame 0.
        let mut last_tick: Option<u64> = None;
        let limit = self.robots.len() * wire::max_frame_bytes() + wire::max_head_bytes();
        let world_token = link::world_token(&self.run);
        loop {
            if stop.load(Ordering::Relaxed) {
                self.give_up(last_tick.map_or(0, |t| t + 1), "the bridge was stopped");
                return Ok(BridgeEnd::Dropped("stopped".into()));
            }
            let bytes = match self.inbox.recv_timeout(Duration::from_millis(100)) {
                Ok(Incoming::Message { bytes, .. }) => bytes,
                Ok(Incoming::Gone { key }) if key == world_token => {
                    return Ok(BridgeEnd::Dropped("the world went away".into()));
                }
                Ok(Incoming::Gone { .. }) | Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err("the Zenoh session closed".into());
                }
            };
            let Some(m) = self.admit(&bytes, limit) else {
                continue;
            };
            let (kill_list, respawn_list, tick_frames) = match m.body {
                Body::End => return Ok(BridgeEnd::Finished),
                Body::Refused { reason } => return Ok(BridgeEnd::Dropped(reason)),
                // The world answers each hello that crossed its welcome: the same welcome.
                Body::Welcome { .. } => continue,
                Body::Frames {
                    kill,
                    respawn,
                    frames,
                } => (kill, respawn, frames),
                _ => {
                    self.refuse_input(
                        |n| n.malformed += 1,
                        "a message out of place during the run",
                    );
                    continue;
                }
            };
            let tick = m.tick;
            if let Some(last) = last_tick.filter(|&t| tick <= t) {
                self.refuse_input(
                    |n| n.wrong_tick += 1,
                    &format!("frames for tick {tick} after tick {last}"),
                );
                continue;
            }
            if let Err(why) =
                self.check_frames(tick, &kill_list, &respawn_list, &tick_frames, &killed)
            {
                self.refuse_input(|n| n.malformed += 1, &why);
                continue;
            }
            let received_ns = monotonic_ns();
            for &r in &kill_list {
                let i = r as usize - 1;
                if !killed[i] {
                    kill_agent(local, r);
                    killed[i] = true;
                }
            }
            live.fill(false);
            for f in &tick_frames {
                let i = f.robot_id as usize - 1;
                live[i] = true;
                frames[i] = *f;
            }
            // Robots a new agent took over, with the old agent's time to go; the others lost.
            let mut took: Vec<(u32, Option<f64>)> = Vec::new();
            let mut failed: Vec<RobotLoss> = Vec::new();
            for &robot in &respawn_list {
                match respawn_agent(local, &committed, robot, tick, start) {
                    Ok(ms) => took.push((robot, ms)),
                    Err((e, detection_ms)) => {
                        tracing::warn!(robot, tick, "respawn failed: {e}");
                        live[robot as usize - 1] = false;
                        failed.push(RobotLoss {
                            robot,
                            cause: LossCause::Killed,
                            detection_ms,
                        });
                    }
                }
            }
            let mut losses = local
                .exchange(tick, &frames, &live, &mut commands)
                .map_err(|e| e.to_string())?;
            committed.record(tick, &live, &commands);
            losses.append(&mut failed);
            let answers = tick_frames
                .iter()
                .map(|f| {
                    let robot = f.robot_id;
                    let command = commands[robot as usize - 1];
                    if let Some(l) = losses.iter().find(|l| l.robot == robot) {
                        killed[robot as usize - 1] = true;
                        return Answer::Lost {
                            robot,
                            cause: l.cause,
                            detection_ms: l.detection_ms,
                        };
                    }
                    match took.iter().find(|(r, _)| *r == robot) {
                        Some((_, detection_ms)) => Answer::Respawned {
                            robot,
                            command,
                            detection_ms: *detection_ms,
                        },
                        _ => Answer::Command { robot, command },
                    }
                })
                .collect();
            self.send(
                tick,
                Body::Commands {
                    received_ns,
                    sent_ns: monotonic_ns(),
                    answers,
                },
            )?;
            last_tick = Some(tick);
        }
    }

    /// Whether a tick's frames, kills and respawns name this host's robots only, each once,
    /// none already gone, every frame of the tick, a frame for each respawn.
    fn check_frames(
        &self,
        tick: u64,
        kill: &[u32],
        respawn: &[u32],
        frames: &[SensorFrame],
        killed: &[bool],
    ) -> Result<(), String> {
        let ours = |r: u32| self.robots.binary_search(&r).is_ok();
        if let Some(r) = kill.iter().chain(respawn).find(|&&r| !ours(r)) {
            return Err(format!("a kill of robot {r}, which is not this host's"));
        }
        if let Some(r) = respawn.iter().find(|&&r| {
            kill.contains(&r)
                || respawn.iter().filter(|&&x| x == r).count() > 1
                || !frames.iter().any(|f| f.robot_id == r)
        }) {
            return Err(format!(
                "a respawn of robot {r} killed in the same tick, twice, or without its frame"
            ));
        }
        let mut seen = vec![false; killed.len()];
        for f in frames {
            let r = f.robot_id;
            if !ours(r) {
                return Err(format!("a frame for robot {r}, which is not this host's"));
            }
            let i = r as usize - 1;
            if i >= killed.len() || std::mem::replace(&mut seen[i], true) {
                return Err(format!("two frames for robot {r}"));
            }
            if killed[i] || kill.contains(&r) {
                return Err(format!("a frame for robot {r}, whose agent is gone"));
            }
            if f.tick != tick {
                return Err(format!(
                    "a frame of tick {} in the message of tick {tick}",
                    f.tick
                ));
            }
        }
        Ok(())
    }

    /// Closes the session: the world sees the token go.
    pub fn close(self) {
        drop(self.token);
        let _ = self.session.close().wait();
    }
}
