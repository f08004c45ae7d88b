//! ARGoS's sensor and actuator noise: the one home of the draws (a uniform value over a closed
//! range, a normal value, a Bernoulli trial, as ARGoS's `CRandom::CRNG` has them), of each
//! robot's stream of them, and of the checks of the noise keys a device table has. Each device
//! applies its own model in its own module.
//!
//! The draws are not ARGoS's numbers (ARGoS draws from MT19937 in the order its robots and
//! devices were built); they are ChaCha8, keyed from the run seed and the purpose, on the
//! stream of the robot's index, at a window of the tick. A draw is then a pure function of
//! (seed, purpose, robot, tick): the same whatever thread senses the robot, whatever the
//! transport, and whatever other robots drew; a device without noise never draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Bernoulli, Distribution, Normal, Uniform};

use super::Problem;

/// What a stream is for: a purpose's key keeps its draws apart from every other's. The
/// bytes spell the purpose, far from any small number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Purpose(u64);

impl Purpose {
    pub const PROXIMITY: Purpose = Purpose(u64::from_le_bytes(*b"nz:proxi"));
    pub const LIGHT: Purpose = Purpose(u64::from_le_bytes(*b"nz:light"));
    pub const GROUND: Purpose = Purpose(u64::from_le_bytes(*b"nz:grund"));
    pub const RAB: Purpose = Purpose(u64::from_le_bytes(*b"nz:rabnd"));
    pub const POSITIONING: Purpose = Purpose(u64::from_le_bytes(*b"nz:posit"));
    pub const ENCODERS: Purpose = Purpose(u64::from_le_bytes(*b"nz:encod"));
    /// The wheels' actuator: its bias (drawn once, at the window of tick 0) and its factors.
    pub const WHEELS: Purpose = Purpose(u64::from_le_bytes(*b"nz:wheel"));
    /// The omnidirectional camera's blob offsets.
    pub const CAMERA: Purpose = Purpose(u64::from_le_bytes(*b"nz:camra"));
}

/// A run's noise: its seed, from which every robot's streams are derived.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Streams {
    seed: u64,
}

/// Words of a stream each tick owns: far more than any tick's draws of one robot.
const TICK_WORDS: u128 = 1 << 24;

impl Streams {
    pub fn new(seed: u64) -> Streams {
        Streams { seed }
    }

    /// Robot index `robot`'s draws for `purpose` at `tick`.
    pub fn draws(&self, purpose: Purpose, robot: usize, tick: u64) -> Draws {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ purpose.0);
        rng.set_stream(robot as u64);
        rng.set_word_pos(u128::from(tick) * TICK_WORDS);
        Draws(rng)
    }
}

/// One robot's draws for one purpose and tick.
pub struct Draws(ChaCha8Rng);

impl Draws {
    /// `CRNG::Uniform(range)`: a value in `[min, max]`, both ends reachable; exactly `min` for
    /// an empty range.
    pub fn uniform(&mut self, [min, max]: [f64; 2]) -> f64 {
        match Uniform::new_inclusive(min, max) {
            Ok(u) if min < max => u.sample(&mut self.0),
            _ => min,
        }
    }

    /// `CRNG::Gaussian(std_dev, mean)`: exactly `mean` when `std_dev` is 0.
    pub fn normal(&mut self, mean: f64, std_dev: f64) -> f64 {
        match Normal::new(mean, std_dev) {
            Ok(n) if std_dev > 0.0 => n.sample(&mut self.0),
            _ => mean,
        }
    }

    /// `CRNG::Bernoulli(p)`: true with probability `p`.
    pub fn bernoulli(&mut self, p: f64) -> bool {
        Bernoulli::new(p).is_ok_and(|b| b.sample(&mut self.0))
    }
}

/// `value + Uniform[-level, level]`, clamped to [0, 1]: the noise of ARGoS's proximity, light
/// and motor ground sensors.
pub fn unit_reading(draws: &mut Draws, value: f64, level: f64) -> f64 {
    (value + draws.uniform(level_range(level))).clamp(0.0, 1.0)
}

/// A noise level `l` (the range `[-l, l]`): finite and not negative, as ARGoS refuses a
/// negative one.
pub fn check_level(field: &str, l: f64) -> Result<(), Problem> {
    if l.is_finite() && l >= 0.0 {
        Ok(())
    } else {
        Err((
            field.into(),
            format!("must be a finite number, 0 or more, got {l}"),
        ))
    }
}

/// A standard deviation: finite and not negative.
pub fn check_std_dev(field: &str, s: f64) -> Result<(), Problem> {
    check_level(field, s)
}

