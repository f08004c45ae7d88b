//! The globals around a script: what stock Lua 5.3 with `LUA_COMPAT_5_2` provides beyond the
//! vendored build, file loading inside the working folder and the script's folder, the
//! deterministic `os`, logging, and the guards that keep the instruction budget uncatchable.

use std::path::{Path, PathBuf};

use mlua::{Function, Lua, MultiValue, Table, Value, Variadic};

use crate::source::{LoadError, load_file};
use crate::{Files, budget, clock};

/// Where a script may load files from: the working folder and the script's own folder, as
/// ARGoS's `package.path` names them. One rule for `dofile`, `loadfile` and `require`: a name
/// resolves against the working folder (an absolute name stays as it is), and the file it
/// names, once `..` and symbolic links are resolved, must lie inside one of the two.
#[derive(Clone, Debug)]
struct Folders {
    work_dir: PathBuf,
    /// The folders as they are on disk (canonical), for the check.
    roots: Vec<PathBuf>,
}

impl Folders {
    fn new(work_dir: &Path, script_dir: &Path) -> Folders {
        let mut roots: Vec<PathBuf> = Vec::new();
        for d in [work_dir, script_dir] {
            if let Ok(c) = std::fs::canonicalize(d)
                && !roots.contains(&c)
            {
                roots.push(c);
            }
        }
        Folders {
            work_dir: work_dir.to_path_buf(),
            roots,
        }
    }

    /// `Ok` when the file it names lies inside the folders; else why not.
    fn check(&self, path: &Path) -> Result<(), String> {
        let real = std::fs::canonicalize(path).map_err(|e| format!("cannot read: {e}"))?;
        if self.roots.iter().any(|r| real.starts_with(r)) {
            return Ok(());
        }
        let folders: Vec<String> = self.roots.iter().map(|r| r.display().to_string()).collect();
        Err(format!(
            "{} lies outside the working folder and the script's folder ({}): a script loads \
             only files inside them",
            real.display(),
            folders.join(", ")
        ))
    }

    /// Loads the file `name` names, if the rule allows it.
    fn load(&self, lua: &Lua, name: &str, env: Option<Table>) -> Result<Function, LoadError> {
        let path = resolve(&self.work_dir, name);
        self.check(&path).map_err(LoadError::Io)?;
        load_file(lua, &path, env)
    }
}

/// The path `name` stands for, resolved against the working folder.
fn resolve(work_dir: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        work_dir.join(p)
    }
}

/// The sandbox's globals, with `dofile`, `loadfile`, `require` and `package` inside `files`,
/// or none of them.
pub(crate) fn install(lua: &Lua, files: Option<Files<'_>>) -> mlua::Result<()> {
    let g = lua.globals();
    install_math(lua, &g)?;
    bit32::install(lua, &g)?;
    install_load(lua, &g)?;
    match files {
        Some(files) => install_files(lua, &g, files)?,
        None => {
            for name in ["dofile", "loadfile", "require", "package"] {
                g.raw_set(name, Value::Nil)?;
            }
        }
    }
    install_os(lua, &g)?;
    install_log(lua, &g)?;
    install_guards(lua, &g)?;
    for name in crate::engine::NOT_IN_LUA53 {
        g.raw_set(*name, Value::Nil)?;
    }
    Ok(())
}

