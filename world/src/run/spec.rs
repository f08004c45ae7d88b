//! The run spec: one experiment, fully resolved, as one value.
//!
//! The launcher builds it once from its flags; the in-process runner executes it, and a
//! distributed run hands it to the world server on standard input ([`RunSpec::read`]), so
//! that both run the very same experiment and neither side turns it back into flags. It says
//! what is simulated (the scenario with every override and the variant applied, the seed),
//! when the run ends, what a failed robot becomes, which faults strike when, what is recorded
//! and measured, what answers the robots' frames, and how the distributed lockstep is set up.
//!
//! A spec from outside is input like any other: [`RunSpec::read`] reads at most
//! [`MAX_SPEC_BYTES`], refuses unknown fields and names the field of every error, and
//! [`RunSpec::check`] holds the values to the limits the flags have. Every field may be left
//! out and takes the launcher's default (`{}` is the study's arena, seed 1, until completion).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::PathBuf;
use std::time::Duration;

use protocol::ControllerVariant;
use protocol::agent::{ControllerKind, Misbehave, Scheduling};
use protocol::lua::{LuaProgram, LuaSettings};

use serde::{Deserialize, Serialize};

use crate::run::faults::{FaultError, FaultSchedule};
use crate::run::hosts::{HostsPlan, HostsSecurity};
use crate::run::session::{SessionConfig, StopRule};
use crate::run::trace::TraceOptions;
use crate::sim::body::FailureMode;
use crate::sim::scenario::Scenario;

/// Largest spec [`RunSpec::read`] accepts, in bytes: a scenario at its own limit
/// ([`crate::sim::limits::MAX_SCENARIO_BYTES`]), twice over for JSON's escapes, and a megabyte for
/// everything else (a fault schedule of some ten thousand entries).
pub const MAX_SPEC_BYTES: usize = 2 * crate::sim::limits::MAX_SCENARIO_BYTES + (1 << 20);

/// The default tick limit (`--max-ticks`).
pub const DEFAULT_MAX_TICKS: u64 = 60_000;

/// How long the world waits for every agent to join by default (`--join-timeout`).
pub const DEFAULT_JOIN_TIMEOUT: Duration = Duration::from_secs(20);

/// The behaviour preset a scenario is resolved with (`--variant`). Each variant is a set of
/// scenario overrides, applied before the user's own (which may undo any of them); the name
/// goes into the run's result and trace.
///
/// The controller's switches of each preset live in protocol's [`ControllerVariant`]
/// constants, where controllers and their tests (which know no scenario) take them from; a
/// variant here names one of them and adds what lies outside the controller (the report's
/// scanner mode).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The reference code's behaviour, which produced the study's numbers.
    #[default]
    Reference,
    /// The report's own wording: steering on edges, short-range scanner readings as such,
    /// the flag relayed only when set, and the scanner at 2 pi rad/s.
    Report,
    /// The lean chain controller (robot-agent's `lean` module, tuned by `[controller.lean]`):
    /// a nest keeper, joining at the chain's edge, unneeded tails withdrawn.
    Lean,
}

impl Variant {
    /// The name in results and traces.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Reference => "reference",
            Variant::Report => "report",
            Variant::Lean => "lean",
        }
    }

    /// The controller's switches this variant sets.
    pub fn controller(self) -> ControllerVariant {
        match self {
            Variant::Reference => ControllerVariant::REFERENCE,
            Variant::Report => ControllerVariant::REPORT,
            Variant::Lean => ControllerVariant::LEAN,
        }
    }

    /// The scenario overrides (`key=value`, as `--set` takes them) that make this variant:
    /// each controller switch where [`Variant::controller`] differs from the reference (so
    /// that the reference leaves a file's own switches alone), then the settings outside the
    /// controller.
    pub fn overrides(self) -> Vec<String> {
        let switches = |v: ControllerVariant| match toml::Value::try_from(v) {
            Ok(toml::Value::Table(t)) => t,
            // A struct of booleans is always a TOML table.
            _ => unreachable!("ControllerVariant serializes as a table"),
        };
        let reference = switches(ControllerVariant::REFERENCE);
        let mut overrides: Vec<String> = switches(self.controller())
            .into_iter()
            .filter(|(key, value)| reference.get(key) != Some(value))
            .map(|(key, value)| format!("controller.variant.{key}={value}"))
            .collect();
        if self == Variant::Report {
            overrides.push("scanner.mode=\"rad_per_s\"".into());
        }
        overrides
    }
}

