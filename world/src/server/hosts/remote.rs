//! The world's side of a run across hosts: a [`Transport`] whose robots live behind host
//! bridges, one batched frames message out and one batched commands message back per host
//! per tick.
//!
//! - A host is admitted once, at the start: its bridge says hello with an epoch (a random
//!   number of its own), gets the spec, starts its agents and reports ready. From then on only
//!   that epoch's messages count; a bridge that restarts, or any other sender, is refused and
//!   counted ([`NetworkIssues`]), so a host that was lost cannot slip back into the run.
//! - A bridge that ends (killed or crashed) withdraws its liveliness token as its Zenoh
//!   session closes: every robot of the host fails at that tick as [`LossCause::HostLost`].
//! - A link that goes quiet is found by the deadline: robots whose answers are missing then
//!   are unresponsive, and their host is lost from that tick on.
//! - Kills of remote robots travel with the tick's frames; the bridge kills the agent before
//!   it hands out the frames, and the robot fails at the scheduled tick as in any other run.
//!   With `--respawn` the robot keeps its frame: the bridge replaces the agent by one resumed
//!   from the last committed tick, as the world does on its own machine, and the new agent's
//!   answer is the robot's command of the tick.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use protocol::{Command, SensorFrame, monotonic_ns};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

use super::link::{self, Incoming, Peer, Role, Security};
use super::network::NetworkShare;
use super::wire::{self, Answer, Body, Envelope};
use crate::run::faults::{FaultAction, FaultInjector};
use crate::run::hosts::{HostPlan, HostsPlan};
use crate::run::latency::{LatencyRecorder, LatencySummary};
use crate::run::result::{FaultRecord, LossCause, NetworkIssues};
use crate::run::transport::{RobotLoss, Transport, TransportError};
use crate::run::{RunSpec, TransportKind};
use crate::server::ServerError;

/// How long the world waits at the end for bridges to leave.
const LEAVE_WAIT: Duration = Duration::from_millis(1500);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// No hello yet.
    Waiting,
    /// Welcomed; its agents are joining.
    Welcomed,
    Ready,
    /// Lost at this tick; nothing of it counts any more.
    Lost(u64),
}

struct RemoteHost {
    plan: HostPlan,
    down: Publisher<'static>,
    epoch: u64,
    stage: Stage,
    /// Robots whose answers this tick still awaits (ids), when frames went out.
    awaiting: Option<Vec<u32>>,
    /// Kills to send with the next frames.
    kills: Vec<u32>,
    /// Kills with respawn to send with the next frames.
    respawns: Vec<u32>,
    /// The respawns sent with this tick's frames: these robots answer as new agents.
    respawning: Vec<u32>,
    /// When this tick's frames went out (world clock).
    sent_ns: u64,
}

/// The world's transport to its host bridges.
pub struct HostsTransport {
    // Subscribers before the session: fields drop in order.
    _messages: Vec<Subscriber<()>>,
    _tokens: Vec<Subscriber<()>>,
    _alive: LivelinessToken,
    security: Security,
    hosts: Vec<RemoteHost>,
    session: zenoh::Session,
    inbox: Receiver<Incoming>,
    run: String,
    /// This run's random number, which the bridges echo.
    world_epoch: u64,
    spec_json: String,
    robots: usize,
    deadline: Duration,
    join_timeout: Duration,
    injector: FaultInjector,
    issues: NetworkIssues,
    /// Whether a refusal of each kind was logged (each kind once, so the network cannot
    /// flood the log).
    logged: BTreeMap<&'static str, bool>,
    network: NetworkShare,
    /// The world's side of each tick (its own step, the wait for every host).
    ticks: LatencyRecorder,
    last_end_ns: Option<u64>,
    finished: bool,
    /// Respawns that took, for the fault log.
    notes: Vec<FaultRecord>,
}

