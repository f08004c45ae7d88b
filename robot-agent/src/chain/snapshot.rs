//! The controller's whole state as a fixed little-endian byte layout, so that a restarted agent
//! continues bit for bit where the dead one stopped (the world stores one with every tick).
//!
//! The generator is stored as ChaCha8's seed, stream and word position rather than as a count
//! of draws: restoring is then O(1) and independent of how many numbers each draw consumes.
//!
//! Layout (`SNAPSHOT_LEN` bytes, every multi-byte field little-endian):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | robot id |
//! | 4 | 1 | state code |
//! | 5 | 1 | flags: bit 0 stopped, bit 1 spot flag, bit 2 in_chain |
//! | 6 | 2 | zero |
//! | 8 | 2 | chain id (0..=256) |
//! | 10 | 2 | zero |
//! | 12 | 4 | half-turn counter (i32) |
//! | 16 | 8 | explorer countdown (i64) |
//! | 24 | 8 | step counter |
//! | 32 | 4 | remembered beacon id (i32, -1 none) |
//! | 36 | 4 | zero |
//! | 40 | 8 | left wheel (f64) |
//! | 48 | 8 | right wheel (f64) |
//! | 56 | 10 | last message |
//! | 66 | 6 | zero |
//! | 72 | 32 | ChaCha8 seed |
//! | 104 | 8 | ChaCha8 stream |
//! | 112 | 16 | ChaCha8 word position (u128, below 2^68) |
//! | 128 | 4 | layout version, [`SNAPSHOT_FORMAT`] |
//!
//! (Bytes 72 to 128 are [`crate::RngState`]'s layout.)

use protocol::devices::range_and_bearing;
use protocol::{ControllerParams, SNAPSHOT_BYTES};
use zerocopy::little_endian::{F64, I32, I64, U16, U32, U64};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use super::{ChainController, SnapshotError, State};
use crate::api::RngState;

/// Layout version; bump on any change to the table above.
pub const SNAPSHOT_FORMAT: u32 = 2;
/// Bytes of a snapshot of this format.
pub const SNAPSHOT_LEN: usize = 132;

const _: () = assert!(SNAPSHOT_LEN <= SNAPSHOT_BYTES);
const _: () = assert!(size_of::<Snapshot>() == SNAPSHOT_LEN);

const STOPPED: u8 = 1 << 0;
const SPOT_FLAG: u8 = 1 << 1;
const IN_CHAIN: u8 = 1 << 2;

/// The table above as a type: every field unaligned and little-endian, so that any
/// [`SNAPSHOT_LEN`] bytes are a value of it and [`decode`] only judges the fields.
#[repr(C)]
#[derive(FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct Snapshot {
    robot_id: U32,
    state: u8,
    flags: u8,
    zero_6: [u8; 2],
    chain_id: U16,
    zero_10: [u8; 2],
    half_turn: I32,
    no_stop_steps: I64,
    steps: U64,
    target_beacon: I32,
    zero_36: [u8; 4],
    left_wheel: F64,
    right_wheel: F64,
    message: [u8; range_and_bearing::PAYLOAD_BYTES],
    zero_66: [u8; 6],
    rng: RngState,
    format: U32,
}

pub(super) fn encode(c: &ChainController) -> [u8; SNAPSHOT_LEN] {
    let snapshot = Snapshot {
        robot_id: c.robot_id.into(),
        state: c.state.code(),
        flags: (if c.stopped { STOPPED } else { 0 })
            | (if c.spot_flag { SPOT_FLAG } else { 0 })
            | (if c.in_chain { IN_CHAIN } else { 0 }),
        zero_6: [0; 2],
        chain_id: c.chain_id.into(),
        zero_10: [0; 2],
        half_turn: c.half_turn.into(),
        no_stop_steps: c.no_stop_steps.into(),
        steps: c.steps.into(),
        target_beacon: c.target_beacon.into(),
        zero_36: [0; 4],
        left_wheel: c.wheels.0.into(),
        right_wheel: c.wheels.1.into(),
        message: c.message,
        zero_66: [0; 6],
        rng: RngState::of(&c.rng),
        format: SNAPSHOT_FORMAT.into(),
    };
    zerocopy::transmute!(snapshot)
}

fn malformed(what: impl Into<String>) -> SnapshotError {
    SnapshotError::Malformed(what.into())
}

