//! The foot-bot's wheels (ARGoS's `differential_steering` actuator): the speeds motion moves
//! each robot by, as its last command set them (checked:
//! `protocol::devices::wheels::Setting::checked`). Every robot has them, so a scenario needs
//! no table for them; its table `[wheels]` holds ARGoS's noise of the actuator alone.
//!
//! The noise, as `CDifferentialSteeringDefaultActuator` applies it, per wheel: a bias
//! b ~ Normal(bias_avg, bias_stddev) m/s drawn once per robot, and at each call of
//! `set_velocity(l, r)` with l or r not 0, a factor f ~ Normal(factor_avg, factor_stddev)
//! (exactly factor_avg when its deviation is 0); the wheel then turns at f (cmd / 100 + b) m/s
//! until the next call, so a script that calls once keeps one draw, and the wheel encoders
//! read what the wheel turns at. A call with both speeds 0 stops the wheels exactly. The
//! command's `call` number says which call set its speeds (a new number, or 0, is a new call:
//! [`protocol::devices::wheels::Setting::call`]). Without noise (the table's defaults) the
//! wheels turn at the speeds commanded, nothing is drawn and no call is told from another.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::wheels::{Config, Reading, Setting};

use super::noise::{self, Key, Purpose, Source};
use super::{Device, GoldenPart, Problem};
use crate::sim::scenario::Scenario;
use crate::sim::validate::finite;

/// `[wheels]`: ARGoS's noise of the actuator, each `[left, right]`; the defaults (no bias,
/// a factor of exactly 1) are no noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// The bias's mean, m/s (ARGoS's unit).
    #[serde(default, skip_serializing_if = "is_zero_pair")]
    pub bias_avg: [f64; 2],
    /// The bias's standard deviation, m/s.
    #[serde(default, skip_serializing_if = "is_zero_pair")]
    pub bias_stddev: [f64; 2],
    /// The factor's mean.
    #[serde(default = "unit_factor", skip_serializing_if = "is_unit_factor")]
    pub factor_avg: [f64; 2],
    /// The factor's standard deviation.
    #[serde(default, skip_serializing_if = "is_zero_pair")]
    pub factor_stddev: [f64; 2],
}

fn unit_factor() -> [f64; 2] {
    [1.0, 1.0]
}

fn is_unit_factor(f: &[f64; 2]) -> bool {
    *f == unit_factor()
}

fn is_zero_pair(p: &[f64; 2]) -> bool {
    *p == [0.0, 0.0]
}

impl Default for Spec {
    fn default() -> Spec {
        Spec {
            bias_avg: [0.0; 2],
            bias_stddev: [0.0; 2],
            factor_avg: unit_factor(),
            factor_stddev: [0.0; 2],
        }
    }
}

impl Spec {
    /// Whether the actuator adds noise: any key away from its default.
    pub fn noisy(&self) -> bool {
        *self != Spec::default()
    }
}

/// The noise attributes of ARGoS's element, general before wheel-specific: an attribute for
/// both wheels sets both, then `_left` and `_right` override it, whatever the order they are
/// written in (the importers read them in this order).
const ATTRIBUTES: &[&str] = &[
    "bias_avg",
    "bias_avg_left",
    "bias_avg_right",
    "bias_stddev",
    "bias_stddev_left",
    "bias_stddev_right",
    "factor_avg",
    "factor_avg_left",
    "factor_avg_right",
    "factor_stddev",
    "factor_stddev_left",
    "factor_stddev_right",
];

/// What one robot's wheels last did with the noise: the call that set them and the speeds
/// drawn for it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Drawn {
    call: u32,
    commanded: (f64, f64),
}

pub struct Model {
    /// Per robot, left and right, cm/s: what motion moves it by and the encoders read.
    speeds: Vec<(f64, f64)>,
    /// With noise, the spec; `None` without.
    noise_spec: Option<Spec>,
    /// Per robot, the last call whose speeds the wheels turn at (`None` before any, and
    /// after a stop).
    last: Vec<Option<Drawn>>,
    noise: Source,
}