impl HostsTransport {
    /// Opens the world's Zenoh session for run `run` with the spec's keys: listens on the
    /// plan's world endpoint and connects to every host's. Each host's keys are subscribed to
    /// one by one, as access control allows each host its own only.
    pub fn create(run: &str, spec: &RunSpec, plan: &HostsPlan) -> Result<Self, ServerError> {
        let setting = spec.hosts_security.as_ref().ok_or_else(|| {
            ServerError::Setup(
                "a run across hosts needs keys (--hosts-keys DIR, written by launch hosts-keys) \
                 or, authenticating no one, --hosts-plain-tcp"
                    .into(),
            )
        })?;
        let security = Security::load(setting, &Peer::World).map_err(ServerError::Setup)?;
        crate::run::hosts::resolve_endpoint("world", &plan.world).map_err(ServerError::Setup)?;
        for h in &plan.hosts {
            crate::run::hosts::resolve_endpoint(&format!("host {}: endpoint", h.name), &h.endpoint)
                .map_err(ServerError::Setup)?;
        }
        let role = Role {
            me: Peer::World,
            hosts: plan.hosts.iter().map(|h| h.name.clone()).collect(),
            run: Some(run.to_string()),
        };
        let connect: Vec<String> = plan.hosts.iter().map(|h| h.endpoint.clone()).collect();
        let session =
            link::open(&plan.world, &connect, &security, &role).map_err(ServerError::Setup)?;
        let (tx, inbox) = mpsc::channel();
        let mut messages = Vec::new();
        let mut tokens = Vec::new();
        for h in &plan.hosts {
            messages.push(
                link::subscribe(&session, &link::up_key(&h.name), tx.clone())
                    .map_err(ServerError::Setup)?,
            );
            tokens.push(
                link::watch_tokens(&session, &link::host_tokens(&h.name), tx.clone())
                    .map_err(ServerError::Setup)?,
            );
        }
        let alive = session
            .liveliness()
            .declare_token(link::world_token(run))
            .wait()
            .map_err(|e| ServerError::Setup(format!("cannot declare the world's token: {e}")))?;
        let mut hosts = Vec::new();
        for h in &plan.hosts {
            hosts.push(RemoteHost {
                plan: h.clone(),
                down: link::publisher(&session, link::down_key(&h.name))
                    .map_err(ServerError::Setup)?,
                epoch: 0,
                stage: Stage::Waiting,
                awaiting: None,
                kills: Vec::new(),
                respawns: Vec::new(),
                respawning: Vec::new(),
                sent_ns: 0,
            });
        }
        // The world's keys are its own: the bridges get the spec without them.
        let spec_json = RunSpec {
            hosts_security: None,
            ..spec.clone()
        }
        .to_json()
        .map_err(|e| ServerError::Setup(e.to_string()))?;
        let robots = spec.robots();
        Ok(HostsTransport {
            _messages: messages,
            _tokens: tokens,
            _alive: alive,
            security,
            network: NetworkShare::new(hosts.iter().map(|h| h.plan.name.clone()).collect()),
            hosts,
            session,
            inbox,
            run: run.to_string(),
            world_epoch: wire::fresh_epoch(),
            spec_json,
            robots: robots as usize,
            deadline: spec.faults.deadline,
            join_timeout: spec.lockstep.join_timeout,
            injector: FaultInjector::new(spec.faults.clone(), spec.seed, robots),
            issues: NetworkIssues::default(),
            logged: BTreeMap::new(),
            ticks: LatencyRecorder::new(TransportKind::Hosts.name(), robots as usize),
            last_end_ns: None,
            finished: false,
            notes: Vec::new(),
        })
    }

    fn send(&self, h: usize, tick: u64, body: Body) -> Result<(), String> {
        let host = &self.hosts[h];
        let m = Envelope {
            run: self.run.clone(),
            host: host.plan.name.clone(),
            epoch: host.epoch,
            world_epoch: self.world_epoch,
            tick,
            body,
        };
        link::put(
            &host.down,
            wire::encode(&m),
            &format!("to host {}", host.plan.name),
        )
    }

    /// Counts a refused message and logs the first of its kind.
    fn refuse(&mut self, kind: &'static str, why: &str) {
        let n = &mut self.issues;
        match kind {
            "undecodable" => n.undecodable += 1,
            "too_large" => n.too_large += 1,
            "unknown_host" => n.unknown_host += 1,
            "other_run" => n.other_run += 1,
            "wrong_tick" => n.wrong_tick += 1,
            "from_lost_host" => n.from_lost_host += 1,
            _ => n.malformed += 1,
        }
        if !self.logged.insert(kind, true).unwrap_or(false) {
            tracing::warn!("refused a message from the network ({kind}): {why}");
        }
    }

    /// The largest message a host may send: its robots' answers and a head.
    fn limit(&self, h: usize) -> usize {
        self.hosts[h].plan.robots.len() * wire::max_answer_bytes() + wire::max_head_bytes()
    }

