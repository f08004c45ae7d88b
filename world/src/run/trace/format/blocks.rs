//! The fixed parts of the records, as they lie in the file: little endian, unaligned, and any
//! bytes a value, so that reading one is a length check and nothing else can go wrong.

use zerocopy::little_endian::{F64, U16, U32, U64};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use super::RobotRecord;
use crate::sim::body::Liveness;

pub(super) const ROBOT_BLOCK: usize = size_of::<RobotBlock>();
const NONE_TICK: u64 = u64::MAX;

const FLAG_IN_CHAIN: u8 = 1;
const FLAG_FAILED_INERT: u8 = 2;
const FLAG_REMOVED: u8 = 4;

/// One robot's block of a frame record (before the XOR with the previous frame's).
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
pub(super) struct RobotBlock {
    pub(super) x: F64,
    pub(super) y: F64,
    pub(super) yaw: F64,
    pub(super) state: u8,
    pub(super) flags: u8,
    /// `NONE_TICK` for none.
    pub(super) failed_at: U64,
}

/// What a frame record holds after its robot blocks, up to the target flags.
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
pub(super) struct FrameMetrics {
    pub(super) robots_in_chain: U32,
    /// First target, completion and connected completion ticks, `NONE_TICK` for none.
    pub(super) ticks: [U64; 3],
    /// 1: connected now; 2: chain broken.
    pub(super) chain_flags: u8,
    pub(super) targets: U16,
}

/// One chain link of a frame record: two robot ids.
pub(super) type LinkBlock = [U32; 2];

/// The end record up to its digest's text.
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
pub(super) struct EndHead {
    pub(super) final_tick: U64,
    pub(super) frames: U64,
    pub(super) digest_len: U16,
}

impl RobotBlock {
    /// The block of robot record `r`.
    pub(super) fn of(r: &RobotRecord) -> RobotBlock {
        let mut flags = if r.in_chain { FLAG_IN_CHAIN } else { 0 };
        flags |= match r.liveness {
            Liveness::Alive => 0,
            Liveness::FailedInert => FLAG_FAILED_INERT,
            Liveness::Removed => FLAG_REMOVED,
        };
        RobotBlock {
            x: F64::new(r.x),
            y: F64::new(r.y),
            yaw: F64::new(r.yaw),
            state: r.state,
            flags,
            failed_at: tick_or_none(r.failed_at),
        }
    }

    /// The robot record this block holds; `None` when its flags contradict each other (both
    /// failed and removed).
    pub(super) fn record(&self) -> Option<RobotRecord> {
        let liveness = match self.flags & (FLAG_FAILED_INERT | FLAG_REMOVED) {
            0 => Liveness::Alive,
            FLAG_FAILED_INERT => Liveness::FailedInert,
            FLAG_REMOVED => Liveness::Removed,
            _ => return None,
        };
        Some(RobotRecord {
            x: self.x.get(),
            y: self.y.get(),
            yaw: self.yaw.get(),
            state: self.state,
            in_chain: self.flags & FLAG_IN_CHAIN != 0,
            liveness,
            failed_at: none_or_tick(self.failed_at),
        })
    }
}

// The layout above says these sizes; a field added by mistake changes the format.
const _: () = assert!(size_of::<RobotBlock>() == 34);
const _: () = assert!(size_of::<FrameMetrics>() == 31);
const _: () = assert!(size_of::<EndHead>() == 18);

pub(super) fn tick_or_none(t: Option<u64>) -> U64 {
    U64::new(t.unwrap_or(NONE_TICK))
}

pub(super) fn none_or_tick(t: U64) -> Option<u64> {
    let t = t.get();
    (t != NONE_TICK).then_some(t)
}