/// Checks every field against what a controller can actually be in, so that a corrupted or
/// foreign snapshot is refused instead of producing a controller no run could have reached.
pub(super) fn decode(
    robot_id: u32,
    params: &ControllerParams,
    snapshot: &[u8],
) -> Result<ChainController, SnapshotError> {
    if snapshot.is_empty() {
        return Err(SnapshotError::Empty);
    }
    let Ok(s) = Snapshot::ref_from_bytes(snapshot) else {
        return Err(malformed(format!(
            "length {} is not {SNAPSHOT_LEN}",
            snapshot.len()
        )));
    };
    let format = s.format.get();
    if format != SNAPSHOT_FORMAT {
        return Err(SnapshotError::Format {
            found: format,
            expected: SNAPSHOT_FORMAT,
        });
    }

    let stored_id = s.robot_id.get();
    if stored_id != robot_id {
        return Err(malformed(format!(
            "written by robot {stored_id}, restored as robot {robot_id}"
        )));
    }
    let state = State::from_code(s.state)
        .ok_or_else(|| malformed(format!("unknown state code {}", s.state)))?;
    let flags = s.flags;
    if flags & !(STOPPED | SPOT_FLAG | IN_CHAIN) != 0 {
        return Err(malformed(format!("unknown flag bits {flags:#04x}")));
    }
    if s.zero_6 != [0; 2] || s.zero_10 != [0; 2] || s.zero_36 != [0; 4] || s.zero_66 != [0; 6] {
        return Err(malformed("nonzero padding"));
    }
    let chain_id = s.chain_id.get();
    if chain_id > 256 {
        return Err(malformed(format!("chain id {chain_id} above 256")));
    }
    let half_turn = s.half_turn.get();
    if !(-1..=i64::from(params.half_turn_ticks)).contains(&i64::from(half_turn)) {
        return Err(malformed(format!(
            "half-turn counter {half_turn} out of range"
        )));
    }
    let no_stop_steps = s.no_stop_steps.get();
    if !(-1..=i64::from(params.t_ns)).contains(&no_stop_steps) {
        return Err(malformed(format!(
            "explorer countdown {no_stop_steps} out of range"
        )));
    }
    let steps = s.steps.get();
    let target_beacon = s.target_beacon.get();
    if !(-1..=255).contains(&target_beacon) {
        return Err(malformed(format!("beacon id {target_beacon} out of range")));
    }
    let wheels = (s.left_wheel.get(), s.right_wheel.get());
    if !(wheels.0.is_finite() && wheels.1.is_finite()) {
        return Err(malformed("wheel speeds are not finite"));
    }
    let message = s.message;
    check_message(&message, robot_id)?;

    let rng = s.rng.rng(robot_id)?;

    Ok(ChainController {
        robot_id,
        params: *params,
        rng,
        state,
        chain_id,
        spot_flag: flags & SPOT_FLAG != 0,
        in_chain: flags & IN_CHAIN != 0,
        stopped: flags & STOPPED != 0,
        half_turn,
        no_stop_steps,
        steps,
        target_beacon,
        wheels,
        message,
    })
}

/// The message is either all zeros (nothing broadcast yet) or one this robot can have sent.
fn check_message(
    m: &[u8; range_and_bearing::PAYLOAD_BYTES],
    robot_id: u32,
) -> Result<(), SnapshotError> {
    if m.iter().all(|&b| b == 0) {
        return Ok(());
    }
    let [id, state, _chain, flag, rest @ ..] = *m;
    if id != robot_id as u8
        || State::from_code(state).is_none()
        || flag > 1
        || rest.iter().any(|&b| b != 0)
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

    fn controller() -> ChainController {
        let mut c = ChainController::new(7, &ControllerParams::default(), 42);
        c.state = State::ChainMember;
        c.chain_id = 255;
        (c.stopped, c.spot_flag, c.in_chain) = (true, false, true);
        (c.half_turn, c.no_stop_steps, c.steps, c.target_beacon) = (5, 17, 123_456_789, 12);
        c.wheels = (1.5, -2.25);
        c.message = [7, State::ChainMember.code(), 3, 1, 0, 0, 0, 0, 0, 0];
        c.rng.set_word_pos(1000);
        c
    }

    /// `controller()`'s snapshot, byte for byte as the table at the top lays it out.
    #[rustfmt::skip]
    const GOLDEN: [u8; SNAPSHOT_LEN] = [
        0x07, 0x00, 0x00, 0x00, 0x03, 0x05, 0x00, 0x00, 0xff, 0x00, 0x00, 0x00,
        0x05, 0x00, 0x00, 0x00, 0x11, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x15, 0xcd, 0x5b, 0x07, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0xc0, 0x07, 0x03, 0x03, 0x01,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0xa4, 0x8f, 0xa1, 0x7b, 0x58, 0x32, 0x3d, 0x0a, 0xea, 0xb8, 0xa1, 0xcc,
        0x69, 0x01, 0x14, 0xb8, 0x2b, 0x8c, 0xc8, 0x75, 0x18, 0xb4, 0xf7, 0x54,
        0x8d, 0x44, 0x6e, 0xa1, 0xe4, 0xdf, 0x20, 0xf2, 0x07, 0x00, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00, 0xe8, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
    ];

    #[test]
    fn a_snapshot_keeps_its_bytes() {
        assert_eq!(encode(&controller()), GOLDEN);
        let c = decode(7, &ControllerParams::default(), &GOLDEN).unwrap();
        assert_eq!(encode(&c), GOLDEN);
    }
}

