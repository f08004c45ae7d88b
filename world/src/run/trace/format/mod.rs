//! The trace file format: its records, its writer and its reader (the recorder that writes
//! one during a run is [`super::recorder`]).
//!
//! By concern: what a trace holds as values ([`content`]: the header, each recorded tick's
//! frame, the end), the fixed-layout blocks those values lie in ([`blocks`]), the framing of a
//! record with its chained checksum ([`records`]), the writer ([`writer`]), the reader frame by
//! frame ([`reader`]) and a whole trace in memory ([`whole`]), and what goes wrong ([`error`]).
//!
//! A trace is what the snapshot and replay commands draw from, so it has to say everything
//! they show without the world that made it: it carries the scenario (as TOML), the seed and
//! the versions in its header, and per recorded tick every robot's exact pose (f64, so a
//! trace can be compared with a run bit for bit), state, liveness, the chain links and the
//! metrics.
//!
//! # Layout (format version 2)
//!
//! ```text
//! raw:   magic "CHAINTRC" (8 bytes) | format version u16 LE | reserved u16
//! zlib:  header record | frame record* | end record
//! record: kind u8 | payload length u32 LE | payload | checksum (16 bytes)
//! ```
//!
//! A record's checksum is the first 16 bytes of the BLAKE3 hash of every record up to and
//! including it (kind, length and payload; checksums excluded), from the header on. zlib's own
//! Adler-32 only covers the compressed stream, so a trace decompressed, altered and
//! recompressed would pass it; the chained hash does not, and it also catches records that
//! were dropped, repeated or reordered. It is not a signature: whoever edits a trace on
//! purpose can compute the hash again. It catches damage and careless edits. A record whose checksum does not match is reported
//! ([`TraceError::Checksum`]) and neither it nor anything after it is given back; every record
//! before it is covered by its own checksum. Version 1 traces (no checksums) are refused.
//!
//! * header (kind 1): [`TraceHeader`] as JSON, so that fields can be added without a
//!   version bump;
//! * frame (kind 2): tick u64, then one 34-byte block per robot (x, y, yaw as f64, state u8,
//!   flags u8, failed_at u64 or `u64::MAX`) XOR-ed with the previous frame's blocks, then
//!   robots in chain u32, first target, completion and connected completion ticks (u64,
//!   `u64::MAX` for none), a byte of chain flags (1 connected now, 2 chain broken), target
//!   count u16 and one byte per target, link count u32 and `(a, b)` robot id pairs as u32.
//! * end (kind 3): final tick u64, frame count u64, digest length u16 and digest text.
//!
//! The XOR against the previous frame is what makes the format compact: stopped robots (the
//! whole chain) become runs of zero bytes, and a moving robot's sign, exponent and high
//! mantissa bytes mostly cancel, which deflate then squeezes. Integers are little endian.
//!
//! The writer flushes the compressor every [`FLUSH_EVERY`] frames, so a trace cut short (a
//! killed process, a full disk) still holds everything up to a recent frame: the reader gives
//! back every complete frame and then reports where and how the file ends
//! ([`Trace::damage`]); [`Trace::open_strict`] turns that into an error instead.
//!
//! Nothing the file says is trusted with memory: the robot count of the header is held to
//! `MAX_ROBOTS`, a record's length to `MAX_TRACE_HEADER_BYTES` or `MAX_TRACE_FRAME_BYTES`
//! (all in [`crate::sim::limits`]), and buffers grow only as the decompressed bytes actually
//! arrive, so a header claiming many robots in a small file allocates nothing for them. A
//! whole trace read into memory ([`Trace::open`]) holds at most `MAX_TRACE_ENTRIES` robot
//! records, links and target flags, however well its frames compressed.

mod blocks;
mod content;
mod error;
mod reader;
mod records;
mod whole;
mod writer;

pub use content::{LINKS_RULE, RobotRecord, TraceEnd, TraceFrame, TraceHeader};
pub use error::TraceError;
pub use reader::TraceReader;
pub use whole::Trace;
pub use writer::TraceWriter;

pub const MAGIC: [u8; 8] = *b"CHAINTRC";
pub const FORMAT_VERSION: u16 = 2;
/// Frames between compressor flushes: what a killed writer can lose at most.
pub const FLUSH_EVERY: u64 = 64;

#[cfg(test)]
mod tests;
