//! `robot.light[1..24]` of ARGoS's generic light sensor: one number per sensor, as
//! `CCI_LightSensor` makes it: the table with every reading at 0 once (`CreateLuaState`),
//! then each number written in place every tick, through non-raw accesses
//! (`ReadingsToLuaState`).

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::generic_light::{Config, Reading, SENSORS, Setting};

use super::{Keys, LuaBinding};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"light"];

    /// No scenario declares both light sensors (both are `robot.light`); where every device
    /// is declared (a check of a script that cannot know the run's scenario), the foot-bot's
    /// table, made first, stays.
    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        if robot.raw_get::<mlua::Value>("light")? != mlua::Value::Nil {
            return Ok(());
        }
        let t = lua.create_table_with_capacity(SENSORS, 0)?;
        for i in 1..=SENSORS {
            t.raw_set(i, 0.0)?;
        }
        robot.raw_set("light", t)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.light");
            for (i, v) in reading.values.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_pushnumber(l, *v);
                ffi::lua_settable(l, -3);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}

#[cfg(test)]
mod tests {
    use crate::lua::{LuaConfig, LuaController};

    fn controller(light: bool, generic: bool) -> LuaController {
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/data/lua/idle.lua");
        let mut cfg = LuaConfig::new(script, 1, 1);
        if light {
            cfg.rig.light = protocol::devices::Declared::new(());
        }
        if generic {
            cfg.rig.generic_light = protocol::devices::Declared::new(());
        }
        LuaController::new(&cfg).unwrap()
    }

    fn eval(c: &LuaController, code: &str) -> Vec<f64> {
        c.lua()
            .load(code)
            .eval::<mlua::Variadic<f64>>()
            .unwrap()
            .to_vec()
    }

    /// `light_generic_sensor`: `robot.light` is 24 plain numbers, 0 before the first reading,
    /// then each tick's, written in place.
    #[test]
    fn the_table_is_24_numbers_written_in_place() {
        let mut c = controller(false, true);
        assert_eq!(eval(&c, "return #robot.light, robot.light[1], robot.light[24]"), [24.0, 0.0, 0.0]);
        c.lua().load("kept = robot.light").exec().unwrap();
        let mut f = protocol::SensorFrame::EMPTY;
        f.tick = 1;
        f.generic_light.values[0] = 0.25;
        f.generic_light.values[23] = 1.0;
        c.step(&f, &mut protocol::Command::idle(1)).unwrap();
        assert_eq!(eval(&c, "return kept[1], kept[24], kept[2]"), [0.25, 1.0, 0.0]);
    }

    /// Where every device is declared (a check of a script before a run), `robot.light` is the
    /// foot-bot's: entries with an angle.
    #[test]
    fn beside_the_foot_bot_s_light_sensor_its_table_stays() {
        let c = controller(true, true);
        assert_eq!(eval(&c, "return #robot.light, robot.light[1].value"), [24.0, 0.0]);
    }
}
