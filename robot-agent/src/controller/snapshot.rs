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

use protocol::{ControllerParams, ControllerSnapshot, RAB_PAYLOAD_BYTES, SNAPSHOT_BYTES};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Controller, SnapshotError, State};

/// Layout version; bump on any change to the table above.
pub const SNAPSHOT_FORMAT: u32 = 1;
/// Bytes in use in a snapshot of this format.
pub const SNAPSHOT_LEN: usize = 128;

const _: () = assert!(SNAPSHOT_LEN <= SNAPSHOT_BYTES);

const STOPPED: u8 = 1 << 0;
const SPOT_FLAG: u8 = 1 << 1;
const IN_CHAIN: u8 = 1 << 2;

/// ChaCha8's word position is a 68-bit number; anything above would not survive a round trip.
const WORD_POS_LIMIT: u128 = 1 << 68;

pub(super) fn encode(c: &Controller) -> ControllerSnapshot {
    let mut b = [0u8; SNAPSHOT_BYTES];
    b[0..4].copy_from_slice(&c.robot_id.to_le_bytes());
    b[4] = c.state.code();
    b[5] = (if c.stopped { STOPPED } else { 0 })
        | (if c.spot_flag { SPOT_FLAG } else { 0 })
        | (if c.in_chain { IN_CHAIN } else { 0 });
    b[8..10].copy_from_slice(&c.chain_id.to_le_bytes());
    b[12..16].copy_from_slice(&c.half_turn.to_le_bytes());
    b[16..24].copy_from_slice(&c.no_stop_steps.to_le_bytes());
    b[24..32].copy_from_slice(&c.steps.to_le_bytes());
    b[32..36].copy_from_slice(&c.target_beacon.to_le_bytes());
    b[40..48].copy_from_slice(&c.wheels.0.to_le_bytes());
    b[48..56].copy_from_slice(&c.wheels.1.to_le_bytes());
    b[56..66].copy_from_slice(&c.message);
    b[72..104].copy_from_slice(&c.rng.get_seed());
    b[104..112].copy_from_slice(&c.rng.get_stream().to_le_bytes());
    b[112..128].copy_from_slice(&c.rng.get_word_pos().to_le_bytes());
    ControllerSnapshot {
        len: SNAPSHOT_LEN as u32,
        format: SNAPSHOT_FORMAT,
        bytes: b,
    }
}

fn malformed(what: impl Into<String>) -> SnapshotError {
    SnapshotError::Malformed(what.into())
}

/// Little-endian field reads from a slice whose length has been checked already.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn array<const N: usize>(&self, at: usize) -> [u8; N] {
        let mut out = [0u8; N];
        out.copy_from_slice(&self.0[at..at + N]);
        out
    }
    fn u16(&self, at: usize) -> u16 {
        u16::from_le_bytes(self.array(at))
    }
    fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes(self.array(at))
    }
    fn i32(&self, at: usize) -> i32 {
        i32::from_le_bytes(self.array(at))
    }
    fn i64(&self, at: usize) -> i64 {
        i64::from_le_bytes(self.array(at))
    }
    fn u64(&self, at: usize) -> u64 {
        u64::from_le_bytes(self.array(at))
    }
    fn u128(&self, at: usize) -> u128 {
        u128::from_le_bytes(self.array(at))
    }
    fn f64(&self, at: usize) -> f64 {
        f64::from_le_bytes(self.array(at))
    }
    fn zero(&self, range: std::ops::Range<usize>) -> bool {
        self.0[range].iter().all(|&b| b == 0)
    }
}

