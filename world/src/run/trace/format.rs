//! The trace file format: its records, its writer and its reader (the recorder that writes
//! one during a run is [`super::recorder`]).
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
//! [`MAX_ROBOTS`], a record's length to [`MAX_TRACE_HEADER_BYTES`] or
//! [`MAX_TRACE_FRAME_BYTES`], and buffers grow only as the decompressed bytes actually arrive,
//! so a header claiming many robots in a small file allocates nothing for them. A whole trace
//! read into memory ([`Trace::open`]) holds at most [`MAX_TRACE_ENTRIES`] robot records,
//! links and target flags, however well its frames compressed.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use serde::{Deserialize, Serialize};
use zerocopy::little_endian::{F64, U16, U32, U64};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

use crate::experiment::chain::Metrics;
use crate::sim::World;
use crate::sim::body::{Body, Liveness, Pose};
use crate::sim::limits::{
    MAX_ROBOTS, MAX_TRACE_ENTRIES, MAX_TRACE_FRAME_BYTES, MAX_TRACE_HEADER_BYTES,
};
use crate::sim::scenario::Scenario;

pub const MAGIC: [u8; 8] = *b"CHAINTRC";
pub const FORMAT_VERSION: u16 = 2;
/// Frames between compressor flushes: what a killed writer can lose at most.
pub const FLUSH_EVERY: u64 = 64;

const KIND_HEADER: u8 = 1;
const KIND_FRAME: u8 = 2;
const KIND_END: u8 = 3;
const ROBOT_BLOCK: usize = size_of::<RobotBlock>();
const NONE_TICK: u64 = u64::MAX;
/// Bytes of the chained BLAKE3 hash stored after each record.
const CHECKSUM_BYTES: usize = 16;

const FLAG_IN_CHAIN: u8 = 1;
const FLAG_FAILED_INERT: u8 = 2;
const FLAG_REMOVED: u8 = 4;

// The fixed parts of the records, as they lie in the file: little endian, unaligned, and any
// bytes a value, so that reading one is a length check and nothing else can go wrong.

/// One robot's block of a frame record (before the XOR with the previous frame's).
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct RobotBlock {
    x: F64,
    y: F64,
    yaw: F64,
    state: u8,
    flags: u8,
    /// `NONE_TICK` for none.
    failed_at: U64,
}

/// What a frame record holds after its robot blocks, up to the target flags.
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct FrameMetrics {
    robots_in_chain: U32,
    /// First target, completion and connected completion ticks, `NONE_TICK` for none.
    ticks: [U64; 3],
    /// 1: connected now; 2: chain broken.
    chain_flags: u8,
    targets: U16,
}

/// One chain link of a frame record: two robot ids.
type LinkBlock = [U32; 2];

/// The end record up to its digest's text.
#[repr(C)]
#[derive(Clone, Copy, FromBytes, IntoBytes, KnownLayout, Immutable, Unaligned)]
struct EndHead {
    final_tick: U64,
    frames: U64,
    digest_len: U16,
}

// The layout above says these sizes; a field added by mistake changes the format.
const _: () = assert!(size_of::<RobotBlock>() == 34);
const _: () = assert!(size_of::<FrameMetrics>() == 31);
const _: () = assert!(size_of::<EndHead>() == 18);

fn tick_or_none(t: Option<u64>) -> U64 {
    U64::new(t.unwrap_or(NONE_TICK))
}

fn none_or_tick(t: U64) -> Option<u64> {
    let t = t.get();
    (t != NONE_TICK).then_some(t)
}

/// What a trace says about the run that made it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceHeader {
    /// `CARGO_PKG_VERSION` of the world crate that wrote the trace.
    pub chainsim_version: String,
    pub protocol_version: u32,
    pub scenario_name: String,
    /// [`Scenario::to_toml_string`]: enough to redraw the arena and to rerun the experiment.
    pub scenario_toml: String,
    pub seed: u64,
    pub robots: u32,
    /// Every `trace_every`-th tick is recorded (tick 0, the placement, always is, and so is
    /// the final tick).
    pub trace_every: u64,
    pub variant: String,
    pub transport: String,
    /// How [`TraceFrame::links`] were computed, in words.
    pub links_rule: String,
}

impl TraceHeader {
    /// The scenario the trace was recorded with, parsed back.
    pub fn scenario(&self) -> Result<Scenario, crate::sim::scenario::ScenarioError> {
        Scenario::from_toml_str(&self.scenario_toml, "the trace header", &[])
    }
}

/// One robot at one recorded tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotRecord {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    /// Controller state code (`protocol::state_code`).
    pub state: u8,
    pub in_chain: bool,
    pub liveness: Liveness,
    pub failed_at: Option<u64>,
}

impl RobotRecord {
    pub fn from_body(body: &Body, state: u8, in_chain: bool) -> RobotRecord {
        RobotRecord {
            x: body.pose.x,
            y: body.pose.y,
            yaw: body.pose.yaw,
            state,
            in_chain,
            liveness: body.liveness,
            failed_at: body.failed_at,
        }
    }

    pub fn is_alive(&self) -> bool {
        self.liveness == Liveness::Alive
    }
}

/// Everything recorded about one tick. `robots[i]` is robot `i + 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceFrame {
    pub tick: u64,
    pub robots: Vec<RobotRecord>,
    pub robots_in_chain: u32,
    pub first_target_tick: Option<u64>,
    pub completion_tick: Option<u64>,
    pub connected_completion_tick: Option<u64>,
    /// The connected-completion condition holds at this tick.
    pub connected_now: bool,
    /// Connected completion was reached once and no longer holds.
    pub chain_broken: bool,
    pub targets_occupied: Vec<bool>,
    /// Pairs of robot ids `(a, b)`, `a < b`, of chain robots that hear each other.
    pub links: Vec<(u32, u32)>,
}

