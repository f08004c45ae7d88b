//! The engine this build links (the `lua53` and `luajit` features, which the sandbox crate
//! checks exclude each other). Everything else in this module tree is the same code on both.

use protocol::agent::LuaEngine;

/// The engine this build links.
#[cfg(feature = "lua53")]
pub const ENGINE: LuaEngine = LuaEngine::Lua53;
/// The engine this build links.
#[cfg(feature = "luajit")]
pub const ENGINE: LuaEngine = LuaEngine::Luajit;