impl Model {
    /// Robot index `i`'s wheel speeds (cm/s) for commanded `(l, r)` cm/s, with the noise of
    /// `spec`: the bias from the window of tick 0 of its stream, the factors from the window of
    /// the tick the speeds first act in.
    fn noisy_speeds(&self, spec: &Spec, i: usize, (l, r): (f64, f64)) -> (f64, f64) {
        if l == 0.0 && r == 0.0 {
            return (0.0, 0.0);
        }
        let mut at_start = self.noise.draws_at(i, 0);
        let bias = [0, 1].map(|w| at_start.normal(spec.bias_avg[w], spec.bias_stddev[w]));
        let mut now = self.noise.draws_next(i);
        let factor = [0, 1].map(|w| now.normal(spec.factor_avg[w], spec.factor_stddev[w]));
        let wheel = |w: usize, cm_s: f64| factor[w] * (cm_s * 0.01 + bias[w]) * 100.0;
        (wheel(0, l), wheel(1, r))
    }
}

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = ();
    type Slot = ();
    type GoldenCase = Plan;
    type GoldenFrame = ();

    fn implied() -> Option<Spec> {
        Some(Spec::default())
    }

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        for (field, pair, deviation) in [
            ("bias_avg", spec.bias_avg, false),
            ("bias_stddev", spec.bias_stddev, true),
            ("factor_avg", spec.factor_avg, false),
            ("factor_stddev", spec.factor_stddev, true),
        ] {
            for (w, v) in pair.into_iter().enumerate() {
                let at = format!("{field}[{w}]");
                if deviation {
                    noise::check_std_dev(&at, v)?;
                } else {
                    finite(&at, v)?;
                }
            }
        }
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(spec: &Spec, _s: &Scenario, robots: usize) -> Model {
        Model {
            speeds: vec![(0.0, 0.0); robots],
            noise_spec: spec.noisy().then(|| spec.clone()),
            last: vec![None; robots],
            noise: Source::new(Purpose::WHEELS),
        }
    }

    fn noise(&mut self) -> Option<&mut Source> {
        Some(&mut self.noise)
    }

    const ARGOS_NOISE: &'static [&'static str] = ATTRIBUTES;

    /// `bias_avg` sets both wheels' entry, `bias_avg_left` the left one's.
    fn import_noise(spec: &mut Spec, name: &str, text: &str) -> Result<(), String> {
        let (field, wheels) = match name.strip_suffix("_left") {
            Some(f) => (f, 0..1),
            None => match name.strip_suffix("_right") {
                Some(f) => (f, 1..2),
                None => (name, 0..2),
            },
        };
        let (pair, deviation) = match field {
            "bias_avg" => (&mut spec.bias_avg, false),
            "bias_stddev" => (&mut spec.bias_stddev, true),
            "factor_avg" => (&mut spec.factor_avg, false),
            "factor_stddev" => (&mut spec.factor_stddev, true),
            _ => return Ok(()),
        };
        for w in wheels {
            let v = &mut pair[w];
            if deviation {
                Key::StdDev(v).import(text)?;
            } else {
                Key::Number(v).import(text)?;
            }
        }
        Ok(())
    }

    fn noiseless(spec: &mut Spec) {
        *spec = Spec::default();
    }

    /// The bias is drawn once per robot, a call's factors are kept until the next call.
    fn noise_kept_over_ticks(spec: &Spec) -> bool {
        spec.noisy()
    }

    fn apply(&mut self, i: usize, s: &Setting) {
        let commanded = (s.left_cm_s, s.right_cm_s);
        let speeds = match &self.noise_spec {
            None => commanded,
            Some(spec) => {
                let now = Drawn {
                    call: s.call,
                    commanded,
                };
                let kept = s.call != 0 && self.last.get(i).copied().flatten() == Some(now);
                if kept {
                    return;
                }
                let speeds = self.noisy_speeds(spec, i, commanded);
                if let Some(l) = self.last.get_mut(i) {
                    *l = Some(now);
                }
                speeds
            }
        };
        if let Some(w) = self.speeds.get_mut(i) {
            *w = speeds;
        }
    }

    fn stop(&mut self, i: usize) {
        if let Some(w) = self.speeds.get_mut(i) {
            *w = (0.0, 0.0);
        }
        if let Some(l) = self.last.get_mut(i) {
            *l = None;
        }
    }

    fn drive(&self) -> Option<&[(f64, f64)]> {
        Some(&self.speeds)
    }

    fn golden_scripted(plan: &Plan, number: u8, tick: u64) -> Option<Setting> {
        plan.setting(number, tick)
    }
}

