//! The flags every run command takes: what is simulated (`--scenario`, `--set`, `--robots`,
//! `--variant`) and by which rules it runs (`--max-ticks`, `--until`, `--on-failure`,
//! `--world-threads`), turned into a run spec.

use std::path::PathBuf;

use clap::Args;
use world::run::session::StopRule;
use world::run::spec::DEFAULT_MAX_TICKS;
use world::run::{RunSpec, Variant};
use world::sim::scenario::ScenarioError;
use world::{FailureMode, Scenario};

/// What is simulated, and by which rules.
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
    /// Tick limit (1 or more).
    #[arg(long, default_value_t = DEFAULT_MAX_TICKS, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_ticks: u64,
    /// When a run ends besides the tick limit.
    #[arg(long, value_enum, default_value_t = StopRule::Completion)]
    pub until: StopRule,
    /// What a failed robot's body becomes.
    #[arg(long, value_enum, default_value_t = FailureMode::Inert)]
    pub on_failure: FailureMode,
    /// Threads the world senses a tick on (0: one per CPU; at most 64, `World::MAX_THREADS`).
    /// The run is the same bit for bit whatever the count. One is the default: on the 2-core
    /// virtual machine handing work to a second thread cost more than it saved
    /// (docs/latency.md), and on one thread a distributed world sends each group of frames as
    /// soon as it has sensed it.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new()
              .range(0..=world::World::MAX_THREADS as u64))]
    pub world_threads: usize,
}

impl ScenarioArgs {
    /// The scenario with every override applied, the variant's first.
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        let mut overrides: Vec<String> = self
            .variant
            .overrides()
            .iter()
            .map(|o| o.to_string())
            .collect();
        if let Some(n) = self.robots {
            overrides.push(format!("robots.count={n}"));
        }
        overrides.extend(self.overrides.iter().cloned());
        let scenario = Scenario::load_or_default(self.scenario.as_deref(), &overrides)?;
        if let Some(lua) = &scenario.lua {
            return Err(ScenarioError {
                origin: self
                    .scenario
                    .as_ref()
                    .map_or_else(|| "(default)".to_string(), |p| p.display().to_string()),
                field: "lua".into(),
                problem: format!(
                    "names the script {}, but launch cannot run Lua controllers yet \
                     (docs/controllers.md): remove the [lua] table to run the chain controller",
                    lua.script
                ),
            });
        }
        Ok(scenario)
    }

    /// The spec of a run of these flags with `seed`: no fault, no trace, no latency, the
    /// agents' defaults.
    pub fn spec(&self, seed: u64) -> Result<RunSpec, ScenarioError> {
        Ok(self.spec_of(self.scenario()?, seed))
    }

    /// [`ScenarioArgs::spec`] of a scenario resolved elsewhere (the bench's scaled arenas):
    /// these flags give the rules and the variant's name only.
    pub fn spec_of(&self, scenario: Scenario, seed: u64) -> RunSpec {
        RunSpec {
            variant: self.variant,
            max_ticks: self.max_ticks,
            stop: self.until,
            on_failure: self.on_failure,
            world_threads: self.world_threads,
            ..RunSpec::new(scenario, seed)
        }
    }
}
