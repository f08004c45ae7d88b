//! `robot.base_ground[1..8]`: `{offset, value}` per sensor, as ARGoS's
//! `CCI_FootBotBaseGroundSensor` makes it: `offset` is `{x, y}` in cm, the foot-bot's fixed
//! place of the sensor (ARGoS gives a vector userdata with the same `.x` and `.y`); `value`
//! (0 or 1) is written in place every tick.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::base_ground::{Config, OFFSETS, Reading, Setting};

use super::motor_ground::{install_ground, write_ground};
use super::{Keys, LuaBinding};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"base_ground", c"value"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        install_ground(lua, robot, "base_ground", &OFFSETS)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        let names = (c"robot.base_ground", c"a robot.base_ground entry");
        unsafe { write_ground(l, keys, names, &reading.values) }
    }

    fn setting(_: &()) -> Setting {}
}
