//! The instruction budget: each call into a script may execute at most so many Lua
//! instructions, counted by one global hook (which, unlike a thread's, also runs in the
//! coroutines the script creates) every [`crate::HOOK_INTERVAL`]. Being a count, it stops the
//! same script at the same instruction on every machine. Past it, every further instruction
//! and every `pcall`, `xpcall` and `coroutine.resume` the script tries fails again, so the
//! script cannot catch the error that stops it; the caller resets it before each call.

use mlua::Lua;

/// The count of the current call, in the state's app data.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Instructions one call may execute.
    pub limit: u64,
    /// The constant that sets `limit`, for the message.
    pub name: &'static str,
    pub used: u64,
    pub exhausted: bool,
}

impl Budget {
    /// The error that stops a script past the budget: `instruction budget exhausted (NAME =
    /// N)`.
    pub fn message(&self) -> String {
        format!(
            "instruction budget exhausted ({} = {})",
            self.name, self.limit
        )
    }
}

/// Sets the budget and, where the engine counts, the hook that counts it.
pub(crate) fn install(lua: &Lua, limit: u64, name: &'static str) -> mlua::Result<()> {
    lua.set_app_data(Budget {
        limit,
        name,
        used: 0,
        exhausted: false,
    });
    // LuaJIT records no trace while a count hook is set (it would run interpreted, at about
    // the speed of Lua 5.3), and its compiled code never calls one: it counts nothing, and the
    // world's deadline stops an endless loop (distributed runs only).
    #[cfg(feature = "lua53")]
    {
        use mlua::{HookTriggers, VmState};
        let every = crate::HOOK_INTERVAL;
        lua.set_global_hook(
            HookTriggers::new().every_nth_instruction(every),
            move |lua, _| {
                let mut b = lua
                    .app_data_mut::<Budget>()
                    .expect("the budget is set at creation");
                b.used += u64::from(every);
                if b.used > b.limit || b.exhausted {
                    b.exhausted = true;
                    return Err(mlua::Error::runtime(b.message()));
                }
                Ok(VmState::Continue)
            },
        )?;
    }
    Ok(())
}

/// A fresh budget, before a call into the script.
pub fn reset(lua: &Lua) {
    if let Some(mut b) = lua.app_data_mut::<Budget>() {
        b.used = 0;
        b.exhausted = false;
    }
}

/// Whether the current call has run past its budget.
pub fn exhausted(lua: &Lua) -> bool {
    lua.app_data_ref::<Budget>().is_some_and(|b| b.exhausted)
}

/// The state's budget, as set at creation.
pub fn of(lua: &Lua) -> Budget {
    *lua.app_data_ref::<Budget>()
        .expect("the budget is set at creation")
}

/// The error of an exhausted budget.
pub fn error(lua: &Lua) -> mlua::Error {
    mlua::Error::runtime(of(lua).message())
}
