//! `math.random` and `math.randomseed` with Lua 5.3's argument forms and formulas, drawn from
//! one ChaCha8 stream of the run seed that the state's owner names (a robot's controller its
//! robot's, loop functions their own), so that a run draws the same numbers on every machine
//! and in every process layout. `math.randomseed(x)` restarts the generator from the run
//! seed and x together: a script that seeds itself still gives the same run for the same run
//! seed, and different runs for different ones.

use mlua::{Lua, Value, Variadic};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `math.random`'s generator, in the state's app data.
pub struct MathRandom {
    pub rng: ChaCha8Rng,
    run_seed: u64,
    stream: u64,
}

impl MathRandom {
    /// The generator from the run seed alone, on `stream`.
    pub fn new(run_seed: u64, stream: u64) -> MathRandom {
        MathRandom {
            rng: Self::generator(run_seed, stream, None),
            run_seed,
            stream,
        }
    }

    /// From the run seed alone, or, after `math.randomseed(x)`, from the run seed and x
    /// together.
    fn generator(run_seed: u64, stream: u64, reseed: Option<i64>) -> ChaCha8Rng {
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
        rng.set_stream(stream);
        rng
    }

    /// `math.randomseed(x)`.
    pub fn reseed(&mut self, x: i64) {
        self.rng = Self::generator(self.run_seed, self.stream, Some(x));
    }

    /// lmathlib.c (5.3): a double in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The state's generator, for a snapshot to save or put back.
pub fn with<T>(lua: &Lua, f: impl FnOnce(&mut MathRandom) -> T) -> T {
    let mut r = lua
        .app_data_mut::<MathRandom>()
        .expect("the generator is set at creation");
    f(&mut r)
}

/// `math.random` and `math.randomseed` on [`MathRandom::new`]`(run_seed, stream)`.
pub(crate) fn install(lua: &Lua, run_seed: u64, stream: u64) -> mlua::Result<()> {
    lua.set_app_data(MathRandom::new(run_seed, stream));
    let math: mlua::Table = lua.globals().raw_get("math")?;
    math.raw_set(
        "random",
        lua.create_function(|lua, a: Variadic<Value>| {
            // A double in [0, 1), scaled for the integer forms.
            let r = with(lua, MathRandom::unit);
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
            let x = crate::environment::number(Some(&x), "randomseed", 1)? as i64;
            with(lua, |r| r.reseed(x));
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

#[cfg(all(test, feature = "lua53"))]
mod tests {
    use super::*;

    /// Draws of `math.random` after `prelude` in a fresh state on `stream` of `seed`.
    fn draws(seed: u64, stream: u64, prelude: &str) -> Vec<i64> {
        let lua = Lua::new();
        install(&lua, seed, stream).unwrap();
        lua.load(prelude).exec().unwrap();
        lua.load("local t = {} for i = 1, 16 do t[i] = math.random(1, 1000000) end return t")
            .eval::<Vec<i64>>()
            .unwrap()
    }

    #[test]
    fn the_same_seed_and_stream_draw_the_same_and_others_differ() {
        let a = draws(7, 42, "");
        assert_eq!(a, draws(7, 42, ""));
        assert_ne!(a, draws(8, 42, ""), "another run seed");
        assert_ne!(a, draws(7, 43, ""), "another stream");
        let seeded = draws(7, 42, "math.randomseed(5)");
        assert_eq!(seeded, draws(7, 42, "math.randomseed(5)"));
        assert_ne!(seeded, a);
        assert_ne!(
            seeded,
            draws(8, 42, "math.randomseed(5)"),
            "the run seed counts"
        );
    }

    #[test]
    fn the_forms_keep_lua_53s_ranges_and_errors() {
        let lua = Lua::new();
        install(&lua, 1, 1).unwrap();
        let ok: bool = lua
            .load(
                "for i = 1, 1000 do
                    local x, k, j = math.random(), math.random(3), math.random(-2, 2)
                    if x < 0 or x >= 1 or k < 1 or k > 3 or j < -2 or j > 2 then return false end
                    if math.type(k) ~= 'integer' then return false end
                end
                return true",
            )
            .eval()
            .unwrap();
        assert!(ok);
        let e = lua
            .load("math.random(3, 1)")
            .exec()
            .unwrap_err()
            .to_string();
        assert!(e.contains("interval is empty"), "{e}");
    }
}