    /// Decodes a message that arrived on host `key_host`'s key and checks that it comes from
    /// a host of the plan, for this run, and (past the hello) from the admitted epoch.
    /// Returns the host's index and the message; counts and logs a refusal.
    fn admit(&mut self, key_host: &str, bytes: &[u8]) -> Option<(usize, Envelope)> {
        let Some(h) = self.hosts.iter().position(|x| x.plan.name == key_host) else {
            self.refuse(
                "unknown_host",
                &format!("a message on the key of host {key_host:?}, which the plan does not name"),
            );
            return None;
        };
        let limit = self.limit(h);
        if bytes.len() > limit {
            self.refuse(
                "too_large",
                &format!(
                    "{} bytes from host {key_host}, more than its limit of {limit}",
                    bytes.len()
                ),
            );
            return None;
        }
        let m = match wire::decode(bytes, limit, self.hosts[h].plan.robots.len()) {
            Ok(m) => m,
            Err(e) => {
                self.refuse("undecodable", &format!("from host {key_host}: {e}"));
                return None;
            }
        };
        if m.host != key_host {
            self.refuse(
                "unknown_host",
                &format!("a message names host {:?} on host {key_host}'s key", m.host),
            );
            return None;
        }
        let stage = self.hosts[h].stage;
        if matches!(m.body, Body::Hello) {
            return Some((h, m));
        }
        if m.run != self.run {
            self.refuse(
                "other_run",
                &format!("host {key_host}: a message of run {:?}", m.run),
            );
            return None;
        }
        if let Stage::Lost(at) = stage {
            self.refuse(
                "from_lost_host",
                &format!("host {key_host} was lost at tick {at}: its messages no longer count"),
            );
            return None;
        }
        if stage == Stage::Waiting || m.epoch != self.hosts[h].epoch {
            self.refuse(
                "other_run",
                &format!(
                    "host {key_host}: a message of epoch {:x}, not the admitted one",
                    m.epoch
                ),
            );
            return None;
        }
        Some((h, m))
    }