impl TraceFrame {
    /// The world as it is now.
    pub fn from_world(world: &World) -> TraceFrame {
        // The chain study's states, flags and figures; an experiment without them records
        // state 0, no flag and no figure.
        let chain = world.experiment().chain();
        let states = chain.map_or(&[][..], |c| c.states());
        let in_chain = chain.map_or(&[][..], |c| c.in_chain());
        let robots: Vec<RobotRecord> = world
            .bodies()
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let state = states.get(i).copied().unwrap_or(0);
                RobotRecord::from_body(b, state, in_chain.get(i).copied().unwrap_or(false))
            })
            .collect();
        let none = Metrics::default();
        let m = chain.map_or(&none, |c| c.metrics());
        TraceFrame {
            tick: world.tick(),
            links: crate::experiment::chain::chain_links(
                world.scenario(),
                world.arena(),
                world.bodies(),
                states,
            ),
            robots,
            robots_in_chain: m.robots_in_chain,
            first_target_tick: m.first_target_tick,
            completion_tick: m.completion_tick,
            connected_completion_tick: m.connected_completion_tick,
            connected_now: m.connected_now,
            chain_broken: m.chain_broken,
            targets_occupied: m.targets_occupied.clone(),
        }
    }

    pub fn targets_occupied_count(&self) -> usize {
        self.targets_occupied.iter().filter(|&&o| o).count()
    }

    /// The bodies as the world held them, for drawing code written against a `World`.
    pub fn bodies(&self) -> Vec<Body> {
        self.robots
            .iter()
            .enumerate()
            .map(|(i, r)| Body {
                id: i as u32 + 1,
                pose: Pose {
                    x: r.x,
                    y: r.y,
                    yaw: r.yaw,
                },
                liveness: r.liveness,
                failed_at: r.failed_at,
            })
            .collect()
    }

    pub fn states(&self) -> Vec<u8> {
        self.robots.iter().map(|r| r.state).collect()
    }

    pub fn in_chain(&self) -> Vec<bool> {
        self.robots.iter().map(|r| r.in_chain).collect()
    }

    /// The recorded metrics; what a trace does not hold (the count frozen at completion,
    /// the failed members) is left at its default.
    pub fn metrics(&self) -> Metrics {
        Metrics {
            first_target_tick: self.first_target_tick,
            completion_tick: self.completion_tick,
            connected_completion_tick: self.connected_completion_tick,
            robots_in_chain: self.robots_in_chain,
            targets_occupied: self.targets_occupied.clone(),
            connected_now: self.connected_now,
            chain_broken: self.chain_broken,
            ..Metrics::default()
        }
    }
}

/// The end record: how the run finished, so a reader can tell a whole trace from a cut one.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceEnd {
    pub final_tick: u64,
    pub frames: u64,
    pub digest: String,
}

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

fn record_name(kind: u8) -> String {
    match kind {
        KIND_HEADER => "header".into(),
        KIND_FRAME => "frame".into(),
        KIND_END => "end".into(),
        k => format!("kind {k}"),
    }
}

/// Folds one record into the chained hash and returns the checksum stored after it.
fn chain(hasher: &mut blake3::Hasher, head: &[u8; 5], payload: &[u8]) -> [u8; CHECKSUM_BYTES] {
    hasher.update(head);
    hasher.update(payload);
    let mut check = [0u8; CHECKSUM_BYTES];
    check.copy_from_slice(&hasher.finalize().as_bytes()[..CHECKSUM_BYTES]);
    check
}

