//! `robot.random` with ARGoS's argument forms and formulas (`lua_utility.cpp`, `rng.cpp`), and
//! `math.random` / `math.randomseed` with Lua 5.3's, each on its own ChaCha8 stream of the run
//! seed.
//!
//! ARGoS maps a 32-bit draw x into a range as `x / (2^32 - 1) * span + min`, so its
//! `uniform()` is in [0, 1] (1 with probability 2^-32) and `uniform_int(n)` truncates into
//! [0, n]; the same mapping is used here on this engine's generator.

use mlua::{Lua, Table, Value, Variadic};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{LUA_MATH_STREAM_BASE, LUA_RANDOM_STREAM_BASE, LuaConfig};

/// Both generators of one robot, kept in the Lua state's app data.
pub(crate) struct Rngs {
    pub robot: ChaCha8Rng,
    pub math: ChaCha8Rng,
    pub run_seed: u64,
    pub robot_id: u32,
}

impl Rngs {
    pub fn new(run_seed: u64, robot_id: u32) -> Rngs {
        let mut robot = ChaCha8Rng::seed_from_u64(run_seed);
        robot.set_stream(LUA_RANDOM_STREAM_BASE + u64::from(robot_id));
        Rngs {
            robot,
            math: math_rng(run_seed, robot_id, None),
            run_seed,
            robot_id,
        }
    }
}

/// The `math.random` generator: from the run seed alone, or, after `math.randomseed(x)`, from
/// the run seed and x together.
fn math_rng(run_seed: u64, robot_id: u32, reseed: Option<i64>) -> ChaCha8Rng {
    let mut rng = match reseed {
        None => ChaCha8Rng::seed_from_u64(run_seed),
        Some(x) => {
            let mut key = [0u8; 32];
            key[..8].copy_from_slice(&run_seed.to_le_bytes());
            key[8..16].copy_from_slice(&x.to_le_bytes());
            key[16] = 1;
            ChaCha8Rng::from_seed(key)
        }
    };
    rng.set_stream(LUA_MATH_STREAM_BASE + u64::from(robot_id));
    rng
}

/// ARGoS's `INT_RANGE.NormalizeValue(Uniform32bit())`: in [0, 1].
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    f64::from(rng.next_u32()) / f64::from(u32::MAX)
}

fn uniform(rng: &mut ChaCha8Rng, min: f64, max: f64) -> f64 {
    unit(rng) * (max - min) + min
}

fn number(v: &Value, fname: &str, pos: usize) -> mlua::Result<f64> {
    match v {
        Value::Integer(i) => Ok(*i as f64),
        Value::Number(n) => Ok(*n),
        other => Err(mlua::Error::runtime(format!(
            "bad argument #{pos} to '{fname}' (number expected, got {})",
            other.type_name()
        ))),
    }
}

fn with_rng<T>(lua: &Lua, f: impl FnOnce(&mut Rngs) -> T) -> T {
    let mut r = lua
        .app_data_mut::<Rngs>()
        .expect("the generators are set at creation");
    f(&mut r)
}

fn arity(name: &str, args: &Variadic<Value>, allowed: &[usize], expects: &str) -> mlua::Result<()> {
    if allowed.contains(&args.len()) {
        Ok(())
    } else {
        Err(mlua::Error::runtime(format!(
            "robot.random.{name}() expects {expects}"
        )))
    }
}

/// ARGoS's `Gaussian(stddev, mean)`: the polar Box-Muller method.
fn gaussian(rng: &mut ChaCha8Rng, stddev: f64, mean: f64) -> f64 {
    loop {
        let a = uniform(rng, -1.0, 1.0);
        let b = uniform(rng, -1.0, 1.0);
        let s = a * a + b * b;
        if s < 1.0 {
            return mean + stddev * a * (-2.0 * s.ln() / s).sqrt();
        }
    }
}

/// ARGoS's `Poisson(mean)`: Devroye's inversion by sequential search.
fn poisson(rng: &mut ChaCha8Rng, mean: f64) -> i64 {
    let mut k: i64 = 0;
    let mut p = (-mean).exp();
    let mut s = p;
    let u = unit(rng);
    // ARGoS loops while u > s; s reaches 1 only up to rounding, so bound the search where s
    // has stopped growing.
    while u > s {
        k += 1;
        p *= mean / k as f64;
        let next = s + p;
        if next == s {
            break;
        }
        s = next;
    }
    k
}

