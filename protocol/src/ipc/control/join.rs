//! The join handshake: a slot's state, claimed by an agent and answered by the world.

use std::sync::atomic::Ordering;

use super::{ControlBlock, REASON_BYTES};

/// Free for an agent to claim.
pub const EMPTY: u32 = 0;
/// Claimed by an agent that waits for the world's answer.
pub const REQUESTED: u32 = 1;
pub const ACCEPTED: u32 = 2;
/// The world refused the agent; the reason is in the slot.
pub const REFUSED: u32 = 3;

impl ControlBlock {
    /// Agent: claims robot index `index`'s slot and asks the world to accept it. Fails with
    /// the holder's pid when another agent holds the slot.
    pub fn request_join(&self, index: usize, protocol: u32, pid: u32) -> Result<(), u32> {
        let s = self.frozen(index);
        match s
            .join
            .compare_exchange(EMPTY, REQUESTED, Ordering::AcqRel, Ordering::Acquire)
        {
            Ok(_) => {
                s.agent_protocol.store(protocol, Ordering::Relaxed);
                s.agent_layout.store(crate::LAYOUT, Ordering::Relaxed);
                s.agent_pid.store(pid, Ordering::Release);
                self.wake_world();
                Ok(())
            }
            Err(_) => Err(s.agent_pid.load(Ordering::Acquire)),
        }
    }

    /// Robot index `index`'s join state (any value: agents write it).
    pub fn join_state(&self, index: usize) -> u32 {
        self.frozen(index).join.load(Ordering::Acquire)
    }

    /// The pid robot index `index`'s slot names (0: none yet). A claim, not a fact: the world
    /// checks it before it believes it.
    pub fn agent_pid(&self, index: usize) -> u32 {
        self.frozen(index).agent_pid.load(Ordering::Acquire)
    }

    /// World: the protocol version robot index `index`'s agent declared, once the slot is
    /// [`REQUESTED`] and its pid is set.
    pub fn agent_protocol(&self, index: usize) -> Option<u32> {
        let s = self.frozen(index);
        (s.join.load(Ordering::Acquire) == REQUESTED && s.agent_pid.load(Ordering::Acquire) != 0)
            .then(|| s.agent_protocol.load(Ordering::Relaxed))
    }

    /// World: the [`crate::LAYOUT`] robot index `index`'s agent declared, read as
    /// [`Self::agent_protocol`] is (an agent of an older version leaves 0 there).
    pub fn agent_layout(&self, index: usize) -> u32 {
        self.frozen(index).agent_layout.load(Ordering::Relaxed)
    }

    /// World: accepts robot index `index`'s agent; the caller rings.
    pub fn accept(&self, index: usize) {
        self.frozen(index).join.store(ACCEPTED, Ordering::Release);
    }

    /// World: refuses robot index `index`'s agent with `reason`; the caller rings.
    pub fn refuse(&self, index: usize, reason: &str) {
        let s = self.frozen(index);
        let mut buf = [0u8; REASON_BYTES];
        let n = reason.len().min(REASON_BYTES - 1);
        buf[..n].copy_from_slice(&reason.as_bytes()[..n]);
        // SAFETY: plain bytes in the mapping; a racing writer can garble them, never make
        // them invalid. The Release store below publishes them.
        unsafe { std::ptr::write_volatile(s.reason.get(), buf) };
        s.join.store(REFUSED, Ordering::Release);
    }

    /// Agent: the world's reason, once the slot is [`REFUSED`].
    pub fn refusal(&self, index: usize) -> String {
        let s = self.frozen(index);
        // SAFETY: plain bytes, copied out; read after an Acquire load saw REFUSED.
        let buf = unsafe { std::ptr::read_volatile(s.reason.get()) };
        let end = buf.iter().position(|&b| b == 0).unwrap_or(REASON_BYTES);
        String::from_utf8_lossy(&buf[..end]).into_owned()
    }

    /// Frees robot index `index`'s slot: an agent after reading its refusal, or the world for
    /// a dead agent whose robot may be restarted.
    pub fn release_slot(&self, index: usize) {
        let s = self.frozen(index);
        s.agent_pid.store(0, Ordering::Relaxed);
        s.join.store(EMPTY, Ordering::Release);
    }
}