/// Argument `pos` of `fname` as `luaL_checknumber` takes it, or Lua's message.
pub fn number(v: Option<&Value>, fname: &str, pos: usize) -> mlua::Result<f64> {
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

/// `math.pow`, `ldexp`, `frexp`, `cosh`, `sinh`, `tanh`, `log10`, `atan2` as `lmathlib.c`
/// defines them under `LUA_COMPAT_MATHLIB`: the C library's functions on doubles.
fn install_math(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let math: Table = g.get("math")?;
    let unary = |name: &'static str, f: fn(f64) -> f64| -> mlua::Result<()> {
        math.raw_set(
            name,
            lua.create_function(move |_, x: Value| number(Some(&x), name, 1).map(f))?,
        )
    };
    unary("cosh", f64::cosh)?;
    unary("sinh", f64::sinh)?;
    unary("tanh", f64::tanh)?;
    unary("log10", f64::log10)?;
    math.raw_set(
        "pow",
        lua.create_function(|_, (x, y): (Value, Value)| {
            Ok(number(Some(&x), "pow", 1)?.powf(number(Some(&y), "pow", 2)?))
        })?,
    )?;
    math.raw_set(
        "frexp",
        lua.create_function(|_, x: Value| {
            let (m, e) = libm::frexp(number(Some(&x), "frexp", 1)?);
            Ok((m, i64::from(e)))
        })?,
    )?;
    math.raw_set(
        "ldexp",
        lua.create_function(|_, (x, e): (Value, Value)| {
            let x = number(Some(&x), "ldexp", 1)?;
            let e = match e {
                Value::Integer(i) => i,
                Value::Number(n) if n.fract() == 0.0 && n.abs() < 9.2e18 => n as i64,
                Value::Number(_) => {
                    return Err(mlua::Error::runtime(
                        "bad argument #2 to 'ldexp' (number has no integer representation)",
                    ));
                }
                other => {
                    return Err(mlua::Error::runtime(format!(
                        "bad argument #2 to 'ldexp' (number expected, got {})",
                        other.type_name()
                    )));
                }
            };
            // lmathlib casts the exponent to a C int.
            Ok(libm::ldexp(x, e as i32))
        })?,
    )?;
    // lmathlib registers `atan2` as the same C function as `atan`.
    let atan: Value = math.raw_get("atan")?;
    math.raw_set("atan2", atan)?;
    Ok(())
}

/// `load` of text only: a crafted bytecode chunk can crash the interpreter.
fn install_load(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let load: Function = g.raw_get("load")?;
    g.raw_set(
        "load",
        lua.create_function(move |lua, args: Variadic<Value>| {
            let mut args: Vec<Value> = args.into_iter().collect();
            if args.len() < 2 {
                args.resize(2, Value::Nil);
            }
            let text = Value::String(lua.create_string("t")?);
            if args.len() < 3 {
                args.push(text);
            } else {
                args[2] = text;
            }
            load.call::<MultiValue>(MultiValue::from_iter(args))
        })?,
    )?;

    Ok(())
}

