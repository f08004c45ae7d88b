//! `robot.compass.value`: the robot's heading, rad (the test device, feature `test-devices`).

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::compass::{Config, Reading, Setting};

use super::{Keys, LuaBinding};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const VALUE: usize = 1;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"compass", c"value"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let compass = lua.create_table_with_capacity(0, 1)?;
        compass.raw_set("value", 0.0)?;
        robot.raw_set("compass", compass)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.compass");
            keys.set(l, VALUE, reading.value);
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
