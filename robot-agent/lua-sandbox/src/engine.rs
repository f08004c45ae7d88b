//! What differs between the two engines a state can run on (the `lua53` and `luajit`
//! features; exactly one): the libraries a state opens, whether instructions are counted, and
//! the names Lua 5.1 gives some tables.

use mlua::StdLib;

#[cfg(all(feature = "lua53", feature = "luajit"))]
compile_error!(
    "lua-sandbox: the features `lua53` and `luajit` exclude each other; build the LuaJIT agent \
     with `--no-default-features --features agent,luajit --bin robot-agent-luajit`"
);
#[cfg(not(any(feature = "lua53", feature = "luajit")))]
compile_error!("lua-sandbox: enable one Lua engine, the feature `lua53` or `luajit`");

/// Lua 5.3's libraries that ARGoS opens, less `io` and `debug` (the sandbox adds what it keeps
/// of `os` and `debug`).
#[cfg(feature = "lua53")]
pub fn libraries() -> StdLib {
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
pub fn libraries() -> StdLib {
    StdLib::TABLE | StdLib::STRING | StdLib::MATH | StdLib::PACKAGE | StdLib::OS
}

/// The names of the table of `require`'s searchers, the one `require` reads first:
/// `package.searchers` in Lua 5.3; in LuaJIT `package.loaders` (Lua 5.1's name), with
/// `searchers` as its 5.2 alias.
#[cfg(feature = "lua53")]
pub const SEARCHERS: &[&str] = &["searchers"];
#[cfg(feature = "luajit")]
pub const SEARCHERS: &[&str] = &["loaders", "searchers"];

/// Globals of Lua 5.1 that LuaJIT keeps and ARGoS's Lua 5.3 lacks; `loadstring` would also
/// load bytecode, which the sandbox refuses.
pub(crate) const NOT_IN_LUA53: &[&str] = &[
    "loadstring",
    "unpack",
    "setfenv",
    "getfenv",
    "module",
    "gcinfo",
    "newproxy",
];
