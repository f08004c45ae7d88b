//! The state digest: a hash folded tick by tick over every robot's exact pose bits and
//! controller-visible state, so that two runs can be compared bit for bit.
//!
//! OWNER: world-sim helper.

use protocol::RAB_PAYLOAD_BYTES;

use crate::body::Body;

pub struct Digest {
    hasher: blake3::Hasher,
}

impl Default for Digest {
    fn default() -> Self {
        Self::new()
    }
}

impl Digest {
    pub fn new() -> Digest {
        Digest {
            hasher: blake3::Hasher::new(),
        }
    }

    pub fn fold_tick(
        &mut self,
        tick: u64,
        bodies: &[Body],
        states: &[u8],
        in_chain: &[bool],
        payloads: &[[u8; RAB_PAYLOAD_BYTES]],
    ) {
        let _ = (tick, bodies, states, in_chain, payloads);
        todo!()
    }

    /// The digest so far, as 64 hex digits.
    pub fn hex(&self) -> String {
        self.hasher.finalize().to_hex().to_string()
    }
}
