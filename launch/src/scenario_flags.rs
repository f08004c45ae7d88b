//! The flags every run command takes: what is simulated (`--scenario`, `--argos`, `--set`,
//! `--robots`, `--density`, `--variant`), what controls the robots (`--lua`, or the scenario's `[lua]`
//! table, else the chain controller) and by which rules it runs (`--max-ticks`, `--until`,
//! `--on-failure`, `--world-threads`), turned into a run spec.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, ValueEnum};
use protocol::agent::{ControllerKind, LuaEngine};
use serde::Serialize;
use world::run::session::StopRule;
use world::run::spec::DEFAULT_MAX_TICKS;
use world::run::{AgentKind, RunSpec, Variant};
use world::sim::scenario::{LuaSpec, ScenarioError};
use world::{FailureMode, Scenario};

/// What is simulated, and by which rules.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the study's arena when omitted.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// An ARGoS experiment file (.argos), read as `launch import-argos` reads it
    /// (docs/argos.md): arena, boxes, robots and Lua scripts from the file, its
    /// `random_seed` and `length` unless `--seed` and `--max-ticks` are given; for the chain
    /// study, what its C++ loop functions did (floor, targets, nest) from `--scenario` (the
    /// study's arena by default).
    #[arg(long, value_name = "FILE")]
    pub argos: Option<PathBuf>,
    /// With `--argos`: the experiment, which ARGoS's C++ loop functions measured (`chain` or
    /// `none`). Default: `chain` for the study's loop functions (label `landmarks`), else
    /// `none`.
    #[arg(long, value_name = "NAME", requires = "argos", value_parser = crate::argos::experiment_name)]
    pub experiment: Option<world::experiment::ExperimentKind>,
    /// Run this ARGoS Lua controller script as every robot's controller (docs/controllers.md).
    /// The current folder is ARGoS's working folder: the script's `dofile` and `require`
    /// resolve against it. Sets the scenario's `[lua]` table, so `--set lua.id_prefix=rescuer`
    /// and `--set lua.params.NAME=VALUE` apply.
    #[arg(long, value_name = "SCRIPT")]
    pub lua: Option<PathBuf>,
    /// The Lua interpreter of the script: `lua53`, ARGoS's; or `luajit`, in agent processes
    /// only (`--transport shm`), from the `robot-agent-luajit` program, which `cargo run`
    /// builds on first use (docs/controllers.md). Same as `--set lua.engine=luajit`.
    #[arg(long, value_enum, value_name = "ENGINE")]
    pub lua_engine: Option<LuaEngine>,
    /// Override a scenario value, e.g. `--set rab.range=1.2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Number of robots (same as `--set robots.count=N`, which `--density` does not scale).
    #[arg(long, alias = "agents")]
    pub robots: Option<u32>,
    /// How the arena grows with `--robots N`: `constant` keeps the scenario's robots per
    /// square metre, scaling arena, walls, boxes, floor, nest, targets and placement region by
    /// sqrt(N / robots.count) above the scenario's own count; `study` keeps the scenario's
    /// arena for every count. `launch run` and `launch batch` default to `study`, `launch
    /// bench` to `constant`.
    #[arg(long, value_enum, value_name = "DENSITY")]
    pub density: Option<Density>,
    /// Behaviour variant.
    #[arg(long, value_enum, default_value_t = Variant::Reference)]
    pub variant: Variant,
    /// Tick limit (1 or more); default 60000, or an ARGoS file's `length` (`--argos`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_ticks: Option<u64>,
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

/// What an ARGoS file says of its run beside the scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ArgosRun {
    /// `<experiment random_seed>`.
    pub seed: Option<u64>,
    /// `<experiment length>` in ticks; `None` for no limit (length 0).
    pub max_ticks: Option<u64>,
}

/// How the arena of a robot count is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Density {
    /// Robots per square metre as in the scenario (weak scaling): above the scenario's own
    /// robot count the arena is scaled by sqrt(N / count); at or below it, unchanged (a
    /// smaller arena than the one laid out would squeeze targets and walls together).
    Constant,
    /// The scenario's arena for every count: more robots crowd the same nest.
    Study,
}

impl Density {
    /// The factor the scenario is scaled by for `robots` robots, when it was laid out for
    /// `reference`.
    pub fn scale(self, robots: u32, reference: u32) -> f64 {
        match self {
            Density::Constant if robots > reference => (robots as f64 / reference as f64).sqrt(),
            Density::Constant | Density::Study => 1.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Density::Constant => "constant",
            Density::Study => "study",
        }
    }

