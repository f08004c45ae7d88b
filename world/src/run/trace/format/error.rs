//! Why a trace could not be written or read.

use std::io;

use super::FORMAT_VERSION;
use crate::sim::limits::MAX_TRACE_ENTRIES;

/// Why a trace could not be written or read. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("trace {path}: {source}")]
    Io { path: String, source: io::Error },
    #[error("{path} is not a chainsim trace (its first bytes are {found:02x?}, not \"CHAINTRC\")")]
    BadMagic { path: String, found: Vec<u8> },
    #[error(
        "trace {path}: format version {found}, but this build reads version {FORMAT_VERSION} \
         (re-record it, or use the chainsim that wrote it)"
    )]
    Version { path: String, found: u16 },
    #[error("trace {path}: truncated {}: {what}", after(*.after_tick))]
    Truncated {
        path: String,
        /// The last tick read completely, if any.
        after_tick: Option<u64>,
        what: String,
    },
    #[error("trace {path}: corrupt {}: {what}", after(*.after_tick))]
    Corrupt {
        path: String,
        after_tick: Option<u64>,
        what: String,
    },
    #[error(
        "trace {path}: content checksum mismatch in the {record} record {}: the file was \
         damaged or edited after it was written",
        after(*.after_tick)
    )]
    Checksum {
        path: String,
        after_tick: Option<u64>,
        /// Which record failed: "header", "frame", "end" or its kind number.
        record: String,
    },
    #[error(
        "trace {path}: too large to read whole {}: it holds more than {MAX_TRACE_ENTRIES} robot \
         records, links and target flags (world::sim::limits::MAX_TRACE_ENTRIES); record with a \
         larger --trace-every",
        after(*.after_tick)
    )]
    TooLarge {
        path: String,
        after_tick: Option<u64>,
    },
}

pub(super) fn after(tick: Option<u64>) -> String {
    match tick {
        Some(t) => format!("after tick {t} (the last complete frame)"),
        None => "before the first frame".to_string(),
    }
}
