//! The devices' controller side: per device, its Lua binding, the table ARGoS's Lua wrapper
//! makes for it (installed once, its reading written every tick, its actuator functions
//! setting what the next command carries). One module per device, in the list of
//! [`protocol::for_each_device`]; a Rust controller reads the protocol's readings directly
//! (`frame.range_and_bearing.messages()`, `frame.distance_scanner.short()`).
//!
//! A device the scenario does not declare has no table, as in ARGoS, where `robot.X` exists
//! only if the experiment file declares the device.

use std::ffi::CStr;

use mlua::{Lua, Table, ffi};
use protocol::Command;
use protocol::devices::Rig;

use crate::lua::snapshot::Reader;
use crate::lua::{LuaError, need_table};

/// One device's Lua binding. Static dispatch only: the list below calls each declared
/// device's binding in list order.
pub(crate) trait LuaBinding {
    /// The device's reading, setting and config (protocol's `protocol::devices::NAME`).
    type Reading;
    type Setting;
    type Config;
    /// What the script's calls of the device's functions leave (the actuator's state, which
    /// persists between ticks as ARGoS's does); `()` for a sensor.
    type State: Copy + Default + PartialEq + std::fmt::Debug;

    /// The field names the binding writes every tick, interned once per Lua state (pushing
    /// one is then an array read, not the hashing of a C string); the first is the device's
    /// table in `robot`.
    const KEYS: &'static [&'static CStr];

    /// Makes the device's table in `robot`, as ARGoS's wrapper does at the controller's start.
    fn install(lua: &Lua, robot: &Table, config: &Self::Config) -> mlua::Result<()>;

    /// Writes one tick's reading into the device's table, as ARGoS's `ReadingsToLuaState`
    /// does, for the device as `config` says it is (the bytes of a message); `robot` is at the
    /// top of the stack, and is left there.
    ///
    /// # Safety
    /// Inside a protected call on `l`, holding only plain data: a Lua error raised inside
    /// skips no destructor.
    unsafe fn write(
        _l: *mut ffi::lua_State,
        _keys: &Keys<'_>,
        _config: &Self::Config,
        _reading: &Self::Reading,
    ) {
    }

    /// The setting the command carries for `state`.
    fn setting(state: &Self::State) -> Self::Setting;

    /// The state's bytes in a Lua controller's snapshot.
    fn encode(_state: &Self::State, _out: &mut Vec<u8>) {}

    /// The state back from a snapshot ([`LuaBinding::encode`]'s bytes).
    fn decode(_r: &mut Reader<'_>) -> Result<Self::State, LuaError> {
        Ok(Self::State::default())
    }
}

/// One device's interned keys, in its [`LuaBinding::KEYS`] order.
#[derive(Clone, Copy)]
pub(crate) struct Keys<'a>(&'a [ffi::lua_Integer]);

impl Keys<'_> {
    /// Pushes key `k`'s string.
    ///
    /// # Safety
    /// As [`LuaBinding::write`].
    pub(crate) unsafe fn push(&self, l: *mut ffi::lua_State, k: usize) {
        unsafe {
            ffi::lua_rawgeti(l, ffi::LUA_REGISTRYINDEX, self.0[k]);
        }
    }

    /// `t[key]` for the table at the top of the stack, pushed (metamethods honoured, as
    /// `lua_getfield`).
    ///
    /// # Safety
    /// As [`LuaBinding::write`].
    pub(crate) unsafe fn get(&self, l: *mut ffi::lua_State, k: usize) {
        unsafe {
            self.push(l, k);
            ffi::lua_gettable(l, -2);
        }
    }

    /// `t[key] = x` for the table at the top of the stack (metamethods honoured, as
    /// `lua_setfield`): for the tables a script keeps between ticks.
    ///
    /// # Safety
    /// As [`LuaBinding::write`].
    pub(crate) unsafe fn set(&self, l: *mut ffi::lua_State, k: usize, x: f64) {
        unsafe {
            self.push(l, k);
            ffi::lua_pushnumber(l, x);
            ffi::lua_settable(l, -3);
        }
    }

    /// `t[key] = x` for a table made this tick: it has no metatable, so the raw write is the
    /// same as `lua_setfield`'s, without the look for a `__newindex`.
    ///
    /// # Safety
    /// As [`LuaBinding::write`].
    pub(crate) unsafe fn set_fresh(&self, l: *mut ffi::lua_State, k: usize, x: f64) {
        unsafe {
            self.push(l, k);
            ffi::lua_pushnumber(l, x);
            ffi::lua_rawset(l, -3);
        }
    }

    /// The device's own table in `robot` (at the top of the stack), pushed; a Lua error when
    /// the script replaced it by something else.
    ///
    /// # Safety
    /// As [`LuaBinding::write`].
    pub(crate) unsafe fn table(&self, l: *mut ffi::lua_State, what: &CStr) {
        unsafe {
            self.get(l, 0);
            need_table(l, what);
        }
    }
}

/// Makes a ring of sensors' table, `robot[name]`, as ARGoS's wrappers make one: an entry per
/// sensor, `robot[name][i + 1]`, holding what `fill(i, entry)` sets there (its angle or its
/// offset) and a `value` of 0 until the first reading.
pub(crate) fn install_ring(
    lua: &Lua,
    robot: &Table,
    name: &str,
    count: usize,
    mut fill: impl FnMut(usize, &Table) -> mlua::Result<()>,
) -> mlua::Result<()> {
    let ring = lua.create_table_with_capacity(count, 0)?;
    for i in 0..count {
        let e = lua.create_table_with_capacity(0, 2)?;
        fill(i, &e)?;
        e.raw_set("value", 0.0)?;
        ring.raw_set(i + 1, e)?;
    }
    robot.raw_set(name, ring)
}