/// Checks every field against what a controller can actually be in, so that a corrupted or
/// foreign snapshot is refused instead of producing a controller no run could have reached.
pub(super) fn decode(
    robot_id: u32,
    params: &ControllerParams,
    snapshot: &ControllerSnapshot,
) -> Result<Controller, SnapshotError> {
    if snapshot.len == 0 {
        return Err(SnapshotError::Empty);
    }
    if snapshot.format != SNAPSHOT_FORMAT {
        return Err(SnapshotError::Format {
            found: snapshot.format,
            expected: SNAPSHOT_FORMAT,
        });
    }
    if snapshot.len as usize != SNAPSHOT_LEN {
        return Err(malformed(format!(
            "length {} is not {SNAPSHOT_LEN}",
            snapshot.len
        )));
    }
    let r = Reader(&snapshot.bytes[..SNAPSHOT_LEN]);

    let stored_id = r.u32(0);
    if stored_id != robot_id {
        return Err(malformed(format!(
            "written by robot {stored_id}, restored as robot {robot_id}"
        )));
    }
    let state = State::from_code(r.0[4])
        .ok_or_else(|| malformed(format!("unknown state code {}", r.0[4])))?;
    let flags = r.0[5];
    if flags & !(STOPPED | SPOT_FLAG | IN_CHAIN) != 0 {
        return Err(malformed(format!("unknown flag bits {flags:#04x}")));
    }
    if !(r.zero(6..8) && r.zero(10..12) && r.zero(36..40) && r.zero(66..72)) {
        return Err(malformed("nonzero padding"));
    }
    let chain_id = r.u16(8);
    if chain_id > 256 {
        return Err(malformed(format!("chain id {chain_id} above 256")));
    }
    let half_turn = r.i32(12);
    if !(-1..=i64::from(params.half_turn_ticks)).contains(&i64::from(half_turn)) {
        return Err(malformed(format!(
            "half-turn counter {half_turn} out of range"
        )));
    }
    let no_stop_steps = r.i64(16);
    if !(-1..=i64::from(params.t_ns)).contains(&no_stop_steps) {
        return Err(malformed(format!(
            "explorer countdown {no_stop_steps} out of range"
        )));
    }
    let steps = r.u64(24);
    let target_beacon = r.i32(32);
    if !(-1..=255).contains(&target_beacon) {
        return Err(malformed(format!("beacon id {target_beacon} out of range")));
    }
    let wheels = (r.f64(40), r.f64(48));
    if !(wheels.0.is_finite() && wheels.1.is_finite()) {
        return Err(malformed("wheel speeds are not finite"));
    }
    let message: [u8; RAB_PAYLOAD_BYTES] = r.array(56);
    check_message(&message, robot_id)?;

    let stream = r.u64(104);
    if stream != Controller::stream(robot_id) {
        return Err(malformed(format!(
            "random stream {stream} is not robot {robot_id}'s"
        )));
    }
    let word_pos = r.u128(112);
    if word_pos >= WORD_POS_LIMIT {
        return Err(malformed("random word position beyond 2^68"));
    }
    let mut rng = ChaCha8Rng::from_seed(r.array(72));
    rng.set_stream(stream);
    rng.set_word_pos(word_pos);

    Ok(Controller {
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
fn check_message(m: &[u8; RAB_PAYLOAD_BYTES], robot_id: u32) -> Result<(), SnapshotError> {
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
mod fuzz {
    //! A snapshot comes back from the world after a restart, through shared memory any agent
    //! could have written: decoding must refuse or accept, never panic, and whatever it
    //! accepts must be exactly what was stored.

    use proptest::prelude::*;

    use super::*;

    fn params() -> ControllerParams {
        ControllerParams::default()
    }

    /// What decode accepted encodes back to the very bytes it read.
    fn accepted_round_trips(robot_id: u32, s: &ControllerSnapshot) {
        if let Ok(c) = decode(robot_id, &params(), s) {
            let back = encode(&c);
            assert_eq!(back.len, s.len);
            assert_eq!(back.format, s.format);
            assert_eq!(back.bytes[..SNAPSHOT_LEN], s.bytes[..SNAPSHOT_LEN]);
        }
    }

    fn snapshot() -> impl Strategy<Value = ControllerSnapshot> {
        (
            prop_oneof![Just(SNAPSHOT_LEN as u32), Just(0u32), any::<u32>()],
            prop_oneof![Just(SNAPSHOT_FORMAT), any::<u32>()],
            proptest::collection::vec(any::<u8>(), SNAPSHOT_BYTES),
        )
            .prop_map(|(len, format, bytes)| ControllerSnapshot {
                len,
                format,
                bytes: bytes.try_into().unwrap(),
            })
    }

    /// A controller in an arbitrary state a run could hold, and its snapshot.
    fn valid() -> impl Strategy<Value = (u32, ControllerSnapshot)> {
        (
            1u32..=300,
            any::<u64>(),
            (0u8..=7, 0u16..=256, any::<[bool; 3]>()),
            (-1i32..=20, -1i64..=100, any::<u64>(), -1i32..=255),
            (-30.0..30.0f64, -30.0..30.0f64, any::<u64>()),
        )
            .prop_map(|(id, seed, (state, chain_id, flags), counters, wheels)| {
                let mut c = Controller::new(id, &params(), seed);
                c.state = State::from_code(state).unwrap_or(State::ExitNest);
                c.chain_id = chain_id;
                [c.stopped, c.spot_flag, c.in_chain] = flags;
                (c.half_turn, c.no_stop_steps, c.steps, c.target_beacon) = counters;
                c.wheels = (wheels.0, wheels.1);
                c.rng.set_word_pos(u128::from(wheels.2));
                (id, encode(&c))
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn arbitrary_snapshots_never_panic(id in prop_oneof![Just(1u32), any::<u32>()], s in snapshot()) {
            let _ = decode(id, &params(), &s);
            // The same bytes claiming to be robot `id`'s, so that the later checks are reached.
            let mut own = s;
            own.bytes[0..4].copy_from_slice(&id.to_le_bytes());
            own.len = SNAPSHOT_LEN as u32;
            own.format = SNAPSHOT_FORMAT;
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
                                                  edits in proptest::collection::vec((0..SNAPSHOT_BYTES, 1u8..), 1..4),
                                                  len in prop_oneof![Just(SNAPSHOT_LEN as u32), any::<u32>()]) {
            let mut s = s;
            for (at, x) in edits {
                s.bytes[at] ^= x;
            }
            s.len = len;
            let _ = decode(id, &params(), &s);
            accepted_round_trips(id, &s);
        }
    }
}
