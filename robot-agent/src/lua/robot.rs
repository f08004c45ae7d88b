//! The `robot` table: the foot-bot's devices as ARGoS's Lua wrappers lay them out, the
//! actuator functions, and the per-tick writing of a [`SensorFrame`] into it.
//!
//! Readings are written as ARGoS writes them, so a script sees the same tables: proximity and
//! motor-ground entries are updated in place (through non-raw accesses, as ARGoS's), the
//! scanner's `short_range` / `long_range` and the range-and-bearing entries are new tables
//! every tick (filled with raw writes: a table made this tick has no metatable, so the raw
//! write is the same as ARGoS's `lua_settable`).

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic, ffi};
use protocol::devices::{motor_ground, proximity, range_and_bearing};
use protocol::{ScannerDrive, SensorFrame};

use super::LuaConfig;

/// The foot-bot's LEDs: 12 on the ring and the beacon.
pub const FOOTBOT_LEDS: usize = 13;

/// The actuators of ARGoS's `robot` table that are no device here: a script sets them, and
/// no medium carries them to anyone (`robot.leds`).
pub const LUA_ONLY_ACTUATORS: &[&str] = &["leds"];

/// Motor ground sensor offsets, cm, as ARGoS's foot-bot motor ground sensor sets them.
const GROUND_OFFSETS_CM: [(f64, f64); motor_ground::SENSORS] =
    [(6.3, 1.16), (-6.3, 1.16), (-6.3, -1.16), (6.3, -1.16)];

/// Proximity sensor i (0-based) before the first frame: 7.5 deg + 15 deg * i, in (-pi, pi].
fn proximity_angle(i: usize) -> f64 {
    protocol::angle::signed_normalize((7.5 + 15.0 * i as f64).to_radians())
}

#[cfg(all(test, feature = "lua53"))]
pub(super) fn proximity_angle_for_tests(i: usize) -> f64 {
    proximity_angle(i)
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// The distance-scanner actuator as ARGoS's keeps it: the drive it hands the turret each tick
/// (off, locked at an angle, turning), and the angle `enable()` locks it at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScannerSetting {
    /// Never [`ScannerDrive::Scenario`]: a script's scanner is its own.
    pub drive: ScannerDrive,
    /// The last `set_angle`, rad (0 before any).
    pub angle: f64,
}

impl ScannerSetting {
    /// ARGoS's `Enable()`: position control at the last angle set, not a return to turning.
    fn enable(&mut self) {
        self.drive = ScannerDrive::Angle(self.angle);
    }

    fn disable(&mut self) {
        self.drive = ScannerDrive::Off;
    }

    fn set_angle(&mut self, a: f64) {
        self.angle = a;
        self.drive = ScannerDrive::Angle(a);
    }

    fn set_rpm(&mut self, rpm: f64) {
        self.drive = ScannerDrive::rpm(rpm);
    }
}

/// Every actuator setting a script can make. They persist between ticks, as ARGoS's do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// `robot.wheels.set_velocity`, cm/s.
    pub wheels: (f64, f64),
    /// `robot.range_and_bearing.set_data`.
    pub rab_data: [u8; range_and_bearing::PAYLOAD_BYTES],
    /// `robot.leds`, index 0 = LED 1.
    pub leds: [Rgb; FOOTBOT_LEDS],
    /// `robot.distance_scanner`.
    pub scanner: ScannerSetting,
}

impl Default for Actuators {
    fn default() -> Self {
        Actuators {
            wheels: (0.0, 0.0),
            rab_data: [0; range_and_bearing::PAYLOAD_BYTES],
            leds: [Rgb::default(); FOOTBOT_LEDS],
            // ARGoS's actuator starts (and resets) switched off.
            scanner: ScannerSetting {
                drive: ScannerDrive::Off,
                angle: 0.0,
            },
        }
    }
}