pub(super) fn install(lua: &Lua, cfg: &LuaConfig) -> mlua::Result<()> {
    lua.set_app_data(Rngs::new(cfg.seed, cfg.robot_id));
    let random = lua.create_table()?;
    random.raw_set(
        "uniform",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("uniform", &a, &[0, 1, 2], "0, 1, or 2 arguments")?;
            let (min, max) = match a.len() {
                0 => (0.0, 1.0),
                1 => (0.0, number(&a[0], "uniform", 1)?),
                _ => (number(&a[0], "uniform", 1)?, number(&a[1], "uniform", 2)?),
            };
            Ok(with_rng(lua, |r| uniform(&mut r.robot, min, max)))
        })?,
    )?;
    random.raw_set(
        "uniform_int",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("uniform_int", &a, &[1, 2], "1 or 2 arguments")?;
            let (min, max) = match a.len() {
                1 => (0.0, number(&a[0], "uniform_int", 1)?.floor()),
                _ => (
                    number(&a[0], "uniform_int", 1)?.floor(),
                    number(&a[1], "uniform_int", 2)?.floor(),
                ),
            };
            // Truncated to an integer, returned as a float, as ARGoS pushes it.
            Ok(with_rng(lua, |r| uniform(&mut r.robot, min, max).trunc()))
        })?,
    )?;
    random.raw_set(
        "bernoulli",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("bernoulli", &a, &[0, 1], "0 or 1 arguments")?;
            let p = match a.first() {
                Some(v) => number(v, "bernoulli", 1)?,
                None => 0.5,
            };
            Ok(with_rng(lua, |r| {
                f64::from(r.robot.next_u32()) < p * f64::from(u32::MAX)
            }))
        })?,
    )?;
    random.raw_set(
        "gaussian",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("gaussian", &a, &[1, 2], "1 or 2 arguments")?;
            let stddev = number(&a[0], "gaussian", 1)?;
            let mean = match a.get(1) {
                Some(v) => number(v, "gaussian", 2)?,
                None => 0.0,
            };
            Ok(with_rng(lua, |r| gaussian(&mut r.robot, stddev, mean)))
        })?,
    )?;
    random.raw_set(
        "exponential",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("exponential", &a, &[1], "1 argument")?;
            let mean = number(&a[0], "exponential", 1)?;
            Ok(with_rng(lua, |r| -unit(&mut r.robot).ln() * mean))
        })?,
    )?;
    random.raw_set(
        "poisson",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("poisson", &a, &[1], "1 argument")?;
            let mean = number(&a[0], "poisson", 1)?;
            Ok(with_rng(lua, |r| poisson(&mut r.robot, mean)))
        })?,
    )?;
    let robot: Table = lua
        .globals()
        .raw_get("robot")
        .or_else(|_| lua.create_table())?;
    robot.raw_set("random", random)?;
    lua.globals().raw_set("robot", robot)?;

    let math: Table = lua.globals().raw_get("math")?;
    math.raw_set(
        "random",
        lua.create_function(|lua, a: Variadic<Value>| {
            // lmathlib.c (5.3): a double in [0, 1), scaled for the integer forms.
            let r = with_rng(lua, |r| {
                (r.math.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
            });
            let (low, up) = match a.len() {
                0 => return Ok(Value::Number(r)),
                1 => (1, integer(&a[0], 1)?),
                2 => (integer(&a[0], 1)?, integer(&a[1], 2)?),
                _ => return Err(mlua::Error::runtime("wrong number of arguments")),
            };
            if low > up {
                return Err(mlua::Error::runtime(
                    "bad argument #1 to 'random' (interval is empty)",
                ));
            }
            if !(low >= 0 || up <= i64::MAX + low) {
                return Err(mlua::Error::runtime(
                    "bad argument #1 to 'random' (interval too large)",
                ));
            }
            let scaled = r * ((up.wrapping_sub(low)) as f64 + 1.0);
            Ok(Value::Integer((scaled as i64).wrapping_add(low)))
        })?,
    )?;
    math.raw_set(
        "randomseed",
        lua.create_function(|lua, x: Value| {
            // lmathlib casts the number to an integer.
            let x = number(&x, "randomseed", 1)? as i64;
            with_rng(lua, |r| r.math = math_rng(r.run_seed, r.robot_id, Some(x)));
            Ok(())
        })?,
    )?;
    Ok(())
}

fn integer(v: &Value, pos: usize) -> mlua::Result<i64> {
    match v {
        Value::Integer(i) => Ok(*i),
        Value::Number(n) if n.fract() == 0.0 && n.abs() < 9.2e18 => Ok(*n as i64),
        Value::Number(_) => Err(mlua::Error::runtime(format!(
            "bad argument #{pos} to 'random' (number has no integer representation)"
        ))),
        other => Err(mlua::Error::runtime(format!(
            "bad argument #{pos} to 'random' (number expected, got {})",
            other.type_name()
        ))),
    }
}

/// The generators' state for a snapshot: (seed, stream, word position) of each.
pub(crate) fn save(lua: &Lua) -> [([u8; 32], u64, u128); 2] {
    with_rng(lua, |r| {
        [
            (
                r.robot.get_seed(),
                r.robot.get_stream(),
                r.robot.get_word_pos(),
            ),
            (
                r.math.get_seed(),
                r.math.get_stream(),
                r.math.get_word_pos(),
            ),
        ]
    })
}

pub(crate) fn load(lua: &Lua, state: [([u8; 32], u64, u128); 2]) {
    let make = |(seed, stream, pos): ([u8; 32], u64, u128)| {
        let mut g = ChaCha8Rng::from_seed(seed);
        g.set_stream(stream);
        g.set_word_pos(pos);
        g
    };
    with_rng(lua, |r| {
        r.robot = make(state[0]);
        r.math = make(state[1]);
    });
}