/// `dofile`, `loadfile`, and `require` through the script's folder and the working folder
/// (Lua files only).
fn install_files(lua: &Lua, g: &Table, files: Files<'_>) -> mlua::Result<()> {
    let work_dir = files.work_dir.to_path_buf();
    // package.path as ARGoS sets it (the script's folder first), with the default `./?.lua`
    // entries made relative to the working folder.
    let script_dir = match files.script.parent() {
        Some(p) if !p.as_os_str().is_empty() => resolve(&work_dir, &p.display().to_string()),
        _ => work_dir.clone(),
    };
    let folders = Folders::new(&work_dir, &script_dir);
    let within = folders.clone();
    g.raw_set(
        "dofile",
        lua.create_function(move |lua, name: Option<String>| {
            let name = name.ok_or_else(|| {
                mlua::Error::runtime("dofile: reading standard input is not available")
            })?;
            let f = within.load(lua, &name, None).map_err(|e| match e {
                LoadError::Io(why) => mlua::Error::runtime(format!("cannot open {name}: {why}")),
                LoadError::Lua(e) => e,
            })?;
            f.call::<MultiValue>(())
        })?,
    )?;

    let within = folders.clone();
    g.raw_set(
        "loadfile",
        lua.create_function(move |lua, args: Variadic<Value>| {
            let name = match args.first() {
                Some(Value::String(s)) => s.to_str()?.to_string(),
                _ => {
                    return Err(mlua::Error::runtime(
                        "loadfile: a file name is needed (standard input is not available)",
                    ));
                }
            };
            let env = match args.get(2) {
                Some(Value::Table(t)) => Some(t.clone()),
                _ => None,
            };
            match within.load(lua, &name, env) {
                Ok(f) => Ok((Value::Function(f), Value::Nil)),
                Err(e) => {
                    let msg = match e {
                        LoadError::Io(why) => format!("cannot open {name}: {why}"),
                        LoadError::Lua(e) => e.to_string(),
                    };
                    Ok((Value::Nil, Value::String(lua.create_string(msg)?)))
                }
            }
        })?,
    )?;

    let templates: Vec<String> = [&script_dir, &work_dir]
        .iter()
        .flat_map(|d| {
            [
                d.join("?.lua").display().to_string(),
                d.join("?").join("init.lua").display().to_string(),
            ]
        })
        .collect();
    let package: Table = g.raw_get("package")?;
    package.raw_set("path", templates.join(";"))?;
    package.raw_set("cpath", "")?;
    package.raw_set("loadlib", Value::Nil)?;
    let searchers: Table = package.raw_get(crate::engine::SEARCHERS[0])?;
    let preload: Value = searchers.raw_get(1)?;
    let searcher = lua.create_function(move |lua, name: String| {
        let file = name.replace('.', "/");
        let mut tried = String::new();
        for t in &templates {
            let path = PathBuf::from(t.replace('?', &file));
            // Found when it exists at all, so that a FIFO or a file outside the folders is
            // refused with its reason rather than skipped.
            if path.exists() {
                let shown = path.display().to_string();
                let f = folders.load(lua, &shown, None).map_err(|e| match e {
                    LoadError::Io(why) => {
                        mlua::Error::runtime(format!("module '{name}': cannot load {shown}: {why}"))
                    }
                    LoadError::Lua(e) => e,
                })?;
                return Ok((
                    Value::Function(f),
                    Value::String(lua.create_string(path.display().to_string())?),
                ));
            }
            tried.push_str(&format!("\n\tno file '{}'", path.display()));
        }
        Ok((Value::String(lua.create_string(tried)?), Value::Nil))
    })?;
    let list = lua.create_table()?;
    list.raw_set(1, preload)?;
    list.raw_set(2, searcher)?;
    for name in crate::engine::SEARCHERS {
        package.raw_set(*name, list.clone())?;
    }
    Ok(())
}

/// `os` with simulated time only.
fn install_os(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let os = lua.create_table()?;
    os.raw_set(
        "time",
        lua.create_function(|lua, t: Value| {
            if !t.is_nil() {
                return Err(mlua::Error::runtime(
                    "os.time with a date table is not available (only simulated time is)",
                ));
            }
            let c = clock(lua);
            Ok((c.tick as f64 / c.tick_rate).floor() as i64)
        })?,
    )?;
    os.raw_set(
        "clock",
        lua.create_function(|lua, ()| {
            let c = clock(lua);
            Ok(c.tick as f64 / c.tick_rate)
        })?,
    )?;
    os.raw_set(
        "difftime",
        lua.create_function(|_, (a, b): (Value, Option<Value>)| {
            let b = match b {
                Some(v) => number(Some(&v), "difftime", 2)?,
                None => 0.0,
            };
            Ok(number(Some(&a), "difftime", 1)? - b)
        })?,
    )?;
    g.raw_set("os", os)?;
    let debug = lua.create_table()?;
    debug.raw_set(
        "traceback",
        lua.create_function(|lua, args: Variadic<Value>| {
            match args.first() {
                Some(Value::String(_)) | Some(Value::Nil) | None => {}
                Some(other) => return Ok(other.clone()),
            }
            let msg = match args.first() {
                Some(Value::String(s)) => Some(s.to_str()?.to_string()),
                _ => None,
            };
            let level = match args.get(1) {
                Some(Value::Integer(l)) => (*l).max(0) as usize,
                _ => 1,
            };
            Ok(Value::String(lua.traceback(msg.as_deref(), level)?))
        })?,
    )?;
    g.raw_set("debug", debug)?;
    g.raw_set("io", Value::Nil)?;
    Ok(())
}

