//! The lean controller's whole state as a fixed little-endian byte layout, so that a
//! restarted agent continues bit for bit (`--respawn`). Its format number differs from the
//! study controller's, so that neither restores from the other's snapshot.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | robot id |
//! | 4 | 4 | layout version, [`LEAN_SNAPSHOT_FORMAT`] |
//! | 8 | 1 | role code |
//! | 9 | 1 | flags: bit 0 needed, bit 1 tail, bit 2 was needed |
//! | 10 | 1 | hop count |
//! | 11 | 1 | parent id |
//! | 12 | 4 | explorer countdown |
//! | 16 | 4 | prune counter |
//! | 20 | 4 | reserve's keeper silence (`u32::MAX`: never heard) |
//! | 24 | 1 | target hop |
//! | 25 | 2 | ticks since the keeper's network was heard (u16) |
//! | 27 | 2 | ticks since a holder's own chain was heard (u16) |
//! | 29 | 3 | zero |
//! | 32 | 8 | step counter |
//! | 40 | 8 | left wheel (f64) |
//! | 48 | 8 | right wheel (f64) |
//! | 56 | 10 | last message |
//! | 66 | 6 | zero |
//! | 72 | 56 | random generator ([`crate::RngState`]) |

use protocol::devices::range_and_bearing;
use protocol::{ControllerParams, SNAPSHOT_BYTES};
use zerocopy::little_endian::{F64, U16, U32, U64};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use super::message::{ALL_FLAGS, Message};
use super::{LeanController, Role};
use crate::api::{RngState, SnapshotError};

/// Layout version ("LN" and version 4); bump on any change to the table above.
pub const LEAN_SNAPSHOT_FORMAT: u32 = 0x4c4e_0004;
/// Bytes of a snapshot of this format.
pub const LEAN_SNAPSHOT_LEN: usize = 128;

const _: () = assert!(LEAN_SNAPSHOT_LEN <= SNAPSHOT_BYTES);
const _: () = assert!(size_of::<Snapshot>() == LEAN_SNAPSHOT_LEN);

const NEEDED: u8 = 1 << 0;
const TAIL: u8 = 1 << 1;
const WAS_NEEDED: u8 = 1 << 2;

/// The first 8 bytes, read before the length is judged: a snapshot of another format is
/// named as such, whatever its length.
#[repr(C)]
#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct Header {
    robot_id: U32,
    format: U32,
}

/// The table above as a type: every field unaligned and little-endian, so that any
/// [`LEAN_SNAPSHOT_LEN`] bytes are a value of it and [`decode`] only judges the fields.
#[repr(C)]
#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct Snapshot {
    header: Header,
    role: u8,
    flags: u8,
    hop: u8,
    parent: u8,
    explore_left: U32,
    prune_count: U32,
    keeper_silence: U32,
    target_hop: u8,
    since_keeper_net: U16,
    since_holder_chain: U16,
    zero_29: [u8; 3],
    steps: U64,
    left_wheel: F64,
    right_wheel: F64,
    message: [u8; range_and_bearing::PAYLOAD_BYTES],
    zero_66: [u8; 6],
    rng: RngState,
}

pub(super) fn encode(c: &LeanController) -> [u8; LEAN_SNAPSHOT_LEN] {
    let snapshot = Snapshot {
        header: Header {
            robot_id: c.robot_id.into(),
            format: LEAN_SNAPSHOT_FORMAT.into(),
        },
        role: c.role.code(),
        flags: (if c.needed { NEEDED } else { 0 })
            | (if c.tail { TAIL } else { 0 })
            | (if c.was_needed { WAS_NEEDED } else { 0 }),
        hop: c.hop,
        parent: c.parent,
        explore_left: c.explore_left.into(),
        prune_count: c.prune_count.into(),
        keeper_silence: c.keeper_silence.into(),
        target_hop: c.target_hop,
        since_keeper_net: c.since_keeper_net.into(),
        since_holder_chain: c.since_holder_chain.into(),
        zero_29: [0; 3],
        steps: c.steps.into(),
        left_wheel: c.wheels.0.into(),
        right_wheel: c.wheels.1.into(),
        message: c.message,
        zero_66: [0; 6],
        rng: RngState::of(&c.rng),
    };
    zerocopy::transmute!(snapshot)
}

fn malformed(what: impl Into<String>) -> SnapshotError {
    SnapshotError::Malformed(what.into())
}

