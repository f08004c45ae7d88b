//! A Lua controller's state as bytes, and back.
//!
//! What is captured: every value reachable from the globals, from `package.loaded` and from the
//! string metatable (`getmetatable("")`, which a script may add to) through table entries (keys and values), metatables and the upvalues of Lua functions: nil,
//! booleans, integers and floats (kept apart, as Lua 5.3 keeps them), strings (any bytes) and
//! tables, with their sharing and cycles (the study's `robot.state` is one of the tables of
//! `STATE`, and stays that very table); plus the engine's own state (actuator settings, both
//! generators, the tick).
//!
//! Functions are not serialised: restoring loads the script again, which defines them anew,
//! and a function is recorded by its place among the objects that existed once the script had
//! loaded (found by a walk in sorted key order, so the same script gives the same places).
//! The values of its upvalues are captured like any other value, so a closure over a changed
//! local keeps its value. Tables that existed then are restored in place (emptied and
//! refilled), so that references the engine and Lua's own libraries hold (`package.loaded`,
//! the library tables) stay valid.
//!
//! Refused, with the path where it was found ([`LuaError::Unsnapshottable`]):
//! - coroutines (a suspended coroutine's stack cannot be rebuilt);
//! - userdata;
//! - functions made after the script loaded (closures created in `init` or `step`, or by
//!   `load`): the reloaded script would not make them.
//!
//! Not captured: objects reachable only from the Lua registry, and the
//! internal layout of tables: a restored table holds the same entries, inserted in the order
//! `next` gave them, but `pairs` may visit them in another order (see the module
//! documentation on determinism).
//!
//! Layout (little-endian; `varint` is unsigned LEB128):
//! magic `CSLUA\0`, format (u32), robot id (u32), tick (u64), the devices' settings in their
//! list order, each as its binding encodes it (`crate::devices`: the scanner's drive as
//! `protocol::ScannerDrive::code`, u8 and f64, and the last `set_angle` f64; the message, 10
//! bytes; the wheels, 2 x f64), LEDs (13 x 3 bytes),
//! 2 generators (seed 32 bytes, stream u64, word position u128), object count (varint), then
//! each object in order (objects 0 to 2 are the roots: the globals, `package.loaded`, the string
//! metatable): `0` new table / `1 id` table that existed at load / `2 id` function
//! that existed at load (id varint); a table continues with its metatable (a value) and its
//! entries (key, value pairs) up to an end tag; a function with its upvalues up to an end tag.
//! A value is a tag: 0 nil, 1 false, 2 true, 3 integer (i64), 4 float (f64 bits), 5 string
//! (varint length, bytes), 6 object (varint index).

use std::collections::HashMap;

use mlua::{Function, Lua, MultiValue, Value, ffi};

use super::robot::Actuators;
use super::{LuaController, LuaError, random};

/// Layout version; bump on any change to the layout above.
pub const LUA_SNAPSHOT_FORMAT: u32 = 3;
/// The largest snapshot a controller writes or reads: what a run stores per robot
/// ([`protocol::SNAPSHOT_BYTES`]). The study's script needs about 9 KiB.
pub const LUA_SNAPSHOT_MAX_BYTES: usize = protocol::SNAPSHOT_BYTES;

const MAGIC: &[u8; 6] = b"CSLUA\0";

const OBJ_NEW_TABLE: u8 = 0;
const OBJ_KNOWN_TABLE: u8 = 1;
const OBJ_KNOWN_FUNCTION: u8 = 2;

const V_NIL: u8 = 0;
const V_FALSE: u8 = 1;
const V_TRUE: u8 = 2;
const V_INT: u8 = 3;
const V_FLOAT: u8 = 4;
const V_STRING: u8 = 5;
const V_OBJECT: u8 = 6;
const V_END: u8 = 0xFF;

/// The tables and functions that exist once the script has loaded, numbered in a walk that
/// gives the same numbers to the same script.
#[derive(Default)]
pub(crate) struct Known {
    /// Held so that the pointers below stay those objects'.
    objects: Vec<Value>,
    by_pointer: HashMap<usize, u32>,
}

