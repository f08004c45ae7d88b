//! The wheel encoders' fields of `robot.wheels`, as ARGoS's differential steering sensor
//! adds them to the table the actuator shares: `distance_left`, `distance_right` (cm),
//! `velocity_left`, `velocity_right` (cm/s) and `axis_length` (cm), written in place every
//! tick (through non-raw accesses, as ARGoS's `lua_setfield`). Before the first tick they are
//! 0 and the axis length, as in ARGoS's `init()`.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::wheel_encoders::{Config, Reading, Setting};

use super::{Keys, LuaBinding};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const DISTANCE_LEFT: usize = 1;
const DISTANCE_RIGHT: usize = 2;
const VELOCITY_LEFT: usize = 3;
const VELOCITY_RIGHT: usize = 4;
const AXIS_LENGTH: usize = 5;

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[
        c"wheels",
        c"distance_left",
        c"distance_right",
        c"velocity_left",
        c"velocity_right",
        c"axis_length",
    ];

    /// Joins the wheels' table when the actuator made it, or makes it (ARGoS's
    /// `OpenRobotStateTable`).
    fn install(lua: &Lua, robot: &Table, config: &Config) -> mlua::Result<()> {
        let wheels = match robot.raw_get::<Option<Table>>("wheels")? {
            Some(t) => t,
            None => lua.create_table()?,
        };
        for k in [
            "distance_left",
            "distance_right",
            "velocity_left",
            "velocity_right",
        ] {
            wheels.raw_set(k, 0.0)?;
        }
        wheels.raw_set("axis_length", config.axis_length_cm)?;
        robot.raw_set("wheels", wheels)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        unsafe {
            keys.table(l, c"robot.wheels");
            keys.set(l, DISTANCE_LEFT, reading.distance_left_cm);
            keys.set(l, DISTANCE_RIGHT, reading.distance_right_cm);
            keys.set(l, VELOCITY_LEFT, reading.velocity_left_cm_s);
            keys.set(l, VELOCITY_RIGHT, reading.velocity_right_cm_s);
            keys.set(l, AXIS_LENGTH, reading.axis_length_cm);
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