/// One line from the arguments, as ARGoS's logger writes them (booleans as 1 or 0, other
/// values that are not numbers or strings by their type name).
pub fn log_line(args: &[Value]) -> mlua::Result<String> {
    let mut line = String::new();
    for v in args {
        match v {
            Value::Boolean(b) => line.push(if *b { '1' } else { '0' }),
            Value::Integer(_) | Value::Number(_) | Value::String(_) => {
                line.push_str(&v.to_string()?)
            }
            other => line.push_str(other.type_name()),
        }
    }
    Ok(line)
}

/// `log` and `logerr` (both on target `lua` at debug level, `logerr` marked `err`): the
/// line is made only when it will be written, so a script that logs every tick costs nothing
/// more unless `RUST_LOG=lua=debug` asks for it.
fn install_log(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let log = lua.create_function(|lua, args: Variadic<Value>| write_log(lua, &args, false))?;
    g.raw_set("print", log.clone())?;
    g.raw_set("log", log)?;
    g.raw_set(
        "logerr",
        lua.create_function(|lua, args: Variadic<Value>| write_log(lua, &args, true))?,
    )?;
    Ok(())
}

/// One line of `log` (`err` false) or `logerr`, with the robot (a controller's) and the tick.
fn write_log(lua: &Lua, args: &[Value], err: bool) -> mlua::Result<()> {
    if !tracing::enabled!(target: "lua", tracing::Level::DEBUG) {
        return Ok(());
    }
    let c = clock(lua);
    let line = log_line(args)?;
    match (c.robot, err) {
        (Some(robot), false) => tracing::debug!(target: "lua", robot, tick = c.tick, "{line}"),
        (Some(robot), true) => {
            tracing::debug!(target: "lua", robot, tick = c.tick, err = true, "{line}")
        }
        (None, false) => tracing::debug!(target: "lua", tick = c.tick, "{line}"),
        (None, true) => tracing::debug!(target: "lua", tick = c.tick, err = true, "{line}"),
    }
    Ok(())
}

