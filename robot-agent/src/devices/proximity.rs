//! `robot.proximity[1..24]`: `{angle, value}` per sensor, written in place every tick (through
//! non-raw accesses, as ARGoS's wrapper does), the angles before the first tick those of the
//! scenario's `[proximity]`.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::proximity::{Config, Reading, SENSORS, Setting};

use super::{Keys, LuaBinding};
use crate::lua::need_table;

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const VALUE: usize = 1;
const ANGLE: usize = 2;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"proximity", c"value", c"angle"];

    fn install(lua: &Lua, robot: &Table, config: &Config) -> mlua::Result<()> {
        let proximity = lua.create_table_with_capacity(SENSORS, 0)?;
        for (i, angle) in config.angles.iter().enumerate() {
            let e = lua.create_table_with_capacity(0, 2)?;
            e.raw_set("angle", *angle)?;
            e.raw_set("value", 0.0)?;
            proximity.raw_set(i + 1, e)?;
        }
        robot.raw_set("proximity", proximity)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.proximity");
            for (i, r) in reading.sensors.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_gettable(l, -2);
                need_table(l, c"a robot.proximity entry");
                keys.set(l, VALUE, r.value);
                keys.set(l, ANGLE, r.angle);
                ffi::lua_settop(l, -2);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