    /// Waits until every host's bridge is ready (its agents joined), welcoming each with the
    /// spec. Fails after the join timeout, naming the hosts still missing.
    pub fn await_hosts(&mut self, stop: &AtomicBool) -> Result<(), ServerError> {
        let until = Instant::now() + self.join_timeout;
        while self.hosts.iter().any(|h| h.stage != Stage::Ready) {
            if stop.load(Ordering::Relaxed) {
                return Err(ServerError::Interrupted);
            }
            let now = Instant::now();
            if now >= until {
                return Err(ServerError::Join(format!(
                    "join timeout after {:.1} s: hosts not ready: {}",
                    self.join_timeout.as_secs_f64(),
                    self.missing_hosts().join(", ")
                )));
            }
            let incoming = match self
                .inbox
                .recv_timeout((until - now).min(Duration::from_millis(100)))
            {
                Ok(i) => i,
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(ServerError::Setup("the Zenoh session closed".into()));
                }
            };
            match incoming {
                Incoming::Gone { key } => {
                    let Some(h) = self.owner_of_token(&key) else {
                        continue;
                    };
                    if self.hosts[h].stage == Stage::Welcomed {
                        // Said at once: waiting out the join timeout would not bring it back.
                        return Err(ServerError::Join(format!(
                            "host {}: its bridge went away after the world welcomed it, before \
                             its agents were ready (killed or crashed: its own output says why)",
                            self.hosts[h].plan.name
                        )));
                    }
                }
                Incoming::Message { host, bytes } => {
                    let Some((h, m)) = self.admit(&host, &bytes) else {
                        continue;
                    };
                    match m.body {
                        Body::Hello => {
                            if self.hosts[h].stage == Stage::Ready && m.epoch != self.hosts[h].epoch
                            {
                                self.refuse(
                                    "other_run",
                                    &format!("host {host}: a second bridge said hello"),
                                );
                                continue;
                            }
                            let first = self.hosts[h].stage == Stage::Waiting
                                || m.epoch != self.hosts[h].epoch;
                            self.hosts[h].epoch = m.epoch;
                            if self.hosts[h].stage == Stage::Waiting {
                                self.hosts[h].stage = Stage::Welcomed;
                            }
                            if first {
                                tracing::info!(host = %host, "a bridge said hello: welcomed");
                            }
                            let spec = self.spec_json.clone();
                            self.send(h, 0, Body::Welcome { spec })
                                .map_err(ServerError::Setup)?;
                        }
                        Body::Ready => {
                            tracing::info!(host = %host, robots = self.hosts[h].plan.robots.len(), "a host is ready");
                            self.hosts[h].stage = Stage::Ready;
                        }
                        Body::Refused { reason } => {
                            return Err(ServerError::Join(format!(
                                "host {host} cannot take part: {reason}"
                            )));
                        }
                        _ => self.refuse(
                            "malformed",
                            &format!("host {host}: a message out of place while joining"),
                        ),
                    }
                }
            }
        }
        tracing::info!(hosts = self.hosts.len(), "every host is ready");
        Ok(())
    }

    /// Each host not ready, and why as far as the world can tell: one that never said hello
    /// is dialled ([`link::probe`]), all at once, so that a refused handshake names its
    /// reason.
    fn missing_hosts(&self) -> Vec<String> {
        std::thread::scope(|scope| {
            let probes: Vec<_> = self
                .hosts
                .iter()
                .filter(|h| h.stage != Stage::Ready)
                .map(|h| {
                    let security = &self.security;
                    scope.spawn(move || match h.stage {
                        Stage::Waiting => {
                            let peer = Peer::Host(h.plan.name.clone());
                            let why = match link::probe(&h.plan.endpoint, security, &peer) {
                                Ok(found) => format!(
                                    "{found}: is its bridge's --world this world's endpoint?"
                                ),
                                Err(e) => e,
                            };
                            format!(
                                "{} (never said hello at {}: {why})",
                                h.plan.name, h.plan.endpoint
                            )
                        }
                        _ => format!("{} (welcomed, its agents not all joined)", h.plan.name),
                    })
                })
                .collect();
            probes
                .into_iter()
                .map(|p| p.join().unwrap_or_else(|_| "a probe failed".into()))
                .collect()
        })
    }

    /// The admitted host whose liveliness token `key` is.
    fn owner_of_token(&self, key: &str) -> Option<usize> {
        let host = link::host_of_key(key)?;
        let epoch = link::epoch_of_token(key)?;
        self.hosts
            .iter()
            .position(|h| h.plan.name == host && h.epoch == epoch && h.stage != Stage::Waiting)
    }

    /// The world's side of every tick, and each host's network share of it.
    pub fn latency_summary(&mut self) -> LatencySummary {
        let mut s = self.ticks.summary();
        s.hosts = self.network.summary();
        s
    }

    /// Ends the run: tells every bridge, then waits (briefly) until the live ones have left.
    pub fn finish(mut self) {
        self.finished = true;
        self.end_all(Body::End);
        let until = Instant::now() + LEAVE_WAIT;
        let mut staying: Vec<usize> = (0..self.hosts.len())
            .filter(|&h| self.hosts[h].stage == Stage::Ready)
            .collect();
        while !staying.is_empty() && Instant::now() < until {
            if let Ok(Incoming::Gone { key }) = self.inbox.recv_timeout(Duration::from_millis(20))
                && let Some(h) = self.owner_of_token(&key)
            {
                staying.retain(|&s| s != h);
            }
        }
        for h in staying {
            tracing::warn!(host = %self.hosts[h].plan.name, "a bridge had not left when the world ended");
        }
    }

    fn end_all(&self, body: Body) {
        for h in 0..self.hosts.len() {
            if self.hosts[h].stage != Stage::Waiting
                && let Err(e) = self.send(h, 0, body.clone())
            {
                tracing::warn!("{e}");
            }
        }
    }

    /// Fails host `h` at `tick`: every robot of it still live is lost with `cause`.
    fn lose_host(
        &mut self,
        h: usize,
        tick: u64,
        live: &[bool],
        cause: LossCause,
        since: Instant,
        losses: &mut Vec<RobotLoss>,
    ) {
        let host = &mut self.hosts[h];
        host.stage = Stage::Lost(tick);
        host.awaiting = None;
        for &r in &host.plan.robots {
            if live.get(r as usize - 1).copied().unwrap_or(false)
                && !losses.iter().any(|l| l.robot == r)
            {
                losses.push(RobotLoss {
                    robot: r,
                    cause,
                    detection_ms: Some(since.elapsed().as_secs_f64() * 1e3),
                });
            }
        }
    }

    /// Takes host `h`'s answers to `tick`, if they match the frames it was sent.
    fn take_answers(
        &mut self,
        h: usize,
        tick: u64,
        body: Body,
        commands: &mut [Command],
        losses: &mut Vec<RobotLoss>,
    ) {
        let name = self.hosts[h].plan.name.clone();
        let Body::Commands {
            received_ns,
            sent_ns,
            answers,
        } = body
        else {
            self.refuse(
                "malformed",
                &format!("host {name}: a message of the wrong kind during the run"),
            );
            return;
        };
        let Some(awaiting) = self.hosts[h].awaiting.as_ref() else {
            self.refuse(
                "wrong_tick",
                &format!("host {name}: answers to tick {tick}, which it has answered"),
            );
            return;
        };
        let mut got: Vec<u32> = answers.iter().map(Answer::robot).collect();
        got.sort_unstable();
        if got != *awaiting {
            self.refuse(
                "malformed",
                &format!("host {name}: answers for robots {got:?} to frames for {awaiting:?}"),
            );
            return;
        }
        let respawning = &self.hosts[h].respawning;
        if let Some(a) = answers.iter().find(|a| match a {
            Answer::Command { robot, .. } => respawning.contains(robot),
            Answer::Respawned { robot, .. } => !respawning.contains(robot),
            Answer::Lost { .. } => false,
        }) {
            self.refuse(
                "malformed",
                &format!(
                    "host {name}: robot {}'s answer does not match its respawn order ({respawning:?})",
                    a.robot()
                ),
            );
            return;
        }
        for a in answers {
            match a {
                Answer::Command { robot, command } => commands[robot as usize - 1] = command,
                Answer::Respawned {
                    robot,
                    command,
                    detection_ms,
                } => {
                    tracing::info!(robot, tick, host = %name, "a new agent took over");
                    commands[robot as usize - 1] = command;
                    self.notes.push(FaultRecord {
                        tick,
                        robot,
                        kind: LossCause::Respawned,
                        detection_ms,
                        detail: None,
                    });
                }
                Answer::Lost {
                    robot,
                    cause,
                    detection_ms,
                } => losses.push(RobotLoss {
                    robot,
                    cause,
                    detection_ms,
                }),
            }
        }
        let now = monotonic_ns();
        let round_trip = now.saturating_sub(self.hosts[h].sent_ns);
        let on_host = sent_ns.saturating_sub(received_ns);
        // Latency counts steps, not frame 0's answer (the controllers' initialisation).
        if protocol::is_step(tick) {
            self.network
                .record(h, round_trip.saturating_sub(on_host), round_trip);
        }
        self.hosts[h].awaiting = None;
    }
}

