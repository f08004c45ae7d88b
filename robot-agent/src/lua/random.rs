//! `robot.random` with ARGoS's argument forms and formulas (`lua_utility.cpp`, `rng.cpp`) on a
//! ChaCha8 stream of the run seed of its own per robot; `math.random` is the sandbox's
//! ([`lua_sandbox::random`]), on another.
//!
//! ARGoS maps a 32-bit draw x into a range as `x / (2^32 - 1) * span + min`, so its
//! `uniform()` is in [0, 1] (1 with probability 2^-32) and `uniform_int(n)` truncates into
//! [0, n]; the same mapping is used here on this engine's generator.

use lua_sandbox::MathRandom;
use lua_sandbox::number;
use mlua::{Lua, Table, Value, Variadic};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{LUA_MATH_STREAM_BASE, LUA_RANDOM_STREAM_BASE, LuaConfig};

/// `robot.random`'s generator of one robot, kept in the Lua state's app data.
pub(crate) struct Rngs {
    pub robot: ChaCha8Rng,
}

impl Rngs {
    pub fn new(run_seed: u64, robot_id: u32) -> Rngs {
        let mut robot = ChaCha8Rng::seed_from_u64(run_seed);
        robot.set_stream(LUA_RANDOM_STREAM_BASE + u64::from(robot_id));
        Rngs { robot }
    }
}

/// The stream of robot `robot_id`'s `math.random`.
pub(super) fn math_stream(robot_id: u32) -> u64 {
    LUA_MATH_STREAM_BASE + u64::from(robot_id)
}

/// ARGoS's `INT_RANGE.NormalizeValue(Uniform32bit())`: in [0, 1].
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    f64::from(rng.next_u32()) / f64::from(u32::MAX)
}