fn after(tick: Option<u64>) -> String {
    match tick {
        Some(t) => format!("after tick {t} (the last complete frame)"),
        None => "before the first frame".to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Writes a trace to any byte sink. Most callers want [`TraceRecorder`], which feeds it from a
/// running world.
pub struct TraceWriter<W: Write> {
    out: ZlibEncoder<W>,
    path: String,
    robots: usize,
    previous: Vec<u8>,
    frames: u64,
    last_tick: Option<u64>,
    buf: Vec<u8>,
    hasher: blake3::Hasher,
}

impl TraceWriter<BufWriter<File>> {
    pub fn create(path: &Path, header: &TraceHeader) -> Result<Self, TraceError> {
        let name = path.display().to_string();
        let file = File::create(path).map_err(|source| TraceError::Io {
            path: name.clone(),
            source,
        })?;
        TraceWriter::new(BufWriter::new(file), &name, header)
    }
}

impl<W: Write> TraceWriter<W> {
    /// `name` is what errors call the sink.
    pub fn new(mut sink: W, name: &str, header: &TraceHeader) -> Result<Self, TraceError> {
        let io = |source| TraceError::Io {
            path: name.to_string(),
            source,
        };
        if header.robots > MAX_ROBOTS {
            return Err(io(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} robots exceed the limit of {MAX_ROBOTS} (world::sim::limits::MAX_ROBOTS)",
                    header.robots
                ),
            )));
        }
        sink.write_all(&MAGIC).map_err(io)?;
        sink.write_all(&FORMAT_VERSION.to_le_bytes()).map_err(io)?;
        sink.write_all(&[0, 0]).map_err(io)?;
        let mut w = TraceWriter {
            out: ZlibEncoder::new(sink, Compression::default()),
            path: name.to_string(),
            robots: header.robots as usize,
            previous: vec![0; header.robots as usize * ROBOT_BLOCK],
            frames: 0,
            last_tick: None,
            buf: Vec::new(),
            hasher: blake3::Hasher::new(),
        };
        let json = serde_json::to_vec(header).expect("a header always serialises");
        w.record(KIND_HEADER, &json)?;
        Ok(w)
    }

    fn io(&self, source: io::Error) -> TraceError {
        TraceError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn record(&mut self, kind: u8, payload: &[u8]) -> Result<(), TraceError> {
        let len = u32::try_from(payload.len()).map_err(|_| {
            self.io(io::Error::new(
                io::ErrorKind::InvalidInput,
                "a record over 4 GiB",
            ))
        })?;
        let mut head = [0u8; 5];
        head[0] = kind;
        head[1..].copy_from_slice(&len.to_le_bytes());
        let check = chain(&mut self.hasher, &head, payload);
        self.out.write_all(&head).map_err(|e| self.io(e))?;
        self.out.write_all(payload).map_err(|e| self.io(e))?;
        self.out.write_all(&check).map_err(|e| self.io(e))
    }

    /// Appends one frame. Frames must come in increasing tick order and hold one record per
    /// robot of the header.
    pub fn write_frame(&mut self, frame: &TraceFrame) -> Result<(), TraceError> {
        if frame.robots.len() != self.robots {
            return Err(self.io(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "frame of tick {} has {} robots, the header says {}",
                    frame.tick,
                    frame.robots.len(),
                    self.robots
                ),
            )));
        }
        if self.last_tick.is_some_and(|t| frame.tick <= t) {
            return Err(self.io(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "frame of tick {} after tick {:?}",
                    frame.tick, self.last_tick
                ),
            )));
        }
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        buf.extend_from_slice(U64::new(frame.tick).as_bytes());
        let start = buf.len();
        for r in &frame.robots {
            let mut flags = if r.in_chain { FLAG_IN_CHAIN } else { 0 };
            flags |= match r.liveness {
                Liveness::Alive => 0,
                Liveness::FailedInert => FLAG_FAILED_INERT,
                Liveness::Removed => FLAG_REMOVED,
            };
            let block = RobotBlock {
                x: F64::new(r.x),
                y: F64::new(r.y),
                yaw: F64::new(r.yaw),
                state: r.state,
                flags,
                failed_at: tick_or_none(r.failed_at),
            };
            buf.extend_from_slice(block.as_bytes());
        }
        for (b, p) in buf[start..].iter_mut().zip(self.previous.iter_mut()) {
            let raw = *b;
            *b ^= *p;
            *p = raw;
        }
        let targets = u16::try_from(frame.targets_occupied.len()).unwrap_or(u16::MAX);
        let metrics = FrameMetrics {
            robots_in_chain: U32::new(frame.robots_in_chain),
            ticks: [
                frame.first_target_tick,
                frame.completion_tick,
                frame.connected_completion_tick,
            ]
            .map(tick_or_none),
            chain_flags: frame.connected_now as u8 | (frame.chain_broken as u8) << 1,
            targets: U16::new(targets),
        };
        buf.extend_from_slice(metrics.as_bytes());
        buf.extend(
            frame.targets_occupied[..targets as usize]
                .iter()
                .map(|&o| o as u8),
        );
        buf.extend_from_slice(U32::new(frame.links.len() as u32).as_bytes());
        for &(a, b) in &frame.links {
            let link: LinkBlock = [U32::new(a), U32::new(b)];
            buf.extend_from_slice(link.as_bytes());
        }
        let result = self.record(KIND_FRAME, &buf);
        self.buf = buf;
        result?;
        self.frames += 1;
        self.last_tick = Some(frame.tick);
        if self.frames.is_multiple_of(FLUSH_EVERY) {
            self.out.flush().map_err(|e| self.io(e))?;
        }
        Ok(())
    }

    pub fn last_tick(&self) -> Option<u64> {
        self.last_tick
    }

    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// What errors call the file being written.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Writes the end record and closes the compressed stream; returns the sink.
    pub fn finish(mut self, digest: &str) -> Result<W, TraceError> {
        let digest = &digest.as_bytes()[..digest.len().min(u16::MAX as usize)];
        let head = EndHead {
            final_tick: U64::new(self.last_tick.unwrap_or(0)),
            frames: U64::new(self.frames),
            digest_len: U16::new(digest.len() as u16),
        };
        let payload = [head.as_bytes(), digest].concat();
        self.record(KIND_END, &payload)?;
        let path = self.path.clone();
        let io = |source| TraceError::Io {
            path: path.clone(),
            source,
        };
        let mut sink = self.out.finish().map_err(io)?;
        sink.flush().map_err(io)?;
        Ok(sink)
    }
}

/// What [`TraceHeader::links_rule`] says for traces made by this build.
pub const LINKS_RULE: &str = "metrics::chain_links: alive robots in states 1-4 that hear each \
    other as RAB decides (range, line of sight past tall boxes, bodies and grippers)";

// ---------------------------------------------------------------------------------------------
// Reading

/// Reads a trace frame by frame.
pub struct TraceReader<R: Read> {
    input: ZlibDecoder<R>,
    path: String,
    header: TraceHeader,
    /// The previous frame's robot blocks; empty until the first frame has arrived.
    previous: Vec<u8>,
    last_tick: Option<u64>,
    frames: u64,
    end: Option<TraceEnd>,
    hasher: blake3::Hasher,
}

impl TraceReader<BufReader<File>> {
    pub fn open(path: &Path) -> Result<Self, TraceError> {
        let name = path.display().to_string();
        let file = File::open(path).map_err(|source| TraceError::Io {
            path: name.clone(),
            source,
        })?;
        TraceReader::new(BufReader::new(file), &name)
    }
}