/// A probability: within [0, 1].
pub fn check_probability(field: &str, p: f64) -> Result<(), Problem> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err((field.into(), format!("must be within [0, 1], got {p}")))
    }
}

/// A range `[min, max]`: finite, min not above max.
pub fn check_range(field: &str, [min, max]: [f64; 2]) -> Result<(), Problem> {
    if !(min.is_finite() && max.is_finite()) {
        return Err((
            field.into(),
            format!("must be finite numbers, got [{min}, {max}]"),
        ));
    }
    if min > max {
        return Err((field.into(), format!("min {min} is above max {max}")));
    }
    Ok(())
}

/// Whether a range draws anything (its span is not 0).
pub fn spans([min, max]: [f64; 2]) -> bool {
    min != max
}

/// `[-l, l]`.
pub fn level_range(l: f64) -> [f64; 2] {
    [-l, l]
}

/// For the tables' serde: a key left out of a file, and not written back, when it is 0.
pub fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// For the tables' serde: a range left out when it is `[0, 0]`.
pub fn is_empty_range(r: &[f64; 2]) -> bool {
    *r == [0.0, 0.0]
}

/// An ARGoS attribute's number: `text` as a finite number.
pub fn argos_number(text: &str) -> Result<f64, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("{text:?} is not a finite number"))
}

/// An ARGoS range attribute, `"min:max"` (`CRange`'s text form).
pub fn argos_range(text: &str) -> Result<[f64; 2], String> {
    let (a, b) = text
        .split_once(':')
        .ok_or_else(|| format!("{text:?} is not a range min:max"))?;
    let r = [argos_number(a)?, argos_number(b)?];
    check_range("", r).map_err(|(_, p)| format!("{text:?}: {p}"))?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_draw_is_a_function_of_seed_purpose_robot_and_tick() {
        let s = Streams::new(7);
        let a = s.draws(Purpose::PROXIMITY, 3, 10).uniform([-1.0, 1.0]);
        assert_eq!(a, s.draws(Purpose::PROXIMITY, 3, 10).uniform([-1.0, 1.0]));
        assert_ne!(a, s.draws(Purpose::PROXIMITY, 4, 10).uniform([-1.0, 1.0]));
        assert_ne!(a, s.draws(Purpose::PROXIMITY, 3, 11).uniform([-1.0, 1.0]));
        assert_ne!(a, s.draws(Purpose::LIGHT, 3, 10).uniform([-1.0, 1.0]));
        assert_ne!(
            a,
            Streams::new(8)
                .draws(Purpose::PROXIMITY, 3, 10)
                .uniform([-1.0, 1.0])
        );
    }

    #[test]
    fn draws_have_the_model_s_statistics() {
        let s = Streams::new(1);
        let n = 20_000;
        let mut d = s.draws(Purpose::RAB, 0, 1);
        let u: Vec<f64> = (0..n).map(|_| d.uniform([-0.5, 1.5])).collect();
        let mean = u.iter().sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert!(u.iter().all(|x| (-0.5..=1.5).contains(x)));
        let g: Vec<f64> = (0..n).map(|_| d.normal(2.0, 0.1)).collect();
        let mean = g.iter().sum::<f64>() / n as f64;
        let var = g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 2.0).abs() < 0.005, "{mean}");
        assert!((var.sqrt() - 0.1).abs() < 0.005, "{var}");
        let hits = (0..n).filter(|_| d.bernoulli(0.3)).count() as f64 / n as f64;
        assert!((hits - 0.3).abs() < 0.02, "{hits}");
        assert_eq!(d.uniform([0.25, 0.25]), 0.25);
        assert_eq!(d.normal(1.0, 0.0), 1.0);
        assert!(!d.bernoulli(0.0));
    }

    #[test]
    fn bad_noise_keys_are_refused_naming_the_key() {
        assert!(check_level("noise_level", 0.0).is_ok());
        assert_eq!(
            check_level("noise_level", -0.1).unwrap_err().0,
            "noise_level"
        );
        assert!(check_level("noise_level", f64::NAN).is_err());
        assert!(
            check_range("pos_noise_range", [0.1, -0.1])
                .unwrap_err()
                .1
                .contains("above")
        );
        assert!(check_range("r", [f64::NAN, 0.0]).is_err());
        assert!(check_probability("packet_drop_prob", 1.5).is_err());
        assert_eq!(argos_range("-0.01:0.02").unwrap(), [-0.01, 0.02]);
        assert!(argos_range("0.02:-0.01").is_err());
        assert!(argos_range("0.02").is_err());
        assert!(argos_number("x").is_err());
    }
}
