//! `robot.range_and_bearing`: one new table per message heard every tick, as ARGoS makes them
//! (`{range (cm), horizontal_bearing, vertical_bearing (0 in this 2D world), data}`, `data` a
//! 1-based table of the robot's data size of bytes as Lua floats, 10 unless its [`Config`]
//! says fewer; entries past the new count set to nil), and `set_data(table)` (exactly that
//! many numbers), `set_data(i, value)` (i from 1 to the data size), `clear_data()` for the
//! message the robot broadcasts from the next tick on.

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic, ffi};
use protocol::devices::byte_of;
use protocol::devices::range_and_bearing::{Config, PAYLOAD_BYTES, Reading, Setting};

use super::{Keys, LuaBinding, with_settings};
use crate::lua::snapshot::Reader;
use crate::lua::{LuaError, number};

/// The message set.
pub type State = [u8; PAYLOAD_BYTES];

pub(crate) struct Binding;

const RANGE: usize = 1;
const HORIZONTAL_BEARING: usize = 2;
const VERTICAL_BEARING: usize = 3;
const DATA: usize = 4;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[
        c"range_and_bearing",
        c"range",
        c"horizontal_bearing",
        c"vertical_bearing",
        c"data",
    ];

    fn install(lua: &Lua, robot: &Table, config: &Config) -> mlua::Result<()> {
        let size = config.data_size();
        let rab = lua.create_table()?;
        rab.raw_set(
            "set_data",
            lua.create_function(move |lua, a: Variadic<Value>| match a.len() {
                1 => {
                    let Value::Table(t) = &a[0] else {
                        return Err(mlua::Error::runtime(format!(
                            "bad argument #1 to 'set_data' (table expected, got {})",
                            a[0].type_name()
                        )));
                    };
                    if t.raw_len() != size {
                        return Err(mlua::Error::runtime(format!(
                            "robot.range_and_bearing.set_data(array) expects an array of {size} numbers"
                        )));
                    }
                    let mut buf = [0u8; PAYLOAD_BYTES];
                    for (i, b) in buf[..size].iter_mut().enumerate() {
                        match t.get::<Value>(i + 1)? {
                            Value::Integer(x) => *b = x as u8,
                            Value::Number(x) => *b = byte_of(x),
                            _ => {
                                return Err(mlua::Error::runtime(format!(
                                    "element #{} of the array is not a number",
                                    i + 1
                                )));
                            }
                        }
                    }
                    with_settings(lua, |s| s.range_and_bearing = buf);
                    Ok(())
                }
                2 => {
                    let idx = number(a.first(), "set_data", 1)?.trunc();
                    let value = byte_of(number(a.get(1), "set_data", 2)?);
                    if !(1.0..=size as f64).contains(&idx) {
                        return Err(mlua::Error::runtime(format!(
                            "passed index {idx} out of bounds [1,{size}]"
                        )));
                    }
                    with_settings(lua, |s| s.range_and_bearing[idx as usize - 1] = value);
                    Ok(())
                }
                _ => Err(mlua::Error::runtime(
                    "robot.range_and_bearing.set_data() expects either one or two arguments",
                )),
            })?,
        )?;
        rab.raw_set(
            "clear_data",
            lua.create_function(|lua, a: Variadic<Value>| {
                if !a.is_empty() {
                    return Err(mlua::Error::runtime(
                        "robot.range_and_bearing.clear_data() expects no arguments",
                    ));
                }
                with_settings(lua, |s| s.range_and_bearing = [0; PAYLOAD_BYTES]);
                Ok(())
            })?,
        )?;
        robot.raw_set("range_and_bearing", rab)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, config: &Config, reading: &Reading) {
        let size = config.data_size();
        unsafe {
            keys.table(l, c"robot.range_and_bearing");
            let before = ffi::lua_rawlen(l, -1);
            let heard = reading.messages();
            for (i, m) in heard.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_createtable(l, 0, 4);
                keys.set_fresh(l, RANGE, m.range_cm);
                keys.set_fresh(l, HORIZONTAL_BEARING, m.bearing);
                keys.set_fresh(l, VERTICAL_BEARING, 0.0);
                keys.push(l, DATA);
                ffi::lua_createtable(l, size as i32, 0);
                for (j, b) in m.data[..size].iter().enumerate() {
                    ffi::lua_pushnumber(l, f64::from(*b));
                    ffi::lua_rawseti(l, -2, j as ffi::lua_Integer + 1);
                }
                ffi::lua_rawset(l, -3);
                ffi::lua_settable(l, -3);
            }
            for i in heard.len() + 1..=before {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer);
                ffi::lua_pushnil(l);
                ffi::lua_settable(l, -3);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(payload: &[u8; PAYLOAD_BYTES]) -> Setting {
        Setting {
            payload: *payload,
            _reserved: [0; 6],
        }
    }

    fn encode(payload: &[u8; PAYLOAD_BYTES], out: &mut Vec<u8>) {
        out.extend_from_slice(payload);
    }

    fn decode(r: &mut Reader<'_>) -> Result<[u8; PAYLOAD_BYTES], LuaError> {
        r.array()
    }
}

#[cfg(test)]
mod tests {
    use protocol::devices::Declared;
    use protocol::devices::range_and_bearing::{Config, Message};
    use protocol::{Command, SensorFrame};

    use crate::lua::{LuaConfig, LuaController};

    /// A robot of 4-byte messages (ARGoS's `rab_data_size="4"`): `set_data` takes four bytes
    /// and refuses a fifth, as ARGoS's does, and every message it hears has four.
    #[test]
    fn a_robot_of_a_smaller_data_size_reads_and_sends_that_many_bytes() {
        let dir = std::env::temp_dir().join(format!("chainsim-rab-size-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let script = dir.join("main.lua");
        std::fs::write(
            &script,
            "function init() robot.range_and_bearing.set_data({1, 2, 3, 4}) end\n\
             function step()\n\
               heard = #robot.range_and_bearing[1].data\n\
               index_ok, index_why = pcall(robot.range_and_bearing.set_data, 5, 9)\n\
               table_ok, table_why = pcall(robot.range_and_bearing.set_data, {1, 2, 3, 4, 5})\n\
               robot.range_and_bearing.set_data(4, 44)\n\
             end",
        )
        .unwrap();
        let mut cfg = LuaConfig::new(&script, 1, 1);
        cfg.rig.range_and_bearing = Declared::new(Config::new(4));
        let mut c = LuaController::new(&cfg).unwrap();
        let mut frame = SensorFrame::EMPTY;
        frame.robot_id = 1;
        let mut out = Command::idle(1);
        c.first(&frame, &mut out).unwrap();
        assert_eq!(out.range_and_bearing.payload, [1, 2, 3, 4, 0, 0, 0, 0, 0, 0]);
        frame.tick = 1;
        frame.range_and_bearing.push(Message {
            range_cm: 50.0,
            data: [7; 10],
            ..Message::default()
        });
        c.step(&frame, &mut out).unwrap();
        assert_eq!(out.range_and_bearing.payload, [1, 2, 3, 44, 0, 0, 0, 0, 0, 0]);
        let eval = |code: &str| -> String { c.lua().load(code).eval().unwrap() };
        assert_eq!(eval("return tostring(heard)"), "4");
        assert_eq!(eval("return tostring(index_ok)"), "false");
        assert!(eval("return index_why").contains("out of bounds [1,4]"));
        assert_eq!(eval("return tostring(table_ok)"), "false");
        assert!(eval("return table_why").contains("expects an array of 4 numbers"));
        let _ = std::fs::remove_dir_all(dir);
    }
}