/// Reads until `buf` is full or the input ends; returns how much was read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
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

impl<R: Read> TraceReader<R> {
    /// Checks the magic and version and reads the header. `name` is what errors call the
    /// source.
    pub fn new(mut input: R, name: &str) -> Result<Self, TraceError> {
        let path = name.to_string();
        let mut prefix = [0u8; 12];
        let got = read_full(&mut input, &mut prefix).map_err(|source| TraceError::Io {
            path: path.clone(),
            source,
        })?;
        if got < 8 || prefix[..8] != MAGIC {
            return Err(TraceError::BadMagic {
                path,
                found: prefix[..got.min(8)].to_vec(),
            });
        }
        if got < 12 {
            return Err(TraceError::Truncated {
                path,
                after_tick: None,
                what: "in the file prefix".into(),
            });
        }
        let version = u16::from_le_bytes([prefix[8], prefix[9]]);
        if version != FORMAT_VERSION {
            return Err(TraceError::Version {
                path,
                found: version,
            });
        }
        let mut input = ZlibDecoder::new(input);
        let mut hasher = blake3::Hasher::new();
        let header =
            match read_record(&mut input, &mut hasher, &path, None, MAX_TRACE_HEADER_BYTES)? {
                Some((KIND_HEADER, payload)) => serde_json::from_slice::<TraceHeader>(&payload)
                    .map_err(|e| TraceError::Corrupt {
                        path: path.clone(),
                        after_tick: None,
                        what: format!("header: {e}"),
                    })?,
                Some((kind, _)) => {
                    return Err(TraceError::Corrupt {
                        path,
                        after_tick: None,
                        what: format!("the first record is of kind {kind}, not a header"),
                    });
                }
                None => {
                    return Err(TraceError::Truncated {
                        path,
                        after_tick: None,
                        what: "before the header".into(),
                    });
                }
            };
        if header.robots > MAX_ROBOTS {
            return Err(TraceError::Corrupt {
                path,
                after_tick: None,
                what: format!(
                    "the header claims {} robots, over the limit of {MAX_ROBOTS} \
                     (world::sim::limits::MAX_ROBOTS)",
                    header.robots
                ),
            });
        }
        Ok(TraceReader {
            input,
            previous: Vec::new(),
            path,
            header,
            last_tick: None,
            frames: 0,
            end: None,
            hasher,
        })
    }

    pub fn header(&self) -> &TraceHeader {
        &self.header
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    /// The end record, once [`next_frame`](Self::next_frame) has returned `Ok(None)`.
    pub fn end(&self) -> Option<&TraceEnd> {
        self.end.as_ref()
    }

    fn corrupt(&self, what: String) -> TraceError {
        TraceError::Corrupt {
            path: self.path.clone(),
            after_tick: self.last_tick,
            what,
        }
    }

    /// The next frame, or `None` after the end record. A file that stops before its end
    /// record is an error ([`TraceError::Truncated`]) naming the last complete tick.
    pub fn next_frame(&mut self) -> Result<Option<TraceFrame>, TraceError> {
        if self.end.is_some() {
            return Ok(None);
        }
        let Some((kind, payload)) = read_record(
            &mut self.input,
            &mut self.hasher,
            &self.path,
            self.last_tick,
            MAX_TRACE_FRAME_BYTES,
        )?
        else {
            return Err(TraceError::Truncated {
                path: self.path.clone(),
                after_tick: self.last_tick,
                what: "the end record is missing (the run was cut short or the file was \
                       copied while being written)"
                    .into(),
            });
        };
        match kind {
            KIND_FRAME => {
                let frame = self.decode_frame(&payload)?;
                self.last_tick = Some(frame.tick);
                self.frames += 1;
                Ok(Some(frame))
            }
            KIND_END => {
                let end = EndHead::read_from_prefix(&payload)
                    .ok()
                    .filter(|(head, digest)| digest.len() == usize::from(head.digest_len.get()))
                    .map(|(head, digest)| TraceEnd {
                        final_tick: head.final_tick.get(),
                        frames: head.frames.get(),
                        digest: String::from_utf8_lossy(digest).into_owned(),
                    })
                    .ok_or_else(|| self.corrupt("end record".into()))?;
                if end.frames != self.frames {
                    return Err(self.corrupt(format!(
                        "the end record counts {} frames, the file holds {}",
                        end.frames, self.frames
                    )));
                }
                // Nothing may follow the end record, and the zlib trailer must be whole:
                // a file cut inside its last bytes is still a cut file.
                let mut probe = [0u8; 1];
                match self.input.read(&mut probe) {
                    Ok(0) => {}
                    Ok(_) => return Err(self.corrupt("data after the end record".into())),
                    Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
                        return Err(TraceError::Truncated {
                            path: self.path.clone(),
                            after_tick: self.last_tick,
                            what: "in the checksum after the end record".into(),
                        });
                    }
                    Err(e) => return Err(self.corrupt(format!("compressed data: {e}"))),
                }
                self.end = Some(end);
                Ok(None)
            }
            other => Err(self.corrupt(format!("unknown record kind {other}"))),
        }
    }