/// A key in the walk's sorted order: booleans, then numbers, then strings. Tables and
/// functions used as keys are not followed (their order is not reproducible).
#[derive(PartialEq, PartialOrd)]
enum SortKey {
    Bool(bool),
    Num(f64, u8),
    Str(Vec<u8>),
}

fn sort_key(v: &Value) -> Option<SortKey> {
    Some(match v {
        Value::Boolean(b) => SortKey::Bool(*b),
        Value::Integer(i) => SortKey::Num(*i as f64, 0),
        Value::Number(n) => SortKey::Num(*n, 1),
        Value::String(s) => SortKey::Str(s.as_bytes().to_vec()),
        _ => return None,
    })
}

/// The objects every walk starts from, objects 0 to 2 of a snapshot.
const ROOTS: usize = 3;

fn roots(lua: &Lua) -> mlua::Result<[Value; ROOTS]> {
    Ok([
        Value::Table(lua.globals()),
        lua.named_registry_value::<Value>("_LOADED")?,
        lua.type_metatable::<mlua::LuaString>()
            .map_or(Value::Nil, Value::Table),
    ])
}

/// A Lua function's upvalues (none for a C function).
fn upvalues(lua: &Lua, f: &Function) -> mlua::Result<Vec<Value>> {
    // SAFETY: plain stack operations in a protected call; nothing to drop inside.
    let all: MultiValue = unsafe {
        lua.exec_raw(f, |l| {
            if ffi::lua_iscfunction(l, 1) != 0 {
                return;
            }
            ffi::luaL_checkstack(l, 260, std::ptr::null());
            let mut n = 1;
            while !ffi::lua_getupvalue(l, 1, n).is_null() {
                n += 1;
            }
        })?
    };
    Ok(all.into_iter().skip(1).collect())
}

/// Sets a Lua function's upvalues 1..; returns how many it has taken.
fn set_upvalues(lua: &Lua, f: &Function, values: Vec<Value>) -> mlua::Result<usize> {
    let n = values.len();
    let mut args = MultiValue::with_capacity(n + 1);
    args.push_back(Value::Function(f.clone()));
    args.extend(values);
    // SAFETY: plain stack operations in a protected call; nothing to drop inside.
    unsafe {
        lua.exec_raw::<i64>(args, move |l| {
            let mut set = 0;
            for i in 1..=n as i32 {
                ffi::lua_pushvalue(l, 1 + i);
                if ffi::lua_setupvalue(l, 1, i).is_null() {
                    ffi::lua_settop(l, -2);
                    break;
                }
                set += 1;
            }
            ffi::lua_settop(l, 0);
            ffi::lua_pushinteger(l, set);
        })
    }
    .map(|s| s as usize)
}

impl Known {
    pub(crate) fn collect(lua: &Lua) -> mlua::Result<Known> {
        let mut k = Known::default();
        let mut queue = std::collections::VecDeque::new();
        let see = |k: &mut Known, v: Value, queue: &mut std::collections::VecDeque<Value>| {
            if matches!(v, Value::Table(_) | Value::Function(_)) {
                let p = v.to_pointer() as usize;
                if let std::collections::hash_map::Entry::Vacant(e) = k.by_pointer.entry(p) {
                    e.insert(k.objects.len() as u32);
                    k.objects.push(v.clone());
                    queue.push_back(v);
                }
            }
        };
        for r in roots(lua)? {
            see(&mut k, r, &mut queue);
        }
        while let Some(v) = queue.pop_front() {
            match v {
                Value::Table(t) => {
                    let mut entries: Vec<(SortKey, Value)> = Vec::new();
                    for pair in t.clone().pairs::<Value, Value>() {
                        let (key, value) = pair?;
                        if let Some(sk) = sort_key(&key) {
                            entries.push((sk, value));
                        }
                    }
                    entries
                        .sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
                    for (_, value) in entries {
                        see(&mut k, value, &mut queue);
                    }
                    if let Some(mt) = t.metatable() {
                        see(&mut k, Value::Table(mt), &mut queue);
                    }
                }
                Value::Function(f) => {
                    for u in upvalues(lua, &f)? {
                        see(&mut k, u, &mut queue);
                    }
                }
                _ => {}
            }
        }
        Ok(k)
    }
}

