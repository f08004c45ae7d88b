//! The block's memory: the header, the bells' cache lines, the slots, the snapshot areas and
//! the run's Lua settings, where each lives, and the header read back from bytes. The offsets are public for tests
//! that write into a running block from outside.

use std::cell::UnsafeCell;
use std::mem::{offset_of, size_of};
use std::sync::atomic::{AtomicU32, AtomicU64};

use super::{BELLS, REASON_BYTES, SECRET_BYTES};
use zerocopy::TryFromBytes;

use crate::devices::Rig;
use crate::{ControllerParams, SNAPSHOT_BYTES, SnapshotRef};

#[repr(C, align(64))]
pub(super) struct CacheLine<T>(pub(super) T);

/// Written once by the world before it publishes [`MAGIC`](super::MAGIC); read-only afterwards (agents copy
/// it once, at open; the world never reads it back).
#[repr(C)]
pub(super) struct Header {
    // Frozen across protocol versions.
    pub(super) magic: AtomicU64,
    pub(super) protocol_version: u32,
    pub(super) robots: u32,
    pub(super) slots_offset: u32,
    pub(super) slot_size: u32,
    pub(super) world_pid: u32,
    /// Protocol version 3: robots per doorbell group (see [`ControlBlock::ring_robots`](super::ControlBlock::ring_robots)).
    pub(super) bell_group: u32,
    pub(super) run_id: [u8; 64],
    // Frozen from protocol version 13 on.
    /// The world's [`crate::LAYOUT`], read before anything whose place it decides.
    pub(super) layout: u32,
    pub(super) _reserved: u32,
    // Protocol version 2.
    pub(super) run_seed: u64,
    pub(super) params: ControllerParams,
    // Protocol version 4.
    /// BLAKE3 of the world's end secret (see [`ControlBlock::world_said`](super::ControlBlock::world_said)).
    pub(super) end_commitment: [u8; SECRET_BYTES],
    // Protocol version 12.
    /// Bytes of the run's Lua settings at [`lua_settings_offset`] (0: the run has none).
    pub(super) lua_settings_bytes: u32,
    pub(super) _reserved_end: u32,
}

#[repr(C)]
pub(super) struct Block {
    pub(super) header: Header,
    /// World to agents: bumped after every tick's frames, every join answer and the end.
    pub(super) doorbell: CacheLine<AtomicU32>,
    pub(super) phase: CacheLine<AtomicU32>,
    /// Tick (low 32 bits) | expected (16 bits) | arrivals (16 bits).
    pub(super) collect: CacheLine<AtomicU64>,
    /// Agents to world: bumped by the last arrival of a tick and by every join request.
    pub(super) world_bell: CacheLine<AtomicU32>,
    /// Protocol version 3: world to one doorbell group, bumped when its frames are out.
    pub(super) bells: [CacheLine<AtomicU32>; BELLS],
    /// Protocol version 4: the world's end secret, zero until the world ends the run.
    pub(super) end_secret: CacheLine<[AtomicU64; SECRET_BYTES / 8]>,
}

/// The part of a slot that is frozen across protocol versions.
#[repr(C)]
pub(super) struct Frozen {
    pub(super) join: AtomicU32,
    pub(super) agent_protocol: AtomicU32,
    pub(super) agent_pid: AtomicU32,
    /// Protocol version 13: the agent's [`crate::LAYOUT`] (older agents leave it 0).
    pub(super) agent_layout: AtomicU32,
    /// Written by the world before it stores [`join::REFUSED`](super::join::REFUSED).
    pub(super) reason: UnsafeCell<[u8; REASON_BYTES]>,
}

/// One robot's slot. Each on its own cache lines, since its agent writes it every tick.
#[repr(C, align(64))]
pub(super) struct Slot {
    pub(super) frozen: Frozen,
    // Protocol version 2.
    /// The tick of the last frame this robot's agent answered and counted itself in for.
    pub(super) arrived: AtomicU64,
    /// For a restarted agent: the tick and snapshot to resume from; tick 0 means "start
    /// fresh".
    pub(super) resume_tick: AtomicU64,
    /// Protocol version 5: the snapshot of `resume_tick`, in buffer `resume_tick % 2` of the
    /// robot's snapshot area.
    pub(super) resume: UnsafeCell<SnapshotRef>,
    /// Protocol version 13: the robot's own rig (its devices and what its controller knows of
    /// each), written by the world before the block is published.
    pub(super) rig: UnsafeCell<Rig>,
}

