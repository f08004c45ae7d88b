//! `robot.positioning`: `position` (`x`, `y`, `z`, metres) and `orientation` (`w`, `x`, `y`,
//! `z`), both new tables every tick as ARGoS pushes new objects in `ReadingsToLuaState` (a
//! script that kept last tick's `position` keeps last tick's numbers). ARGoS's are a vector3
//! and a quaternion userdata; these are tables with the same fields, and the orientation has
//! ARGoS's methods through a metatable: `toeulerangles()` (z, y, x, rad) and `toangleaxis()`
//! (angle, and the axis as a table `{x, y, z}`).

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::devices::positioning::{Config, Quaternion, Reading, Setting};

use super::{Keys, LuaBinding};

/// A sensor alone: nothing to set.
pub type State = ();

pub(crate) struct Binding;

const POSITION: usize = 1;
const ORIENTATION: usize = 2;
const W: usize = 3;
const X: usize = 4;
const Y: usize = 5;
const Z: usize = 6;

/// Where the orientations' metatable lives in the registry (the name as mlua and as the C API
/// take it).
const QUATERNION_NAME: &str = "chainsim.positioning.quaternion";
const QUATERNION: &CStr = c"chainsim.positioning.quaternion";

/// The quaternion of an orientation table a script hands a method.
fn quaternion(t: &Table) -> mlua::Result<Quaternion> {
    let part = |k: &str| -> mlua::Result<f64> {
        t.get::<Option<f64>>(k)?.ok_or_else(|| {
            mlua::Error::runtime(format!(
                "an orientation needs a number `{k}` (robot.positioning.orientation.{k})"
            ))
        })
    };
    Ok(Quaternion {
        w: part("w")?,
        x: part("x")?,
        y: part("y")?,
        z: part("z")?,
    })
}

/// The orientations' metatable: ARGoS's quaternion methods.
fn metatable(lua: &Lua) -> mlua::Result<Table> {
    let methods = lua.create_table_with_capacity(0, 2)?;
    methods.raw_set(
        "toeulerangles",
        lua.create_function(|_, t: Table| {
            let [z, y, x] = quaternion(&t)?.euler_zyx();
            Ok((z, y, x))
        })?,
    )?;
    methods.raw_set(
        "toangleaxis",
        lua.create_function(|lua, t: Table| {
            let (angle, [x, y, z]) = quaternion(&t)?.angle_axis();
            let axis = lua.create_table_with_capacity(0, 3)?;
            axis.raw_set("x", x)?;
            axis.raw_set("y", y)?;
            axis.raw_set("z", z)?;
            Ok((angle, axis))
        })?,
    )?;
    let mt = lua.create_table_with_capacity(0, 1)?;
    mt.raw_set("__index", methods)?;
    Ok(mt)
}

impl LuaBinding for Binding {
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type State = State;

    const KEYS: &'static [&'static CStr] = &[
        c"positioning",
        c"position",
        c"orientation",
        c"w",
        c"x",
        c"y",
        c"z",
    ];

    /// ARGoS's reading before the first update: the origin, no rotation.
    fn install(lua: &Lua, robot: &Table, _config: &Config) -> mlua::Result<()> {
        let mt = metatable(lua)?;
        lua.set_named_registry_value(QUATERNION_NAME, &mt)?;
        let position = lua.create_table_with_capacity(0, 3)?;
        for k in ["x", "y", "z"] {
            position.raw_set(k, 0.0)?;
        }
        let orientation = lua.create_table_with_capacity(0, 4)?;
        orientation.raw_set("w", 1.0)?;
        for k in ["x", "y", "z"] {
            orientation.raw_set(k, 0.0)?;
        }
        orientation.set_metatable(Some(mt))?;
        let positioning = lua.create_table_with_capacity(0, 2)?;
        positioning.raw_set("position", position)?;
        positioning.raw_set("orientation", orientation)?;
        robot.raw_set("positioning", positioning)
    }

    unsafe fn write(l: *mut ffi::lua_State, keys: &Keys<'_>, _config: &Config, reading: &Reading) {
        let [px, py, pz] = reading.position;
        let q = &reading.orientation;
        unsafe {
            keys.table(l, c"robot.positioning");
            keys.push(l, POSITION);
            ffi::lua_createtable(l, 0, 3);
            keys.set_fresh(l, X, px);
            keys.set_fresh(l, Y, py);
            keys.set_fresh(l, Z, pz);
            ffi::lua_settable(l, -3);
            keys.push(l, ORIENTATION);
            ffi::lua_createtable(l, 0, 4);
            keys.set_fresh(l, W, q.w);
            keys.set_fresh(l, X, q.x);
            keys.set_fresh(l, Y, q.y);
            keys.set_fresh(l, Z, q.z);
            ffi::lua_getfield(l, ffi::LUA_REGISTRYINDEX, QUATERNION.as_ptr());
            ffi::lua_setmetatable(l, -2);
            ffi::lua_settable(l, -3);
            ffi::lua_settop(l, -2);
        }
    }

    fn setting(_: &()) -> Setting {}
}