/// What the fast walk stopped at.
#[derive(Clone, Copy)]
enum Bad {
    Coroutine,
    Userdata,
    NewFunction,
}

impl Bad {
    fn what(self) -> &'static str {
        match self {
            Bad::Coroutine => "a coroutine",
            Bad::Userdata => "a userdata",
            Bad::NewFunction => "a function made after the script loaded",
        }
    }

    fn why(self) -> &'static str {
        match self {
            Bad::Coroutine => "a suspended coroutine's stack cannot be rebuilt",
            Bad::Userdata => "its contents are not visible to Lua",
            Bad::NewFunction => {
                "restoring reloads the script, which makes only the functions it makes while loading; define it at the top level of the script"
            }
        }
    }
}

/// The state of the fast walk, outside the protected call so that a Lua error inside skips
/// no destructor.
struct Walk<'a> {
    known: &'a HashMap<usize, u32>,
    index: HashMap<usize, u32>,
    count: u32,
    out: Vec<u8>,
    bad: Option<Bad>,
}

fn varint(out: &mut Vec<u8>, mut x: u64) {
    loop {
        let b = (x & 0x7F) as u8;
        x >>= 7;
        if x == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

/// Encodes the value at stack index `idx` (absolute); objects seen for the first time are
/// appended to the queue table at stack index 1.
///
/// # Safety
/// Inside a protected call, `idx` absolute, stack index 1 the queue table.
unsafe fn value(l: *mut ffi::lua_State, idx: i32, w: &mut Walk<'_>) {
    unsafe {
        match ffi::lua_type(l, idx) {
            ffi::LUA_TNIL => w.out.push(V_NIL),
            ffi::LUA_TBOOLEAN => w.out.push(if ffi::lua_toboolean(l, idx) != 0 {
                V_TRUE
            } else {
                V_FALSE
            }),
            ffi::LUA_TNUMBER => {
                if ffi::lua_isinteger(l, idx) != 0 {
                    w.out.push(V_INT);
                    w.out.extend_from_slice(
                        &ffi::lua_tointegerx(l, idx, std::ptr::null_mut()).to_le_bytes(),
                    );
                } else {
                    w.out.push(V_FLOAT);
                    w.out.extend_from_slice(
                        &ffi::lua_tonumberx(l, idx, std::ptr::null_mut())
                            .to_bits()
                            .to_le_bytes(),
                    );
                }
            }
            ffi::LUA_TSTRING => {
                let mut len = 0usize;
                let p = ffi::lua_tolstring(l, idx, &mut len);
                w.out.push(V_STRING);
                varint(&mut w.out, len as u64);
                w.out
                    .extend_from_slice(std::slice::from_raw_parts(p as *const u8, len));
            }
            t @ (ffi::LUA_TTABLE | ffi::LUA_TFUNCTION) => {
                let p = ffi::lua_topointer(l, idx) as usize;
                if t == ffi::LUA_TFUNCTION && !w.known.contains_key(&p) {
                    w.bad = Some(Bad::NewFunction);
                    return;
                }
                let i = match w.index.get(&p) {
                    Some(&i) => i,
                    None => {
                        let i = w.count;
                        w.count += 1;
                        w.index.insert(p, i);
                        ffi::lua_pushvalue(l, idx);
                        ffi::lua_rawseti(l, 1, ffi::lua_Integer::from(i) + 1);
                        i
                    }
                };
                w.out.push(V_OBJECT);
                varint(&mut w.out, u64::from(i));
            }
            ffi::LUA_TTHREAD => w.bad = Some(Bad::Coroutine),
            _ => w.bad = Some(Bad::Userdata),
        }
    }
}

/// Encodes every object in the queue (stack index 1), appending new ones as they appear.
///
/// # Safety
/// Inside a protected call with the queue table at stack index 1 holding the roots.
unsafe fn objects(l: *mut ffi::lua_State, w: &mut Walk<'_>) {
    unsafe {
        let mut i = 0;
        while i < w.count && w.bad.is_none() {
            ffi::lua_settop(l, 1);
            ffi::lua_rawgeti(l, 1, ffi::lua_Integer::from(i) + 1);
            if !matches!(ffi::lua_type(l, 2), ffi::LUA_TTABLE | ffi::LUA_TFUNCTION) {
                // A root that is missing (no string metatable): an empty table, which a
                // restore refuses as not that root.
                w.out.extend_from_slice(&[OBJ_NEW_TABLE, V_NIL, V_END]);
                i += 1;
                continue;
            }
            let p = ffi::lua_topointer(l, 2) as usize;
            let known = w.known.get(&p).copied();
            if ffi::lua_type(l, 2) == ffi::LUA_TFUNCTION {
                let id = known.expect("only known functions are queued");
                w.out.push(OBJ_KNOWN_FUNCTION);
                varint(&mut w.out, u64::from(id));
                if ffi::lua_iscfunction(l, 2) == 0 {
                    let mut n = 1;
                    while !ffi::lua_getupvalue(l, 2, n).is_null() {
                        value(l, 3, w);
                        ffi::lua_settop(l, 2);
                        if w.bad.is_some() {
                            return;
                        }
                        n += 1;
                    }
                }
                w.out.push(V_END);
            } else {
                match known {
                    Some(id) => {
                        w.out.push(OBJ_KNOWN_TABLE);
                        varint(&mut w.out, u64::from(id));
                    }
                    None => w.out.push(OBJ_NEW_TABLE),
                }
                if ffi::lua_getmetatable(l, 2) != 0 {
                    value(l, 3, w);
                    ffi::lua_settop(l, 2);
                } else {
                    w.out.push(V_NIL);
                }
                ffi::lua_pushnil(l);
                while ffi::lua_next(l, 2) != 0 {
                    value(l, 3, w);
                    value(l, 4, w);
                    if w.bad.is_some() {
                        return;
                    }
                    ffi::lua_settop(l, 3);
                }
                w.out.push(V_END);
            }
            i += 1;
        }
    }
}

fn header(c: &LuaController, out: &mut Vec<u8>) {
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&LUA_SNAPSHOT_FORMAT.to_le_bytes());
    out.extend_from_slice(&c.robot_id.to_le_bytes());
    out.extend_from_slice(&c.tick.to_le_bytes());
    let a = c.actuators();
    crate::devices::encode(&a.devices, out);
    for (seed, stream, pos) in random::save(c.lua()) {
        out.extend_from_slice(&seed);
        out.extend_from_slice(&stream.to_le_bytes());
        out.extend_from_slice(&pos.to_le_bytes());
    }
}

pub(super) fn encode(c: &LuaController) -> Result<Vec<u8>, LuaError> {
    let lua = c.lua();
    let engine = |e: mlua::Error| LuaError::Engine(e.to_string());
    let queue = lua.create_table().map_err(engine)?;
    for (i, r) in roots(lua).map_err(engine)?.into_iter().enumerate() {
        queue.raw_set(i + 1, r).map_err(engine)?;
    }
    let mut w = Walk {
        known: &c.known.by_pointer,
        index: HashMap::new(),
        count: 0,
        out: Vec::with_capacity(16 << 10),
        bad: None,
    };
    // Roots are objects 0 to ROOTS - 1.
    for i in 0..ROOTS {
        let v: Value = queue.raw_get(i + 1).map_err(engine)?;
        let p = v.to_pointer() as usize;
        w.index.insert(p, i as u32);
    }
    w.count = ROOTS as u32;
    // SAFETY: `objects` and `value` only push and read stack slots; the walk state lives
    // outside the protected call.
    let walked = unsafe { lua.exec_raw::<()>(queue.clone(), |l| objects(l, &mut w)) };
    walked.map_err(engine)?;
    if let Some(bad) = w.bad {
        return Err(LuaError::Unsnapshottable {
            path: locate(lua, &c.known, bad).unwrap_or_else(|_| "?".to_string()),
            what: bad.what().to_string(),
            why: bad.why(),
        });
    }
    let mut out = Vec::with_capacity(w.out.len() + 256);
    header(c, &mut out);
    varint(&mut out, u64::from(w.count));
    out.extend_from_slice(&w.out);
    if out.len() > LUA_SNAPSHOT_MAX_BYTES {
        return Err(LuaError::SnapshotTooLarge {
            len: out.len(),
            max: LUA_SNAPSHOT_MAX_BYTES,
        });
    }
    Ok(out)
}

fn key_text(k: &Value) -> String {
    match k {
        Value::String(s) => {
            let s = s.to_string_lossy();
            let ident = !s.is_empty()
                && s.chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if ident {
                format!(".{s}")
            } else {
                format!("[{s:?}]")
            }
        }
        Value::Integer(i) => format!("[{i}]"),
        Value::Number(n) => format!("[{n}]"),
        Value::Boolean(b) => format!("[{b}]"),
        other => format!("[<{}>]", other.type_name()),
    }
}

/// The path of the first value the fast walk refused, found by a walk in the same order that
/// keeps paths (slower, and only on failure).
fn locate(lua: &Lua, known: &Known, bad: Bad) -> mlua::Result<String> {
    let [g, loaded, strings] = roots(lua)?;
    let mut seen: HashMap<usize, ()> = HashMap::new();
    let mut queue = std::collections::VecDeque::new();
    for (v, name) in [
        (g, String::new()),
        (loaded, "package.loaded".to_string()),
        (strings, "getmetatable(\"\")".to_string()),
    ] {
        seen.insert(v.to_pointer() as usize, ());
        queue.push_back((v, name));
    }
    let refused = |v: &Value| match (v, bad) {
        (Value::Thread(_), Bad::Coroutine) => true,
        (Value::UserData(_) | Value::LightUserData(_), Bad::Userdata) => true,
        (Value::Function(f), Bad::NewFunction) => {
            !known.by_pointer.contains_key(&(f.to_pointer() as usize))
        }
        _ => false,
    };
    let join = |base: &str, part: &str| {
        if base.is_empty() {
            part.trim_start_matches('.').to_string()
        } else {
            format!("{base}{part}")
        }
    };
    while let Some((v, path)) = queue.pop_front() {
        let mut children: Vec<(Value, String)> = Vec::new();
        match &v {
            Value::Table(t) => {
                if let Some(mt) = t.metatable() {
                    children.push((
                        Value::Table(mt),
                        format!("getmetatable({})", display(&path)),
                    ));
                }
                for pair in t.clone().pairs::<Value, Value>() {
                    let (k, val) = pair?;
                    children.push((k.clone(), format!("{} (a key)", join(&path, &key_text(&k)))));
                    children.push((val, join(&path, &key_text(&k))));
                }
            }
            Value::Function(f) => {
                for (i, u) in upvalues(lua, f)?.into_iter().enumerate() {
                    children.push((u, format!("upvalue {} of {}", i + 1, display(&path))));
                }
            }
            _ => {}
        }
        for (child, child_path) in children {
            if refused(&child) {
                return Ok(child_path);
            }
            if matches!(child, Value::Table(_) | Value::Function(_))
                && seen.insert(child.to_pointer() as usize, ()).is_none()
            {
                queue.push_back((child, child_path));
            }
        }
    }
    Ok("?".to_string())
}

fn display(path: &str) -> &str {
    if path.is_empty() { "_G" } else { path }
}

/// A value read back, before the objects exist.
enum Val {
    Nil,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Vec<u8>),
    Obj(u32),
}