/// What answers each robot's frames. In a distributed run each kind is a program the
/// launcher starts once per robot; in process, the same controller called directly. A new
/// kind of agent (a user's own binary, a script for an embedded interpreter) is one variant
/// here, with its program's path or script as its data.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    /// The workspace's `robot-agent` with one of its built-in controllers.
    Builtin(ControllerKind),
    /// A program of the user's (`launch run --agent-bin`), whose `main` calls
    /// `robot_agent::agent::run` with a controller of its own: started with the standard agent
    /// flags, then `args`. Distributed runs only.
    Program { path: PathBuf, args: Vec<String> },
}

impl Default for AgentKind {
    fn default() -> Self {
        AgentKind::Builtin(ControllerKind::Chain)
    }
}

/// The agents of a run.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentSpec {
    pub kind: AgentKind,
    /// Linux scheduling class of every agent process.
    pub scheduling: Scheduling,
    /// Robot id to the bad commands its agent sends on purpose (tests of the world's input
    /// checks; distributed runs only).
    pub misbehave: BTreeMap<u32, Misbehave>,
}

/// How the distributed lockstep is set up; an in-process run has none of it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lockstep {
    /// Robots per doorbell group (`None`: the control block's default,
    /// `protocol::ipc::control::DEFAULT_BELL_GROUP`).
    pub bell_group: Option<u32>,
    /// How long the world waits for the next agent to join (each first join starts the wait
    /// again).
    pub join_timeout: Duration,
    /// The lockstep alone (`world::run::bare`): empty frames out, answers dropped, no world behind
    /// them, so no faults and no trace.
    pub bare: bool,
}

impl Default for Lockstep {
    fn default() -> Self {
        Lockstep {
            bell_group: None,
            join_timeout: DEFAULT_JOIN_TIMEOUT,
            bare: false,
        }
    }
}

/// One experiment, fully resolved (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// The scenario, every override and the variant applied. It travels in its file format
    /// (TOML text), read back by the one scenario reader, which validates it and derives what
    /// the file does not say.
    #[serde(with = "scenario_text")]
    pub scenario: Scenario,
    /// The preset `scenario` was resolved with, for the result and the trace.
    pub variant: Variant,
    /// Placement, every controller's random stream and the chaos draws derive from it.
    pub seed: u64,
    /// Tick limit, 1 or more.
    pub max_ticks: u64,
    /// When the run ends besides the tick limit.
    pub stop: StopRule,
    /// What a failed robot's body becomes.
    pub on_failure: FailureMode,
    /// Threads the world senses a tick on (0: one per CPU; at most `World::MAX_THREADS`).
    pub world_threads: usize,
    /// The faults to inject, and the deadline after which an agent is unresponsive.
    pub faults: FaultSchedule,
    /// Record the run into a trace file.
    pub trace: Option<TraceOptions>,
    /// Measure latencies (`world::run::latency`): the distributed transport's timestamps, or the
    /// in-process exchanges timed from outside.
    pub latency: bool,
    pub agents: AgentSpec,
    pub lockstep: Lockstep,
    /// Robots on other hosts, each host's agents behind its bridge (`launch run --hosts`);
    /// `None`: every agent on the world's machine.
    pub hosts: Option<HostsPlan>,
    /// How the world's Zenoh session proves who it is and hides what it sends (`launch run
    /// --hosts-keys` or `--hosts-plain-tcp`): the world's own, so never sent to a bridge,
    /// which has its own. Left out of a spec without hosts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hosts_security: Option<HostsSecurity>,
}

impl Default for RunSpec {
    /// The launcher's defaults: the study's arena, seed 1, until completion or 60,000 ticks.
    fn default() -> Self {
        RunSpec::new(Scenario::default_landmarks(), 1)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("run spec from {origin}: {problem}")]
    Read { origin: String, problem: String },
    #[error("run spec: field `{field}`: {problem}")]
    Field { field: String, problem: String },
    #[error("run spec: field `faults`: {0}")]
    Faults(#[from] FaultError),
}

fn field(field: &str, problem: impl Into<String>) -> SpecError {
    SpecError::Field {
        field: field.to_string(),
        problem: problem.into(),
    }
}

impl RunSpec {
    /// `scenario` run with `seed` and every other setting at its default.
    pub fn new(scenario: Scenario, seed: u64) -> RunSpec {
        RunSpec {
            scenario,
            variant: Variant::default(),
            seed,
            max_ticks: DEFAULT_MAX_TICKS,
            stop: StopRule::default(),
            on_failure: FailureMode::default(),
            world_threads: 1,
            faults: FaultSchedule::default(),
            trace: None,
            latency: false,
            agents: AgentSpec::default(),
            lockstep: Lockstep::default(),
            hosts: None,
            hosts_security: None,
        }
    }

