//! Writing a trace.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use flate2::Compression;
use flate2::write::ZlibEncoder;
use zerocopy::IntoBytes;
use zerocopy::little_endian::{U16, U32, U64};

use super::blocks::{EndHead, FrameMetrics, LinkBlock, ROBOT_BLOCK, RobotBlock, tick_or_none};
use super::records::{KIND_END, KIND_FRAME, KIND_HEADER, chain};
use super::{FLUSH_EVERY, FORMAT_VERSION, MAGIC, TraceError, TraceFrame, TraceHeader};
use crate::sim::limits::MAX_ROBOTS;

/// Writes a trace to any byte sink. Most callers want [`TraceRecorder`], which feeds it from a
/// running world.
pub struct TraceWriter<W: Write> {
    pub(super) out: ZlibEncoder<W>,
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
            buf.extend_from_slice(RobotBlock::of(r).as_bytes());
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