fn uniform(rng: &mut ChaCha8Rng, min: f64, max: f64) -> f64 {
    unit(rng) * (max - min) + min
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

/// The largest mean `robot.random.poisson` takes: far beyond any count a controller draws, and
/// where the rejection method's arithmetic still resolves every integer (2^40 > 10^12).
pub(crate) const POISSON_MAX_MEAN: f64 = 1e12;

/// Means up to this one are drawn as ARGoS draws them: `exp(-mean)` is a normal double there
/// (it turns subnormal past 708, losing precision, and 0 past 745).
const POISSON_INVERSION_MAX_MEAN: f64 = 700.0;

/// `robot.random.poisson(mean)`: ARGoS's `Poisson` (Devroye's inversion by sequential search)
/// for means up to [`POISSON_INVERSION_MAX_MEAN`], the same draws; beyond, where `exp(-mean)`
/// loses its precision and then vanishes (ARGoS's loop never ends there), Hörmann's
/// transformed rejection with squeeze (PTRS), which is exact and takes a few draws whatever
/// the mean. A mean that is negative, not finite, or above [`POISSON_MAX_MEAN`] is refused.
fn poisson(rng: &mut ChaCha8Rng, mean: f64) -> Result<i64, String> {
    if !(0.0..=POISSON_MAX_MEAN).contains(&mean) {
        return Err(format!(
            "bad argument #1 to 'poisson' (the mean must be a number from 0 to {POISSON_MAX_MEAN:e}, got {mean})"
        ));
    }
    if mean > POISSON_INVERSION_MAX_MEAN {
        return Ok(poisson_ptrs(rng, mean));
    }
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
    Ok(k)
}

/// W. Hörmann, "The transformed rejection method for generating Poisson random variables",
/// Insurance: Mathematics and Economics 12 (1993), algorithm PTRS, for means of 10 or more,
/// with `libm`'s functions so that every machine draws the same.
fn poisson_ptrs(rng: &mut ChaCha8Rng, mean: f64) -> i64 {
    let slam = mean.sqrt();
    let loglam = libm::log(mean);
    let b = 0.931 + 2.53 * slam;
    let a = -0.059 + 0.02483 * b;
    let invalpha = 1.1239 + 1.1328 / (b - 3.4);
    let vr = 0.9277 - 3.6224 / (b - 2.0);
    loop {
        let u = unit(rng) - 0.5;
        let v = unit(rng);
        let us = 0.5 - u.abs();
        let k = libm::floor((2.0 * a / us + b) * u + mean + 0.43);
        if us >= 0.07 && v <= vr {
            return k as i64;
        }
        // An infinite k comes of u = -0.5 or 0.5 (us = 0), once in 2^32 draws.
        if k < 0.0 || !k.is_finite() || (us < 0.013 && v > us) {
            continue;
        }
        if libm::log(v) + libm::log(invalpha) - libm::log(a / (us * us) + b)
            <= -mean + k * loglam - libm::lgamma(k + 1.0)
        {
            return k as i64;
        }
    }
}

/// `robot.random`, on robot `cfg.robot_id`'s stream of the run seed.
pub(super) fn install(lua: &Lua, cfg: &LuaConfig) -> mlua::Result<()> {
    lua.set_app_data(Rngs::new(cfg.seed, cfg.robot_id));
    let random = lua.create_table()?;
    random.raw_set(
        "uniform",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("uniform", &a, &[0, 1, 2], "0, 1, or 2 arguments")?;
            let (min, max) = match a.len() {
                0 => (0.0, 1.0),
                1 => (0.0, number(a.first(), "uniform", 1)?),
                _ => (
                    number(a.first(), "uniform", 1)?,
                    number(a.get(1), "uniform", 2)?,
                ),
            };
            Ok(with_rng(lua, |r| uniform(&mut r.robot, min, max)))
        })?,
    )?;
    random.raw_set(
        "uniform_int",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("uniform_int", &a, &[1, 2], "1 or 2 arguments")?;
            let (min, max) = match a.len() {
                1 => (0.0, number(a.first(), "uniform_int", 1)?.floor()),
                _ => (
                    number(a.first(), "uniform_int", 1)?.floor(),
                    number(a.get(1), "uniform_int", 2)?.floor(),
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
                Some(v) => number(Some(v), "bernoulli", 1)?,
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
            let stddev = number(a.first(), "gaussian", 1)?;
            let mean = match a.get(1) {
                Some(v) => number(Some(v), "gaussian", 2)?,
                None => 0.0,
            };
            Ok(with_rng(lua, |r| gaussian(&mut r.robot, stddev, mean)))
        })?,
    )?;
    random.raw_set(
        "exponential",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("exponential", &a, &[1], "1 argument")?;
            let mean = number(a.first(), "exponential", 1)?;
            Ok(with_rng(lua, |r| -unit(&mut r.robot).ln() * mean))
        })?,
    )?;
    random.raw_set(
        "poisson",
        lua.create_function(|lua, a: Variadic<Value>| {
            arity("poisson", &a, &[1], "1 argument")?;
            let mean = number(a.first(), "poisson", 1)?;
            with_rng(lua, |r| poisson(&mut r.robot, mean)).map_err(mlua::Error::runtime)
        })?,
    )?;
    let robot: Table = lua
        .globals()
        .raw_get("robot")
        .or_else(|_| lua.create_table())?;
    robot.raw_set("random", random)?;
    lua.globals().raw_set("robot", robot)?;

    Ok(())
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
            lua_sandbox::random::with(lua, |m: &mut MathRandom| {
                (m.rng.get_seed(), m.rng.get_stream(), m.rng.get_word_pos())
            }),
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
    with_rng(lua, |r| r.robot = make(state[0]));
    lua_sandbox::random::with(lua, |m| m.rng = make(state[1]));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng() -> ChaCha8Rng {
        Rngs::new(11, 3).robot
    }

    /// Mean and variance of `n` draws.
    fn moments(mean: f64, n: usize) -> (f64, f64) {
        let mut r = rng();
        let draws: Vec<f64> = (0..n)
            .map(|_| poisson(&mut r, mean).unwrap() as f64)
            .collect();
        let m = draws.iter().sum::<f64>() / n as f64;
        let v = draws.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
        (m, v)
    }

    /// Where ARGoS's inversion loses its precision (past 708) or returns 1 (past 745), and far
    /// beyond, the draws have the Poisson distribution's mean and variance (both the mean):
    /// within 5 standard errors, for a fixed seed.
    #[test]
    fn poisson_draws_have_the_mean_and_variance_asked_for() {
        let n = 20_000;
        for mean in [3.5, 120.0, 700.0, 701.0, 740.0, 746.0, 1e4, 1e6, 1e12] {
            let (m, v) = moments(mean, n);
            let se_mean = (mean / n as f64).sqrt();
            assert!(
                (m - mean).abs() < 5.0 * se_mean,
                "mean {mean}: drew mean {m}"
            );
            // The variance of a sample variance of a Poisson is about 2 mean^2 / n.
            let se_var = (2.0 * mean * mean / n as f64).sqrt();
            assert!(
                (v - mean).abs() < 5.0 * se_var,
                "mean {mean}: drew variance {v}"
            );
        }
    }

    /// Up to 700 the draws are ARGoS's inversion, one uniform each: the same as before the
    /// rejection method took over the large means.
    #[test]
    fn small_means_are_drawn_by_inversion_from_one_uniform() {
        let (mut a, mut b) = (rng(), rng());
        for mean in [0.0, 0.5, 4.0, 80.0, 700.0] {
            let k = poisson(&mut a, mean).unwrap();
            let u = unit(&mut b);
            // The smallest k whose cumulative probability reaches u.
            let cdf = |k: i64| -> f64 {
                let mut p = (-mean).exp();
                let mut s = p;
                for i in 1..=k {
                    p *= mean / i as f64;
                    s += p;
                }
                s
            };
            assert!(
                u <= cdf(k) && (k == 0 || u > cdf(k - 1)),
                "mean {mean}: {k} for {u}"
            );
        }
    }

    #[test]
    fn poisson_refuses_means_it_cannot_draw() {
        let mut r = rng();
        for bad in [-1.0, -1e-300, f64::NAN, f64::INFINITY, 2e12] {
            let e = poisson(&mut r, bad).unwrap_err();
            assert!(e.contains("bad argument #1 to 'poisson'"), "{bad}: {e}");
        }
    }
}