#[cfg(test)]
mod fuzz {
    //! A snapshot comes back from the world after a restart, through shared memory any agent
    //! could have written: decoding must refuse or accept, never panic, and whatever it
    //! accepts must be exactly what was stored.

    use proptest::prelude::*;

    use super::*;

    const FORMAT_AT: usize = std::mem::offset_of!(Snapshot, format);

    fn params() -> ControllerParams {
        ControllerParams::default()
    }

    /// What decode accepted encodes back to the very bytes it read.
    fn accepted_round_trips(robot_id: u32, s: &[u8]) {
        if let Ok(c) = decode(robot_id, &params(), s) {
            assert_eq!(encode(&c)[..], s[..]);
        }
    }

    /// Arbitrary bytes, usually as long as a snapshot, sometimes of any length.
    fn snapshot() -> impl Strategy<Value = Vec<u8>> {
        prop_oneof![
            4 => proptest::collection::vec(any::<u8>(), SNAPSHOT_LEN),
            1 => proptest::collection::vec(any::<u8>(), 0..400),
        ]
    }

    /// A controller in an arbitrary state a run could hold, and its snapshot.
    fn valid() -> impl Strategy<Value = (u32, Vec<u8>)> {
        (
            1u32..=300,
            any::<u64>(),
            (0u8..=7, 0u16..=256, any::<[bool; 3]>()),
            (-1i32..=20, -1i64..=100, any::<u64>(), -1i32..=255),
            (-30.0..30.0f64, -30.0..30.0f64, any::<u64>()),
        )
            .prop_map(|(id, seed, (state, chain_id, flags), counters, wheels)| {
                let mut c = ChainController::new(id, &params(), seed);
                c.state = State::from_code(state).unwrap_or(State::ExitNest);
                c.chain_id = chain_id;
                [c.stopped, c.spot_flag, c.in_chain] = flags;
                (c.half_turn, c.no_stop_steps, c.steps, c.target_beacon) = counters;
                c.wheels = (wheels.0, wheels.1);
                c.rng.set_word_pos(u128::from(wheels.2));
                (id, encode(&c).to_vec())
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn arbitrary_snapshots_never_panic(id in prop_oneof![Just(1u32), any::<u32>()], s in snapshot()) {
            let _ = decode(id, &params(), &s);
            // The same bytes claiming to be robot `id`'s, so that the later checks are reached.
            let mut own = s;
            own.resize(SNAPSHOT_LEN, 0);
            own[0..4].copy_from_slice(&id.to_le_bytes());
            own[FORMAT_AT..FORMAT_AT + 4].copy_from_slice(&SNAPSHOT_FORMAT.to_le_bytes());
            accepted_round_trips(id, &own);
        }

        #[test]
        fn valid_snapshots_round_trip((id, s) in valid()) {
            let c = decode(id, &params(), &s);
            prop_assert!(c.is_ok(), "{:?}", c.err());
            accepted_round_trips(id, &s);
        }

        /// A valid snapshot with bytes changed: refused, or accepted as exactly those bytes.
        #[test]
        fn altered_snapshots_are_refused_or_exact((id, s) in valid(),
                                                  edits in proptest::collection::vec((0..SNAPSHOT_LEN, 1u8..), 1..4),
                                                  len in prop_oneof![3 => Just(SNAPSHOT_LEN), 1 => 0..400usize]) {
            let mut s = s;
            for (at, x) in edits {
                s[at] ^= x;
            }
            s.resize(len, 0);
            let _ = decode(id, &params(), &s);
            accepted_round_trips(id, &s);
        }
    }
}