/// Checks every field against what a lean controller can be in; anything else is refused.
pub(super) fn decode(
    robot_id: u32,
    params: &ControllerParams,
    b: &[u8],
) -> Result<LeanController, SnapshotError> {
    if b.is_empty() {
        return Err(SnapshotError::Empty);
    }
    let wrong_length = || malformed(format!("length {} is not {LEAN_SNAPSHOT_LEN}", b.len()));
    let (header, _) = Header::ref_from_prefix(b).map_err(|_| wrong_length())?;
    let format = header.format.get();
    if format != LEAN_SNAPSHOT_FORMAT {
        return Err(SnapshotError::Format {
            found: format,
            expected: LEAN_SNAPSHOT_FORMAT,
        });
    }
    let s = Snapshot::ref_from_bytes(b).map_err(|_| wrong_length())?;
    let stored_id = s.header.robot_id.get();
    if stored_id != robot_id {
        return Err(malformed(format!(
            "written by robot {stored_id}, restored as robot {robot_id}"
        )));
    }
    let role = Role::from_code(s.role)
        .ok_or_else(|| malformed(format!("unknown role code {}", s.role)))?;
    let flags = s.flags;
    if flags & !(NEEDED | TAIL | WAS_NEEDED) != 0 {
        return Err(malformed(format!("unknown flag bits {flags:#04x}")));
    }
    if s.zero_29 != [0; 3] || s.zero_66 != [0; 6] {
        return Err(malformed("nonzero padding"));
    }
    let (hop, parent) = (s.hop, s.parent);
    let counts = role.is_chain_robot() || matches!(role, Role::Nest | Role::Reserve);
    if (!role.is_chain_robot() && (parent != 0 || flags != 0)) || (!counts && hop != 0) {
        return Err(malformed(format!(
            "a {role} with hop {hop}, parent {parent}, flags {flags:#04x}"
        )));
    }
    let explore_left = s.explore_left.get();
    let most = params.lean.explore_ticks.max(super::KEEPER_STEP_OUT_TICKS);
    if explore_left > most {
        return Err(malformed(format!(
            "explorer countdown {explore_left} above {most}"
        )));
    }
    let prune_count = s.prune_count.get();
    let longest = params.lean.longest_patience();
    if prune_count > longest {
        return Err(malformed(format!(
            "prune counter {prune_count} above {longest}"
        )));
    }
    let keeper_silence = s.keeper_silence.get();
    let steps = s.steps.get();
    let wheels = (s.left_wheel.get(), s.right_wheel.get());
    if !(wheels.0.is_finite() && wheels.1.is_finite()) {
        return Err(malformed("wheel speeds are not finite"));
    }
    let message = s.message;
    check_message(&message, robot_id)?;
    let rng = s.rng.rng(robot_id)?;
    Ok(LeanController {
        robot_id,
        params: super::driving(params),
        rng,
        role,
        hop,
        parent,
        target_hop: s.target_hop,
        needed: flags & NEEDED != 0,
        was_needed: flags & WAS_NEEDED != 0,
        tail: flags & TAIL != 0,
        explore_left,
        prune_count,
        keeper_silence,
        since_keeper_net: s.since_keeper_net.get(),
        since_holder_chain: s.since_holder_chain.get(),
        steps,
        wheels,
        message,
    })
}

/// The message is all zeros (nothing sent yet) or one this robot can have sent.
fn check_message(
    m: &[u8; range_and_bearing::PAYLOAD_BYTES],
    robot_id: u32,
) -> Result<(), SnapshotError> {
    if m.iter().all(|&b| b == 0) {
        return Ok(());
    }
    let decoded = Message::decode(m);
    let known_state = matches!(decoded.state, 0..=5 | 7);
    if decoded.id != robot_id as u8
        || !known_state
        || decoded.flags & !ALL_FLAGS != 0
        || m[6..].iter().any(|&b| b != 0)
    {
        return Err(malformed(format!("message {m:?} is not this robot's")));
    }
    Ok(())
}

#[cfg(test)]
mod golden {
    //! A snapshot's bytes fixed when the layout was written: a change to the encoder that
    //! moves any field fails here, whatever the round trip says.

    use super::*;

    fn lean_params() -> ControllerParams {
        ControllerParams {
            variant: protocol::ControllerVariant::LEAN,
            ..ControllerParams::default()
        }
    }

    fn controller() -> LeanController {
        let mut c = LeanController::new(9, &lean_params(), 42);
        c.role = Role::Beacon;
        (c.hop, c.parent, c.target_hop) = (3, 5, 2);
        (c.needed, c.tail, c.was_needed) = (true, true, false);
        (c.explore_left, c.prune_count, c.keeper_silence) = (0, 2, 77);
        (c.since_keeper_net, c.since_holder_chain) = (300, u16::MAX);
        c.steps = 999;
        c.wheels = (-0.5, 3.75);
        c.rng.set_word_pos(4321);
        c
    }

    /// `controller()`'s snapshot, byte for byte as the table at the top lays it out.
    #[rustfmt::skip]
    const GOLDEN: [u8; LEAN_SNAPSHOT_LEN] = [
        0x09, 0x00, 0x00, 0x00, 0x04, 0x00, 0x4e, 0x4c, 0x03, 0x03, 0x03, 0x05,
        0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x4d, 0x00, 0x00, 0x00,
        0x02, 0x2c, 0x01, 0xff, 0xff, 0x00, 0x00, 0x00, 0xe7, 0x03, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0xbf,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0e, 0x40, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0xa4, 0x8f, 0xa1, 0x7b, 0x58, 0x32, 0x3d, 0x0a, 0xea, 0xb8, 0xa1, 0xcc,
        0x69, 0x01, 0x14, 0xb8, 0x2b, 0x8c, 0xc8, 0x75, 0x18, 0xb4, 0xf7, 0x54,
        0x8d, 0x44, 0x6e, 0xa1, 0xe4, 0xdf, 0x20, 0xf2, 0x09, 0x00, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00, 0xe1, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    ];

    #[test]
    fn a_snapshot_keeps_its_bytes() {
        assert_eq!(encode(&controller()), GOLDEN);
        let c = decode(9, &lean_params(), &GOLDEN).unwrap();
        assert_eq!(encode(&c), GOLDEN);
    }
}
