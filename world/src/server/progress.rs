//! Progress of a running world, once a second: as a human line on stderr when the world was
//! started by hand, or as an event line on stdout for the launcher, which shows it.
//!
//! The world reports progress because only it knows the metrics; the launcher's line is a
//! rendering of these events.

use std::io::Write;
use std::time::{Duration, Instant};

use protocol::SensorFrame;
use serde::{Deserialize, Serialize};

use crate::World;
use crate::run::session::Observer;

/// One progress report. Key names are read by the launcher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgressEvent {
    pub tick: u64,
    pub ticks_per_s: f64,
    pub targets_occupied: u32,
    pub targets: u32,
    pub robots_in_chain: u32,
    pub failed_robots: u32,
}

impl ProgressEvent {
    pub fn line(&self) -> String {
        format!(
            "tick {:>6}  {:>6.0} ticks/s  targets {}/{}  robots in chain {}{}",
            self.tick,
            self.ticks_per_s,
            self.targets_occupied,
            self.targets,
            self.robots_in_chain,
            if self.failed_robots > 0 {
                format!("  failed {}", self.failed_robots)
            } else {
                String::new()
            }
        )
    }
}

/// Where events go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sink {
    /// `progress {json}` lines on stdout, for the launcher.
    Events,
    /// Human lines on stderr.
    Stderr,
    Off,
}

/// Writes `kind {json}` on stdout and flushes: the launcher reads stdout line by line.
pub fn emit<T: Serialize>(kind: &str, value: &T) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{kind} {}",
        serde_json::to_string(value).unwrap_or_else(|_| "null".into())
    );
    let _ = out.flush();
}

pub struct Progress {
    sink: Sink,
    every: Duration,
    last: Instant,
    last_tick: u64,
}

impl Progress {
    pub fn new(sink: Sink) -> Progress {
        Progress {
            sink,
            every: Duration::from_secs(1),
            last: Instant::now(),
            last_tick: 0,
        }
    }
}

impl Observer for Progress {
    fn on_tick(&mut self, world: &World, _frames: &[SensorFrame]) {
        if self.sink == Sink::Off {
            return;
        }
        let elapsed = self.last.elapsed();
        if elapsed < self.every {
            return;
        }
        let m = world.metrics();
        let event = ProgressEvent {
            tick: world.tick(),
            ticks_per_s: (world.tick() - self.last_tick) as f64 / elapsed.as_secs_f64(),
            targets_occupied: m.targets_occupied.iter().filter(|&&o| o).count() as u32,
            targets: m.targets_occupied.len() as u32,
            robots_in_chain: m.robots_in_chain,
            failed_robots: world.bodies().iter().filter(|b| !b.is_alive()).count() as u32,
        };
        self.last = Instant::now();
        self.last_tick = world.tick();
        match self.sink {
            Sink::Events => emit("progress", &event),
            Sink::Stderr => eprintln!("{}", event.line()),
            Sink::Off => {}
        }
    }
}
