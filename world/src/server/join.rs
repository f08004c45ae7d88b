//! The join desk: the world's side of the handshake in the control block's slots.
//!
//! An agent claims its robot's slot with its protocol version and pid; the world accepts it
//! or refuses it with a reason the agent prints. A refused agent frees the slot itself, so a
//! correct agent can still join in time.

use std::time::Duration;

use protocol::PROTOCOL_VERSION;
use protocol::control::{ControlBlock, join};

pub struct Desk {
    joined: Vec<bool>,
    /// The last refusal per robot, for the join timeout's message.
    refused: Vec<Option<String>>,
}

impl Desk {
    pub fn new(robots: usize) -> Desk {
        Desk {
            joined: vec![false; robots],
            refused: vec![None; robots],
        }
    }

    /// Answers every pending request; returns whether any was answered (then the caller
    /// rings, so the waiting agents see their answer).
    pub fn serve(&mut self, control: &ControlBlock, pids: &mut [u32]) -> bool {
        let mut answered = false;
        for (i, slot_pid) in pids.iter_mut().enumerate() {
            let Some(version) = control.agent_protocol(i) else {
                continue;
            };
            let pid = control.agent_pid(i);
            answered = true;
            if version == PROTOCOL_VERSION {
                control.accept(i);
                self.joined[i] = true;
                *slot_pid = pid;
                tracing::debug!(robot = i + 1, pid, "agent joined");
            } else {
                let reason = format!(
                    "the agent speaks protocol version {version}, this world speaks {PROTOCOL_VERSION}"
                );
                tracing::warn!(robot = i + 1, pid, "refused an agent: {reason}");
                control.refuse(i, &reason);
                self.refused[i] = Some(reason);
            }
        }
        answered
    }

    /// Frees the slots of accepted agents that died before the run started, so that another
    /// agent can take the robot.
    pub fn forget_dead(&mut self, control: &ControlBlock, pids: &mut [u32]) {
        for (i, pid) in pids.iter_mut().enumerate() {
            if self.joined[i] && !super::procs::alive(*pid) {
                tracing::warn!(
                    robot = i + 1,
                    pid = *pid,
                    "a joined agent died before the start"
                );
                self.joined[i] = false;
                *pid = 0;
                control.release_slot(i);
            } else if !self.joined[i] && control.join_state(i) == join::REFUSED {
                // A refused agent that died before freeing its slot.
                let pid = control.agent_pid(i);
                if !super::procs::alive(pid) {
                    control.release_slot(i);
                }
            }
        }
    }

    pub fn all_joined(&self) -> bool {
        self.joined.iter().all(|&j| j)
    }

    pub fn missing_report(&self, waited: Duration) -> String {
        let missing: Vec<String> = (0..self.joined.len())
            .filter(|&i| !self.joined[i])
            .map(|i| match &self.refused[i] {
                Some(r) => format!("{} (refused: {r})", i + 1),
                None => (i + 1).to_string(),
            })
            .collect();
        format!(
            "join timeout after {:.1} s: {} of {} robots have no agent: {}",
            waited.as_secs_f64(),
            missing.len(),
            self.joined.len(),
            missing.join(", ")
        )
    }
}