    /// The robots of the run.
    pub fn robots(&self) -> u32 {
        self.scenario.robots.count
    }

    /// What the lockstep loop needs of it.
    pub fn session(&self) -> SessionConfig {
        SessionConfig {
            seed: self.seed,
            max_ticks: self.max_ticks,
            stop: self.stop,
            on_failure: self.on_failure,
            variant: self.variant,
        }
    }

    /// Holds every value to the limits its flag has (the scenario was validated when it was
    /// read): a spec that passes runs, or fails for a reason that has nothing to do with it.
    pub fn check(&self) -> Result<(), SpecError> {
        if self.max_ticks == 0 {
            return Err(field("max_ticks", "must be 1 or more, got 0"));
        }
        if self.world_threads > crate::World::MAX_THREADS {
            return Err(field(
                "world_threads",
                format!(
                    "at most {} (World::MAX_THREADS), got {}",
                    crate::World::MAX_THREADS,
                    self.world_threads
                ),
            ));
        }
        let robots = self.robots();
        self.faults.check(robots)?;
        if let Some(t) = &self.trace
            && t.every == 0
        {
            return Err(field("trace.every", "must be 1 or more, got 0"));
        }
        if self.lockstep.bell_group == Some(0) {
            return Err(field("lockstep.bell_group", "must be 1 or more, got 0"));
        }
        let join = self.lockstep.join_timeout;
        if join.is_zero() || join.as_secs_f64() > protocol::args::MAX_SECONDS {
            return Err(field(
                "lockstep.join_timeout",
                format!(
                    "must be more than 0 and at most {} seconds, got {}",
                    protocol::args::MAX_SECONDS,
                    join.as_secs_f64()
                ),
            ));
        }
        if let Some((&id, _)) = self
            .agents
            .misbehave
            .iter()
            .find(|(id, _)| **id == 0 || **id > robots)
        {
            return Err(field(
                "agents.misbehave",
                format!("robot {id} does not exist (robots are 1..={robots})"),
            ));
        }
        self.check_lua()?;
        match (&self.hosts, &self.hosts_security) {
            (None, Some(_)) => {
                return Err(field(
                    "hosts_security",
                    "keys or plain TCP are for a run across hosts: add --hosts",
                ));
            }
            (Some(plan), Some(security)) => {
                security
                    .check_endpoint("world", &plan.world)
                    .and_then(|()| {
                        plan.hosts.iter().try_for_each(|h| {
                            security.check_endpoint(&format!("host {:?}", h.name), &h.endpoint)
                        })
                    })
                    .map_err(|e| field("hosts", e))?;
            }
            _ => {}
        }
        if let Some(plan) = &self.hosts {
            plan.check(robots).map_err(|e| field("hosts", e))?;
            if self.lockstep.bare {
                return Err(field("hosts", "--bare runs on one machine: drop --hosts"));
            }
            if !self.faults.hangs.is_empty() {
                return Err(field(
                    "hosts",
                    "a run across hosts injects kills and respawns, not hangs",
                ));
            }
        }
        if self.lockstep.bare {
            if !self.faults.is_empty() {
                return Err(field(
                    "lockstep.bare",
                    "--bare runs no world, so it injects no faults: drop the fault flags",
                ));
            }
            if self.trace.is_some() {
                return Err(field(
                    "lockstep.bare",
                    "--bare runs no world, so there is nothing to trace: drop --trace",
                ));
            }
        }
        Ok(())
    }

