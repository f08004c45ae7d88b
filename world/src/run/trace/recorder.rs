//! Recording a run as it goes: the trace [`super::format`] written by an [`Observer`] of the
//! session, so that the world server of a distributed run records exactly what an in-process
//! run does, and recording never changes a digest.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use protocol::SensorFrame;
use serde::{Deserialize, Serialize};

use super::format::{LINKS_RULE, TraceError, TraceFrame, TraceHeader, TraceWriter};
use crate::run::result::RunResult;
use crate::run::session::{self, Observer, SessionConfig, SessionError};
use crate::run::transport::Transport;
use crate::sim::World;

/// What the command line asks for: `--trace FILE --trace-every K`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceOptions {
    pub path: PathBuf,
    /// Record every `every`-th tick (at least 1; 1 when left out).
    #[serde(default = "every_tick")]
    pub every: u64,
}

fn every_tick() -> u64 {
    1
}

impl TraceOptions {
    pub fn new(path: impl Into<PathBuf>, every: u64) -> TraceOptions {
        TraceOptions {
            path: path.into(),
            every: every.max(1),
        }
    }

    /// The one line a runner needs: creates the file, writes the header and the placement
    /// (tick 0). Pass the recorder to `session::run` as its observer (or inside a [`Tee`]),
    /// then call [`TraceRecorder::finish`] with the world once the run returns.
    pub fn start(
        &self,
        world: &World,
        config: &SessionConfig,
        transport: &str,
    ) -> Result<TraceRecorder, TraceError> {
        TraceRecorder::create(&self.path, world, self.every, config, transport)
    }
}

/// Records a run as it goes. It only reads the world, so recording never changes a digest.
///
/// Write errors cannot stop the run (an observer returns nothing): the first one is kept,
/// recording stops, and [`TraceRecorder::finish`] returns it.
pub struct TraceRecorder {
    writer: Option<TraceWriter<BufWriter<File>>>,
    every: u64,
    error: Option<TraceError>,
}

/// What a finished recording wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceSummary {
    pub path: PathBuf,
    pub frames: u64,
    pub final_tick: u64,
    pub bytes: u64,
}

impl TraceRecorder {
    pub fn create(
        path: &Path,
        world: &World,
        every: u64,
        config: &SessionConfig,
        transport: &str,
    ) -> Result<TraceRecorder, TraceError> {
        let every = every.max(1);
        let header = header_for(world, every, config, transport);
        let mut writer = TraceWriter::create(path, &header)?;
        writer.write_frame(&TraceFrame::from_world(world))?;
        Ok(TraceRecorder {
            writer: Some(writer),
            every,
            error: None,
        })
    }

    fn record(&mut self, world: &World) {
        if self.error.is_some() {
            return;
        }
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        if w.last_tick().is_some_and(|t| t >= world.tick()) {
            return;
        }
        if let Err(e) = w.write_frame(&TraceFrame::from_world(world)) {
            self.error = Some(e);
        }
    }

    /// Records the final tick if thinning skipped it, writes the end record (with the run's
    /// digest) and closes the file.
    pub fn finish(mut self, world: &World) -> Result<TraceSummary, TraceError> {
        self.record(world);
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let w = self.writer.take().expect("finish is called once");
        let frames = w.frames();
        let final_tick = w.last_tick().unwrap_or(0);
        let path = PathBuf::from(w.path());
        let sink = w.finish(&world.digest_hex())?;
        let file = sink.into_inner().map_err(|e| TraceError::Io {
            path: path.display().to_string(),
            source: e.into_error(),
        })?;
        let bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
        Ok(TraceSummary {
            path,
            frames,
            final_tick,
            bytes,
        })
    }
}

impl Observer for TraceRecorder {
    fn on_tick(&mut self, world: &World, _frames: &[SensorFrame]) {
        if world.tick().is_multiple_of(self.every) {
            self.record(world);
        }
    }
}

/// A run that fails either as a run or as a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordedRunError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Trace(#[from] TraceError),
}

/// [`session::run`], recording a trace when `trace` is given: what a runner calls instead of
/// `session::run` so that `--trace` needs no further code. `observer` still sees every tick.
/// A trace that cannot be created fails the run before its first tick; one that fails later
/// fails it after the last (the run itself is never disturbed).
pub fn run_session(
    trace: Option<&TraceOptions>,
    world: &mut World,
    transport: &mut dyn Transport,
    config: &SessionConfig,
    observer: &mut dyn Observer,
    stop: &AtomicBool,
) -> Result<RunResult, RecordedRunError> {
    let Some(options) = trace else {
        return Ok(session::run(world, transport, config, observer, stop)?);
    };
    let mut recorder = options.start(world, config, transport.name())?;
    let result = session::run(
        world,
        transport,
        config,
        &mut Tee(&mut recorder, observer),
        stop,
    )?;
    let summary = recorder.finish(world)?;
    tracing::info!(
        path = %summary.path.display(),
        frames = summary.frames,
        bytes = summary.bytes,
        "trace written"
    );
    Ok(result)
}

/// Two observers as one, e.g. a progress line and a recorder.
pub struct Tee<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Tee<'_> {
    fn on_tick(&mut self, world: &World, frames: &[SensorFrame]) {
        self.0.on_tick(world, frames);
        self.1.on_tick(world, frames);
    }
}

pub fn header_for(
    world: &World,
    every: u64,
    config: &SessionConfig,
    transport: &str,
) -> TraceHeader {
    TraceHeader {
        chainsim_version: env!("CARGO_PKG_VERSION").to_string(),
        protocol_version: protocol::PROTOCOL_VERSION,
        scenario_name: world.scenario().name.clone(),
        scenario_toml: world.scenario().to_toml_string(),
        seed: config.seed,
        robots: world.robot_count() as u32,
        trace_every: every.max(1),
        variant: config.variant.name().to_string(),
        transport: transport.to_string(),
        links_rule: LINKS_RULE.to_string(),
    }
}
