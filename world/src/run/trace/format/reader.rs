//! Reading a trace frame by frame.

use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

use flate2::read::ZlibDecoder;
use zerocopy::FromBytes;
use zerocopy::little_endian::{U32, U64};

use super::blocks::{EndHead, FrameMetrics, LinkBlock, ROBOT_BLOCK, RobotBlock, none_or_tick};
use super::records::{KIND_END, KIND_FRAME, KIND_HEADER, read_full, read_record};
use super::{FORMAT_VERSION, MAGIC, TraceEnd, TraceError, TraceFrame, TraceHeader};
use crate::sim::limits::{MAX_ROBOTS, MAX_TRACE_FRAME_BYTES, MAX_TRACE_HEADER_BYTES};

/// Reads a trace frame by frame.
pub struct TraceReader<R: Read> {
    input: ZlibDecoder<R>,
    pub(super) path: String,
    pub(super) header: TraceHeader,
    /// The previous frame's robot blocks; empty until the first frame has arrived.
    pub(super) previous: Vec<u8>,
    last_tick: Option<u64>,
    frames: u64,
    pub(super) end: Option<TraceEnd>,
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
            let robot = b
                .record()
                .ok_or_else(|| bad(self, &format!("robot {} has contradictory flags", i + 1)))?;
            robots.push(robot);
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
