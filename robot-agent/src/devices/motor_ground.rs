//! `robot.motor_ground[1..4]`: `{offset, value}` per sensor. `offset` is `{x, y}` in cm, where
//! the scenario's `[ground]` puts the sensor (ARGoS gives a vector userdata with the same `.x`
//! and `.y`); `value` is written in place every tick.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::motor_ground::{Config, Reading, Setting};

use super::{Keys, LuaBinding, install_ring, write_ring};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const VALUE: usize = 1;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"motor_ground", c"value"];

    fn install(lua: &Lua, robot: &Table, config: &Config) -> mlua::Result<()> {
        install_ground(lua, robot, "motor_ground", &config.offsets)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        let names = (c"robot.motor_ground", c"a robot.motor_ground entry");
        unsafe { write_ground(l, keys, names, &reading.values) }
    }

    fn setting(_: &()) -> Setting {}
}

/// A ring of ground sensors' table, `robot[name]` (the motor ground's and the base
/// ground's): each entry's `offset` is `{x, y}` in cm, where `offsets` (metres) puts the
/// sensor.
pub(crate) fn install_ground(
    lua: &Lua,
    robot: &Table,
    name: &str,
    offsets: &[[f64; 2]],
) -> mlua::Result<()> {
    install_ring(lua, robot, name, offsets.len(), |i, e| {
        let [x, y] = offsets[i];
        let offset = lua.create_table_with_capacity(0, 2)?;
        offset.raw_set("x", x * 100.0)?;
        offset.raw_set("y", y * 100.0)?;
        e.raw_set("offset", offset)
    })
}

/// One tick's grey levels into a ring of ground sensors' `value`s (the device's first key
/// after its table's), `names` its table's and an entry's names for errors.
///
/// # Safety
/// As [`LuaBinding::write`].
pub(crate) unsafe fn write_ground(
    l: *mut ffi::lua_State,
    keys: &Keys<'_>,
    names: (&CStr, &CStr),
    values: &[f64],
) {
    unsafe { write_ring(l, keys, names, values.len(), |i| keys.set(l, VALUE, values[i])) }
}
