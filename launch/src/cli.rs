//! Command-line arguments shared by every subcommand.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use world::{FailureMode, Scenario, session::StopAt};

#[derive(Parser)]
#[command(
    name = "launch",
    version,
    about = "Chain-formation experiments: runs, faults, latency, batches"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run one experiment.
    Run(crate::run::RunArgs),
    /// Many chaos runs back to back: counts kills, world hangs, crashes and leaked files.
    Soak(crate::soak::SoakArgs),
    /// Draw one tick of a trace (`run --trace`) as an SVG picture.
    Snapshot(crate::trace_cmd::SnapshotArgs),
    /// Turn a trace into one self-contained HTML page that plays the run.
    Replay(crate::trace_cmd::ReplayArgs),
    /// Run many seeds (optionally sweeping a parameter) into a folder; resumable.
    Batch(crate::batch::BatchArgs),
    /// Statistics, plots and report.md for a batch folder.
    Report(crate::report::ReportArgs),
    /// Ticks per second in process, distributed, and at the IPC floor (null controllers).
    Bench(crate::shm::bench::BenchArgs),
    /// Compare the world's sensors with ARGoS's golden readings (argos-golden/*.json).
    Conformance(crate::conformance::ConformanceArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Variant {
    /// The reference code's behaviour, which produced the study's numbers.
    Reference,
    /// The report's own wording: steering on edges, short-range scanner readings as such,
    /// the flag relayed only when set, and the scanner at 2 pi rad/s.
    Report,
}

impl Variant {
    pub fn name(self) -> &'static str {
        match self {
            Variant::Reference => "reference",
            Variant::Report => "report",
        }
    }
}

/// What is simulated: the scenario, its overrides and the seed.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the study's arena when omitted.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Override a scenario value, e.g. `--set rab.range=1.2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Number of robots (same as `--set robots.count=N`).
    #[arg(long, alias = "agents")]
    pub robots: Option<u32>,
    /// Behaviour variant.
    #[arg(long, value_enum, default_value_t = Variant::Reference)]
    pub variant: Variant,
    /// Tick limit.
    #[arg(long, default_value_t = 60_000)]
    pub max_ticks: u64,
    /// When a run ends besides the tick limit.
    #[arg(long, value_enum, default_value_t = Until::Completion)]
    pub until: Until,
    /// What a failed robot's body becomes.
    #[arg(long, value_enum, default_value_t = OnFailure::Inert)]
    pub on_failure: OnFailure,
    /// Threads the world senses a tick on (0: one per CPU). The run is the same bit for bit
    /// whatever the count. One is the default: on the 2-core virtual machine handing work to a
    /// second thread cost more than it saved (docs/latency.md), and on one thread a
    /// distributed world sends each group of frames as soon as it has sensed it.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub world_threads: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Until {
    Completion,
    Connected,
    Never,
}

impl From<Until> for StopAt {
    fn from(u: Until) -> StopAt {
        match u {
            Until::Completion => StopAt::Completion,
            Until::Connected => StopAt::Connected,
            Until::Never => StopAt::Never,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnFailure {
    Inert,
    Remove,
}

impl From<OnFailure> for FailureMode {
    fn from(o: OnFailure) -> FailureMode {
        match o {
            OnFailure::Inert => FailureMode::Inert,
            OnFailure::Remove => FailureMode::Remove,
        }
    }
}

impl ScenarioArgs {
    /// The world's sensing threads: `--world-threads`, or one per CPU.
    pub fn world_threads(&self) -> usize {
        match self.world_threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    /// A world for these arguments, sensing on [`ScenarioArgs::world_threads`] threads.
    pub fn world(
        &self,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<world::World, world::sim::WorldError> {
        let mut world = world::World::new(scenario, seed)?;
        world.set_threads(self.world_threads())?;
        Ok(world)
    }

    /// How a run of these arguments ends, for `session::run`.
    pub fn session_config(&self, seed: u64) -> world::session::SessionConfig {
        world::session::SessionConfig {
            seed,
            max_ticks: self.max_ticks,
            until: self.until.into(),
            failure_mode: self.on_failure.into(),
        }
    }

    /// The scenario with every override applied, the variant's included.
    pub fn scenario(&self) -> Result<Scenario, world::scenario::ScenarioError> {
        let mut overrides = Vec::new();
        if self.variant == Variant::Report {
            overrides.extend(
                [
                    "controller.variant.steer_on_edges=true",
                    "controller.variant.short_range_fixed=true",
                    "controller.variant.flag_relay_fixed=true",
                    "scanner.mode=\"rad_per_s\"",
                ]
                .map(String::from),
            );
        }
        if let Some(n) = self.robots {
            overrides.push(format!("robots.count={n}"));
        }
        overrides.extend(self.overrides.iter().cloned());
        Scenario::load_or_default(self.scenario.as_deref(), &overrides)
    }
}