fn number(v: Option<&Value>, fname: &str, pos: usize) -> mlua::Result<f64> {
    match v {
        Some(Value::Integer(i)) => Ok(*i as f64),
        Some(Value::Number(n)) => Ok(*n),
        Some(other) => Err(mlua::Error::runtime(format!(
            "bad argument #{pos} to '{fname}' (number expected, got {})",
            other.type_name()
        ))),
        None => Err(mlua::Error::runtime(format!(
            "bad argument #{pos} to '{fname}' (number expected, got no value)"
        ))),
    }
}

/// A Lua number cast to a byte as ARGoS's C++ does on x86-64 (truncated to an integer, low
/// byte kept).
fn byte(x: f64) -> u8 {
    x.trunc() as i64 as u8
}

fn with_actuators<T>(lua: &Lua, f: impl FnOnce(&mut Actuators) -> T) -> T {
    let mut a = lua
        .app_data_mut::<Actuators>()
        .expect("actuators are set at creation");
    f(&mut a)
}

/// ARGoS's `CColor::Set(string)`: a name or "r,g,b[,a]".
fn colour(name: &str) -> mlua::Result<Rgb> {
    Ok(match name {
        "black" => Rgb(0, 0, 0),
        "white" => Rgb(255, 255, 255),
        "red" => Rgb(255, 0, 0),
        "green" => Rgb(0, 255, 0),
        "blue" => Rgb(0, 0, 255),
        "magenta" => Rgb(255, 0, 255),
        "cyan" => Rgb(0, 255, 255),
        "yellow" => Rgb(255, 255, 0),
        "orange" => Rgb(255, 140, 0),
        "brown" => Rgb(165, 42, 42),
        "purple" => Rgb(160, 32, 240),
        "gray10" => Rgb(26, 26, 26),
        "gray20" => Rgb(51, 51, 51),
        "gray30" => Rgb(77, 77, 77),
        "gray40" => Rgb(102, 102, 102),
        "gray50" => Rgb(127, 127, 127),
        "gray60" => Rgb(153, 153, 153),
        "gray70" => Rgb(179, 179, 179),
        "gray80" => Rgb(204, 204, 204),
        "gray90" => Rgb(229, 229, 229),
        other => {
            let parts: Vec<&str> = other.split(',').collect();
            let values: Option<Vec<u16>> = parts.iter().map(|p| p.trim().parse().ok()).collect();
            match values {
                Some(v) if v.len() == 4 && v.iter().all(|&c| c <= 255) => {
                    Rgb(v[0] as u8, v[1] as u8, v[2] as u8)
                }
                _ => {
                    return Err(mlua::Error::runtime(format!(
                        "Error while parsing color input string: `{other}` is neither a colour name nor r,g,b,a"
                    )));
                }
            }
        }
    })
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
        let c = |i: usize| number(args.get(i), fname, first + i).map(byte);
        Ok(Rgb(c(0)?, c(1)?, c(2)?))
    }
}

