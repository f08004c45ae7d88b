//! Each robot's snapshot area: the agent writes its controller's snapshot of every tick, and
//! a restarted agent resumes from the one the world committed (see "Snapshots" in the
//! module's documentation).

use std::sync::atomic::Ordering;

use super::{ControlBlock, layout};
use crate::{SNAPSHOT_BYTES, SnapshotRef};

/// The first 8 bytes of the BLAKE3 hash of `bytes`: what a [`SnapshotRef`] carries, so that
/// snapshot bytes changed after their tick was committed are found before a restarted agent
/// takes them.
pub fn checksum(bytes: &[u8]) -> u64 {
    let hash = blake3::hash(bytes);
    u64::from_le_bytes(hash.as_bytes()[..8].try_into().expect("8 bytes"))
}

impl ControlBlock {
    /// Robot index `index`'s snapshot buffer for tick `tick` (buffer `tick % 2`), as a raw
    /// pointer to [`SNAPSHOT_BYTES`] bytes, when the layout is this build's.
    fn snapshot_buffer(&self, index: usize, tick: u64) -> Option<*mut u8> {
        self.slot(index)?;
        let at = layout::snapshot_area(self.known.robots as usize, index)
            + (tick % 2) as usize * SNAPSHOT_BYTES;
        debug_assert!(at + SNAPSHOT_BYTES <= self.len);
        // SAFETY: a compatible block is mapped as far as `layout::len(robots)` (checked at
        // open; the world made it so), and the index is below the robot count (`slot`).
        Some(unsafe { self.ptr.add(at) })
    }

    /// Agent of robot index `index`: stores its controller's snapshot after the step of tick
    /// `tick` in the buffer of that tick, and returns the reference its command carries.
    /// Fails when the snapshot is longer than [`SNAPSHOT_BYTES`] or the layout is not this
    /// build's.
    pub fn write_snapshot(
        &self,
        index: usize,
        tick: u64,
        bytes: &[u8],
    ) -> Result<SnapshotRef, String> {
        if bytes.len() > SNAPSHOT_BYTES {
            return Err(format!(
                "a snapshot of {} bytes exceeds the limit of {SNAPSHOT_BYTES} \
                 (protocol::SNAPSHOT_BYTES)",
                bytes.len()
            ));
        }
        let buffer = self
            .snapshot_buffer(index, tick)
            .ok_or("the control block's layout is not this build's")?;
        // SAFETY: in bounds (see snapshot_buffer); plain bytes, any pattern valid. Other
        // processes can write the same bytes, which only ever changes what the checksum
        // finds at a restart.
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), buffer, bytes.len()) };
        Ok(SnapshotRef {
            len: bytes.len() as u32,
            _reserved: 0,
            checksum: checksum(bytes),
        })
    }

    /// A copy of the `len` bytes (at most [`SNAPSHOT_BYTES`]) of robot index `index`'s
    /// snapshot buffer of tick `tick`, checked against `snapshot`'s checksum.
    fn read_snapshot(
        &self,
        index: usize,
        tick: u64,
        snapshot: &SnapshotRef,
    ) -> Result<Vec<u8>, String> {
        if !snapshot.in_bounds() {
            return Err(format!(
                "its snapshot claims {} bytes, more than the limit of {SNAPSHOT_BYTES}",
                snapshot.len
            ));
        }
        let buffer = self
            .snapshot_buffer(index, tick)
            .ok_or("the control block's layout is not this build's")?;
        let mut bytes = vec![0u8; snapshot.len as usize];
        // SAFETY: in bounds (see snapshot_buffer, and the length was checked); plain bytes.
        unsafe { std::ptr::copy_nonoverlapping(buffer, bytes.as_mut_ptr(), bytes.len()) };
        let found = checksum(&bytes);
        if found != snapshot.checksum {
            return Err(format!(
                "its snapshot of tick {tick} changed after the tick was committed (checksum \
                 {found:#018x}, committed {:#018x})",
                snapshot.checksum
            ));
        }
        Ok(bytes)
    }

    /// World: what a restarted agent for robot index `index` resumes from (tick 0: start
    /// fresh); set it before accepting. The snapshot of `tick` is checked against its
    /// committed reference first: an error says why it cannot be resumed from.
    pub fn set_resume(
        &self,
        index: usize,
        tick: u64,
        snapshot: &SnapshotRef,
    ) -> Result<(), String> {
        let Some(s) = self.slot(index) else {
            return Err("the control block's layout is not this build's".into());
        };
        if tick != 0 {
            self.read_snapshot(index, tick, snapshot)?;
        }
        // SAFETY: plain data (every bit pattern is a reference), written by the world before
        // it accepts the agent, read by the agent after.
        unsafe { std::ptr::write_volatile(s.resume.get(), *snapshot) };
        s.resume_tick.store(tick, Ordering::Release);
        Ok(())
    }

    /// Agent: the tick to resume from and a copy of its snapshot, if the world gave one; an
    /// error when the slot's reference or the bytes do not check out.
    pub fn resume(&self, index: usize) -> Option<Result<(u64, Vec<u8>), String>> {
        let s = self.slot(index)?;
        let tick = s.resume_tick.load(Ordering::Acquire);
        if tick == 0 {
            return None;
        }
        // SAFETY: see set_resume; the copy is validated below and by whoever decodes it.
        let snapshot = unsafe { std::ptr::read_volatile(s.resume.get()) };
        Some(
            self.read_snapshot(index, tick, &snapshot)
                .map(|b| (tick, b)),
        )
    }
}
