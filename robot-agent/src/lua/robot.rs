//! The `robot` table: what ARGoS's Lua controller gives a script besides the devices (its
//! id, its parameters, the LEDs), the devices' tables (`crate::devices`, installed for the
//! devices the run declares), and the per-tick writing of a [`SensorFrame`] into it.
//!
//! Readings are written as ARGoS writes them, so a script sees the same tables: proximity and
//! motor-ground entries are updated in place (through non-raw accesses, as ARGoS's), the
//! scanner's `short_range` / `long_range` and the range-and-bearing entries are new tables
//! every tick (filled with raw writes: a table made this tick has no metatable, so the raw
//! write is the same as ARGoS's `lua_settable`).

use std::ffi::CStr;

use mlua::{Lua, Table, Value, ffi};
use protocol::SensorFrame;
use protocol::devices::Rig;

use crate::devices::{LuaKeys, LuaSettings};

use super::LuaConfig;

/// The foot-bot's LEDs: 12 on the ring and the beacon.
pub const FOOTBOT_LEDS: usize = protocol::devices::leds::LEDS;

pub use protocol::colour::Rgb;

/// Every actuator setting a script can make. They persist between ticks, as ARGoS's do.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuators {
    /// The devices' (wheels, message, scanner, LEDs): what the commands carry.
    pub devices: LuaSettings,
}

/// Reads a numeric argument as ARGoS's Lua wrappers do, naming the function and position of
/// a wrong one: the sandbox's.
pub(crate) use lua_sandbox::number;

pub(crate) fn with_actuators<T>(lua: &Lua, f: impl FnOnce(&mut Actuators) -> T) -> T {
    let mut a = lua
        .app_data_mut::<Actuators>()
        .expect("actuators are set at creation");
    f(&mut a)
}

pub(super) fn install(lua: &Lua, cfg: &LuaConfig) -> mlua::Result<()> {
    lua.set_app_data(Actuators::default());
    lua.set_app_data(LuaKeys::intern(lua)?);
    let robot: Table = lua.globals().raw_get("robot")?;
    robot.raw_set("id", cfg.entity_id())?;
    crate::devices::install(lua, &robot, &cfg.rig)?;

    if cfg.rig.leds.get().is_none() {
        crate::devices::leds::install_table(lua, &robot)?;
    }

    let params = lua.create_table()?;
    for (k, v) in &cfg.params {
        params.raw_set(k.as_str(), v.as_str())?;
    }
    if !cfg.params.contains_key("script") {
        params.raw_set("script", cfg.script.display().to_string())?;
    }
    robot.raw_set("params", params)?;
    Ok(())
}

/// `robot[name]` after a step, as a reported variable: a number, or the `encoding` of a
/// table (the study's script keeps `robot.state` so); anything else is none. What a value
/// means is the experiment's (the chain study reads a whole number in 0..=255 as a state code
/// and any other number than 0, NaN aside, as the in_chain flag).
pub(super) fn read_report(lua: &Lua, name: &str) -> Option<f64> {
    let Ok(Value::Table(robot)) = lua.globals().get::<Value>("robot") else {
        return None;
    };
    let number = |v: Value| match v {
        Value::Integer(i) => Some(i as f64),
        Value::Number(n) => Some(n),
        _ => None,
    };
    match robot.raw_get::<Value>(name) {
        Ok(Value::Table(t)) => t.raw_get::<Value>("encoding").ok().and_then(number),
        Ok(v) => number(v),
        Err(_) => None,
    }
}

/// Raises a Lua error unless the value at the top of the stack is a table.
///
/// # Safety
/// Inside a protected call on `l`, with no Rust value that needs dropping alive.
pub(crate) unsafe fn need_table(l: *mut ffi::lua_State, what: &CStr) {
    unsafe {
        if ffi::lua_type(l, -1) != ffi::LUA_TTABLE {
            ffi::luaL_error(
                l,
                c"%s is not a table (the script replaced it)".as_ptr(),
                what.as_ptr(),
            );
        }
    }
}

/// Writes one tick's readings into `robot`, as ARGoS's sensors' `ReadingsToLuaState` do, for
/// the devices `rig` declares.
pub(super) fn write_readings(lua: &Lua, rig: &Rig, frame: &SensorFrame) -> mlua::Result<()> {
    let keys = lua
        .app_data_ref::<LuaKeys>()
        .expect("the keys are interned at creation");
    // SAFETY: the closure runs in a protected call; it holds only references to `frame`,
    // `rig` and the interned keys (plain data), so a Lua error raised inside skips no
    // destructor.
    unsafe {
        lua.exec_raw::<()>((), |l| {
            ffi::lua_getglobal(l, c"robot".as_ptr());
            need_table(l, c"robot");
            crate::devices::write(l, &keys, rig, frame);
            ffi::lua_settop(l, -2);
        })
    }
}