    fn decode_frame(&mut self, payload: &[u8]) -> Result<TraceFrame, TraceError> {
        let n = self.header.robots as usize;
        let bad = |this: &Self, what: &str| this.corrupt(format!("frame record: {what}"));
        let (tick, rest) = U64::read_from_prefix(payload).map_err(|_| bad(self, "too short"))?;
        let tick = tick.get();
        if self.last_tick.is_some_and(|t| tick <= t) {
            return Err(bad(self, &format!("tick {tick} does not increase")));
        }
        let (raw, rest) = rest
            .split_at_checked(n * ROBOT_BLOCK)
            .ok_or_else(|| bad(self, "too short for the robots"))?;
        // Allocated only now that a frame proves the file holds that many robots.
        if self.previous.len() != raw.len() {
            self.previous = vec![0; raw.len()];
        }
        for (p, b) in self.previous.iter_mut().zip(raw) {
            *p ^= *b;
        }
        let blocks = <[RobotBlock]>::ref_from_bytes(&self.previous)
            .expect("whole robot blocks, of one-byte alignment");
        let mut robots = Vec::with_capacity(n);
        for (i, b) in blocks.iter().enumerate() {
            let liveness = match b.flags & (FLAG_FAILED_INERT | FLAG_REMOVED) {
                0 => Liveness::Alive,
                FLAG_FAILED_INERT => Liveness::FailedInert,
                FLAG_REMOVED => Liveness::Removed,
                _ => {
                    return Err(bad(
                        self,
                        &format!("robot {} has contradictory flags", i + 1),
                    ));
                }
            };
            robots.push(RobotRecord {
                x: b.x.get(),
                y: b.y.get(),
                yaw: b.yaw.get(),
                state: b.state,
                in_chain: b.flags & FLAG_IN_CHAIN != 0,
                liveness,
                failed_at: none_or_tick(b.failed_at),
            });
        }
        let rest = (|| {
            let (m, rest) = FrameMetrics::read_from_prefix(rest).ok()?;
            let (targets, rest) = rest.split_at_checked(usize::from(m.targets.get()))?;
            let (links_n, rest) = U32::read_from_prefix(rest).ok()?;
            let links = <[LinkBlock]>::ref_from_bytes_with_elems(rest, links_n.get() as usize)
                .ok()?
                .iter()
                .map(|[a, b]| (a.get(), b.get()))
                .collect();
            Some((m, targets.iter().map(|&b| b != 0).collect(), links))
        })();
        let Some((m, targets_occupied, links)) = rest else {
            return Err(bad(self, &format!("tick {tick}: bad metrics or links")));
        };
        Ok(TraceFrame {
            tick,
            robots,
            robots_in_chain: m.robots_in_chain.get(),
            first_target_tick: none_or_tick(m.ticks[0]),
            completion_tick: none_or_tick(m.ticks[1]),
            connected_completion_tick: none_or_tick(m.ticks[2]),
            connected_now: m.chain_flags & 1 != 0,
            chain_broken: m.chain_flags & 2 != 0,
            targets_occupied,
            links,
        })
    }
}

