//! The chaos draw: which live robot, if any, `--chaos RATE` kills at a tick.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Key-derivation constant for the chaos generator: chaos never shares a stream with the
/// placement or with any controller.
const CHAOS_KEY: u64 = 0x6368_616f_735f_6b31; // "chaos_k1"

/// The chaos draw for `tick`: with probability `rate`, one robot of `live` (ids in ascending
/// order), chosen uniformly. A pure function of (seed, tick, live set, rate): the generator is
/// ChaCha8 keyed from the run seed, on the stream numbered `tick`, so no earlier draw matters.
pub fn chaos_victim(seed: u64, tick: u64, rate: f64, live: &[u32]) -> Option<u32> {
    if rate <= 0.0 || live.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ CHAOS_KEY);
    rng.set_stream(tick);
    // 53 random bits as a uniform value in [0, 1): explicit, so it never depends on how a
    // library version maps bits to floats.
    let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    if u >= rate {
        return None;
    }
    // Lemire's multiply-shift: uniform enough (bias below 2^-32 for any swarm size).
    let i = ((rng.next_u64() as u128 * live.len() as u128) >> 64) as usize;
    Some(live[i])
}