impl Drop for HostsTransport {
    fn drop(&mut self) {
        if !self.finished {
            // An error or a panic: the bridges stop their agents at once instead of waiting.
            self.end_all(Body::Refused {
                reason: "the world stopped".into(),
            });
        }
    }
}

impl Transport for HostsTransport {
    fn name(&self) -> &'static str {
        TransportKind::Hosts.name()
    }

    fn before_exchange(&mut self, tick: u64) -> Vec<RobotLoss> {
        let mut losses = Vec::new();
        for action in self.injector.at_tick(tick) {
            match action {
                FaultAction::KillWorld => {
                    tracing::warn!(tick, "--kill-world: the world kills itself");
                    let _ = nix::sys::signal::raise(nix::sys::signal::Signal::SIGKILL);
                }
                FaultAction::Kill { robot, respawn, .. } => {
                    let Some(h) = self
                        .hosts
                        .iter()
                        .position(|x| x.plan.robots.contains(&robot))
                    else {
                        continue;
                    };
                    if matches!(self.hosts[h].stage, Stage::Lost(_)) {
                        continue;
                    }
                    tracing::info!(robot, tick, respawn, host = %self.hosts[h].plan.name, "killing a remote agent");
                    if respawn {
                        self.hosts[h].respawns.push(robot);
                        continue;
                    }
                    self.hosts[h].kills.push(robot);
                    self.injector.note_lost(robot);
                    losses.push(RobotLoss {
                        robot,
                        cause: LossCause::Killed,
                        detection_ms: None,
                    });
                }
                // The spec refuses hangs across hosts.
                FaultAction::Stop { .. } | FaultAction::Continue { .. } => {}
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
        let mut losses = Vec::new();
        let started = Instant::now();
        let started_ns = monotonic_ns();
        for h in 0..self.hosts.len() {
            if matches!(self.hosts[h].stage, Stage::Lost(_)) {
                continue;
            }
            let robots: Vec<u32> = self.hosts[h]
                .plan
                .robots
                .iter()
                .copied()
                .filter(|&r| live.get(r as usize - 1).copied().unwrap_or(false))
                .collect();
            let kill = std::mem::take(&mut self.hosts[h].kills);
            let mut respawn = std::mem::take(&mut self.hosts[h].respawns);
            // A robot lost before its respawn's exchange has nothing left to replace.
            respawn.retain(|r| robots.contains(r));
            if robots.is_empty() && kill.is_empty() {
                continue;
            }
            self.hosts[h].respawning = respawn.clone();
            let now = monotonic_ns();
            let out: Vec<SensorFrame> = robots
                .iter()
                .map(|&r| {
                    let mut f = frames[r as usize - 1];
                    f.timing.world_publish_ns = now;
                    f
                })
                .collect();
            self.hosts[h].sent_ns = now;
            self.hosts[h].awaiting = Some(robots);
            self.send(
                h,
                tick,
                Body::Frames {
                    kill,
                    respawn,
                    frames: out,
                },
            )
            .map_err(TransportError::Failed)?;
        }
        loop {
            if self.hosts.iter().all(|h| h.awaiting.is_none()) {
                break;
            }
            let waited = started.elapsed();
            if waited >= self.deadline {
                for h in 0..self.hosts.len() {
                    if let Some(awaiting) = self.hosts[h].awaiting.clone() {
                        tracing::warn!(
                            host = %self.hosts[h].plan.name,
                            tick,
                            robots = awaiting.len(),
                            "no answer from the host within the deadline: its robots are unresponsive and the host is lost"
                        );
                        self.lose_host(
                            h,
                            tick,
                            live,
                            LossCause::Unresponsive,
                            started,
                            &mut losses,
                        );
                    }
                }
                break;
            }
            let incoming = match self.inbox.recv_timeout(self.deadline - waited) {
                Ok(i) => i,
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(TransportError::Failed("the Zenoh session closed".into()));
                }
            };
            match incoming {
                Incoming::Gone { key } => {
                    if let Some(h) = self.owner_of_token(&key)
                        && !matches!(self.hosts[h].stage, Stage::Lost(_))
                    {
                        tracing::warn!(host = %self.hosts[h].plan.name, tick, "the host's bridge went away: its robots fail");
                        self.lose_host(h, tick, live, LossCause::HostLost, started, &mut losses);
                    }
                }
                Incoming::Message { host, bytes } => {
                    let Some((h, m)) = self.admit(&host, &bytes) else {
                        continue;
                    };
                    if matches!(m.body, Body::Hello) {
                        self.refuse(
                            "from_lost_host",
                            &format!("host {host}: a bridge said hello after the run started"),
                        );
                        let refusal = Envelope {
                            run: self.run.clone(),
                            host: host.clone(),
                            epoch: m.epoch,
                            world_epoch: self.world_epoch,
                            tick,
                            body: Body::Refused {
                                reason: "the run has started: a host cannot join or rejoin it"
                                    .into(),
                            },
                        };
                        let _ = link::put(&self.hosts[h].down, wire::encode(&refusal), "a refusal");
                        continue;
                    }
                    if m.tick != tick {
                        self.refuse(
                            "wrong_tick",
                            &format!("host {host}: a message for tick {} at tick {tick}", m.tick),
                        );
                        continue;
                    }
                    if let Body::Refused { reason } = &m.body {
                        tracing::warn!(host = %host, tick, "the host gave up: {reason}");
                        self.lose_host(h, tick, live, LossCause::HostLost, started, &mut losses);
                        continue;
                    }
                    self.take_answers(h, tick, m.body, commands, &mut losses);
                }
            }
        }
        for l in &losses {
            self.injector.note_lost(l.robot);
        }
        let end = monotonic_ns();
        if protocol::is_step(tick) {
            let step = self.last_end_ns.map(|e| started_ns.saturating_sub(e));
            self.ticks.record_tick(step, end.saturating_sub(started_ns));
        }
        self.last_end_ns = Some(end);
        Ok(losses)
    }

    fn fault_notes(&mut self) -> Vec<FaultRecord> {
        std::mem::take(&mut self.notes)
    }

    fn network_issues(&self) -> Option<NetworkIssues> {
        Some(self.issues)
    }
}

impl HostsTransport {
    pub fn robot_count(&self) -> usize {
        self.robots
    }

    /// The session, for closing it in order.
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }
}