enum Record {
    Table {
        known: Option<u32>,
        metatable: Val,
        entries: Vec<(Val, Val)>,
    },
    Function {
        known: u32,
        upvalues: Vec<Val>,
    },
}

/// A snapshot's bytes, read front to back; every read checks what is left.
pub(crate) struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

pub(crate) fn malformed(what: impl Into<String>) -> LuaError {
    LuaError::Malformed(what.into())
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], LuaError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| malformed(format!("ends at byte {} inside a field", self.b.len())))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }

    pub(crate) fn array<const N: usize>(&mut self) -> Result<[u8; N], LuaError> {
        Ok(self.take(N)?.try_into().expect("take gives N bytes"))
    }

    pub(crate) fn u8(&mut self) -> Result<u8, LuaError> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, LuaError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn u64(&mut self) -> Result<u64, LuaError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    pub(crate) fn f64(&mut self) -> Result<f64, LuaError> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn varint(&mut self) -> Result<u64, LuaError> {
        let mut x = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.u8()?;
            x |= u64::from(b & 0x7F) << shift;
            if b & 0x80 == 0 {
                return Ok(x);
            }
        }
        Err(malformed(format!("varint too long at byte {}", self.at)))
    }

    fn id(&mut self, count: u32) -> Result<u32, LuaError> {
        let at = self.at;
        let i = self.varint()?;
        u32::try_from(i).ok().filter(|&i| i < count).ok_or_else(|| {
            malformed(format!(
                "object {i} at byte {at} is not below the count {count}"
            ))
        })
    }

    /// A value, or `None` at the end tag.
    fn value(&mut self, count: u32) -> Result<Option<Val>, LuaError> {
        let at = self.at;
        Ok(Some(match self.u8()? {
            V_NIL => Val::Nil,
            V_FALSE => Val::Bool(false),
            V_TRUE => Val::Bool(true),
            V_INT => Val::Int(self.u64()? as i64),
            V_FLOAT => Val::Float(self.f64()?),
            V_STRING => {
                let n = self.varint()?;
                let n = usize::try_from(n).map_err(|_| malformed("string length"))?;
                Val::Str(self.take(n)?.to_vec())
            }
            V_OBJECT => Val::Obj(self.id(count)?),
            V_END => return Ok(None),
            t => return Err(malformed(format!("unknown value tag {t} at byte {at}"))),
        }))
    }

    fn need_value(&mut self, count: u32) -> Result<Val, LuaError> {
        let at = self.at;
        self.value(count)?
            .ok_or_else(|| malformed(format!("end tag at byte {at} where a value belongs")))
    }
}