pub(super) fn install(lua: &Lua, cfg: &LuaConfig) -> mlua::Result<()> {
    lua.set_app_data(Actuators::default());
    lua.set_app_data(Keys::intern(lua)?);
    let robot: Table = lua.globals().raw_get("robot")?;
    robot.raw_set("id", cfg.entity_id())?;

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
            with_actuators(lua, |act| act.wheels = (l, r));
            Ok(())
        })?,
    )?;
    robot.raw_set("wheels", wheels)?;

    let rab = lua.create_table()?;
    rab.raw_set(
        "set_data",
        lua.create_function(|lua, a: Variadic<Value>| match a.len() {
            1 => {
                let Value::Table(t) = &a[0] else {
                    return Err(mlua::Error::runtime(format!(
                        "bad argument #1 to 'set_data' (table expected, got {})",
                        a[0].type_name()
                    )));
                };
                if t.raw_len() != range_and_bearing::PAYLOAD_BYTES {
                    return Err(mlua::Error::runtime(format!(
                        "robot.range_and_bearing.set_data(array) expects an array of {} numbers",
                        range_and_bearing::PAYLOAD_BYTES
                    )));
                }
                let mut buf = [0u8; range_and_bearing::PAYLOAD_BYTES];
                for (i, b) in buf.iter_mut().enumerate() {
                    match t.get::<Value>(i + 1)? {
                        Value::Integer(x) => *b = x as u8,
                        Value::Number(x) => *b = byte(x),
                        _ => {
                            return Err(mlua::Error::runtime(format!(
                                "element #{} of the array is not a number",
                                i + 1
                            )));
                        }
                    }
                }
                with_actuators(lua, |act| act.rab_data = buf);
                Ok(())
            }
            2 => {
                let idx = number(a.first(), "set_data", 1)?.trunc();
                let value = byte(number(a.get(1), "set_data", 2)?);
                if !(1.0..=range_and_bearing::PAYLOAD_BYTES as f64).contains(&idx) {
                    return Err(mlua::Error::runtime(format!(
                        "passed index {idx} out of bounds [1,{}]",
                        range_and_bearing::PAYLOAD_BYTES
                    )));
                }
                with_actuators(lua, |act| act.rab_data[idx as usize - 1] = value);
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
            with_actuators(lua, |act| {
                act.rab_data = [0; range_and_bearing::PAYLOAD_BYTES]
            });
            Ok(())
        })?,
    )?;
    robot.raw_set("range_and_bearing", rab)?;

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
            if !(1.0..=FOOTBOT_LEDS as f64).contains(&idx) {
                return Err(mlua::Error::runtime(format!(
                    "passed index {idx} out of bounds [1,{FOOTBOT_LEDS}]"
                )));
            }
            let c = colour_args(&a[1..], "set_single_color", 2)?;
            with_actuators(lua, |act| act.leds[idx as usize - 1] = c);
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
            with_actuators(lua, |act| act.leds = [c; FOOTBOT_LEDS]);
            Ok(())
        })?,
    )?;
    robot.raw_set("leds", leds)?;

    let scanner = lua.create_table()?;
    let no_args = |name: &'static str, f: fn(&mut ScannerSetting)| {
        lua.create_function(move |lua, a: Variadic<Value>| {
            if !a.is_empty() {
                return Err(mlua::Error::runtime(format!(
                    "robot.distance_scanner.{name}() expects no arguments"
                )));
            }
            with_actuators(lua, |act| f(&mut act.scanner));
            Ok(())
        })
    };
    scanner.raw_set("enable", no_args("enable", ScannerSetting::enable)?)?;
    scanner.raw_set("disable", no_args("disable", ScannerSetting::disable)?)?;
    let one_arg = |name: &'static str, f: fn(&mut ScannerSetting, f64)| {
        lua.create_function(move |lua, a: Variadic<Value>| {
            if a.len() != 1 {
                return Err(mlua::Error::runtime(format!(
                    "robot.distance_scanner.{name}() expects 1 argument"
                )));
            }
            let x = number(a.first(), name, 1)?;
            with_actuators(lua, |act| f(&mut act.scanner, x));
            Ok(())
        })
    };
    scanner.raw_set("set_rpm", one_arg("set_rpm", ScannerSetting::set_rpm)?)?;
    scanner.raw_set(
        "set_angle",
        one_arg("set_angle", ScannerSetting::set_angle)?,
    )?;
    scanner.raw_set("short_range", lua.create_table()?)?;
    scanner.raw_set("long_range", lua.create_table()?)?;
    robot.raw_set("distance_scanner", scanner)?;

    let proximity = lua.create_table_with_capacity(proximity::SENSORS, 0)?;
    for i in 0..proximity::SENSORS {
        let e = lua.create_table_with_capacity(0, 2)?;
        e.raw_set("angle", proximity_angle(i))?;
        e.raw_set("value", 0.0)?;
        proximity.raw_set(i + 1, e)?;
    }
    robot.raw_set("proximity", proximity)?;

    let ground = lua.create_table_with_capacity(motor_ground::SENSORS, 0)?;
    for (i, (x, y)) in GROUND_OFFSETS_CM.iter().enumerate() {
        let offset = lua.create_table_with_capacity(0, 2)?;
        offset.raw_set("x", *x)?;
        offset.raw_set("y", *y)?;
        let e = lua.create_table_with_capacity(0, 2)?;
        e.raw_set("offset", offset)?;
        e.raw_set("value", 0.0)?;
        ground.raw_set(i + 1, e)?;
    }
    robot.raw_set("motor_ground", ground)?;

    let params = lua.create_table()?;
    for (k, v) in &cfg.params {
        params.raw_set(k.as_str(), v.as_str())?;
    }
    if !cfg.params.contains_key("script") {
        params.raw_set("script", cfg.script.display().to_string())?;
    }
    robot.raw_set("params", params)?;
    Ok(())
}