/// `pcall`, `xpcall` and `coroutine.resume` that re-raise an exhausted budget and a memory
/// error, `setmetatable` that refuses finalizers, and `ipairs` that honours `__ipairs`
/// (`LUA_COMPAT_IPAIRS`). Written in Lua so that a coroutine may still
/// yield inside a `pcall`.
fn install_guards(lua: &Lua, g: &Table) -> mlua::Result<()> {
    let check = lua.create_function(|lua, ()| {
        if budget::exhausted(lua) {
            Err(budget::error(lua))
        } else {
            Ok(())
        }
    })?;
    lua.load(
        r#"
        local check, pcall, xpcall, resume, ipairs, getmetatable, rawget, type =
            ...
        local tostring, error, find, setmetatable = tostring, error, string.find, setmetatable
        -- An error raised by the engine's functions arrives as a userdata: give the script
        -- its message, as ARGoS's C functions give one. A state out of memory stops its
        -- call, as the budget does: caught, each retry would cost a full collection.
        local function pass(ok, ...)
            check()
            if not ok then
                local e = (...)
                if type(e) == "userdata" then e = tostring(e) end
                if type(e) == "string" and find(e, "not enough memory", 1, true) then
                    error(e, 0)
                end
                if type((...)) == "userdata" then return false, e end
            end
            return ok, ...
        end
        -- Lua runs a finalizer with hooks off, so the instruction budget could not stop one
        -- that loops (in a step, or as the state closes): a table is only ever finalized if
        -- its metatable has `__gc` when it is set, so refusing that refuses them all.
        _G.setmetatable = function(t, mt)
            if type(mt) == "table" and rawget(mt, "__gc") ~= nil then
                error("setmetatable: a metatable with __gc is refused (finalizers run with " ..
                    "hooks off, out of the instruction budget's reach)", 2)
            end
            return (setmetatable(t, mt))
        end
        _G.pcall = function(...) return pass(pcall(...)) end
        _G.xpcall = function(...) return pass(xpcall(...)) end
        coroutine.resume = function(...) return pass(resume(...)) end
        _G.ipairs = function(t)
            local mt = getmetatable(t)
            local h = type(mt) == "table" and rawget(mt, "__ipairs")
            if h then
                local f, s, i = h(t)
                return f, s, i
            end
            return ipairs(t)
        end
        "#,
    )
    .set_name(format!("={}", crate::GUARDS_CHUNK))
    .call::<()>((
        check,
        g.raw_get::<Value>("pcall")?,
        g.raw_get::<Value>("xpcall")?,
        g.raw_get::<Table>("coroutine")?
            .raw_get::<Value>("resume")?,
        g.raw_get::<Value>("ipairs")?,
        // The raw metatable, as luaL_getmetafield reads it (not `__metatable`).
        lua.create_function(|_, v: Value| {
            Ok(match v {
                Value::Table(t) => t.metatable().map(Value::Table).unwrap_or(Value::Nil),
                _ => Value::Nil,
            })
        })?,
        g.raw_get::<Value>("rawget")?,
        g.raw_get::<Value>("type")?,
    ))
}

pub mod bit32 {
    //! Lua 5.2's `bit32`, as `lbitlib.c` defines it under `LUA_COMPAT_BITLIB`: numbers are
    //! taken as integers modulo 2^32 and results are unsigned 32-bit integers.

    use mlua::{Lua, Table, Value, Variadic};

    const BITS: i64 = 32;
    const ALL: u64 = 0xFFFF_FFFF;

    fn arg(v: Option<&Value>, name: &str, pos: usize) -> mlua::Result<u64> {
        match v {
            Some(Value::Integer(i)) => Ok(*i as u64 & ALL),
            Some(Value::Number(n)) if n.fract() == 0.0 && n.abs() < 9.2e18 => {
                Ok(*n as i64 as u64 & ALL)
            }
            Some(Value::Number(_)) => Err(mlua::Error::runtime(format!(
                "bad argument #{pos} to '{name}' (number has no integer representation)"
            ))),
            Some(other) => Err(mlua::Error::runtime(format!(
                "bad argument #{pos} to '{name}' (number expected, got {})",
                other.type_name()
            ))),
            None => Err(mlua::Error::runtime(format!(
                "bad argument #{pos} to '{name}' (number expected, got no value)"
            ))),
        }
    }

    fn int(v: Option<&Value>, name: &str, pos: usize) -> mlua::Result<i64> {
        match v {
            Some(Value::Integer(i)) => Ok(*i),
            Some(Value::Number(n)) if n.fract() == 0.0 && n.abs() < 9.2e18 => Ok(*n as i64),
            _ => arg(v, name, pos).map(|u| u as i64),
        }
    }

    fn fold(args: &[Value], name: &str, init: u64, f: fn(u64, u64) -> u64) -> mlua::Result<u64> {
        let mut r = init;
        for (i, v) in args.iter().enumerate() {
            r = f(r, arg(Some(v), name, i + 1)?);
        }
        Ok(r & ALL)
    }

    fn shift(r: u64, i: i64) -> u64 {
        if i < 0 {
            if i <= -BITS { 0 } else { (r >> (-i)) & ALL }
        } else if i >= BITS {
            0
        } else {
            (r << i) & ALL
        }
    }

    fn rotate(r: u64, i: i64) -> u64 {
        let i = (i & (BITS - 1)) as u32;
        let r = r as u32;
        u64::from(r.rotate_left(i))
    }

