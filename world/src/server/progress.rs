//! Progress of a running world, once a second: as a human line on stderr when the world was
//! started by hand, or as a [`WorldEvent::Progress`] on stdout for the launcher, which shows it.
//!
//! The world reports progress because only it knows the experiment's figures (its per-tick
//! row, [`crate::experiment::LoopFunctions::row`]); the launcher's line is a rendering of
//! these events.

use std::time::{Duration, Instant};

use protocol::SensorFrame;
use serde::{Deserialize, Serialize};

use super::events::WorldEvent;
use crate::World;
use crate::experiment::LoopFunctions;
use crate::run::session::Observer;

/// One progress report. Key names are read by the launcher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgressEvent {
    pub tick: u64,
    pub ticks_per_s: f64,
    pub failed_robots: u32,
    /// The experiment's row at this tick, column by column (none for an experiment that
    /// measures nothing).
    pub figures: Vec<(String, f64)>,
}

impl ProgressEvent {
    pub fn line(&self) -> String {
        let mut line = format!("tick {:>6}  {:>6.0} ticks/s", self.tick, self.ticks_per_s);
        for (column, value) in &self.figures {
            line += &format!("  {column} {value}");
        }
        if self.failed_robots > 0 {
            line += &format!("  failed {}", self.failed_robots);
        }
        line
    }
}

/// Where progress goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sink {
    /// [`WorldEvent::Progress`] lines on stdout, for the launcher.
    Events,
    /// Human lines on stderr.
    Stderr,
    Off,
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
        let experiment = world.experiment();
        let figures = experiment
            .columns()
            .iter()
            .map(|c| c.to_string())
            .zip(experiment.row(world.bodies()))
            .collect();
        let event = ProgressEvent {
            tick: world.tick(),
            ticks_per_s: (world.tick() - self.last_tick) as f64 / elapsed.as_secs_f64(),
            failed_robots: world.bodies().iter().filter(|b| !b.is_alive()).count() as u32,
            figures,
        };
        self.last = Instant::now();
        self.last_tick = world.tick();
        match self.sink {
            Sink::Events => WorldEvent::Progress(event).emit(),
            Sink::Stderr => eprintln!("{}", event.line()),
            Sink::Off => {}
        }
    }
}