    /// `base` (laid out for its own `robots.count`) with `robots` robots, scaled as this
    /// density says and validated again; also the factor. A count that does not fit says
    /// which flag makes it fit.
    pub fn grow(self, base: &Scenario, robots: u32) -> Result<(Scenario, f64), ScenarioError> {
        let scale = self.scale(robots, base.robots.count);
        let mut scenario = base.scaled(scale);
        scenario.robots.count = robots;
        scenario.validate().map_err(|(field, mut problem)| {
            if field == "robots.count" && self == Density::Study && robots > base.robots.count {
                problem = format!(
                    "{problem}; `--density constant` grows the arena with the swarm (by \
                     sqrt({robots} / {}))",
                    base.robots.count
                );
            }
            ScenarioError {
                origin: format!(
                    "`{}` with {robots} robots (density {}, arena x{scale:.3})",
                    base.name,
                    self.name()
                ),
                field,
                problem,
            }
        })?;
        Ok((scenario, scale))
    }
}

impl ScenarioArgs {
    /// The scenario with every override applied, the variant's first; with `--robots N`, laid
    /// out for N robots as `--density` says (`study` unless given).
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        self.scenario_with_density(Density::Study)
    }

    /// [`ScenarioArgs::scenario`], with `default` the density when `--density` is not given.
    pub fn scenario_with_density(&self, default: Density) -> Result<Scenario, ScenarioError> {
        let mut overrides = self.variant.overrides();
        overrides.extend(self.overrides.iter().cloned());
        let mut scenario = self.scenario_of(&overrides)?;
        if let Some(n) = self.robots {
            scenario = self.density.unwrap_or(default).grow(&scenario, n)?.0;
        }
        if let Some(engine) = self.lua_engine {
            let Some(lua) = scenario.lua.as_mut() else {
                return Err(ScenarioError {
                    origin: "--lua-engine".into(),
                    field: "lua.engine".into(),
                    problem: "there is no Lua script to run: give --lua SCRIPT, or a scenario \
                              with a [lua] table"
                        .into(),
                });
            };
            lua.engine = engine;
        }
        Ok(scenario)
    }

    /// What the ARGoS file (`--argos`) says of the run beside its scenario: its `random_seed`
    /// and its `length` in ticks.
    pub fn argos_run(&self) -> Result<ArgosRun, ScenarioError> {
        let Some(file) = &self.argos else {
            return Ok(ArgosRun::default());
        };
        let import = self.import(file)?;
        Ok(ArgosRun {
            seed: import.random_seed,
            max_ticks: import.max_ticks(),
        })
    }

    /// The tick limit: `--max-ticks`, else the ARGoS file's length, else the default.
    pub fn max_ticks(&self) -> Result<u64, ScenarioError> {
        Ok(match self.max_ticks {
            Some(t) => t,
            None => self.argos_run()?.max_ticks.unwrap_or(DEFAULT_MAX_TICKS),
        })
    }

    /// The ARGoS file read with the base scenario (`--scenario`) and `--lua`, `--experiment`.
    fn import(&self, file: &Path) -> Result<crate::argos::Import, ScenarioError> {
        let base = Scenario::load_or_default(self.scenario.as_deref(), &[])?;
        let options = crate::argos::ImportOptions {
            script: self.lua.as_deref(),
            experiment: self.experiment,
        };
        crate::argos::import_file(file, &base, options).map_err(|problem| ScenarioError {
            origin: file.display().to_string(),
            field: String::new(),
            problem,
        })
    }

    /// The scenario of the file, the ARGoS file and the script, with `overrides` applied.
    fn scenario_of(&self, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        if self.argos.is_none() && self.lua.is_none() {
            return Scenario::load_or_default(self.scenario.as_deref(), overrides);
        }
        // The file (or the ARGoS file) and the script first, so that the overrides reach the
        // `[lua]` table these flags make.
        let mut base = Scenario::load_or_default(self.scenario.as_deref(), &[])?;
        let mut origin = self
            .scenario
            .as_ref()
            .map_or_else(|| "(default)".to_string(), |p| p.display().to_string());
        if let Some(file) = &self.argos {
            origin = file.display().to_string();
            // With --lua, the file's controllers (their robots' id prefixes, their
            // parameters) run that script, as `import-argos --script` makes it.
            let import = self.import(file)?;
            static WARNED: AtomicBool = AtomicBool::new(false);
            if !WARNED.swap(true, Ordering::Relaxed) {
                for w in &import.warnings {
                    eprintln!("launch: warning: {w}");
                }
            }
            base = import.scenario;
        }
        if let Some(script) = self.lua.as_ref().filter(|_| self.argos.is_none()) {
            let err = |problem: String| ScenarioError {
                origin: "--lua".into(),
                field: "lua.script".into(),
                problem,
            };
            let script = absolute(script).map_err(&err)?;
            let work_dir = std::env::current_dir()
                .map_err(|e| err(format!("cannot tell the current folder: {e}")))?;
            let (id_prefix, params, engine) = match base.lua.take() {
                Some(l) => (l.id_prefix, l.params, l.engine),
                None => (
                    robot_agent::lua::DEFAULT_ID_PREFIX.to_string(),
                    Default::default(),
                    Default::default(),
                ),
            };
            base.lua = Some(LuaSpec {
                script: script.display().to_string(),
                work_dir: Some(work_dir.display().to_string()),
                id_prefix,
                params,
                engine,
            });
        }
        Scenario::from_toml_str(&base.to_toml_string(), &origin, overrides)
    }

    /// The spec of a run of these flags with `seed` (else the ARGoS file's `random_seed`,
    /// else 1): no fault, no trace, no latency, the agents' defaults.
    pub fn spec(&self, seed: Option<u64>) -> Result<RunSpec, ScenarioError> {
        let argos = self.argos_run()?;
        let mut spec = self.spec_of(self.scenario()?, seed.or(argos.seed).unwrap_or(1));
        if self.max_ticks.is_none()
            && let Some(t) = argos.max_ticks
        {
            spec.max_ticks = t;
        }
        Ok(spec)
    }

    /// [`ScenarioArgs::spec`] of a scenario resolved elsewhere (the bench's scaled arenas):
    /// these flags give the rules and the variant's name only.
    pub fn spec_of(&self, scenario: Scenario, seed: u64) -> RunSpec {
        let mut spec = RunSpec {
            variant: self.variant,
            max_ticks: self.max_ticks.unwrap_or(DEFAULT_MAX_TICKS),
            stop: self.until,
            on_failure: self.on_failure,
            world_threads: self.world_threads,
            ..RunSpec::new(scenario, seed)
        };
        if spec.scenario.lua.is_some() {
            spec.agents.kind = AgentKind::Builtin(ControllerKind::Lua);
        }
        spec
    }
}