pub(super) fn decode(c: &mut LuaController, bytes: &[u8]) -> Result<(), LuaError> {
    if bytes.len() > LUA_SNAPSHOT_MAX_BYTES {
        return Err(LuaError::SnapshotTooLarge {
            len: bytes.len(),
            max: LUA_SNAPSHOT_MAX_BYTES,
        });
    }
    let mut r = Reader { b: bytes, at: 0 };
    if r.take(MAGIC.len()).ok() != Some(&MAGIC[..]) {
        return Err(malformed("it does not start with the Lua snapshot magic"));
    }
    let format = r.u32()?;
    if format != LUA_SNAPSHOT_FORMAT {
        return Err(malformed(format!(
            "format {format}, not this engine's {LUA_SNAPSHOT_FORMAT}"
        )));
    }
    let robot = r.u32()?;
    if robot != c.robot_id {
        return Err(malformed(format!(
            "it is robot {robot}'s, not robot {}'s",
            c.robot_id
        )));
    }
    let tick = r.u64()?;
    let devices = crate::devices::decode(&mut r)?;
    let mut gens = [([0u8; 32], 0u64, 0u128); 2];
    for g in &mut gens {
        let seed = r.array::<32>()?;
        let stream = r.u64()?;
        let pos = u128::from_le_bytes(r.array()?);
        // ChaCha8's word position is a 68-bit number.
        if pos >= 1 << 68 {
            return Err(malformed(format!("generator word position {pos}")));
        }
        *g = (seed, stream, pos);
    }
    let count = u32::try_from(r.varint()?).map_err(|_| malformed("object count"))?;
    if count < ROOTS as u32 {
        return Err(malformed(format!("fewer than the {ROOTS} root objects")));
    }
    let known_count = c.known.objects.len() as u32;
    let mut records = Vec::with_capacity(count.min(1 << 16) as usize);
    for i in 0..count {
        let at = r.at;
        let rec = match r.u8()? {
            OBJ_NEW_TABLE | OBJ_KNOWN_TABLE => {
                let known = if r.b[at] == OBJ_KNOWN_TABLE {
                    Some(r.id(known_count)?)
                } else {
                    None
                };
                let metatable = r.need_value(count)?;
                let mut entries = Vec::new();
                while let Some(k) = r.value(count)? {
                    entries.push((k, r.need_value(count)?));
                }
                Record::Table {
                    known,
                    metatable,
                    entries,
                }
            }
            OBJ_KNOWN_FUNCTION => {
                let known = r.id(known_count)?;
                let mut upvalues = Vec::new();
                while let Some(v) = r.value(count)? {
                    upvalues.push(v);
                }
                Record::Function { known, upvalues }
            }
            t => {
                return Err(malformed(format!(
                    "object {i}: unknown kind {t} at byte {at}"
                )));
            }
        };
        records.push(rec);
    }
    if r.at != bytes.len() {
        return Err(malformed(format!(
            "{} bytes after the last object",
            bytes.len() - r.at
        )));
    }

    let lua = c.lua().clone();
    let engine = |e: mlua::Error| LuaError::Engine(e.to_string());
    // The objects first (forward references are allowed), then their contents.
    let mut objs: Vec<Value> = Vec::with_capacity(records.len());
    for (i, rec) in records.iter().enumerate() {
        let v = match rec {
            Record::Table {
                known: Some(id), ..
            } => match &c.known.objects[*id as usize] {
                t @ Value::Table(_) => t.clone(),
                _ => {
                    return Err(malformed(format!(
                        "object {i}: known object {id} is not a table"
                    )));
                }
            },
            Record::Table { known: None, .. } => Value::Table(lua.create_table().map_err(engine)?),
            Record::Function { known, .. } => match &c.known.objects[*known as usize] {
                f @ Value::Function(_) => f.clone(),
                _ => {
                    return Err(malformed(format!(
                        "object {i}: known object {known} is not a function"
                    )));
                }
            },
        };
        objs.push(v);
    }
    let roots = roots(&lua).map_err(engine)?;
    for (i, root) in roots.iter().enumerate() {
        if objs[i].to_pointer() != root.to_pointer() {
            return Err(malformed(format!("object {i} is not root {i}")));
        }
    }
    let to_value = |v: &Val| -> Result<Value, LuaError> {
        Ok(match v {
            Val::Nil => Value::Nil,
            Val::Bool(b) => Value::Boolean(*b),
            Val::Int(i) => Value::Integer(*i),
            Val::Float(f) => Value::Number(*f),
            Val::Str(s) => Value::String(lua.create_string(s).map_err(engine)?),
            Val::Obj(j) => objs[*j as usize].clone(),
        })
    };
    // Every table is emptied and given its metatable before any is filled: a metatable is
    // then empty as it is set, so that no restored table is marked for finalization (a
    // metatable that gained `__gc` after its `setmetatable` never finalized its tables).
    for (i, rec) in records.iter().enumerate() {
        if let Record::Table { .. } = rec {
            let Value::Table(t) = &objs[i] else {
                unreachable!("table records make tables")
            };
            t.clear().map_err(engine)?;
        }
    }
    for (i, rec) in records.iter().enumerate() {
        if let Record::Table { metatable, .. } = rec {
            let Value::Table(t) = &objs[i] else {
                unreachable!("table records make tables")
            };
            let mt = match to_value(metatable)? {
                Value::Nil => None,
                Value::Table(m) => Some(m),
                other => {
                    return Err(malformed(format!(
                        "object {i}: metatable is a {}",
                        other.type_name()
                    )));
                }
            };
            t.set_metatable(mt).map_err(engine)?;
        }
    }
    for (i, rec) in records.iter().enumerate() {
        match rec {
            Record::Table { entries, .. } => {
                let Value::Table(t) = &objs[i] else {
                    unreachable!("table records make tables")
                };
                for (k, v) in entries {
                    let k = to_value(k)?;
                    if k.is_nil() || matches!(k, Value::Number(n) if n.is_nan()) {
                        return Err(malformed(format!("object {i}: a nil or NaN key")));
                    }
                    t.raw_set(k, to_value(v)?).map_err(engine)?;
                }
            }
            Record::Function { upvalues, .. } => {
                let Value::Function(f) = &objs[i] else {
                    unreachable!("function records make functions")
                };
                let values = upvalues
                    .iter()
                    .map(&to_value)
                    .collect::<Result<Vec<_>, _>>()?;
                let n = values.len();
                let set = set_upvalues(&lua, f, values).map_err(engine)?;
                if set != n {
                    return Err(malformed(format!(
                        "object {i}: {n} upvalues, but the reloaded function has {set}"
                    )));
                }
            }
        }
    }

    if let Some(mut a) = lua.app_data_mut::<Actuators>() {
        *a = Actuators { devices };
    }
    random::load(&lua, gens);
    c.tick = tick;
    Ok(())
}
