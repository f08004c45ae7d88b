//! `robot.leds`: `set_single_color(i, color)` / `(i, r, g, b)` and `set_all_colors(color)` /
//! `(r, g, b)`, with the checks and messages of ARGoS's `CCI_LEDsActuator`; a colour is a
//! name or `"r,g,b,a"` (`protocol::colour::Rgb::from_argos`). The colours persist between
//! ticks and every command carries them when the scenario declares `[leds]`. A script whose
//! scenario does not declare them still has the table (the study's scripts call it), and its
//! colours stay in the controller.

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic};
use protocol::colour::Rgb;
use protocol::devices::byte_of;
use protocol::devices::leds::{Config, LEDS, Reading, Setting};

use super::{LuaBinding, with_settings};
use crate::lua::snapshot::Reader;
use crate::lua::{LuaError, number};

/// Every LED's colour, LED 1 first.
pub type State = [Rgb; LEDS];

pub(crate) struct Binding;

/// ARGoS's `CColor::Set(string)`: a name or "r,g,b[,a]".
fn colour(name: &str) -> mlua::Result<Rgb> {
    Rgb::from_argos(name)
        .map_err(|e| mlua::Error::runtime(format!("Error while parsing color input string: {e}")))
}

fn colour_args(args: &[Value], fname: &str, first: usize) -> mlua::Result<Rgb> {
    if args.len() == 1 {
        match &args[0] {
            Value::String(s) => colour(&s.to_str()?),
            other => Err(mlua::Error::runtime(format!(
                "bad argument #{first} to '{fname}' (string expected, got {})",
                other.type_name()
            ))),
        }
    } else {
        let c = |i: usize| number(args.get(i), fname, first + i).map(byte_of);
        Ok(Rgb(c(0)?, c(1)?, c(2)?))
    }
}

/// Makes `robot.leds`: for a scenario that declares the LEDs, and for one that does not.
pub(crate) fn install_table(lua: &Lua, robot: &Table) -> mlua::Result<()> {
    let leds = lua.create_table()?;
    leds.raw_set(
        "set_single_color",
        lua.create_function(|lua, a: Variadic<Value>| {
            if a.len() != 2 && a.len() != 4 {
                return Err(mlua::Error::runtime(
                    "robot.leds.set_single_color() expects 2 or 4 arguments",
                ));
            }
            let idx = number(a.first(), "set_single_color", 1)?.trunc();
            if !(1.0..=LEDS as f64).contains(&idx) {
                return Err(mlua::Error::runtime(format!(
                    "passed index {idx} out of bounds [1,{LEDS}]"
                )));
            }
            let c = colour_args(&a[1..], "set_single_color", 2)?;
            with_settings(lua, |s| s.leds[idx as usize - 1] = c);
            Ok(())
        })?,
    )?;
    leds.raw_set(
        "set_all_colors",
        lua.create_function(|lua, a: Variadic<Value>| {
            if a.len() != 1 && a.len() != 3 {
                return Err(mlua::Error::runtime(
                    "robot.leds.set_all_colors() expects 1 or 3 arguments",
                ));
            }
            let c = colour_args(&a, "set_all_colors", 1)?;
            with_settings(lua, |s| s.leds = [c; LEDS]);
            Ok(())
        })?,
    )?;
    robot.raw_set("leds", leds)
}

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[c"leds"];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        install_table(lua, robot)
    }

    fn setting(colours: &State) -> Setting {
        Setting {
            colours: *colours,
            _reserved: 0,
        }
    }

    /// Three bytes per LED.
    fn encode(colours: &State, out: &mut Vec<u8>) {
        for Rgb(r, g, b) in colours {
            out.extend_from_slice(&[*r, *g, *b]);
        }
    }

    fn decode(r: &mut Reader<'_>) -> Result<State, LuaError> {
        let mut colours = [Rgb::BLACK; LEDS];
        for c in &mut colours {
            let [a, b, cc] = r.array::<3>()?;
            *c = Rgb(a, b, cc);
        }
        Ok(colours)
    }
}