    /// A Lua controller and the scenario's `[lua]` table go together: the table says what the
    /// `lua` agents run, and a scenario that names a script is never run by another
    /// controller instead.
    fn check_lua(&self) -> Result<(), SpecError> {
        if let Some(settings) = self.lua_settings() {
            settings.check().map_err(|e| field("scenario", e))?;
        }
        let lua_agents = self.agents.kind == AgentKind::Builtin(ControllerKind::Lua);
        match (&self.scenario.lua, lua_agents) {
            (Some(_), true) | (None, false) => Ok(()),
            (None, true) => Err(field(
                "agents.kind",
                "the lua controller runs the scenario's [lua] script, and the scenario has no \
                 [lua] table (launch run --lua SCRIPT sets one)",
            )),
            (Some(lua), false) => Err(field(
                "agents.kind",
                format!(
                    "the scenario's [lua] table names the script {}, so the agents must be the \
                     lua controller, not {}",
                    lua.script,
                    match &self.agents.kind {
                        AgentKind::Builtin(k) => {
                            format!(
                                "the built-in {} controller",
                                format!("{k:?}").to_lowercase()
                            )
                        }
                        AgentKind::Program { path, .. } =>
                            format!("--agent-bin {}", path.display()),
                    }
                ),
            )),
        }
    }

    /// What the run's Lua controllers are given besides their readings, when the scenario
    /// has a `[lua]` table: every robot's program (its group's, else the table's) and
    /// `robot.id` number, the one reading of those tables for every runner. The world puts it in the run's control block for its
    /// agents (and a host's bridge for the agents of its host), and the in-process runner
    /// makes its controllers from it.
    pub fn lua_settings(&self) -> Option<LuaSettings> {
        // A group's own program needs the table (`validate`), so without it no robot runs Lua.
        self.scenario.lua.as_ref()?;
        let robots = (1..=self.robots())
            .map(|robot| {
                let (lua, number) = self.scenario.lua_of(robot)?;
                let program = LuaProgram {
                    script: lua.script.clone(),
                    work_dir: lua.work_dir.clone(),
                    id_prefix: lua.id_prefix.clone(),
                    params: lua.param_strings().into_iter().collect(),
                };
                Some((program, number))
            })
            .collect::<Option<Vec<_>>>()?;
        Some(LuaSettings::of_robots(
            robots,
            self.scenario.tick_rate,
            self.faults.respawn,
        ))
    }

    /// Reads a spec (JSON) from `input`, at most [`MAX_SPEC_BYTES`], and checks it; `origin`
    /// names the input in errors (`standard input`).
    pub fn read(input: impl Read, origin: &str) -> Result<RunSpec, SpecError> {
        let err = |problem: String| SpecError::Read {
            origin: origin.to_string(),
            problem,
        };
        let mut bytes = Vec::new();
        input
            .take(MAX_SPEC_BYTES as u64 + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| err(format!("cannot read it: {e}")))?;
        if bytes.len() > MAX_SPEC_BYTES {
            return Err(err(format!(
                "longer than the limit of {MAX_SPEC_BYTES} bytes (world::run::MAX_SPEC_BYTES)"
            )));
        }
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return Err(err(
                "empty: a run spec is one JSON object (`launch spec` writes one)".into(),
            ));
        }
        let de = &mut serde_json::Deserializer::from_slice(&bytes);
        let spec: RunSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let at = e.path().to_string();
            if at == "." {
                err(e.inner().to_string())
            } else {
                err(format!("field `{at}`: {}", e.inner()))
            }
        })?;
        spec.check()?;
        Ok(spec)
    }

    /// The spec as one line of JSON, what [`RunSpec::read`] reads.
    pub fn to_json(&self) -> Result<String, SpecError> {
        serde_json::to_string(self).map_err(|e| SpecError::Read {
            origin: "this run".into(),
            problem: format!("cannot be written as JSON: {e}"),
        })
    }
}

/// The scenario in its file format inside a spec: the one reader of scenario text validates
/// it, derives what a file never says (the controller's copy of the RAB range) and keeps
/// every number exactly as the launcher had it.
mod scenario_text {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::sim::scenario::Scenario;

