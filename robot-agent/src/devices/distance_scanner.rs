//! `robot.distance_scanner`: `enable()`, `disable()`, `set_rpm(n)`, `set_angle(a)` with the
//! semantics of ARGoS's actuator ([`ScannerSetting`]), sent in each command, and `short_range`
//! / `long_range`, new tables every tick (as ARGoS makes them) of `{angle, distance}`,
//! distance in cm, -1 too close, -2 nothing.

use std::ffi::CStr;

use mlua::{Lua, Table, Value, Variadic, ffi};
use protocol::ScannerDrive;
use protocol::devices::distance_scanner::{Config, Reading, Setting};

use super::{Keys, LuaBinding, with_settings};
use crate::lua::snapshot::{Reader, malformed};
use crate::lua::{LuaError, number};

/// The actuator as ARGoS's keeps it: the drive it hands the turret each tick (off, locked at
/// an angle, turning), and the angle `enable()` locks it at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScannerSetting {
    /// Never [`ScannerDrive::Scenario`]: a script's scanner is its own.
    pub drive: ScannerDrive,
    /// The last `set_angle`, rad (0 before any).
    pub angle: f64,
}

/// ARGoS's actuator starts (and resets) switched off.
impl Default for ScannerSetting {
    fn default() -> Self {
        ScannerSetting {
            drive: ScannerDrive::Off,
            angle: 0.0,
        }
    }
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

pub type State = ScannerSetting;

pub(crate) struct Binding;

const SHORT_RANGE: usize = 1;
const LONG_RANGE: usize = 2;
const ANGLE: usize = 3;
const DISTANCE: usize = 4;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[
        c"distance_scanner",
        c"short_range",
        c"long_range",
        c"angle",
        c"distance",
    ];

    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let scanner = lua.create_table()?;
        let no_args = |name: &'static str, f: fn(&mut ScannerSetting)| {
            lua.create_function(move |lua, a: Variadic<Value>| {
                if !a.is_empty() {
                    return Err(mlua::Error::runtime(format!(
                        "robot.distance_scanner.{name}() expects no arguments"
                    )));
                }
                with_settings(lua, |s| f(&mut s.distance_scanner));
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
                with_settings(lua, |s| f(&mut s.distance_scanner, x));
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
        robot.raw_set("distance_scanner", scanner)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.distance_scanner");
            for (key, list) in [(SHORT_RANGE, reading.short()), (LONG_RANGE, reading.long())] {
                keys.push(l, key);
                ffi::lua_createtable(l, list.len() as i32, 0);
                for (i, r) in list.iter().enumerate() {
                    ffi::lua_createtable(l, 0, 2);
                    keys.set_fresh(l, ANGLE, r.angle);
                    keys.set_fresh(l, DISTANCE, r.distance_cm);
                    ffi::lua_rawseti(l, -2, i as ffi::lua_Integer + 1);
                }
                ffi::lua_settable(l, -3);
            }
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(s: &ScannerSetting) -> Setting {
        Setting::new(s.drive)
    }

    /// The drive (`ScannerDrive::code`, u8 and f64) and the last `set_angle` (f64).
    fn encode(s: &ScannerSetting, out: &mut Vec<u8>) {
        let (code, x) = s.drive.code();
        out.push(code);
        out.extend_from_slice(&x.to_bits().to_le_bytes());
        out.extend_from_slice(&s.angle.to_bits().to_le_bytes());
    }

    fn decode(r: &mut Reader<'_>) -> Result<ScannerSetting, LuaError> {
        let (code, x) = (r.u8()?, r.f64()?);
        // A script's scanner is its own: it never follows the scenario's table.
        let drive = ScannerDrive::from_code(code, x)
            .filter(|d| *d != ScannerDrive::Scenario)
            .ok_or_else(|| malformed(format!("scanner drive code {code}")))?;
        let angle = r.f64()?;
        Ok(ScannerSetting { drive, angle })
    }
}
