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
    Bench(crate::bench::BenchArgs),
    /// Compare the world's sensors with ARGoS's golden readings (argos-golden/*.json).
    Conformance(crate::conformance::ConformanceArgs),
    /// Turn an ARGoS experiment file (.argos) into a scenario, onto a base scenario.
    ImportArgos(crate::argos::ImportArgs),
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
    /// Tick limit (1 or more).
    #[arg(long, default_value_t = 60_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_ticks: u64,
    /// When a run ends besides the tick limit.
    #[arg(long, value_enum, default_value_t = Until::Completion)]
    pub until: Until,
    /// What a failed robot's body becomes.
    #[arg(long, value_enum, default_value_t = OnFailure::Inert)]
    pub on_failure: OnFailure,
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

/// Which program every robot's agent process runs, in a distributed run.
#[derive(Args, Clone, Debug, Default)]
pub struct AgentBinArgs {
    /// Run PATH as every robot's agent process instead of `robot-agent`: a program whose
    /// `main` calls `robot_agent::agent::run` with a controller of your own
    /// (docs/controllers.md). Distributed runs only (`--transport shm`); checked to be an
    /// executable file before anything starts.
    #[arg(long, value_name = "PATH", value_parser = executable)]
    pub agent_bin: Option<PathBuf>,
    /// One more argument for every agent process, after the standard ones (repeatable; for
    /// the flags of your own agent: `--agent-arg=--gain=2`).
    #[arg(long = "agent-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub agent_args: Vec<String>,
}

impl AgentBinArgs {
    /// Refuses the agent flags for a run that starts no agent process.
    pub fn check_transport(&self, distributed: bool) -> Result<(), String> {
        if distributed {
            return Ok(());
        }
        match (&self.agent_bin, self.agent_args.first()) {
            (Some(p), _) => Err(format!(
                "--agent-bin {}: agent programs run only in distributed runs (--transport \
                 shm); in process, only the chain controller runs (docs/controllers.md)",
                p.display()
            )),
            (None, Some(a)) => Err(format!(
                "--agent-arg {a}: agent arguments are for distributed runs (--transport shm)"
            )),
            (None, None) => Ok(()),
        }
    }

    /// What a batch folder records of the agents, so that runs of another agent program (or
    /// of the same path rebuilt) are never pooled with these: the path, the BLAKE3 of the
    /// file, and the extra arguments. `None` for `robot-agent`.
    pub fn identity(&self) -> Result<Option<String>, String> {
        let Some(p) = &self.agent_bin else {
            return Ok(None);
        };
        let bytes = std::fs::read(p)
            .map_err(|e| format!("--agent-bin {}: cannot read it: {e}", p.display()))?;
        Ok(Some(format!(
            "{} (blake3 {}) {:?}",
            p.display(),
            blake3::hash(&bytes).to_hex(),
            self.agent_args
        )))
    }
}