    /// lbitlib's `fieldargs`: field and width, checked.
    fn field(args: &[Value], name: &str, fpos: usize) -> mlua::Result<(u32, u32)> {
        let f = int(args.get(fpos - 1), name, fpos)?;
        let w = match args.get(fpos) {
            None | Some(Value::Nil) => 1,
            v => int(v, name, fpos + 1)?,
        };
        if f < 0 {
            return Err(mlua::Error::runtime(format!(
                "bad argument #{fpos} to '{name}' (field cannot be negative)"
            )));
        }
        if w <= 0 {
            return Err(mlua::Error::runtime(format!(
                "bad argument #{} to '{name}' (width must be positive)",
                fpos + 1
            )));
        }
        if f + w > BITS {
            return Err(mlua::Error::runtime(format!(
                "trying to access non-existent bits in '{name}'"
            )));
        }
        Ok((f as u32, w as u32))
    }

    fn mask(w: u32) -> u64 {
        (ALL >> (BITS as u32 - w)) & ALL
    }

    fn u(x: u64) -> Value {
        Value::Integer(x as i64)
    }

    pub fn install(lua: &Lua, g: &Table) -> mlua::Result<()> {
        let t = lua.create_table()?;
        macro_rules! def {
            ($name:literal, |$args:ident| $body:expr) => {
                t.raw_set(
                    $name,
                    lua.create_function(|_, $args: Variadic<Value>| -> mlua::Result<Value> {
                        $body
                    })?,
                )?;
            };
        }
        def!("band", |a| Ok(u(fold(&a, "band", ALL, |r, x| r & x)?)));
        def!("bor", |a| Ok(u(fold(&a, "bor", 0, |r, x| r | x)?)));
        def!("bxor", |a| Ok(u(fold(&a, "bxor", 0, |r, x| r ^ x)?)));
        def!("btest", |a| Ok(Value::Boolean(
            fold(&a, "btest", ALL, |r, x| r & x)? != 0
        )));
        def!("bnot", |a| Ok(u(!arg(a.first(), "bnot", 1)? & ALL)));
        def!("lshift", |a| Ok(u(shift(
            arg(a.first(), "lshift", 1)?,
            int(a.get(1), "lshift", 2)?
        ))));
        def!("rshift", |a| Ok(u(shift(
            arg(a.first(), "rshift", 1)?,
            int(a.get(1), "rshift", 2)?.saturating_neg()
        ))));
        def!("arshift", |a| {
            let r = arg(a.first(), "arshift", 1)?;
            let i = int(a.get(1), "arshift", 2)?;
            if i < 0 || r & (1 << 31) == 0 {
                Ok(u(shift(r, i.saturating_neg())))
            } else if i >= BITS {
                Ok(u(ALL))
            } else {
                Ok(u(((r >> i) | !(ALL >> i)) & ALL))
            }
        });
        def!("lrotate", |a| Ok(u(rotate(
            arg(a.first(), "lrotate", 1)?,
            int(a.get(1), "lrotate", 2)?
        ))));
        def!("rrotate", |a| Ok(u(rotate(
            arg(a.first(), "rrotate", 1)?,
            int(a.get(1), "rrotate", 2)?.wrapping_neg()
        ))));
        def!("extract", |a| {
            let r = arg(a.first(), "extract", 1)?;
            let (f, w) = field(&a, "extract", 2)?;
            Ok(u((r >> f) & mask(w)))
        });
        def!("replace", |a| {
            let r = arg(a.first(), "replace", 1)?;
            let v = arg(a.get(1), "replace", 2)?;
            let (f, w) = field(&a, "replace", 3)?;
            let m = mask(w);
            Ok(u(((r & !(m << f)) | ((v & m) << f)) & ALL))
        });
        g.raw_set("bit32", t)?;
        Ok(())
    }
}
