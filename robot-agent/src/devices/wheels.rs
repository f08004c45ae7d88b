//! `robot.wheels.set_velocity(left, right)`, cm/s: what the next commands carry until the
//! script sets other speeds.

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic};
use protocol::devices::wheels::{Config, Reading, Setting};

use super::{LuaBinding, with_settings};
use crate::lua::number;
use crate::lua::snapshot::Reader;
use crate::lua::LuaError;

/// Left and right, cm/s.
pub type State = (f64, f64);

pub(crate) struct Binding;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"wheels"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let wheels = lua.create_table()?;
        wheels.raw_set(
            "set_velocity",
            lua.create_function(|lua, a: Variadic<Value>| {
                if a.len() != 2 {
                    return Err(mlua::Error::runtime(
                        "robot.wheels.set_velocity() expects 2 arguments",
                    ));
                }
                let l = number(a.first(), "set_velocity", 1)?;
                let r = number(a.get(1), "set_velocity", 2)?;
                with_settings(lua, |s| s.wheels = (l, r));
                Ok(())
            })?,
        )?;
        robot.raw_set("wheels", wheels)
    }

    fn setting(&(l, r): &(f64, f64)) -> Setting {
        Setting::new(l, r)
    }

    fn encode(&(l, r): &(f64, f64), out: &mut Vec<u8>) {
        out.extend_from_slice(&l.to_bits().to_le_bytes());
        out.extend_from_slice(&r.to_bits().to_le_bytes());
    }

    fn decode(r: &mut Reader<'_>) -> Result<(f64, f64), LuaError> {
        Ok((r.f64()?, r.f64()?))
    }
}