/// `--agent-bin`'s check: an existing file this user may execute, as an absolute path (so
/// that starting it never searches `PATH`).
fn executable(raw: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(raw);
    let meta = std::fs::metadata(&path).map_err(|e| format!("cannot use it: {e}"))?;
    if !meta.is_file() {
        return Err("not a file".into());
    }
    nix::unistd::access(&path, nix::unistd::AccessFlags::X_OK).map_err(|e| {
        use std::os::unix::fs::PermissionsExt;
        format!(
            "not executable by this user (mode {:o}: {e})",
            meta.permissions().mode() & 0o7777
        )
    })?;
    std::fs::canonicalize(&path).map_err(|e| format!("cannot resolve it: {e}"))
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
    /// A world for these arguments, sensing on `--world-threads` threads.
    pub fn world(
        &self,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<world::World, world::sim::WorldError> {
        let mut world = world::World::new(scenario, seed)?;
        world.set_threads(self.world_threads)?;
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
    pub fn scenario(&self) -> Result<Scenario, world::sim::scenario::ScenarioError> {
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
        let scenario = Scenario::load_or_default(self.scenario.as_deref(), &overrides)?;
        if let Some(lua) = &scenario.lua {
            return Err(world::sim::scenario::ScenarioError {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn refusal(argv: &[&str]) -> String {
        match Cli::try_parse_from(std::iter::once("launch").chain(argv.iter().copied())) {
            Ok(_) => panic!("{argv:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    /// A scenario naming a Lua script is refused, not run with the chain controller instead.
    #[test]
    fn a_lua_scenario_is_refused_until_lua_runs() {
        let dir = std::env::temp_dir().join(format!("chainsim-cli-lua-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lua.toml");
        let text = format!(
            "{}\n[lua]\nscript = \"controller.lua\"\nid_prefix = \"fb\"\n",
            world::sim::scenario::DEFAULT_SCENARIO_TOML
        );
        std::fs::write(&path, text).unwrap();
        let cli =
            Cli::try_parse_from(["launch", "run", "--scenario", path.to_str().unwrap()]).unwrap();
        let Command::Run(run) = cli.command else {
            panic!("not a run")
        };
        let e = run.scenario.scenario().unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(e.contains("`lua`") && e.contains("cannot run Lua"), "{e}");
    }

    /// Every flag in seconds goes through `protocol::args::positive_seconds`: a clear error
    /// naming the flag and the value, never a panic.
    #[test]
    fn every_seconds_flag_refuses_what_is_not_a_sane_duration() {
        let flags: [&[&str]; 3] = [
            &["run", "--deadline"],
            &["soak", "--deadline"],
            &["soak", "--run-timeout"],
        ];
        for flag in flags {
            for bad in ["nan", "inf", "1e300", "-1", "0", "x"] {
                let arg = format!("{}={bad}", flag[1]);
                let argv = [flag[0], &arg];
                let e = refusal(&argv);
                assert!(
                    e.contains(flag[1]) && e.contains(&format!("'{bad}'")),
                    "{argv:?}: {e}"
                );
            }
        }
        assert!(Cli::try_parse_from(["launch", "soak", "--run-timeout", "86400"]).is_ok());
    }

    /// `--agent-bin` names a file this user can execute, or the flag and the reason.
    #[test]
    fn agent_bin_must_be_an_executable_file() {
        let e = refusal(&["run", "--agent-bin", "/nonexistent/agent"]);
        assert!(
            e.contains("--agent-bin")
                && e.contains("/nonexistent/agent")
                && e.contains("No such file"),
            "{e}"
        );
        let e = refusal(&["run", "--agent-bin", "/tmp"]);
        assert!(e.contains("--agent-bin") && e.contains("not a file"), "{e}");
        let plain = std::env::temp_dir().join(format!("chainsim-agent-bin-{}", std::process::id()));
        std::fs::write(&plain, "not a program").unwrap();
        let e = refusal(&["run", "--agent-bin", plain.to_str().unwrap()]);
        std::fs::remove_file(&plain).unwrap();
        assert!(
            e.contains("--agent-bin") && e.contains("not executable"),
            "{e}"
        );
        let Ok(cli) = Cli::try_parse_from(["launch", "run", "--agent-bin", "/bin/true"]) else {
            panic!("/bin/true is an executable file");
        };
        let Command::Run(run) = cli.command else {
            panic!("not a run");
        };
        assert!(
            run.agents
                .agent_bin
                .as_ref()
                .is_some_and(|p| p.is_absolute())
        );
        let e = run.agents.check_transport(false).unwrap_err();
        assert!(
            e.contains("--agent-bin") && e.contains("--transport shm"),
            "{e}"
        );
    }

    #[test]
    fn tick_limits_and_threads_are_bounded() {
        let e = refusal(&["run", "--max-ticks", "0"]);
        assert!(e.contains("--max-ticks") && e.contains("'0'"), "{e}");
        let e = refusal(&["batch", "--out", "x", "--world-threads", "100000"]);
        assert!(e.contains("--world-threads") && e.contains("100000"), "{e}");
        assert!(Cli::try_parse_from(["launch", "run", "--world-threads", "64"]).is_ok());
        // The world enforces the limit itself, for callers without the flag.
        let mut w = world::World::new(&Scenario::default_landmarks(), 1).unwrap();
        let e = w.set_threads(world::World::MAX_THREADS + 1).unwrap_err();
        assert!(e.to_string().contains("at most 64"), "{e}");
        w.set_threads(0).unwrap();
        assert!((1..=world::World::MAX_THREADS).contains(&w.threads()));
    }
}
