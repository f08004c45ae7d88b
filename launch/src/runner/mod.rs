//! The one runner: executes a [`RunSpec`] in this process or as a world server with one agent
//! process per robot. `launch run`, `batch`, `soak` and `bench` all run their experiments
//! through [`run`], so that a spec means the same whichever command built it.

pub mod distributed;
pub mod inproc;

use std::error::Error;
use std::sync::atomic::AtomicBool;

use clap::ValueEnum;
use world::run::RunSpec;
use world::run::latency::LatencySummary;
use world::run::session::RunResult;

/// Where a run's controllers run (`--transport`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportKind {
    /// Every controller in this process (the oracle).
    Inproc,
    /// A world server and one robot-agent process per robot over iceoryx2 shared memory.
    Shm,
}

/// How a spec is executed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Exec {
    /// The world and every controller in this process.
    InProcess,
    /// A world server and one agent process per robot.
    Distributed {
        /// Names every service and file of the run (a fresh one when `None`).
        run_id: Option<String>,
        /// The world's progress line on stderr, once a second.
        progress: bool,
    },
}

impl Exec {
    /// `transport` with the distributed run's defaults: a fresh run id, no progress line.
    pub fn quiet(transport: TransportKind) -> Exec {
        match transport {
            TransportKind::Inproc => Exec::InProcess,
            TransportKind::Shm => Exec::Distributed {
                run_id: None,
                progress: false,
            },
        }
    }
}

/// What a run gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub result: RunResult,
    /// When the spec asks for latencies.
    pub latency: Option<LatencySummary>,
}

/// Runs `spec` as `exec` says. `stop` (set by a signal handler) stops it in order after the
/// current tick, with every figure computed so far (`interrupted` in the result).
pub fn run(spec: &RunSpec, exec: &Exec, stop: &AtomicBool) -> Result<Outcome, Box<dyn Error>> {
    match exec {
        Exec::InProcess => inproc::run(spec, stop),
        Exec::Distributed { run_id, progress } => {
            distributed::run(spec, run_id.as_deref(), *progress, stop)
        }
    }
}
