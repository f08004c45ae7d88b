//! A record as the compressed stream holds it: kind, payload length, payload, and the chained
//! checksum that covers every record up to it (see the layout in [`super`]).

use std::io::{self, Read};

use super::TraceError;

pub(super) const KIND_HEADER: u8 = 1;
pub(super) const KIND_FRAME: u8 = 2;
pub(super) const KIND_END: u8 = 3;
/// Bytes of the chained BLAKE3 hash stored after each record.
pub(super) const CHECKSUM_BYTES: usize = 16;

fn record_name(kind: u8) -> String {
    match kind {
        KIND_HEADER => "header".into(),
        KIND_FRAME => "frame".into(),
        KIND_END => "end".into(),
        k => format!("kind {k}"),
    }
}

/// Folds one record into the chained hash and returns the checksum stored after it.
pub(super) fn chain(
    hasher: &mut blake3::Hasher,
    head: &[u8; 5],
    payload: &[u8],
) -> [u8; CHECKSUM_BYTES] {
    hasher.update(head);
    hasher.update(payload);
    let mut check = [0u8; CHECKSUM_BYTES];
    check.copy_from_slice(&hasher.finalize().as_bytes()[..CHECKSUM_BYTES]);
    check
}

/// Reads until `buf` is full or the input ends; returns how much was read.
pub(super) fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            // flate2's word for compressed data that stops early: a cut file, not an I/O
            // failure; the caller reports it by where it happened.
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => break,
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// One record, `None` at a clean end of input (between records).
pub(super) fn read_record(
    input: &mut impl Read,
    hasher: &mut blake3::Hasher,
    path: &str,
    after_tick: Option<u64>,
    max_len: u32,
) -> Result<Option<(u8, Vec<u8>)>, TraceError> {
    let fail = |e: io::Error| {
        if e.kind() == io::ErrorKind::InvalidInput || e.kind() == io::ErrorKind::InvalidData {
            TraceError::Corrupt {
                path: path.to_string(),
                after_tick,
                what: format!("compressed data: {e}"),
            }
        } else {
            TraceError::Io {
                path: path.to_string(),
                source: e,
            }
        }
    };
    let truncated = |what: &str| TraceError::Truncated {
        path: path.to_string(),
        after_tick,
        what: what.to_string(),
    };
    let mut head = [0u8; 5];
    let got = read_full(input, &mut head).map_err(fail)?;
    if got == 0 {
        return Ok(None);
    }
    if got < head.len() {
        return Err(truncated("in the middle of a record"));
    }
    let len = u32::from_le_bytes(head[1..].try_into().unwrap());
    if len > max_len {
        return Err(TraceError::Corrupt {
            path: path.to_string(),
            after_tick,
            what: format!("a record claims {len} bytes"),
        });
    }
    let payload = read_payload(input, len as usize).map_err(fail)?;
    let mut stored = [0u8; CHECKSUM_BYTES];
    if payload.len() < len as usize || read_full(input, &mut stored).map_err(fail)? < CHECKSUM_BYTES
    {
        return Err(truncated("in the middle of a record"));
    }
    if chain(hasher, &head, &payload) != stored {
        return Err(TraceError::Checksum {
            path: path.to_string(),
            after_tick,
            record: record_name(head[0]),
        });
    }
    Ok(Some((head[0], payload)))
}

/// Up to `len` bytes, fewer if the input ends first. The buffer grows with what arrives, not
/// with what the length field claims.
pub(super) fn read_payload(input: &mut impl Read, len: usize) -> io::Result<Vec<u8>> {
    const CHUNK: usize = 64 << 10;
    let mut buf = Vec::new();
    while buf.len() < len {
        let at = buf.len();
        let want = (len - at).min(CHUNK);
        buf.resize(at + want, 0);
        let got = read_full(input, &mut buf[at..])?;
        buf.truncate(at + got);
        if got < want {
            break;
        }
    }
    Ok(buf)
}
