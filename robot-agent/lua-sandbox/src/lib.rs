//! The Lua environment a script runs in, whoever runs it: a robot's ARGoS controller (the
//! robot-agent, in process or in its own process) and an experiment's loop functions (the
//! world). Both are held to the same rules, so that a script behaves the same in either
//! place and a run is the same on every machine:
//!
//! - the libraries ARGoS's Lua 5.3 opens (LuaJIT's counterparts on that engine), less `io`
//!   and `debug`, plus what stock Lua 5.3 built with `LUA_COMPAT_5_2` adds (`math.pow`,
//!   `math.ldexp`, ..., `bit32`, `__ipairs`): [`environment`];
//! - source text only (no bytecode, no C modules), read from regular files of bounded size
//!   ([`read_regular_file`]); `dofile`, `loadfile` and `require` only inside the folders a
//!   [`Files`] names, and absent without one;
//! - `os` with simulated time only ([`Clock`]), `log`/`print`/`logerr` on the tracing target
//!   `lua`;
//! - an instruction budget per call, counted so that a script stops at the same instruction
//!   everywhere ([`budget`]), and a memory limit, neither of which `pcall` can swallow;
//! - `math.random` and `math.randomseed` drawn from a named ChaCha8 stream of the run seed
//!   ([`random`]), never from the clock.
//!
//! Each user adds what is its own: the controller its `robot` table, the loop functions their
//! `loop`, `floor` and `output` tables.

use std::path::Path;

use mlua::{Lua, LuaOptions};

pub mod budget;
mod engine;
mod environment;
pub mod random;
mod source;

pub use budget::Budget;
pub use engine::{SEARCHERS, libraries};
pub use environment::{bit32, log_line, number};
pub use random::MathRandom;
pub use source::{LoadError, load_file, read_regular_file};

/// The largest Lua source file a state loads (the script itself, `dofile`, `loadfile`,
/// `require`); ARGoS scripts are a few kilobytes.
pub const LUA_SOURCE_MAX_BYTES: u64 = 16 << 20;
/// The name of the sandbox's own Lua chunk (the guards around `pcall`, `xpcall` and
/// `coroutine.resume`), as its frames appear in a traceback: not the script's lines.
pub const GUARDS_CHUNK: &str = "chainsim sandbox";
/// Instructions between two looks at the budget.
pub const HOOK_INTERVAL: u32 = 10_000;

/// Where `dofile`, `loadfile` and `require` may read: the working folder (relative names
/// resolve against it) and the script's own folder, as ARGoS's `package.path` names them.
#[derive(Clone, Copy, Debug)]
pub struct Files<'a> {
    pub work_dir: &'a Path,
    pub script: &'a Path,
}

/// The tick and robot that `log`, `os.clock` and `os.time` refer to, kept in the state's app
/// data; its owner moves the tick on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// The robot whose controller this is; `None` for loop functions.
    pub robot: Option<u32>,
    pub tick: u64,
    pub tick_rate: f64,
}

/// What one state is made from.
#[derive(Clone, Copy, Debug)]
pub struct Spec<'a> {
    /// Bytes the state may allocate.
    pub memory_limit: usize,
    /// Instructions one call into the script may execute, and the constant's name, which the
    /// error names.
    pub budget: (u64, &'static str),
    /// `None`: no `dofile`, `loadfile`, `require` or `package`.
    pub files: Option<Files<'a>>,
    pub clock: Clock,
    /// `math.random`'s generator: the run seed and the stream.
    pub random: (u64, u64),
}

/// A fresh state with the sandbox's libraries and globals, its budget counted, its memory
/// limited and its `math.random` seeded.
pub fn state(spec: &Spec<'_>) -> mlua::Result<Lua> {
    let lua = Lua::new_with(libraries(), LuaOptions::default())?;
    lua.set_memory_limit(spec.memory_limit)?;
    lua.set_app_data(spec.clock);
    budget::install(&lua, spec.budget.0, spec.budget.1)?;
    environment::install(&lua, spec.files)?;
    random::install(&lua, spec.random.0, spec.random.1)?;
    Ok(lua)
}

/// The state's clock.
pub fn clock(lua: &Lua) -> Clock {
    *lua.app_data_ref::<Clock>()
        .expect("the clock is set at creation")
}

/// Moves the state's clock to `tick`.
pub fn set_tick(lua: &Lua, tick: u64) {
    if let Some(mut c) = lua.app_data_mut::<Clock>() {
        c.tick = tick;
    }
}
