//! The end commitment: the world's secret, its hash in the header, and the phase an agent
//! believes only when the revealed secret matches (see "The end" in the module's
//! documentation).

use std::fs::File;
use std::io::{self, Read};
use std::sync::atomic::Ordering;

use super::{ControlBlock, phase};

/// Bytes of the world's end secret.
pub const SECRET_BYTES: usize = 32;

/// OS randomness for the end secret (not simulation randomness: nothing depends on its value).
pub(super) fn secret() -> io::Result<[u8; SECRET_BYTES]> {
    let mut s = [0u8; SECRET_BYTES];
    File::open("/dev/urandom")?.read_exact(&mut s)?;
    Ok(s)
}

/// What the phase word says, once an agent checked it against the world's commitment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Said {
    /// The run goes on (or has not started).
    Going,
    /// The world ended the run, and proved it.
    Ended,
    /// The world gave up, and proved it.
    Aborted,
    /// The phase says `phase`, an end, but the revealed secret does not match: some other
    /// process wrote it. Ignore it.
    Unproven(u32),
}

impl ControlBlock {
    /// The phase word as it stands; agents go by [`Self::world_said`].
    pub fn phase(&self) -> u32 {
        self.block().phase.0.load(Ordering::Acquire)
    }

    /// World: sets the phase and rings, so that waiting agents see it at once. An end
    /// (`ENDED`, `ABORTED`) reveals the world's secret first, which is what makes agents
    /// believe it.
    pub fn set_phase(&self, p: u32) {
        if let (Some(owner), true) = (&self.owner, p == phase::ENDED || p == phase::ABORTED) {
            for (word, bytes) in self
                .block()
                .end_secret
                .0
                .iter()
                .zip(owner.secret.chunks_exact(8))
            {
                word.store(
                    u64::from_ne_bytes(bytes.try_into().expect("8 bytes")),
                    Ordering::Relaxed,
                );
            }
        }
        self.block().phase.0.store(p, Ordering::Release);
        self.ring();
    }

    /// Agent: what the phase says, trusting an end only when the revealed secret hashes to the
    /// commitment this agent copied at open.
    pub fn world_said(&self) -> Said {
        let p = self.phase();
        if p != phase::ENDED && p != phase::ABORTED {
            return Said::Going;
        }
        if !self.known.compatible {
            return Said::Unproven(p);
        }
        let mut revealed = [0u8; SECRET_BYTES];
        for (bytes, word) in revealed.chunks_exact_mut(8).zip(&self.block().end_secret.0) {
            bytes.copy_from_slice(&word.load(Ordering::Acquire).to_ne_bytes());
        }
        if blake3::hash(&revealed).as_bytes() != &self.known.commitment {
            return Said::Unproven(p);
        }
        if p == phase::ENDED {
            Said::Ended
        } else {
            Said::Aborted
        }
    }
}
