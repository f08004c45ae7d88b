//! ARGoS's sensor and actuator noise: the one home of the draws (a uniform value over a closed
//! range, a normal value, a Bernoulli trial, as ARGoS's `CRandom::CRNG` has them), of each
//! robot's stream of them, of a device's noise over a run ([`Source`]: how it is seeded and
//! begun each tick), and of the noise keys a device table has ([`Key`]: their import from
//! ARGoS's attributes, their checks, and a table without them). Each device applies its own
//! model in its own module.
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
    /// The foot-bot's light sensor.
    pub const LIGHT: Purpose = Purpose(u64::from_le_bytes(*b"nz:light"));
    /// ARGoS's generic light sensor.
    pub const GENERIC_LIGHT: Purpose = Purpose(u64::from_le_bytes(*b"nz:glght"));
    /// The motor ground sensors.
    pub const GROUND: Purpose = Purpose(u64::from_le_bytes(*b"nz:grund"));
    /// The base ground sensors.
    pub const BASE_GROUND: Purpose = Purpose(u64::from_le_bytes(*b"nz:bgrnd"));
    pub const RAB: Purpose = Purpose(u64::from_le_bytes(*b"nz:rabnd"));
    pub const POSITIONING: Purpose = Purpose(u64::from_le_bytes(*b"nz:posit"));
    pub const ENCODERS: Purpose = Purpose(u64::from_le_bytes(*b"nz:encod"));
    /// The wheels' actuator: its bias (drawn once, at the window of tick 0, in which no tick
    /// is sensed) and its factors (at the window of the tick a call's speeds first act in).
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

/// A device's noise over a run: the streams of its purpose, once the run seeds them
/// ([`super::Device::noise`] hands the source to the models, which seed it with the run's
/// streams and begin it at each tick before any robot is sensed). The one place that says how
/// a device's draws are keyed: a device draws a robot's values of a tick from its source alone.
#[derive(Clone, Copy, Debug)]
pub struct Source {
    purpose: Purpose,
    streams: Streams,
    tick: u64,
}

impl Source {
    /// The source of a device whose draws are for `purpose`, before the run seeds it.
    pub fn new(purpose: Purpose) -> Source {
        Source {
            purpose,
            streams: Streams::default(),
            tick: 0,
        }
    }

    /// The run's streams.
    pub fn seed(&mut self, streams: Streams) {
        self.streams = streams;
    }

    /// The tick about to be sensed.
    pub fn begin(&mut self, tick: u64) {
        self.tick = tick;
    }

    /// Robot index `robot`'s draws at this tick.
    pub fn draws(&self, robot: usize) -> Draws {
        self.streams.draws(self.purpose, robot, self.tick)
    }

    /// Robot index `robot`'s draws for what acts in the next tick: an actuator's, whose
    /// setting is applied before the tick it acts in begins.
    pub fn draws_next(&self, robot: usize) -> Draws {
        self.streams
            .draws(self.purpose, robot, self.tick.saturating_add(1))
    }

    /// Robot index `robot`'s draws at the window of `tick`, whatever tick began: a draw made
    /// once for a run (at tick 0, which no sensing begins).
    pub fn draws_at(&self, robot: usize, tick: u64) -> Draws {
        self.streams.draws(self.purpose, robot, tick)
    }

    /// Each of robot index `robot`'s `values`, in order, as `value + Uniform[-level, level]`
    /// clamped to [0, 1]: the noise of ARGoS's proximity, light sensors and ground sensors (the base
    /// ground sensors threshold the result at one half, which the clamping does not move). A
    /// level of 0 draws nothing and leaves the values as they are.
    pub fn unit_readings<'a>(
        &self,
        robot: usize,
        level: f64,
        values: impl IntoIterator<Item = &'a mut f64>,
    ) {
        if level > 0.0 {
            let mut d = self.draws(robot);
            for value in values {
                *value = (*value + d.uniform(level_range(level))).clamp(0.0, 1.0);
            }
        }
    }
}

