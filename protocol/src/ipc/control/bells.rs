//! The lockstep's wake-ups: the doorbell, the group doorbells, the world bell and the arrival
//! counter (steps 1 to 4 and "Doorbell groups" of the module's protocol).

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use super::ControlBlock;
use super::futex::{Wake, futex_wait, futex_wake};

/// Robots per doorbell group unless the world says otherwise: small enough that the first
/// agents start early, large enough that ringing costs a handful of syscalls per tick.
pub const DEFAULT_BELL_GROUP: u32 = 4;
/// Group doorbells in the control block.
pub const BELLS: usize = 32;

pub(super) fn pack(tick: u64, expected: u32, arrivals: u32) -> u64 {
    ((tick & 0xffff_ffff) << 32) | ((expected as u64 & 0xffff) << 16) | (arrivals as u64 & 0xffff)
}

pub(super) fn unpack(c: u64) -> (u32, u32, u32) {
    (
        (c >> 32) as u32,
        ((c >> 16) & 0xffff) as u32,
        (c & 0xffff) as u32,
    )
}

/// How an agent's arrival was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// Counted; others are still missing.
    Counted,
    /// Counted as the last one: this agent woke the world.
    Last,
    /// The count was already complete (a double count somewhere): the world was woken anyway,
    /// so that it re-checks the slots.
    Surplus,
    /// The world no longer waits for this tick.
    Stale,
}

impl ControlBlock {
    /// World: opens tick `tick` for `expected` arrivals. Call before publishing its frames:
    /// an agent may find its frame before the doorbell rings.
    pub fn arm(&self, tick: u64, expected: u32) {
        self.block()
            .collect
            .0
            .store(pack(tick, expected, 0), Ordering::Release);
    }

    /// World: wakes every agent: those waiting for a join answer or a phase on the main
    /// doorbell, and every group's.
    pub fn ring(&self) {
        self.block().doorbell.0.fetch_add(1, Ordering::Release);
        futex_wake(&self.block().doorbell.0, i32::MAX);
        let groups = (self.known.robots as usize)
            .div_ceil(self.bell_group() as usize)
            .clamp(1, BELLS);
        for bell in &self.block().bells[..groups] {
            bell.0.fetch_add(1, Ordering::Release);
            futex_wake(&bell.0, i32::MAX);
        }
    }

    /// Robots per doorbell group.
    pub fn bell_group(&self) -> u32 {
        self.known.bell_group
    }

    /// The group doorbell robot index `index` sleeps on for its frames.
    fn group_bell(&self, index: usize) -> &AtomicU32 {
        &self.block().bells[(index / self.bell_group() as usize) % BELLS].0
    }

    /// World: wakes the agents of robot indices `first..end` (and of any group sharing their
    /// doorbells, [`BELLS`] groups apart), one syscall per group.
    pub fn ring_robots(&self, first: usize, end: usize) {
        if first >= end {
            return;
        }
        let g = self.bell_group() as usize;
        let groups = (first / g)..=((end - 1) / g);
        for k in groups.take(BELLS) {
            let bell = &self.block().bells[k % BELLS].0;
            bell.fetch_add(1, Ordering::Release);
            futex_wake(bell, i32::MAX);
        }
    }

    /// Agent of robot index `index`: read before draining the frame subscriber, then pass to
    /// [`Self::wait_frame_bell`].
    pub fn frame_bell(&self, index: usize) -> u32 {
        self.group_bell(index).load(Ordering::Acquire)
    }

    /// Agent of robot index `index`: sleeps until its group is rung (or everyone is), or the
    /// timeout.
    pub fn wait_frame_bell(&self, index: usize, seen: u32, timeout: Duration) -> Wake {
        futex_wait(self.group_bell(index), seen, timeout)
    }

    /// Agent: read before draining the frame subscriber, then pass to [`Self::wait_doorbell`].
    pub fn doorbell(&self) -> u32 {
        self.block().doorbell.0.load(Ordering::Acquire)
    }

    pub fn wait_doorbell(&self, seen: u32, timeout: Duration) -> Wake {
        futex_wait(&self.block().doorbell.0, seen, timeout)
    }

    /// World: read before checking the slots, then pass to [`Self::wait_world_bell`]. Any
    /// value will do: it only says when to look again.
    pub fn world_bell(&self) -> u32 {
        self.block().world_bell.0.load(Ordering::Acquire)
    }

    pub fn wait_world_bell(&self, seen: u32, timeout: Duration) -> Wake {
        futex_wait(&self.block().world_bell.0, seen, timeout)
    }

    pub(super) fn wake_world(&self) {
        self.block().world_bell.0.fetch_add(1, Ordering::Release);
        futex_wake(&self.block().world_bell.0, 1);
    }

    /// Agent of robot index `index`: counts itself in for `tick`, after publishing its
    /// command. The slot shows the tick before the count does.
    pub fn arrive(&self, index: usize, tick: u64) -> Arrival {
        let Some(slot) = self.slot(index) else {
            return Arrival::Stale;
        };
        slot.arrived.store(tick, Ordering::Release);
        let collect = &self.block().collect.0;
        let mut c = collect.load(Ordering::Acquire);
        loop {
            let (t, expected, arrivals) = unpack(c);
            if t != tick as u32 {
                return Arrival::Stale;
            }
            if arrivals >= expected {
                self.wake_world();
                return Arrival::Surplus;
            }
            match collect.compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) if arrivals + 1 == expected => {
                    self.wake_world();
                    return Arrival::Last;
                }
                Ok(_) => return Arrival::Counted,
                Err(now) => c = now,
            }
        }
    }

    /// World: the tick robot index `index` last answered (`u64::MAX`: none yet). Written by
    /// agents: any value may be there, and the world checks it.
    pub fn arrived(&self, index: usize) -> u64 {
        self.slot(index)
            .map_or(u64::MAX, |s| s.arrived.load(Ordering::Acquire))
    }

    /// World: whether the counter says tick `tick` is complete (a hint; the slots decide).
    pub fn count_complete(&self, tick: u64) -> bool {
        let (t, expected, arrivals) = unpack(self.block().collect.0.load(Ordering::Acquire));
        t == tick as u32 && arrivals >= expected
    }
}