/// `path` as an absolute path to an existing file: agents started elsewhere find it too.
fn absolute(path: &Path) -> Result<PathBuf, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("{}: not a file", path.display()));
    }
    std::fs::canonicalize(path).map_err(|e| format!("{}: cannot resolve it: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        scenario: ScenarioArgs,
    }

    fn flags(args: &[&str]) -> ScenarioArgs {
        Flags::try_parse_from(std::iter::once("launch").chain(args.iter().copied()))
            .unwrap()
            .scenario
    }

    #[test]
    fn constant_density_scales_above_the_reference_only() {
        assert_eq!(Density::Constant.scale(10, 50), 1.0);
        assert_eq!(Density::Constant.scale(50, 50), 1.0);
        assert_eq!(Density::Constant.scale(100, 50), 2.0f64.sqrt());
        assert_eq!(Density::Constant.scale(200, 50), 2.0);
        assert_eq!(Density::Study.scale(200, 50), 1.0);
    }

    /// A swarm too large for the study's arena is refused with the flag that makes it fit,
    /// and that flag lays the arena out for it.
    #[test]
    fn robots_that_do_not_fit_name_the_density_flag() {
        let e = flags(&["--robots", "500"]).scenario().unwrap_err();
        let shown = e.to_string();
        assert_eq!(e.field, "robots.count", "{shown}");
        assert!(shown.contains("do not fit"), "{shown}");
        assert!(shown.contains("`--density constant`"), "{shown}");

        let base = Scenario::default_landmarks();
        let s = flags(&["--robots", "500", "--density", "constant"])
            .scenario()
            .unwrap();
        let mut want = base.scaled(10f64.sqrt());
        want.robots.count = 500;
        assert_eq!(s, want);
        // At or below the scenario's own count both densities keep its arena, and the default
        // is the study's: the scenario of `--robots 50` is the study's own.
        for args in [
            &["--robots", "50"][..],
            &["--robots", "20", "--density", "constant"],
        ] {
            let s = flags(args).scenario().unwrap();
            assert_eq!((s.arena, s.nest), (base.arena.clone(), base.nest.clone()));
        }
        assert_eq!(flags(&["--robots", "50"]).scenario().unwrap(), base);
    }

    /// The bench's default density is constant; `run` and `batch` keep the study's arena.
    #[test]
    fn the_default_density_is_the_command_s() {
        let args = flags(&["--robots", "200"]);
        assert_eq!(
            args.scenario().unwrap().arena,
            Scenario::default_landmarks().arena
        );
        let grown = args.scenario_with_density(Density::Constant).unwrap();
        assert_eq!(
            grown.arena.max[0],
            Scenario::default_landmarks().arena.max[0] * 2.0
        );
    }
}