/// One `robot.wheels.set_velocity` of a golden case's script: from which tick its speeds act,
/// and whether the script calls it again in every step (ARGoS's noise draws at each call).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Call {
    pub from: u64,
    pub left: f64,
    pub right: f64,
    pub every_step: bool,
}

/// What a golden case's scripts do with the wheels, robot by robot. A speed set in ARGoS's
/// `init()` acts from tick 1, one set in step t from tick t + 1, and it stays until the next
/// call, as ARGoS's actuator keeps it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// By robot number: the calls, in the order made.
    pub by_robot: BTreeMap<u8, Vec<Call>>,
}

impl Plan {
    /// The speeds robot `number`'s script last set for the step that produces `tick`, if it
    /// set any.
    pub fn speeds(&self, number: u8, tick: u64) -> Option<(f64, f64)> {
        self.last(number, tick).map(|(_, c)| (c.left, c.right))
    }

    /// The last call for the step that produces `tick` and its place in the plan.
    fn last(&self, number: u8, tick: u64) -> Option<(usize, &Call)> {
        self.by_robot
            .get(&number)?
            .iter()
            .enumerate()
            .rev()
            .find(|(_, c)| c.from <= tick)
    }

    /// The command's setting for the step that produces `tick`: the last call's speeds and
    /// its number, a new number at every step for a call made in every step.
    pub fn setting(&self, number: u8, tick: u64) -> Option<Setting> {
        let (k, c) = self.last(number, tick)?;
        let call = if c.every_step { tick } else { k as u64 + 1 };
        // A plan has far fewer calls, and a case far fewer ticks, than a u32 holds (0 is
        // never a number here: the first call is 1).
        let call = u32::try_from(call).unwrap_or(u32::MAX).max(1);
        Some(Setting::called(c.left, c.right, call))
    }
}

