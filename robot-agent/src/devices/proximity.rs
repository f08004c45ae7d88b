//! `robot.proximity[1..24]`: `{angle, value}` per sensor, written in place every tick (through
//! non-raw accesses, as ARGoS's wrapper does), the angles before the first tick those of the
//! scenario's `[proximity]`.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::proximity::{Config, Reading, SENSORS, Setting};

use super::{Keys, LuaBinding, install_ring, write_ring};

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
        install_ring(lua, robot, "proximity", SENSORS, |i, e| {
            e.raw_set("angle", config.angles[i])
        })
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        let names = (c"robot.proximity", c"a robot.proximity entry");
        unsafe {
            write_ring(l, keys, names, reading.sensors.len(), |i| {
                let r = &reading.sensors[i];
                keys.set(l, VALUE, r.value);
                keys.set(l, ANGLE, r.angle);
            });
        }
    }

    fn setting(_: &()) -> Setting {}
}
