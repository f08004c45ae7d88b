//! `robot.base_ground[1..8]`: `{offset, value}` per sensor, as ARGoS's
//! `CCI_FootBotBaseGroundSensor` makes it: `offset` is `{x, y}` in cm, the foot-bot's fixed
//! place of the sensor (ARGoS gives a vector userdata with the same `.x` and `.y`); `value`
//! (0 or 1) is written in place every tick.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::base_ground::{Config, OFFSETS, Reading, SENSORS, Setting};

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

    const KEYS: &'static [&'static CStr] = &[c"base_ground", c"value"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let ground = lua.create_table_with_capacity(SENSORS, 0)?;
        for (i, [x, y]) in OFFSETS.iter().enumerate() {
            let offset = lua.create_table_with_capacity(0, 2)?;
            offset.raw_set("x", x * 100.0)?;
            offset.raw_set("y", y * 100.0)?;
            let e = lua.create_table_with_capacity(0, 2)?;
            e.raw_set("offset", offset)?;
            e.raw_set("value", 0.0)?;
            ground.raw_set(i + 1, e)?;
        }
        robot.raw_set("base_ground", ground)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.base_ground");
            for (i, v) in reading.values.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_gettable(l, -2);
                need_table(l, c"a robot.base_ground entry");
                keys.set(l, VALUE, *v);
                ffi::lua_settop(l, -2);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