/// One record, `None` at a clean end of input (between records).
fn read_record(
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
fn read_payload(input: &mut impl Read, len: usize) -> io::Result<Vec<u8>> {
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

/// A whole trace in memory.
#[derive(Debug)]
pub struct Trace {
    pub path: String,
    pub header: TraceHeader,
    pub frames: Vec<TraceFrame>,
    /// `None` when the file was cut short.
    pub end: Option<TraceEnd>,
    /// Why reading stopped before the end record, if it did: `frames` holds every frame
    /// before that point.
    pub damage: Option<TraceError>,
}

impl Trace {
    /// Reads every complete frame. Only an unreadable prefix or header is an error; a file
    /// cut short or damaged later gives the frames before the damage, with
    /// [`Trace::damage`] saying what happened.
    pub fn open(path: &Path) -> Result<Trace, TraceError> {
        let reader = TraceReader::open(path)?;
        Ok(Trace::read_all(reader))
    }

    /// Like [`Trace::open`], but a damaged or truncated file is an error.
    pub fn open_strict(path: &Path) -> Result<Trace, TraceError> {
        let mut t = Trace::open(path)?;
        match t.damage.take() {
            Some(e) => Err(e),
            None => Ok(t),
        }
    }

    /// Reads frames until the end record, the first damage, or [`MAX_TRACE_ENTRIES`] robot
    /// records, links and target flags in all, whichever comes first.
    pub fn read_all<R: Read>(reader: TraceReader<R>) -> Trace {
        Trace::read_at_most(reader, MAX_TRACE_ENTRIES)
    }

    fn read_at_most<R: Read>(mut reader: TraceReader<R>, limit: u64) -> Trace {
        let mut frames: Vec<TraceFrame> = Vec::new();
        let mut entries = 0u64;
        let damage = loop {
            match reader.next_frame() {
                Ok(Some(f)) => {
                    entries += (f.robots.len() + f.links.len() + f.targets_occupied.len()) as u64;
                    if entries > limit {
                        break Some(TraceError::TooLarge {
                            path: reader.path.clone(),
                            after_tick: frames.last().map(|f| f.tick),
                        });
                    }
                    frames.push(f)
                }
                Ok(None) => break None,
                Err(e) => break Some(e),
            }
        };
        Trace {
            path: reader.path.clone(),
            end: reader.end.clone(),
            header: reader.header,
            frames,
            damage,
        }
    }

    /// The frame recorded at `tick`, or else the last one before it.
    pub fn frame_at(&self, tick: u64) -> Option<&TraceFrame> {
        let i = self.frames.partition_point(|f| f.tick <= tick);
        i.checked_sub(1).map(|i| &self.frames[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(robots: u32) -> TraceHeader {
        TraceHeader {
            chainsim_version: "test".into(),
            protocol_version: protocol::PROTOCOL_VERSION,
            scenario_name: "landmarks".into(),
            scenario_toml: Scenario::default_landmarks().to_toml_string(),
            seed: 7,
            robots,
            trace_every: 1,
            variant: "reference".into(),
            transport: "test".into(),
            links_rule: LINKS_RULE.into(),
        }
    }

    /// Robots wandering on a deterministic pseudo-random walk, a few of them stopping as
    /// beacons and one failing.
    pub(crate) fn synthetic(robots: u32, ticks: u64) -> (TraceHeader, Vec<TraceFrame>) {
        let mut frames = Vec::new();
        let mut rs: Vec<RobotRecord> = (0..robots)
            .map(|i| RobotRecord {
                x: -1.5 + 0.3 * (i % 10) as f64,
                y: -4.5 + 0.3 * (i / 10) as f64,
                yaw: 0.1 * i as f64,
                state: 0,
                in_chain: false,
                liveness: Liveness::Alive,
                failed_at: None,
            })
            .collect();
        for tick in 0..=ticks {
            for (i, r) in rs.iter_mut().enumerate() {
                if r.state == 2 || !r.is_alive() {
                    continue;
                }
                r.yaw += 0.05 * ((i as f64 + tick as f64 * 0.37).sin());
                r.x += 0.01 * r.yaw.cos();
                r.y += 0.01 * r.yaw.sin();
                if tick > 20 && i % 3 == 0 {
                    r.state = 2;
                    r.in_chain = true;
                } else if tick > 5 {
                    r.state = 7;
                }
                if tick == 30 && i == 1 {
                    r.liveness = Liveness::FailedInert;
                    r.failed_at = Some(tick);
                }
            }
            let in_chain = rs.iter().filter(|r| r.in_chain).count() as u32;
            frames.push(TraceFrame {
                tick,
                // Any pairs will do here: consecutive chain robots.
                links: {
                    let ids: Vec<u32> = (1..=robots)
                        .filter(|&i| rs[i as usize - 1].state == 2)
                        .collect();
                    ids.windows(2).map(|w| (w[0], w[1])).collect()
                },
                connected_now: tick > 50,
                chain_broken: false,
                robots: rs.clone(),
                robots_in_chain: in_chain,
                first_target_tick: (tick > 40).then_some(41),
                completion_tick: None,
                connected_completion_tick: None,
                targets_occupied: vec![tick > 40, false, false, false, false],
            });
        }
        (header(robots), frames)
    }

    fn encode(header: &TraceHeader, frames: &[TraceFrame]) -> Vec<u8> {
        let mut w = TraceWriter::new(Vec::new(), "mem", header).unwrap();
        for f in frames {
            w.write_frame(f).unwrap();
        }
        w.finish("abc").unwrap()
    }

    fn decode(bytes: &[u8]) -> Result<Trace, TraceError> {
        Ok(Trace::read_all(TraceReader::new(bytes, "mem.trace")?))
    }

    #[test]
    fn round_trip_is_exact() {
        let (h, frames) = synthetic(20, 60);
        let bytes = encode(&h, &frames);
        let t = decode(&bytes).unwrap();
        assert!(t.damage.is_none(), "{:?}", t.damage);
        assert_eq!(t.header, h);
        assert_eq!(t.frames, frames);
        let end = t.end.unwrap();
        assert_eq!(end.final_tick, 60);
        assert_eq!(end.frames, 61);
        assert_eq!(end.digest, "abc");
        assert!(
            frames.iter().any(|f| !f.links.is_empty()),
            "the sample has links"
        );
    }

    /// A worst case: two thirds of the swarm turn every tick, so their low mantissa bytes
    /// are noise. Real runs, where most robots wait or stand in the chain, do much better.
    #[test]
    fn compact() {
        let (h, frames) = synthetic(50, 400);
        let bytes = encode(&h, &frames);
        let raw = frames.len() * 50 * ROBOT_BLOCK;
        assert!(bytes.len() * 2 < raw, "{} bytes for {raw} raw", bytes.len());
    }

    #[test]
    fn foreign_file_is_refused_by_name() {
        let e = decode(b"PK\x03\x04 not a trace at all").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, TraceError::BadMagic { .. }), "{msg}");
        assert!(
            msg.contains("mem.trace") && msg.contains("not a chainsim trace"),
            "{msg}"
        );
        assert!(matches!(
            decode(b"").unwrap_err(),
            TraceError::BadMagic { .. }
        ));
    }

    #[test]
    fn other_version_is_refused() {
        let (h, frames) = synthetic(3, 3);
        let mut bytes = encode(&h, &frames);
        bytes[8] = 9;
        let msg = decode(&bytes).unwrap_err().to_string();
        assert!(
            msg.contains("format version 9") && msg.contains("reads version 2"),
            "{msg}"
        );
    }

    #[test]
    fn every_truncation_reads_up_to_the_last_complete_frame() {
        let (h, frames) = synthetic(10, 300);
        let bytes = encode(&h, &frames);
        for cut in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
            match decode(&bytes[..cut]) {
                Err(e) => {
                    let msg = e.to_string();
                    assert!(msg.contains("mem.trace"), "{msg}");
                }
                Ok(t) => {
                    let damage = t.damage.expect("a cut file is never whole");
                    assert!(
                        matches!(
                            damage,
                            TraceError::Truncated { .. } | TraceError::Corrupt { .. }
                        ),
                        "{damage}"
                    );
                    assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
                    let msg = damage.to_string();
                    match t.frames.last() {
                        Some(f) => {
                            assert!(msg.contains(&format!("after tick {}", f.tick)), "{msg}")
                        }
                        None => assert!(msg.contains("before the first frame"), "{msg}"),
                    }
                }
            }
        }
    }

    #[test]
    fn flushes_make_a_killed_writer_readable() {
        let (h, frames) = synthetic(10, 200);
        let mut w = TraceWriter::new(Vec::new(), "mem", &h).unwrap();
        for f in &frames {
            w.write_frame(f).unwrap();
        }
        // The writer is never finished: what reached the sink is what a killed process
        // leaves behind.
        let bytes = w.out.get_ref().clone();
        let t = decode(&bytes).unwrap();
        assert!(t.frames.len() as u64 >= (201 / FLUSH_EVERY) * FLUSH_EVERY);
        assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
        let msg = t.damage.unwrap().to_string();
        assert!(
            msg.contains("truncated after tick") && msg.contains("end record"),
            "{msg}"
        );
    }

    #[test]
    fn corrupt_bytes_never_panic() {
        let (h, frames) = synthetic(6, 100);
        let bytes = encode(&h, &frames);
        let mut state = 12345u64;
        for _ in 0..300 {
            let mut b = bytes.clone();
            for _ in 0..3 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let i = 12 + (state >> 33) as usize % (b.len() - 12);
                b[i] ^= (state >> 20) as u8 | 1;
            }
            if let Ok(t) = decode(&b) {
                for (f, g) in t.frames.iter().zip(&frames) {
                    assert_eq!(f.robots.len(), g.robots.len());
                }
            }
        }
    }

    /// The zlib stream of a trace, decompressed.
    fn content(bytes: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        ZlibDecoder::new(&bytes[12..])
            .read_to_end(&mut out)
            .unwrap();
        out
    }

    /// A trace file around `content`, compressed afresh: what someone who altered a trace
    /// and recompressed it would write.
    fn recompressed(content: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&[0, 0]);
        let mut z = ZlibEncoder::new(out, Compression::fast());
        z.write_all(content).unwrap();
        z.finish().unwrap()
    }

    /// A trace made of these records, each with a correct checksum.
    fn raw_trace(records: &[(u8, Vec<u8>)]) -> Vec<u8> {
        let mut hasher = blake3::Hasher::new();
        let mut content = Vec::new();
        for (kind, payload) in records {
            let mut head = [*kind, 0, 0, 0, 0];
            head[1..].copy_from_slice(&(payload.len() as u32).to_le_bytes());
            let check = chain(&mut hasher, &head, payload);
            content.extend_from_slice(&head);
            content.extend_from_slice(payload);
            content.extend_from_slice(&check);
        }
        recompressed(&content)
    }

    #[test]
    fn altered_and_recompressed_content_is_caught_by_the_checksum() {
        let (h, frames) = synthetic(6, 100);
        let plain = content(&encode(&h, &frames));
        // A byte in the middle (a frame), then one in the header.
        for at in [plain.len() / 2, 20] {
            let mut altered = plain.clone();
            altered[at] ^= 0x10;
            let bytes = recompressed(&altered);
            let (t, e) = match decode(&bytes) {
                Ok(mut t) => {
                    let e = t.damage.take().expect("an altered trace is damaged");
                    (Some(t), e)
                }
                Err(e) => (None, e),
            };
            let msg = e.to_string();
            assert!(matches!(e, TraceError::Checksum { .. }), "{msg}");
            assert!(
                msg.starts_with("trace mem.trace: content checksum mismatch in the "),
                "{msg}"
            );
            if let Some(t) = t {
                // Only the frames before the altered one come back, and they are intact.
                assert!(t.frames.len() < frames.len() && !t.frames.is_empty());
                assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
                let last = t.frames.last().unwrap().tick;
                assert!(
                    msg.contains(&format!("frame record after tick {last}")),
                    "{msg}"
                );
            } else {
                assert!(
                    msg.contains("header record before the first frame"),
                    "{msg}"
                );
            }
        }
    }

    #[test]
    fn version_1_traces_are_refused_by_name() {
        let (h, frames) = synthetic(2, 2);
        let mut bytes = encode(&h, &frames);
        bytes[8..10].copy_from_slice(&1u16.to_le_bytes());
        let e = decode(&bytes).unwrap_err();
        assert!(matches!(e, TraceError::Version { found: 1, .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("mem.trace")
                && msg.contains("format version 1")
                && msg.contains("re-record"),
            "{msg}"
        );
    }

    /// A header claiming a billion robots is refused before anything is allocated for them
    /// (34 GB).
    #[test]
    fn a_header_over_the_robot_limit_is_refused() {
        let mut h = header(1);
        h.robots = 1_000_000_000;
        let bytes = raw_trace(&[(KIND_HEADER, serde_json::to_vec(&h).unwrap())]);
        let msg = decode(&bytes).unwrap_err().to_string();
        assert!(
            msg.contains("mem.trace")
                && msg.contains("claims 1000000000 robots")
                && msg.contains(&format!("limit of {MAX_ROBOTS}")),
            "{msg}"
        );
        // The writer refuses it too, before allocating.
        let e = TraceWriter::new(Vec::new(), "mem", &h).err().unwrap();
        assert!(e.to_string().contains("exceed the limit"), "{e}");
    }

    /// A header within the limit but a file that cannot hold its robots: nothing is allocated
    /// for them, and the short frame is reported.
    #[test]
    fn a_header_the_file_cannot_back_allocates_nothing() {
        let h = header(MAX_ROBOTS);
        let mut frame = 5u64.to_le_bytes().to_vec();
        frame.extend_from_slice(&[0; 100]);
        let bytes = raw_trace(&[
            (KIND_HEADER, serde_json::to_vec(&h).unwrap()),
            (KIND_FRAME, frame),
        ]);
        let reader = TraceReader::new(&bytes[..], "mem.trace").unwrap();
        assert!(reader.previous.is_empty());
        let t = Trace::read_all(reader);
        let msg = t.damage.unwrap().to_string();
        assert!(msg.contains("too short for the robots"), "{msg}");
        // A record that claims more bytes than the file holds gets only what arrives.
        let mut head = vec![KIND_FRAME];
        head.extend_from_slice(&(MAX_TRACE_FRAME_BYTES).to_le_bytes());
        let payload = read_payload(&mut &[7u8; 10][..], MAX_TRACE_FRAME_BYTES as usize).unwrap();
        assert_eq!(payload.len(), 10);
        assert!(payload.capacity() <= 64 << 10);
    }

    #[test]
    fn a_trace_too_large_for_memory_gives_its_first_frames() {
        let (h, frames) = synthetic(10, 30);
        let bytes = encode(&h, &frames);
        // Each frame holds 10 robots, 5 target flags and a few links.
        let t = Trace::read_at_most(TraceReader::new(&bytes[..], "mem.trace").unwrap(), 100);
        assert!(
            !t.frames.is_empty() && t.frames.len() < 8,
            "{}",
            t.frames.len()
        );
        assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
        let msg = t.damage.unwrap().to_string();
        let last = t.frames.last().unwrap().tick;
        assert!(
            msg.contains("mem.trace: too large to read whole")
                && msg.contains(&format!("after tick {last}"))
                && msg.contains("MAX_TRACE_ENTRIES"),
            "{msg}"
        );
    }

    mod fuzz {
        use super::*;
        use proptest::prelude::*;

        fn small_trace() -> (Vec<TraceFrame>, Vec<u8>) {
            static TRACE: std::sync::OnceLock<(Vec<TraceFrame>, Vec<u8>)> =
                std::sync::OnceLock::new();
            TRACE
                .get_or_init(|| {
                    let (h, frames) = synthetic(4, 12);
                    let bytes = encode(&h, &frames);
                    (frames, bytes)
                })
                .clone()
        }

        /// Whatever a reader gives back is a prefix of what was written.
        fn only_a_prefix(bytes: &[u8], frames: &[TraceFrame]) {
            if let Ok(t) = decode(bytes) {
                assert!(t.frames.len() <= frames.len());
                assert_eq!(&frames[..t.frames.len()], &t.frames[..]);
                if t.damage.is_none() {
                    assert_eq!(t.frames.len(), frames.len());
                }
            }
        }

        #[derive(Clone, Debug)]
        enum Edit {
            Flip(usize, u8),
            Insert(usize, u8),
            Delete(usize),
            Cut(usize),
        }

        fn edit() -> impl Strategy<Value = Edit> {
            prop_oneof![
                (any::<usize>(), 1u8..).prop_map(|(i, x)| Edit::Flip(i, x)),
                (any::<usize>(), any::<u8>()).prop_map(|(i, x)| Edit::Insert(i, x)),
                any::<usize>().prop_map(Edit::Delete),
                any::<usize>().prop_map(Edit::Cut),
            ]
        }

        fn apply(bytes: &mut Vec<u8>, edits: &[Edit]) {
            for e in edits {
                if bytes.is_empty() {
                    return;
                }
                match *e {
                    Edit::Flip(i, x) => {
                        let i = i % bytes.len();
                        bytes[i] ^= x;
                    }
                    Edit::Insert(i, x) => bytes.insert(i % (bytes.len() + 1), x),
                    Edit::Delete(i) => {
                        bytes.remove(i % bytes.len());
                    }
                    Edit::Cut(i) => bytes.truncate(i % bytes.len()),
                }
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(256))]

            #[test]
            fn arbitrary_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..512),
                                           with_prefix in any::<bool>()) {
                if with_prefix {
                    let mut b = MAGIC.to_vec();
                    b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
                    b.extend_from_slice(&[0, 0]);
                    b.append(&mut bytes);
                    bytes = b;
                }
                let _ = decode(&bytes);
            }

            #[test]
            fn arbitrary_content_never_panics(content in proptest::collection::vec(any::<u8>(), 0..512)) {
                let _ = decode(&recompressed(&content));
            }

            /// Edits of the compressed file: zlib or the checksums catch them, and nothing
            /// altered is ever given back.
            #[test]
            fn edited_files_give_back_only_what_was_written(edits in proptest::collection::vec(edit(), 1..4)) {
                let (frames, mut bytes) = small_trace();
                let keep = bytes[..12].to_vec();
                apply(&mut bytes, &edits);
                only_a_prefix(&bytes, &frames);
                // The same edits past the prefix, so that they reach the compressed data.
                let mut tail = small_trace().1[12..].to_vec();
                apply(&mut tail, &edits);
                let mut b = keep;
                b.extend_from_slice(&tail);
                only_a_prefix(&b, &frames);
            }

            /// Edits of the decompressed content, recompressed: only the checksums stand
            /// between them and the reader.
            #[test]
            fn edited_content_gives_back_only_what_was_written(edits in proptest::collection::vec(edit(), 1..4)) {
                let (frames, bytes) = small_trace();
                let mut plain = content(&bytes);
                apply(&mut plain, &edits);
                only_a_prefix(&recompressed(&plain), &frames);
            }
        }
    }

    #[test]
    fn frame_at_picks_the_last_frame_not_after() {
        let (h, mut frames) = synthetic(2, 30);
        frames.retain(|f| f.tick % 10 == 0);
        let t = decode(&encode(&h, &frames)).unwrap();
        assert_eq!(t.frame_at(10).unwrap().tick, 10);
        assert_eq!(t.frame_at(19).unwrap().tick, 10);
        assert_eq!(t.frame_at(99).unwrap().tick, 30);
    }
}