/// Writes one tick's reading into a ring of sensors' table (`robot` at the top of the stack,
/// the device's table its first key): each of the `count` entries pushed in turn, with
/// non-raw accesses as ARGoS's `ReadingsToLuaState`, for `write(i)` to set its keys, then
/// popped. A Lua error names `table` or `entry` when the script replaced one by something
/// else.
///
/// # Safety
/// As [`LuaBinding::write`]: `write` too holds only plain data.
pub(crate) unsafe fn write_ring(
    l: *mut ffi::lua_State,
    keys: &Keys<'_>,
    (table, entry): (&CStr, &CStr),
    count: usize,
    mut write: impl FnMut(usize),
) {
    unsafe {
        keys.table(l, table);
        for i in 0..count {
            ffi::lua_pushinteger(l, i as ffi::lua_Integer + 1);
            ffi::lua_gettable(l, -2);
            need_table(l, entry);
            write(i);
            ffi::lua_settop(l, -2);
        }
        ffi::lua_settop(l, -2);
    }
}

macro_rules! agent_devices {
    ($($(#[$m:meta])* $name:ident,)*) => {
        $($(#[$m])* pub mod $name;)*

        /// What a script's calls of the devices' functions leave, per device: the settings its
        /// commands carry, and that persist between ticks as ARGoS's actuators do.
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct LuaSettings {
            $($(#[$m])* pub $name: $name::State,)*
        }

        /// Every device's interned keys, one run of registry references per device.
        #[derive(Clone, Default)]
        pub(crate) struct LuaKeys {
            refs: Vec<ffi::lua_Integer>,
            $($(#[$m])* $name: usize,)*
        }

        impl LuaKeys {
            /// Interns every device's keys in `lua`'s registry.
            pub(crate) fn intern(lua: &Lua) -> mlua::Result<LuaKeys> {
                let mut keys = LuaKeys::default();
                let mut names: Vec<&'static CStr> = Vec::new();
                $($(#[$m])* {
                    keys.$name = names.len();
                    names.extend_from_slice(<$name::Binding as LuaBinding>::KEYS);
                })*
                let mut refs = vec![0; names.len()];
                // SAFETY: pushes and references strings; an allocation failure raises inside
                // the protected call and skips no destructor (`refs` is plain data).
                unsafe {
                    lua.exec_raw::<()>((), |l| {
                        for (r, name) in refs.iter_mut().zip(&names) {
                            ffi::lua_pushstring(l, name.as_ptr());
                            *r = ffi::lua_Integer::from(ffi::luaL_ref(l, ffi::LUA_REGISTRYINDEX));
                        }
                    })?;
                }
                keys.refs = refs;
                Ok(keys)
            }
        }

        /// Makes the table of every device `rig` declares in `robot`, in list order.
        pub(crate) fn install(lua: &Lua, robot: &Table, rig: &Rig) -> mlua::Result<()> {
            $($(#[$m])* if let Some(config) = rig.$name.get() {
                <$name::Binding as LuaBinding>::install(lua, robot, config)?;
            })*
            Ok(())
        }

        /// Writes the reading of every device `rig` declares; `robot` is at the top of the
        /// stack.
        ///
        /// # Safety
        /// As [`LuaBinding::write`].
        pub(crate) unsafe fn write(
            l: *mut ffi::lua_State,
            keys: &LuaKeys,
            rig: &Rig,
            frame: &protocol::SensorFrame,
        ) {
            $($(#[$m])* if let Some(config) = rig.$name.get() {
                let n = <$name::Binding as LuaBinding>::KEYS.len();
                let k = Keys(&keys.refs[keys.$name..keys.$name + n]);
                unsafe { <$name::Binding as LuaBinding>::write(l, &k, config, &frame.$name) };
            })*
        }

        /// The settings every command carries for what the script set: a device `rig` does
        /// not declare sends its idle setting, whatever the script did with its table.
        pub(crate) fn command(settings: &LuaSettings, rig: &Rig, out: &mut Command) {
            $($(#[$m])* {
                out.$name = match rig.$name.get() {
                    Some(_) => <$name::Binding as LuaBinding>::setting(&settings.$name),
                    None => protocol::devices::Setting::IDLE,
                };
            })*
        }

        /// The settings' bytes in a snapshot, device by device in list order.
        pub(crate) fn encode(settings: &LuaSettings, out: &mut Vec<u8>) {
            $($(#[$m])* <$name::Binding as LuaBinding>::encode(&settings.$name, out);)*
        }

        pub(crate) fn decode(r: &mut Reader<'_>) -> Result<LuaSettings, LuaError> {
            Ok(LuaSettings {
                $($(#[$m])* $name: <$name::Binding as LuaBinding>::decode(r)?,)*
            })
        }
    };
}

protocol::for_each_device!(agent_devices);

/// A script's settings, for the actuator functions of its devices' tables.
pub(crate) fn with_settings<T>(lua: &Lua, f: impl FnOnce(&mut LuaSettings) -> T) -> T {
    crate::lua::with_actuators(lua, |a| f(&mut a.devices))
}