/// `robot.state` (an integer code, or a table's `encoding`) and `robot.in_chain` (a number
/// other than 0; NaN is none), read after a step.
pub(super) fn read_flags(lua: &Lua) -> (u8, bool) {
    let Ok(Value::Table(robot)) = lua.globals().get::<Value>("robot") else {
        return (0, false);
    };
    let code = |v: Value| match v {
        Value::Integer(i) if (0..=255).contains(&i) => Some(i as u8),
        Value::Number(n) if n.fract() == 0.0 && (0.0..=255.0).contains(&n) => Some(n as u8),
        _ => None,
    };
    let state = match robot.raw_get::<Value>("state") {
        Ok(Value::Table(t)) => t.raw_get::<Value>("encoding").ok().and_then(code),
        Ok(v) => code(v),
        Err(_) => None,
    };
    let in_chain = match robot.raw_get::<Value>("in_chain") {
        Ok(Value::Integer(i)) => i != 0,
        // NaN is not a number other than 0.
        Ok(Value::Number(n)) => n != 0.0 && !n.is_nan(),
        _ => false,
    };
    (state.unwrap_or(0), in_chain)
}

/// Raises a Lua error unless the value at the top of the stack is a table.
///
/// # Safety
/// Inside a protected call on `l`, with no Rust value that needs dropping alive.
unsafe fn need_table(l: *mut ffi::lua_State, what: &CStr) {
    unsafe {
        if ffi::lua_type(l, -1) != ffi::LUA_TTABLE {
            ffi::luaL_error(
                l,
                c"%s is not a table (the script replaced it)".as_ptr(),
                what.as_ptr(),
            );
        }
    }
}

/// The field names written every tick. They are interned once, at [`install`], and held in
/// the registry, so that pushing one is an array read rather than hashing and comparing a C
/// string (`lua_setfield`), about a tenth of the cost of writing a tick's readings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
enum Key {
    Proximity,
    MotorGround,
    DistanceScanner,
    RangeAndBearing,
    Value,
    Angle,
    ShortRange,
    LongRange,
    Distance,
    Range,
    HorizontalBearing,
    VerticalBearing,
    Data,
}

const KEY_NAMES: [&CStr; 13] = [
    c"proximity",
    c"motor_ground",
    c"distance_scanner",
    c"range_and_bearing",
    c"value",
    c"angle",
    c"short_range",
    c"long_range",
    c"distance",
    c"range",
    c"horizontal_bearing",
    c"vertical_bearing",
    c"data",
];

/// The registry references of [`KEY_NAMES`], in the state's app data.
#[derive(Clone, Copy)]
struct Keys([ffi::lua_Integer; KEY_NAMES.len()]);

impl Keys {
    fn intern(lua: &Lua) -> mlua::Result<Keys> {
        let mut refs = [0; KEY_NAMES.len()];
        // SAFETY: pushes and references strings; an allocation failure raises inside the
        // protected call and skips no destructor (`refs` is plain data).
        unsafe {
            lua.exec_raw::<()>((), |l| {
                for (r, name) in refs.iter_mut().zip(KEY_NAMES) {
                    ffi::lua_pushstring(l, name.as_ptr());
                    *r = ffi::lua_Integer::from(ffi::luaL_ref(l, ffi::LUA_REGISTRYINDEX));
                }
            })?;
        }
        Ok(Keys(refs))
    }

    /// Pushes the key's string.
    unsafe fn push(&self, l: *mut ffi::lua_State, key: Key) {
        unsafe {
            ffi::lua_rawgeti(l, ffi::LUA_REGISTRYINDEX, self.0[key as usize]);
        }
    }

