//! `robot.colored_blob_omnidirectional_camera`: `enable()`, `disable()` and the blobs, 1-based
//! `{distance, angle, color = {red, green, blue}}` (cm, rad in the robot's frame, 0..255), as
//! ARGoS's `CCI_ColoredBlobOmnidirectionalCameraSensor` makes the table: no entries before the
//! first reading, then every tick entries 1..n overwritten by new tables and the ones beyond n
//! set to nil (`ReadingsToLuaState`). The camera starts disabled; a disabled camera's reading
//! is the list it saw last, so the table keeps it, as ARGoS's does.

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic, ffi};
use protocol::devices::camera::{Config, Reading, Setting};

use super::{Keys, LuaBinding, with_settings};
use crate::lua::LuaError;
use crate::lua::snapshot::{Reader, malformed};

/// Whether the script enabled the camera.
pub type State = bool;

pub(crate) struct Binding;

const DISTANCE: usize = 1;
const ANGLE: usize = 2;
const COLOR: usize = 3;
const RED: usize = 4;
const GREEN: usize = 5;
const BLUE: usize = 6;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[
        c"colored_blob_omnidirectional_camera",
        c"distance",
        c"angle",
        c"color",
        c"red",
        c"green",
        c"blue",
    ];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let camera = lua.create_table()?;
        for (name, on) in [("enable", true), ("disable", false)] {
            camera.raw_set(
                name,
                lua.create_function(move |lua, a: Variadic<Value>| {
                    if !a.is_empty() {
                        return Err(mlua::Error::runtime(format!(
                            "robot.colored_blob_omnidirectional_camera.{name}() expects no arguments"
                        )));
                    }
                    with_settings(lua, |s| s.camera = on);
                    Ok(())
                })?,
            )?;
        }
        robot.raw_set("colored_blob_omnidirectional_camera", camera)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.colored_blob_omnidirectional_camera");
            let before = ffi::lua_rawlen(l, -1);
            let blobs = reading.blobs();
            for (i, b) in blobs.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_createtable(l, 0, 3);
                keys.set_fresh(l, DISTANCE, b.distance_cm);
                keys.set_fresh(l, ANGLE, b.angle);
                keys.push(l, COLOR);
                ffi::lua_createtable(l, 0, 3);
                keys.set_fresh(l, RED, f64::from(b.colour.0));
                keys.set_fresh(l, GREEN, f64::from(b.colour.1));
                keys.set_fresh(l, BLUE, f64::from(b.colour.2));
                ffi::lua_rawset(l, -3);
                ffi::lua_settable(l, -3);
            }
            for i in blobs.len() + 1..=before {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer);
                ffi::lua_pushnil(l);
                ffi::lua_settable(l, -3);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(enabled: &bool) -> Setting {
        Setting::new(*enabled)
    }

    fn encode(enabled: &bool, out: &mut Vec<u8>) {
        out.push(u8::from(*enabled));
    }

    fn decode(r: &mut Reader<'_>) -> Result<bool, LuaError> {
        match r.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(malformed(format!("camera switch {b}"))),
        }
    }
}