/// The [`super::Device`] items of a device whose noise is ARGoS's one `noise_level` (the
/// proximity, both light and both ground sensors): its source in the model's field `noise`, its
/// level in the table's field `noise_level` ([`Key::Level`]), drawn with
/// [`Source::unit_readings`].
macro_rules! level_noise {
    () => {
        fn noise(&mut self) -> Option<&mut $crate::devices::noise::Source> {
            Some(&mut self.noise)
        }

        const ARGOS_NOISE: &'static [&'static str] = &["noise_level"];

        fn noise_key<'a>(
            spec: &'a mut Self::Spec,
            _name: &str,
        ) -> Option<$crate::devices::noise::Key<'a>> {
            Some($crate::devices::noise::Key::Level(&mut spec.noise_level))
        }
    };
}
pub(crate) use level_noise;

/// Where one of ARGoS's noise attributes goes in a device's table, and what kind of value it
/// holds: the one place that says how an attribute's text is read and checked
/// ([`Key::import`]) and what a table without noise holds there ([`Key::clear`]).
pub enum Key<'a> {
    /// A level `l`, the range `[-l, l]` (`noise_level`).
    Level(&'a mut f64),
    /// A mean, any finite number (`bias_avg`, `factor_avg`).
    Number(&'a mut f64),
    /// A standard deviation (`noise_std_dev`).
    StdDev(&'a mut f64),
    /// A probability (`packet_drop_prob`).
    Probability(&'a mut f64),
    /// A range, `"min:max"` as ARGoS writes it (`pos_noise_range`).
    Range(&'a mut [f64; 2]),
}

impl Key<'_> {
    /// The attribute's `text` into the table; an error says what is wrong with the value.
    pub fn import(self, text: &str) -> Result<(), String> {
        let checked = match self {
            Key::Level(v) => {
                *v = argos_number(text)?;
                check_level("", *v)
            }
            Key::Number(v) => {
                *v = argos_number(text)?;
                Ok(())
            }
            Key::StdDev(v) => {
                *v = argos_number(text)?;
                check_std_dev("", *v)
            }
            Key::Probability(v) => {
                *v = argos_number(text)?;
                check_probability("", *v)
            }
            Key::Range(r) => {
                *r = argos_range(text)?;
                Ok(())
            }
        };
        checked.map_err(|(_, p)| p)
    }

    /// No noise: 0, or the range `[0, 0]`.
    pub fn clear(self) {
        match self {
            Key::Level(v) | Key::Number(v) | Key::StdDev(v) | Key::Probability(v) => *v = 0.0,
            Key::Range(r) => *r = [0.0, 0.0],
        }
    }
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
    fn a_source_draws_its_purpose_s_stream_at_the_tick_it_began() {
        let mut source = Source::new(Purpose::GROUND);
        source.seed(Streams::new(7));
        source.begin(12);
        let want = Streams::new(7)
            .draws(Purpose::GROUND, 2, 12)
            .uniform([-1.0, 1.0]);
        assert_eq!(source.draws(2).uniform([-1.0, 1.0]), want);
        let mut values = [0.5, 0.25];
        source.unit_readings(2, 0.0, &mut values);
        assert_eq!(values, [0.5, 0.25], "a level of 0 leaves the values");
        source.unit_readings(2, 0.1, &mut values);
        let mut d = Streams::new(7).draws(Purpose::GROUND, 2, 12);
        let first = (0.5 + d.uniform([-0.1, 0.1])).clamp(0.0, 1.0);
        assert_eq!(values[0], first);
        assert_ne!(values[1], 0.25);
    }

    #[test]
    fn a_key_imports_checks_and_clears_its_value() {
        let (mut level, mut range) = (0.0, [0.0; 2]);
        Key::Level(&mut level).import("0.05").unwrap();
        assert_eq!(level, 0.05);
        assert!(
            Key::Level(&mut level)
                .import("-1")
                .unwrap_err()
                .contains("0 or more")
        );
        assert!(Key::Probability(&mut level).import("2").is_err());
        Key::Range(&mut range).import("-0.01:0.02").unwrap();
        assert_eq!(range, [-0.01, 0.02]);
        Key::Range(&mut range).clear();
        Key::Level(&mut level).clear();
        assert_eq!((level, range), (0.0, [0.0; 2]));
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
