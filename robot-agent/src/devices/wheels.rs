//! `robot.wheels.set_velocity(left, right)`, cm/s: what the next commands carry until the
//! script sets other speeds, with the number of the call that set them (the actuator's noise
//! draws anew at each call, as ARGoS's does, and keeps what it drew until the next).

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic};
use protocol::devices::wheels::{Config, Reading, Setting};

use super::{LuaBinding, with_settings};
use crate::lua::number;
use crate::lua::snapshot::Reader;
use crate::lua::LuaError;

/// The speeds the script set last and the number of that call of `set_velocity`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Left and right, cm/s.
    pub speeds: (f64, f64),
    /// The script's calls so far, counted from 1 and wrapping from `u32::MAX` to 1 (0: none
    /// yet), as the command's `call` carries them.
    pub calls: u32,
}

impl State {
    /// After one more call that set `speeds`.
    fn set(self, speeds: (f64, f64)) -> State {
        State {
            speeds,
            calls: self.calls.checked_add(1).unwrap_or(1),
        }
    }
}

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
                with_settings(lua, |s| s.wheels = s.wheels.set((l, r)));
                Ok(())
            })?,
        )?;
        robot.raw_set("wheels", wheels)
    }

    fn setting(s: &State) -> Setting {
        Setting::called(s.speeds.0, s.speeds.1, s.calls)
    }

    fn encode(s: &State, out: &mut Vec<u8>) {
        out.extend_from_slice(&s.speeds.0.to_bits().to_le_bytes());
        out.extend_from_slice(&s.speeds.1.to_bits().to_le_bytes());
        out.extend_from_slice(&s.calls.to_le_bytes());
    }

    fn decode(r: &mut Reader<'_>) -> Result<State, LuaError> {
        Ok(State {
            speeds: (r.f64()?, r.f64()?),
            calls: u32::from_le_bytes(r.array()?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_call_has_the_next_number_and_wraps_past_zero() {
        let s = State::default().set((1.0, 2.0));
        assert_eq!(Binding::setting(&s), Setting::called(1.0, 2.0, 1));
        let s = s.set((1.0, 2.0));
        assert_eq!(s.calls, 2, "the same speeds again are another call");
        let last = State {
            speeds: (0.0, 0.0),
            calls: u32::MAX,
        };
        assert_eq!(last.set((3.0, 3.0)).calls, 1);
    }

    /// A command carries the number of the script's last `set_velocity`: the same number in
    /// a step that calls it not, the next in one that calls it (with the same speeds too).
    #[test]
    fn a_script_s_commands_number_its_calls() {
        use crate::lua::{LuaConfig, LuaController};
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/data/lua/idle.lua");
        let mut cfg = LuaConfig::new(script, 1, 1);
        cfg.rig.wheels = protocol::devices::Declared::new(());
        let mut c = LuaController::new(&cfg).unwrap();
        let mut frame = protocol::SensorFrame::EMPTY;
        let mut out = protocol::Command::idle(1);
        let mut step = |c: &mut LuaController, tick: u64, code: &str| {
            c.lua().load(code).exec().unwrap();
            frame.tick = tick;
            c.step(&frame, &mut out).unwrap();
            out.wheels
        };
        assert_eq!(step(&mut c, 0, ""), Setting::called(0.0, 0.0, 0));
        let set = "robot.wheels.set_velocity(3, 4)";
        assert_eq!(step(&mut c, 1, set), Setting::called(3.0, 4.0, 1));
        assert_eq!(step(&mut c, 2, ""), Setting::called(3.0, 4.0, 1));
        assert_eq!(step(&mut c, 3, set), Setting::called(3.0, 4.0, 2));
        // A snapshot keeps the count.
        let back = LuaController::restore(&cfg, &c.snapshot().unwrap()).unwrap();
        assert_eq!(Binding::setting(&back.actuators().devices.wheels).call, 2);
    }
}
