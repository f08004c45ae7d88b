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

use super::message::{ALL_FLAGS, Message};
use super::{LeanController, Role};
use crate::api::{RngState, SnapshotError};

/// Layout version ("LN" and version 4); bump on any change to the table above.
pub const LEAN_SNAPSHOT_FORMAT: u32 = 0x4c4e_0004;
/// Bytes of a snapshot of this format.
pub const LEAN_SNAPSHOT_LEN: usize = 128;

const _: () = assert!(LEAN_SNAPSHOT_LEN <= SNAPSHOT_BYTES);

const NEEDED: u8 = 1 << 0;
const TAIL: u8 = 1 << 1;
const WAS_NEEDED: u8 = 1 << 2;
const RNG_AT: usize = 72;

pub(super) fn encode(c: &LeanController) -> [u8; LEAN_SNAPSHOT_LEN] {
    let mut b = [0u8; LEAN_SNAPSHOT_LEN];
    b[0..4].copy_from_slice(&c.robot_id.to_le_bytes());
    b[4..8].copy_from_slice(&LEAN_SNAPSHOT_FORMAT.to_le_bytes());
    b[8] = c.role.code();
    b[9] = (if c.needed { NEEDED } else { 0 })
        | (if c.tail { TAIL } else { 0 })
        | (if c.was_needed { WAS_NEEDED } else { 0 });
    b[10] = c.hop;
    b[11] = c.parent;
    b[12..16].copy_from_slice(&c.explore_left.to_le_bytes());
    b[16..20].copy_from_slice(&c.prune_count.to_le_bytes());
    b[20..24].copy_from_slice(&c.keeper_silence.to_le_bytes());
    b[24] = c.target_hop;
    b[25..27].copy_from_slice(&c.since_keeper_net.to_le_bytes());
    b[27..29].copy_from_slice(&c.since_holder_chain.to_le_bytes());
    b[32..40].copy_from_slice(&c.steps.to_le_bytes());
    b[40..48].copy_from_slice(&c.wheels.0.to_le_bytes());
    b[48..56].copy_from_slice(&c.wheels.1.to_le_bytes());
    b[56..66].copy_from_slice(&c.message);
    let mut rng = [0u8; RngState::LEN];
    RngState::write(&c.rng, &mut rng);
    b[RNG_AT..RNG_AT + RngState::LEN].copy_from_slice(&rng);
    b
}

fn malformed(what: impl Into<String>) -> SnapshotError {
    SnapshotError::Malformed(what.into())
}

fn array<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    b[at..at + N].try_into().expect("length checked")
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(array(b, at))
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(array(b, at))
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
    if b.len() < 8 {
        return Err(malformed(format!(
            "length {} is not {LEAN_SNAPSHOT_LEN}",
            b.len()
        )));
    }
    let format = u32_at(b, 4);
    if format != LEAN_SNAPSHOT_FORMAT {
        return Err(SnapshotError::Format {
            found: format,
            expected: LEAN_SNAPSHOT_FORMAT,
        });
    }
    if b.len() != LEAN_SNAPSHOT_LEN {
        return Err(malformed(format!(
            "length {} is not {LEAN_SNAPSHOT_LEN}",
            b.len()
        )));
    }
    let stored_id = u32_at(b, 0);
    if stored_id != robot_id {
        return Err(malformed(format!(
            "written by robot {stored_id}, restored as robot {robot_id}"
        )));
    }
    let role =
        Role::from_code(b[8]).ok_or_else(|| malformed(format!("unknown role code {}", b[8])))?;
    let flags = b[9];
    if flags & !(NEEDED | TAIL | WAS_NEEDED) != 0 {
        return Err(malformed(format!("unknown flag bits {flags:#04x}")));
    }
    if b[29..32].iter().chain(&b[66..72]).any(|&x| x != 0) {
        return Err(malformed("nonzero padding"));
    }
    let (hop, parent) = (b[10], b[11]);
    let counts = role.is_chain_robot() || matches!(role, Role::Nest | Role::Reserve);
    if (!role.is_chain_robot() && (parent != 0 || flags != 0)) || (!counts && hop != 0) {
        return Err(malformed(format!(
            "a {role} with hop {hop}, parent {parent}, flags {flags:#04x}"
        )));
    }
    let explore_left = u32_at(b, 12);
    let most = params.lean.explore_ticks.max(super::KEEPER_STEP_OUT_TICKS);
    if explore_left > most {
        return Err(malformed(format!(
            "explorer countdown {explore_left} above {most}"
        )));
    }
    let prune_count = u32_at(b, 16);
    let longest = params.lean.longest_patience();
    if prune_count > longest {
        return Err(malformed(format!(
            "prune counter {prune_count} above {longest}"
        )));
    }
    let keeper_silence = u32_at(b, 20);
    let steps = u64::from_le_bytes(array(b, 32));
    let wheels = (f64_at(b, 40), f64_at(b, 48));
    if !(wheels.0.is_finite() && wheels.1.is_finite()) {
        return Err(malformed("wheel speeds are not finite"));
    }
    let message: [u8; range_and_bearing::PAYLOAD_BYTES] = array(b, 56);
    check_message(&message, robot_id)?;
    let rng = RngState::read(&array(b, RNG_AT), robot_id)?;
    Ok(LeanController {
        robot_id,
        params: super::driving(params),
        rng,
        role,
        hop,
        parent,
        target_hop: b[24],
        needed: flags & NEEDED != 0,
        was_needed: flags & WAS_NEEDED != 0,
        tail: flags & TAIL != 0,
        explore_left,
        prune_count,
        keeper_silence,
        since_keeper_net: u16::from_le_bytes(array(b, 25)),
        since_holder_chain: u16::from_le_bytes(array(b, 27)),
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
