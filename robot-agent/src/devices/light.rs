//! `robot.light[1..24]`: `{angle, value}` per sensor, as ARGoS's `CCI_FootBotLightSensor`
//! makes it: the table and the angles once (`CreateLuaState`), then only each sensor's
//! `value` written in place every tick, through non-raw accesses (`ReadingsToLuaState`), so a
//! script that changes an `angle` keeps its own.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::light::{Config, Reading, SENSORS, Setting, angle};

use super::{Keys, LuaBinding};
use crate::lua::need_table;

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const VALUE: usize = 1;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"light", c"value"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let light = lua.create_table_with_capacity(SENSORS, 0)?;
        for i in 0..SENSORS {
            let e = lua.create_table_with_capacity(0, 2)?;
            e.raw_set("angle", angle(i))?;
            e.raw_set("value", 0.0)?;
            light.raw_set(i + 1, e)?;
        }
        robot.raw_set("light", light)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.light");
            for (i, r) in reading.sensors.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_gettable(l, -2);
                need_table(l, c"a robot.light entry");
                keys.set(l, VALUE, r.value);
                ffi::lua_settop(l, -2);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
