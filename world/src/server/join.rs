//! The join desk: the world's side of the handshake in the control block's slots.
//!
//! An agent claims its robot's slot with its protocol version and pid; the world accepts it
//! or refuses it with a reason the agent prints. A refused agent frees the slot itself, so a
//! correct agent can still join in time.
//!
//! Slots are agent-written: the world accepts a pid only once it checks out
//! ([`AgentProc::verify`]) and belongs to no other robot, answers a slot only while it waits
//! for that robot, and names a slot whose state is none of the protocol's in its timeout
//! message.

use std::time::Duration;

use protocol::ipc::control::{ControlBlock, join};
use protocol::{LAYOUT, PROTOCOL_VERSION};

use super::procs::{self, AgentProc};

pub struct Desk {
    /// The robots this desk awaits agents for; the others are served elsewhere (another
    /// host, or the rest of a running run), and the desk never touches their slots.
    wanted: Vec<bool>,
    joined: Vec<bool>,
    /// The last refusal per robot, for the join timeout's message.
    refused: Vec<Option<String>>,
}

/// Why the world refuses the agent in robot index `index`'s slot, which claims `pid` and
/// `version`; else the agent, verified.
fn check_claim(
    control: &ControlBlock,
    agents: &[Option<AgentProc>],
    index: usize,
    version: u32,
    pid: u32,
) -> Result<AgentProc, String> {
    if version != PROTOCOL_VERSION {
        return Err(format!(
            "the agent speaks protocol version {version}, this world speaks {PROTOCOL_VERSION}"
        ));
    }
    let layout = control.agent_layout(index);
    if layout != LAYOUT {
        return Err(format!(
            "the agent was built with other devices than this world (layout {layout:#010x}, \
             the world's {LAYOUT:#010x}): build them together, with one set of features"
        ));
    }
    if let Some(other) = agents
        .iter()
        .enumerate()
        .position(|(j, a)| j != index && a.as_ref().is_some_and(|a| a.pid() == pid && a.alive()))
    {
        return Err(format!("pid {pid} is already robot {}'s agent", other + 1));
    }
    AgentProc::verify(pid, control)
}

impl Desk {
    pub fn new(robots: usize) -> Desk {
        Desk::for_some(&vec![true; robots])
    }

    /// A desk for robot index `index` alone: a restarted agent taking over a robot during
    /// the run is checked and answered as at the start.
    pub fn for_one(robots: usize, index: usize) -> Desk {
        let mut wanted = vec![false; robots];
        wanted[index] = true;
        Desk::for_some(&wanted)
    }

    /// A desk for the robots with `wanted[i]` alone.
    pub fn for_some(wanted: &[bool]) -> Desk {
        Desk {
            wanted: wanted.to_vec(),
            joined: vec![false; wanted.len()],
            refused: vec![None; wanted.len()],
        }
    }

    /// Why robot index `index`'s last claim was refused, if it was.
    pub fn refusal(&self, index: usize) -> Option<&str> {
        self.refused[index].as_deref()
    }

    /// Answers every pending request of a robot still without an agent; returns whether any
    /// was answered (then the caller rings, so the waiting agents see their answer).
    pub fn serve(&mut self, control: &ControlBlock, agents: &mut [Option<AgentProc>]) -> bool {
        let mut answered = false;
        for i in 0..agents.len() {
            if !self.wanted[i] || self.joined[i] {
                continue;
            }
            let Some(version) = control.agent_protocol(i) else {
                continue;
            };
            let pid = control.agent_pid(i);
            answered = true;
            match check_claim(control, agents, i, version, pid) {
                Ok(agent) => {
                    control.accept(i);
                    self.joined[i] = true;
                    agents[i] = Some(agent);
                    tracing::debug!(robot = i + 1, pid, "agent joined");
                }
                Err(reason) => {
                    tracing::warn!(robot = i + 1, pid, "refused an agent: {reason}");
                    control.refuse(i, &reason);
                    self.refused[i] = Some(reason);
                }
            }
        }
        answered
    }

    /// Frees the slots of accepted agents that died before the run started, so that another
    /// agent can take the robot.
    pub fn forget_dead(&mut self, control: &ControlBlock, agents: &mut [Option<AgentProc>]) {
        for (i, agent) in agents.iter_mut().enumerate() {
            if !self.wanted[i] {
                continue;
            }
            if self.joined[i] && !agent.as_ref().is_some_and(|a| a.alive()) {
                tracing::warn!(
                    robot = i + 1,
                    pid = agent.as_ref().map(|a| a.pid()),
                    "a joined agent died before the start"
                );
                self.joined[i] = false;
                *agent = None;
                control.release_slot(i);
            } else if !self.joined[i] && control.join_state(i) == join::REFUSED {
                // A refused agent that died before freeing its slot. Only looked at, never
                // signalled: the pid is the slot's claim.
                if !procs::alive(control.agent_pid(i)) {
                    control.release_slot(i);
                }
            }
        }
    }

    /// How many robots have an agent now.
    pub fn joined(&self) -> usize {
        self.joined.iter().filter(|&&j| j).count()
    }

    pub fn all_joined(&self) -> bool {
        self.joined.iter().zip(&self.wanted).all(|(&j, &w)| j || !w)
    }

    pub fn missing_report(&self, control: &ControlBlock, waited: Duration) -> String {
        let missing: Vec<String> = (0..self.joined.len())
            .filter(|&i| self.wanted[i] && !self.joined[i])
            .map(|i| {
                let state = control.join_state(i);
                match &self.refused[i] {
                    Some(r) => format!("{} (refused: {r})", i + 1),
                    None if state == join::ACCEPTED => format!(
                        "{} (its slot says accepted, but the world accepted no agent for it)",
                        i + 1
                    ),
                    None if state > join::REFUSED => {
                        format!(
                            "{} (its slot holds join state {state}, no state of the protocol)",
                            i + 1
                        )
                    }
                    None => (i + 1).to_string(),
                }
            })
            .collect();
        format!(
            "join timeout after {:.1} s without a new agent (--join-timeout): {} of {} robots \
             have no agent: {}",
            waited.as_secs_f64(),
            missing.len(),
            self.wanted.iter().filter(|&&w| w).count(),
            missing.join(", ")
        )
    }
}
