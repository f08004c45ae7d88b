//! What the world server tells the launcher that started it: one [`WorldEvent`] per line of
//! JSON on its standard output (`world --events`), because only the world knows the metrics
//! and the result. The launcher reads them back with [`WorldEvent::read`].

use std::io::{BufRead, Write};

use serde::{Deserialize, Serialize};

use super::progress::ProgressEvent;
use crate::run::latency::LatencySummary;
use crate::run::result::RunResult;

/// Longest event line the launcher reads, in bytes. The largest event is a latency summary,
/// about 1 KB per agent: 64 MiB holds the summary of every robot a scenario may have
/// (`MAX_ROBOTS`) many times over.
pub const MAX_EVENT_BYTES: usize = 64 << 20;

/// The world's request to the launcher: start a new agent for `robot`, whose old one was
/// killed at `tick` (fault injection with respawn).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RespawnRequest {
    pub robot: u32,
    pub tick: u64,
}

/// One line of the world's standard output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldEvent {
    /// Every service of the run exists: agents may start now (QoS given when an agent opens a
    /// service is only a minimum, so the world's must be in place first).
    Ready { pid: u32 },
    /// Every agent joined and the lockstep starts. An agent that exits before this stops the
    /// run (no agent would take its robot, and the world would wait out its join timeout);
    /// after it, the world reports the exit as the robot's fault.
    Running,
    /// Once a second while the run goes.
    Progress(ProgressEvent),
    /// Start a new agent for a robot, now.
    Respawn(RespawnRequest),
    /// The latency summary, when the spec asks for it: before the result, since the launcher
    /// stops reading at the result.
    Latency(Box<LatencySummary>),
    /// The run's result, last.
    Result(Box<RunResult>),
}

impl WorldEvent {
    /// Writes the event as one line on stdout and flushes: the launcher reads line by line.
    pub fn emit(&self) {
        let mut out = std::io::stdout().lock();
        match serde_json::to_string(self) {
            Ok(line) => {
                let _ = writeln!(out, "{line}");
                let _ = out.flush();
            }
            Err(e) => tracing::error!("cannot write an event: {e}"),
        }
    }

    /// The next event from `input`: `Ok(None)` at the end of the input, an error naming the
    /// problem for a line that is not an event or is longer than [`MAX_EVENT_BYTES`].
    pub fn read<R: BufRead>(input: &mut R) -> Result<Option<WorldEvent>, String> {
        let mut line = Vec::new();
        let read = <&mut _ as std::io::Read>::take(input, MAX_EVENT_BYTES as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|e| format!("cannot read the world's events: {e}"))?;
        if read == 0 {
            return Ok(None);
        }
        if line.len() > MAX_EVENT_BYTES {
            return Err(format!(
                "an event line of the world is longer than {MAX_EVENT_BYTES} bytes \
                 (world::server::events::MAX_EVENT_BYTES)"
            ));
        }
        serde_json::from_slice(&line).map(Some).map_err(|e| {
            let shown = String::from_utf8_lossy(&line[..line.len().min(200)]).into_owned();
            format!("not an event of the world ({e}): {}", shown.trim_end())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_read_back_one_per_line() {
        let events = [
            WorldEvent::Ready { pid: 7 },
            WorldEvent::Running,
            WorldEvent::Respawn(RespawnRequest { robot: 3, tick: 40 }),
            WorldEvent::Progress(ProgressEvent {
                tick: 10,
                ticks_per_s: 1234.5,
                failed_robots: 0,
                figures: vec![("targets_occupied".into(), 1.0), ("targets".into(), 5.0)],
            }),
        ];
        let mut text = String::new();
        for e in &events {
            text += &serde_json::to_string(e).unwrap();
            text.push('\n');
        }
        text += "ready 12\n";
        let mut input = text.as_bytes();
        for e in &events {
            assert_eq!(WorldEvent::read(&mut input).unwrap().as_ref(), Some(e));
        }
        let e = WorldEvent::read(&mut input).unwrap_err();
        assert!(
            e.contains("not an event of the world") && e.contains("ready 12"),
            "{e}"
        );
        assert_eq!(WorldEvent::read(&mut input).unwrap(), None);
    }
}
