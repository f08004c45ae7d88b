//! What differs between the two Lua engines a robot-agent can link (the `lua53` and `luajit`
//! features; exactly one): the libraries a state opens, the instruction budget, and the names
//! Lua 5.1 gives some tables. Everything else in this module tree is the same code on both.

use mlua::{Lua, StdLib};
use protocol::agent::LuaEngine;

#[cfg(all(feature = "lua53", feature = "luajit"))]
compile_error!(
    "robot-agent: the features `lua53` and `luajit` exclude each other; build the LuaJIT agent \
     with `--no-default-features --features agent,luajit --bin robot-agent-luajit`"
);
#[cfg(not(any(feature = "lua53", feature = "luajit")))]
compile_error!("robot-agent: enable one Lua engine, the feature `lua53` or `luajit`");

/// The engine this build links.
#[cfg(feature = "lua53")]
pub const ENGINE: LuaEngine = LuaEngine::Lua53;
/// The engine this build links.
#[cfg(feature = "luajit")]
pub const ENGINE: LuaEngine = LuaEngine::Luajit;

/// Lua 5.3's libraries that ARGoS opens, less `io` and `debug` (the sandbox adds what it keeps
/// of `os` and `debug`).
#[cfg(feature = "lua53")]
pub(super) fn libraries() -> StdLib {
    StdLib::COROUTINE
        | StdLib::TABLE
        | StdLib::STRING
        | StdLib::UTF8
        | StdLib::MATH
        | StdLib::PACKAGE
        | StdLib::OS
}
/// LuaJIT's counterparts (its base library holds `coroutine`); not `ffi`, which reaches any
/// memory, nor `jit` and `bit`, which ARGoS's Lua 5.3 does not have (the sandbox's `bit32`
/// stands in for `bit`).
#[cfg(feature = "luajit")]
pub(super) fn libraries() -> StdLib {
    StdLib::TABLE | StdLib::STRING | StdLib::MATH | StdLib::PACKAGE | StdLib::OS
}

/// Counts the instructions of each call into the script and stops it past
/// [`super::LUA_INSTRUCTION_BUDGET`]. The global hook, unlike a thread's, also runs in
/// coroutines the script creates.
#[cfg(feature = "lua53")]
pub(super) fn count_instructions(lua: &Lua) -> mlua::Result<()> {
    use super::{Budget, HOOK_INTERVAL, LUA_INSTRUCTION_BUDGET, budget_message};
    use mlua::{HookTriggers, VmState};
    lua.set_global_hook(
        HookTriggers::new().every_nth_instruction(HOOK_INTERVAL),
        |lua, _| {
            let mut b = lua
                .app_data_mut::<Budget>()
                .expect("the budget is set at creation");
            b.used += u64::from(HOOK_INTERVAL);
            if b.used > LUA_INSTRUCTION_BUDGET || b.exhausted {
                b.exhausted = true;
                return Err(mlua::Error::runtime(budget_message()));
            }
            Ok(VmState::Continue)
        },
    )
}

/// LuaJIT records no trace while a count hook is set (it would run interpreted, at about the
/// speed of Lua 5.3), and its compiled code never calls one: it counts nothing, and the
/// world's deadline stops an endless loop (distributed runs only).
#[cfg(feature = "luajit")]
pub(super) fn count_instructions(_: &Lua) -> mlua::Result<()> {
    Ok(())
}

/// The names of the table of `require`'s searchers, the one `require` reads first:
/// `package.searchers` in Lua 5.3; in LuaJIT `package.loaders` (Lua 5.1's name), with
/// `searchers` as its 5.2 alias.
#[cfg(feature = "lua53")]
pub(super) const SEARCHERS: &[&str] = &["searchers"];
#[cfg(feature = "luajit")]
pub(super) const SEARCHERS: &[&str] = &["loaders", "searchers"];

/// Globals of Lua 5.1 that LuaJIT keeps and ARGoS's Lua 5.3 lacks; `loadstring` would also
/// load bytecode, which the sandbox refuses.
pub(super) const NOT_IN_LUA53: &[&str] = &[
    "loadstring",
    "unpack",
    "setfenv",
    "getfenv",
    "module",
    "gcinfo",
    "newproxy",
];
