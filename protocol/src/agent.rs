//! What an agent process is asked to be: which controller answers its frames, its Linux
//! scheduling class, and (for the tests of the world's input checks) how it misbehaves.
//!
//! The launcher chooses these and the robot-agent obeys them, so each is defined here once;
//! the flag value (`robot-agent --controller null`) is the variant's name in kebab case, the
//! same on both sides ([`flag_value`]).

use serde::{Deserialize, Serialize};

/// The controllers the robot-agent binary has built in (`robot-agent --controller`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The chain-formation controller.
    #[default]
    Chain,
    /// Answers every frame with stopped wheels and a silent message: the IPC floor.
    Null,
    /// An ARGoS Lua controller script, one Lua state per robot; the script and what ARGoS
    /// gives it come from the scenario's `[lua]` table, which the world hands every agent in
    /// the run's control block (`crate::lua::LuaSettings`).
    Lua,
}

/// The Lua interpreter a Lua controller runs on (`launch run --lua-engine`). A robot-agent
/// build links exactly one (mlua's engines exclude each other), so the engine is which agent
/// program runs ([`Self::agent_program`]), and nothing an agent is handed chooses it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum LuaEngine {
    /// PUC Lua 5.3, the interpreter ARGoS links: the `robot-agent` binary and the in-process
    /// runner.
    #[default]
    Lua53,
    /// LuaJIT 2.1 (Lua 5.1 with its 5.2 extensions), the `robot-agent-luajit` binary:
    /// distributed runs only, since compiled code never calls the hook that counts the
    /// instruction budget and only the world's deadline stops an endless loop.
    Luajit,
}

impl LuaEngine {
    /// The agent program that links this engine, in the build folder.
    pub fn agent_program(self) -> &'static str {
        match self {
            LuaEngine::Lua53 => "robot-agent",
            LuaEngine::Luajit => "robot-agent-luajit",
        }
    }

    /// The arguments of `cargo build` (profile and folder aside) that build
    /// [`Self::agent_program`]: the LuaJIT agent is robot-agent with the `luajit` feature
    /// instead of `lua53`, which exclude each other, so no workspace build holds it.
    pub fn cargo_build_args(self) -> &'static [&'static str] {
        match self {
            LuaEngine::Lua53 => &["-p", "robot-agent", "--bin", "robot-agent"],
            LuaEngine::Luajit => &[
                "-p",
                "robot-agent",
                "--no-default-features",
                "--features",
                "agent,luajit",
                "--bin",
                "robot-agent-luajit",
            ],
        }
    }
}

/// Linux scheduling class of an agent process (`robot-agent --scheduling`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Scheduling {
    /// SCHED_BATCH: runs as much as before, but a wake-up never preempts a running process,
    /// so a woken agent never takes the world's core.
    #[default]
    Batch,
    /// SCHED_OTHER, Linux's default class.
    Normal,
}

/// Bad commands, sent on purpose so that tests can check that the world counts and survives
/// them (`robot-agent --misbehave`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Misbehave {
    /// Answer with another tick's number.
    WrongTick,
    /// NaN and infinite wheel speeds.
    NanWheels,
    /// Wheel speeds far beyond the foot-bot's.
    HugeWheels,
    /// Claim to be another robot.
    WrongRobot,
    /// A snapshot whose length exceeds its buffer.
    BadSnapshot,
}

/// The command-line value of `value`, as clap parses it back on the agent's side: what the
/// launcher puts on an agent's command line. Clap's names are the variants' in kebab case, as
/// are serde's, so a spec and a command line spell a value alike.
#[cfg(feature = "clap")]
pub fn flag_value<T: clap::ValueEnum>(value: &T) -> String {
    value
        .to_possible_value()
        .map(|v| v.get_name().to_string())
        .expect("no variant of a flag enum is skipped")
}

#[cfg(all(test, feature = "clap"))]
mod tests {
    use super::*;

    fn serde_name<T: Serialize>(v: &T) -> String {
        serde_json::to_value(v)
            .unwrap()
            .as_str()
            .unwrap()
            .to_string()
    }

    /// A spec (serde) and a command line (clap) spell every value the same way.
    #[test]
    fn flag_values_are_the_serde_names() {
        use clap::ValueEnum;
        for v in ControllerKind::value_variants() {
            assert_eq!(flag_value(v), serde_name(v));
        }
        for v in Scheduling::value_variants() {
            assert_eq!(flag_value(v), serde_name(v));
        }
        for v in Misbehave::value_variants() {
            assert_eq!(flag_value(v), serde_name(v));
        }
        for v in LuaEngine::value_variants() {
            assert_eq!(flag_value(v), serde_name(v));
        }
        assert_eq!(flag_value(&LuaEngine::Lua53), "lua53");
        assert_eq!(flag_value(&Misbehave::NanWheels), "nan-wheels");
    }
}