/// Read by the reader of files whose cases bring their controllers' plans
/// (`crate::sim::golden_arena`), from no key of a case.
impl GoldenPart for Plan {
    const KEYS: &'static [&'static str] = &[];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, _d: D) -> Result<(), D::Error> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call(from: u64, left: f64, right: f64) -> Call {
        Call {
            from,
            left,
            right,
            every_step: false,
        }
    }

    /// `wheels_schedule`: set in init(), then in steps 5 and 10.
    #[test]
    fn a_plan_s_speed_acts_from_the_next_tick_and_stays() {
        let mut plan = Plan::default();
        plan.by_robot.insert(
            1,
            vec![
                call(1, 10.0, 10.0),
                call(6, -10.0, 10.0),
                call(11, 0.0, 0.0),
            ],
        );
        assert_eq!(plan.speeds(1, 1), Some((10.0, 10.0)));
        assert_eq!(plan.speeds(1, 5), Some((10.0, 10.0)));
        assert_eq!(plan.speeds(1, 6), Some((-10.0, 10.0)));
        assert_eq!(plan.speeds(1, 30), Some((0.0, 0.0)));
        assert_eq!(plan.speeds(2, 3), None);
        plan.by_robot.insert(2, vec![call(4, 1.0, 2.0)]);
        assert_eq!(plan.speeds(2, 3), None);
        // One call keeps its number; a call of every step has a new one each tick.
        assert_eq!(plan.setting(1, 2).map(|s| s.call), Some(1));
        assert_eq!(plan.setting(1, 7).map(|s| s.call), Some(2));
        plan.by_robot.insert(
            3,
            vec![Call {
                every_step: true,
                ..call(1, 5.0, 5.0)
            }],
        );
        assert_eq!(plan.setting(3, 1).map(|s| s.call), Some(1));
        assert_eq!(plan.setting(3, 2).map(|s| s.call), Some(2));
    }

    fn noisy() -> Spec {
        Spec {
            bias_stddev: [0.01, 0.01],
            factor_stddev: [0.1, 0.1],
            ..Spec::default()
        }
    }

    fn model(spec: &Spec, robots: usize) -> Model {
        let mut m = Model::new(spec, &Scenario::default_landmarks(), robots);
        m.noise.seed(noise::Streams::new(16071));
        m
    }

    #[test]
    fn without_noise_the_wheels_turn_at_the_commanded_speeds() {
        let mut m = model(&Spec::default(), 1);
        m.apply(0, &Setting::called(10.0, -3.5, 7));
        assert_eq!(m.speeds[0], (10.0, -3.5));
        m.apply(0, &Setting::called(10.0, -3.5, 7));
        assert_eq!(m.speeds[0], (10.0, -3.5));
        m.stop(0);
        assert_eq!(m.speeds[0], (0.0, 0.0));
    }

    /// `noise_wheels_actuator`: fb1 calls every step (a new draw each tick), fb5 once (one
    /// draw kept), fb6 sets 0 (exactly 0).
    #[test]
    fn a_call_draws_its_factors_and_keeps_them_until_the_next() {
        let mut m = model(&noisy(), 3);
        let mut once = Vec::new();
        let mut every = Vec::new();
        for tick in 0..300u64 {
            m.noise.begin(tick);
            m.apply(0, &Setting::called(10.0, 10.0, tick as u32 + 1));
            m.apply(1, &Setting::called(10.0, 10.0, 1));
            m.apply(2, &Setting::called(0.0, 0.0, tick as u32 + 1));
            every.push(m.speeds[0].0);
            once.push(m.speeds[1]);
            assert_eq!(m.speeds[2], (0.0, 0.0));
        }
        assert!(once.iter().all(|s| *s == once[0]), "one call, one draw");
        assert_ne!(once[0], (10.0, 10.0));
        let mean = every.iter().sum::<f64>() / 300.0;
        let sd = (every.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 300.0).sqrt();
        // f (0.1 + b) * 100: the bias moves the mean by at most a few cm/s, the factor
        // spreads it by about 1 cm/s.
        assert!((mean - 10.0).abs() < 4.0, "{mean}");
        assert!((0.7..1.4).contains(&sd), "{sd}");
        // The same call's speeds are kept, a stop forgets them.
        m.stop(1);
        m.noise.begin(400);
        m.apply(1, &Setting::called(10.0, 10.0, 1));
        assert_ne!(m.speeds[1], once[0], "drawn anew after a stop");
    }

    #[test]
    fn the_bias_is_the_robot_s_own_and_the_factor_scales_it() {
        // A bias alone: every call of a robot the same speed, each robot its own.
        let spec = Spec {
            bias_stddev: [0.01, 0.02],
            ..Spec::default()
        };
        let mut m = model(&spec, 2);
        m.noise.begin(3);
        m.apply(0, &Setting::new(10.0, 10.0));
        let first = m.speeds[0];
        m.noise.begin(9);
        m.apply(0, &Setting::new(10.0, 10.0));
        assert_eq!(m.speeds[0], first);
        m.apply(1, &Setting::new(10.0, 10.0));
        assert_ne!(m.speeds[1], first);
        // A factor alone, without deviation: exactly factor x speed.
        let spec = Spec {
            factor_avg: [3.0, 0.5],
            ..Spec::default()
        };
        let mut m = model(&spec, 1);
        m.apply(0, &Setting::new(10.0, 4.0));
        assert_eq!(m.speeds[0], (3.0 * (10.0 * 0.01) * 100.0, 0.5 * (4.0 * 0.01) * 100.0));
    }

    #[test]
    fn attributes_for_both_wheels_then_each_and_bad_values_refused() {
        let mut spec = Spec::default();
        for (name, text) in [
            ("bias_avg", "0.2"),
            ("bias_avg_left", "0.3"),
            ("factor_stddev_right", "0.5"),
        ] {
            Model::import_noise(&mut spec, name, text).unwrap();
        }
        assert_eq!(spec.bias_avg, [0.3, 0.2]);
        assert_eq!(spec.factor_stddev, [0.0, 0.5]);
        assert!(spec.noisy());
        assert!(
            Model::import_noise(&mut spec, "bias_stddev", "-1")
                .unwrap_err()
                .contains("0 or more")
        );
        assert!(Model::import_noise(&mut spec, "factor_avg", "x").is_err());
        let s = Scenario::default_landmarks();
        let bad = Spec {
            factor_stddev: [0.0, -0.1],
            ..Spec::default()
        };
        assert_eq!(Model::check(&bad, &s).unwrap_err().0, "factor_stddev[1]");
        let bad = Spec {
            bias_avg: [f64::NAN, 0.0],
            ..Spec::default()
        };
        assert_eq!(Model::check(&bad, &s).unwrap_err().0, "bias_avg[0]");
        Model::noiseless(&mut spec);
        assert!(!spec.noisy());
    }
}
