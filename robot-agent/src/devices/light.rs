//! `robot.light[1..24]`: `{angle, value}` per sensor, as ARGoS's `CCI_FootBotLightSensor`
//! makes it: the table and the angles once (`CreateLuaState`), then only each sensor's
//! `value` written in place every tick, through non-raw accesses (`ReadingsToLuaState`), so a
//! script that changes an `angle` keeps its own.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::light::{Config, Reading, SENSORS, Setting, angle};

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

    const KEYS: &'static [&'static CStr] = &[c"light", c"value"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        install_ring(lua, robot, "light", SENSORS, |i, e| e.raw_set("angle", angle(i)))
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        let names = (c"robot.light", c"a robot.light entry");
        unsafe {
            write_ring(l, keys, names, reading.sensors.len(), |i| {
                keys.set(l, VALUE, reading.sensors[i].value)
            });
        }
    }

    fn setting(_: &()) -> Setting {}
}