pub(super) const fn slots_offset() -> usize {
    size_of::<Block>().next_multiple_of(64)
}

/// Bytes of one robot's snapshot area: two buffers of [`SNAPSHOT_BYTES`], one for even
/// ticks and one for odd ones, so that the snapshot of the last committed tick stays whole
/// while the agent writes the next one.
pub(super) const SNAPSHOT_AREA: usize = 2 * SNAPSHOT_BYTES;

/// Where the snapshot areas start: after the slots, on a page of their own. Derived from the
/// robot count and this build's layout, never read from the block.
pub(super) const fn snapshots_offset(robots: usize) -> usize {
    (slots_offset() + robots * size_of::<Slot>()).next_multiple_of(4096)
}

pub const HEADER_BYTES: usize = size_of::<Header>();
pub const PHASE: usize = offset_of!(Block, phase);
pub const SLOTS: usize = slots_offset();
pub const SLOT_BYTES: usize = size_of::<Slot>();
pub const SLOT_JOIN: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, join);
pub const SLOT_PROTOCOL: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, agent_protocol);
pub const SLOT_PID: usize = offset_of!(Slot, frozen) + offset_of!(Frozen, agent_pid);
pub const SLOT_ARRIVED: usize = offset_of!(Slot, arrived);
/// Where the slots of a block of `robots` robots end.
pub const fn slots_end(robots: usize) -> usize {
    SLOTS + robots * SLOT_BYTES
}
/// Where robot index `index`'s snapshot area starts, in a block of `robots` robots.
pub const fn snapshot_area(robots: usize, index: usize) -> usize {
    snapshots_offset(robots) + index * SNAPSHOT_AREA
}
/// The size of a block of `robots` robots, snapshot areas included: what a process maps.
pub const fn len(robots: usize) -> usize {
    snapshot_area(robots, robots)
}
/// Where the run's Lua settings start ([`crate::lua::LuaSettings`], as many bytes as the
/// header says), in a block of `robots` robots: after everything mapped, since they are
/// written once before the block is sealed and read once, with `pread`, at open.
pub const fn lua_settings_offset(robots: usize) -> usize {
    len(robots)
}

/// Where the header says how many bytes the Lua settings take.
pub(super) const LUA_SETTINGS_BYTES: usize = offset_of!(Header, lua_settings_bytes);

pub(super) fn read_u32(raw: &[u8], at: usize) -> u32 {
    u32::from_ne_bytes(raw[at..at + 4].try_into().expect("4 bytes"))
}

pub(super) fn read_u64(raw: &[u8], at: usize) -> u64 {
    u64::from_ne_bytes(raw[at..at + 8].try_into().expect("8 bytes"))
}

/// The controller parameters in a header's bytes, checked by zerocopy's `TryFromBytes`
/// derive: every field takes any bytes but the variant's switches, which must be 0 or 1.
pub(super) fn read_params(raw: &[u8]) -> Result<ControllerParams, String> {
    let at = offset_of!(Header, params);
    ControllerParams::try_read_from_bytes(&raw[at..at + size_of::<ControllerParams>()]).map_err(
        |_| {
            "params: a switch of params.variant holds a byte other than 0 or 1, not a bool"
                .to_string()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerVariant;

    #[test]
    fn params_are_read_only_when_every_switch_is_a_bool() {
        let mut raw = vec![0u8; size_of::<Header>()];
        let lean = offset_of!(Header, params)
            + offset_of!(ControllerParams, variant)
            + offset_of!(ControllerVariant, lean);
        assert!(!read_params(&raw).unwrap().variant.lean);
        raw[lean] = 1;
        assert!(read_params(&raw).unwrap().variant.lean);
        raw[lean] = 2;
        let e = read_params(&raw).unwrap_err();
        assert!(e.contains("params.variant"), "{e}");
    }
}