    /// `t[key]` for the table at the top of the stack, pushed (metamethods honoured, as
    /// `lua_getfield`).
    unsafe fn get(&self, l: *mut ffi::lua_State, key: Key) {
        unsafe {
            self.push(l, key);
            ffi::lua_gettable(l, -2);
        }
    }

    /// `t[key] = x` for the table at the top of the stack (metamethods honoured, as
    /// `lua_setfield`): for the tables a script keeps between ticks.
    unsafe fn set(&self, l: *mut ffi::lua_State, key: Key, x: f64) {
        unsafe {
            self.push(l, key);
            ffi::lua_pushnumber(l, x);
            ffi::lua_settable(l, -3);
        }
    }

    /// `t[key] = x` for a table made this tick: it has no metatable, so the raw write is the
    /// same as `lua_setfield`'s, without the look for a `__newindex`.
    unsafe fn set_fresh(&self, l: *mut ffi::lua_State, key: Key, x: f64) {
        unsafe {
            self.push(l, key);
            ffi::lua_pushnumber(l, x);
            ffi::lua_rawset(l, -3);
        }
    }
}

/// Writes one tick's readings into `robot`, as ARGoS's sensors' `ReadingsToLuaState` do:
/// proximity and motor-ground values in place, new scanner and range-and-bearing tables.
pub(super) fn write_readings(lua: &Lua, frame: &SensorFrame) -> mlua::Result<()> {
    let keys = *lua
        .app_data_ref::<Keys>()
        .expect("the keys are interned at creation");
    // SAFETY: the closure runs in a protected call; it holds only references to `frame` and
    // plain data, so a Lua error raised inside skips no destructor.
    unsafe {
        lua.exec_raw::<()>((), |l| {
            ffi::lua_getglobal(l, c"robot".as_ptr());
            need_table(l, c"robot");

            keys.get(l, Key::Proximity);
            need_table(l, c"robot.proximity");
            for (i, r) in frame.proximity.sensors.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_gettable(l, -2);
                need_table(l, c"a robot.proximity entry");
                keys.set(l, Key::Value, r.value);
                keys.set(l, Key::Angle, r.angle);
                ffi::lua_settop(l, -2);
            }
            ffi::lua_settop(l, -2);

            keys.get(l, Key::MotorGround);
            need_table(l, c"robot.motor_ground");
            for (i, v) in frame.motor_ground.values.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_gettable(l, -2);
                need_table(l, c"a robot.motor_ground entry");
                keys.set(l, Key::Value, *v);
                ffi::lua_settop(l, -2);
            }
            ffi::lua_settop(l, -2);

            keys.get(l, Key::DistanceScanner);
            need_table(l, c"robot.distance_scanner");
            for (key, list) in [
                (Key::ShortRange, frame.distance_scanner.short()),
                (Key::LongRange, frame.distance_scanner.long()),
            ] {
                keys.push(l, key);
                ffi::lua_createtable(l, list.len() as i32, 0);
                for (i, r) in list.iter().enumerate() {
                    ffi::lua_createtable(l, 0, 2);
                    keys.set_fresh(l, Key::Angle, r.angle);
                    keys.set_fresh(l, Key::Distance, r.distance_cm);
                    ffi::lua_rawseti(l, -2, i as ffi::lua_Integer + 1);
                }
                ffi::lua_settable(l, -3);
            }
            ffi::lua_settop(l, -2);

            keys.get(l, Key::RangeAndBearing);
            need_table(l, c"robot.range_and_bearing");
            let before = ffi::lua_rawlen(l, -1);
            let heard = frame.range_and_bearing.messages();
            for (i, m) in heard.iter().enumerate() {
                ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
                ffi::lua_createtable(l, 0, 4);
                keys.set_fresh(l, Key::Range, m.range_cm);
                keys.set_fresh(l, Key::HorizontalBearing, m.bearing);
                keys.set_fresh(l, Key::VerticalBearing, 0.0);
                keys.push(l, Key::Data);
                ffi::lua_createtable(l, range_and_bearing::PAYLOAD_BYTES as i32, 0);
                for (j, b) in m.data.iter().enumerate() {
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
            ffi::lua_settop(l, -3);
        })
    }
}
