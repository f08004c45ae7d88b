//! A whole trace read into memory, as the snapshot and replay commands use it.

use std::io::Read;
use std::path::Path;

use super::{TraceEnd, TraceError, TraceFrame, TraceHeader, TraceReader};
use crate::sim::limits::MAX_TRACE_ENTRIES;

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

    pub(super) fn read_at_most<R: Read>(mut reader: TraceReader<R>, limit: u64) -> Trace {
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