    pub fn serialize<S: Serializer>(s: &Scenario, out: S) -> Result<S::Ok, S::Error> {
        out.serialize_str(&s.to_toml_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(input: D) -> Result<Scenario, D::Error> {
        let text = String::deserialize(input)?;
        Scenario::from_toml_str(&text, "the spec's scenario", &[]).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::faults::FaultSpecs;

    fn read(text: &str) -> Result<RunSpec, SpecError> {
        RunSpec::read(text.as_bytes(), "the test")
    }

    #[test]
    fn a_spec_goes_through_json_unchanged() {
        let mut scenario =
            Scenario::load_or_default(None, &["rab.range=1.63456789012345".into()]).unwrap();
        scenario.robots.count = 7;
        let mut spec = RunSpec::new(scenario, u64::MAX);
        spec.variant = Variant::Report;
        spec.stop = StopRule::Never;
        spec.on_failure = FailureMode::Remove;
        spec.faults = FaultSchedule::parse(
            &FaultSpecs {
                kills: vec!["3@10".into()],
                hangs: vec!["2@5:0.3".into()],
                chaos: Some(0.1 + 0.2),
                ..FaultSpecs::default()
            },
            7,
        )
        .unwrap();
        spec.trace = Some(TraceOptions::new("x.trace", 3));
        spec.agents.kind = AgentKind::Builtin(ControllerKind::Null);
        spec.agents.misbehave.insert(2, Misbehave::NanWheels);
        spec.lockstep.bell_group = Some(7);
        let back = read(&spec.to_json().unwrap()).unwrap();
        assert_eq!(back, spec);
        assert_eq!(back.scenario.controller.rab_range, 1.63456789012345 * 100.0);
    }

    #[test]
    fn every_field_has_a_default() {
        let spec = read("{}").unwrap();
        assert_eq!(spec, RunSpec::default());
        assert_eq!(spec.robots(), 50);
        let spec =
            read(r#"{"seed": 2, "stop": "never", "agents": {"scheduling": "normal"}}"#).unwrap();
        assert_eq!((spec.seed, spec.stop), (2, StopRule::Never));
        assert_eq!(spec.agents.scheduling, Scheduling::Normal);
    }

    #[test]
    fn bad_specs_are_refused_by_field() {
        for (text, want) in [
            ("", "empty"),
            ("[1]", "invalid type"),
            (r#"{"sed": 1}"#, "unknown field `sed`"),
            (
                r#"{"stop": "soon"}"#,
                "field `stop`: unknown variant `soon`",
            ),
            (
                r#"{"max_ticks": 0}"#,
                "field `max_ticks`: must be 1 or more",
            ),
            (r#"{"world_threads": 65}"#, "at most 64"),
            (r#"{"seed": -1}"#, "field `seed`"),
            (r#"{"scenario": "tick_rate = 1"}"#, "the spec's scenario"),
            (r#"{"lockstep": {"bell_group": 0}}"#, "lockstep.bell_group"),
            (
                r#"{"lockstep": {"join_timeout": {"secs": 0, "nanos": 0}}}"#,
                "lockstep.join_timeout",
            ),
            (r#"{"trace": {"path": "t", "every": 0}}"#, "trace.every"),
            (
                r#"{"agents": {"misbehave": {"51": "nan-wheels"}}}"#,
                "robot 51",
            ),
            (
                r#"{"faults": {"kills": [{"tick": 5, "robot": 51}]}}"#,
                "robots are 1..=50",
            ),
            (
                r#"{"faults": {"chaos": 0.1}, "lockstep": {"bare": true}}"#,
                "--bare",
            ),
            (
                r#"{"agents": {"kind": {"builtin": "lua"}}}"#,
                "field `agents.kind`: the lua controller runs the scenario's [lua] script",
            ),
        ] {
            let e = read(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        let huge = vec![b' '; MAX_SPEC_BYTES + 1];
        let e = RunSpec::read(&huge[..], "standard input").unwrap_err();
        assert!(e.to_string().contains("longer than the limit"), "{e}");
    }

    #[test]
    fn each_variant_is_its_overrides() {
        for variant in [Variant::Reference, Variant::Report, Variant::Lean] {
            let s = Scenario::load_or_default(None, &variant.overrides()).unwrap();
            assert_eq!(s.controller.variant, variant.controller(), "{variant:?}");
            let mode = s.devices.distance_scanner.as_ref().map(|d| d.mode);
            let rad_per_s = mode == Some(crate::devices::distance_scanner::ScannerMode::RadPerS);
            assert_eq!(
                rad_per_s,
                variant == Variant::Report,
                "{variant:?}: {mode:?}"
            );
        }
        assert!(Variant::Reference.overrides().is_empty());
        assert_eq!(
            Variant::Lean.overrides(),
            ["controller.variant.lean=true".to_string()]
        );
    }
}
