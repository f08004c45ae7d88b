//! The foot-bot's LEDs in the world: each robot's colours as its last command set them, which
//! the LED medium shows to every camera ([`super::camera`]) from the sensing of the same tick
//! on, as ARGoS's actuator sets its LED entities before the sensors update. A robot that sends
//! no command keeps its colours (a failed robot's LEDs stay as they were).
//!
//! The colours add nothing to the digest: they change a run only through what cameras see,
//! and that shows in the poses, so an ARGoS file that declares `<leds>` and no camera runs bit
//! for bit as it did before the LEDs reached the world.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};

use protocol::colour::Rgb;
use protocol::devices::leds::{Config, LEDS, Reading, Setting};

use super::{Device, GoldenPart, Problem};
use crate::sim::scenario::Scenario;

/// `[leds]`: the LED medium the LEDs belong to (ARGoS's `medium` of `<leds>`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    #[serde(default = "default_medium")]
    pub medium: String,
}

/// The medium ARGoS's own examples name (`<led id="leds"/>`).
pub fn default_medium() -> String {
    "leds".to_string()
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            medium: default_medium(),
        }
    }
}

pub struct Model {
    colours: Vec<Setting>,
}

impl Model {
    /// Every robot's LEDs, by index.
    pub fn colours(&self) -> &[Setting] {
        &self.colours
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

    fn check(spec: &Spec, _s: &Scenario) -> Result<(), Problem> {
        if spec.medium.is_empty() {
            return Err(("medium".into(), "must name the LED medium".into()));
        }
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(_: &Spec, _s: &Scenario, robots: usize) -> Model {
        Model {
            colours: vec![<Setting as protocol::devices::Setting>::IDLE; robots],
        }
    }

    fn argos_default() -> Option<Spec> {
        Some(Spec::default())
    }

    fn apply(&mut self, i: usize, s: &Setting) {
        if let Some(c) = self.colours.get_mut(i) {
            *c = *s;
        }
    }

    fn golden_scripted(plan: &Plan, number: u8, tick: u64) -> Option<Setting> {
        plan.colours(number, tick)
    }
}

/// What a golden case's scripts do with the LEDs, robot by robot: (first tick it acts, the
/// LED, index from 0, or `None` for all, the colour), in the order they act. A colour set in
/// ARGoS's `init()` shows from tick 1, one set in step t from tick t + 1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    pub by_robot: BTreeMap<u8, Vec<(u64, Option<usize>, Rgb)>>,
}

impl Plan {
    /// Robot `number`'s LEDs for the step that produces `tick`, if its script ever sets any.
    pub fn colours(&self, number: u8, tick: u64) -> Option<Setting> {
        let actions = self.by_robot.get(&number)?;
        let mut s = <Setting as protocol::devices::Setting>::IDLE;
        for &(_, led, c) in actions.iter().filter(|a| a.0 <= tick) {
            match led {
                Some(k) if k < LEDS => s.colours[k] = c,
                Some(_) => {}
                None => s.colours = [c; LEDS],
            }
        }
        Some(s)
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

    /// `cam_leds_off`'s fb4: red in init(), black in step 2.
    #[test]
    fn a_plan_s_colours_act_from_the_next_tick_and_single_leds_add_up() {
        let red = Rgb(255, 0, 0);
        let mut plan = Plan::default();
        plan.by_robot.insert(
            4,
            vec![(1, None, red), (3, None, Rgb::BLACK), (3, Some(12), red)],
        );
        assert_eq!(plan.colours(4, 1), Some(Setting::all(red)));
        assert_eq!(plan.colours(4, 2), Some(Setting::all(red)));
        let mut beacon = Setting::all(Rgb::BLACK);
        beacon.colours[12] = red;
        assert_eq!(plan.colours(4, 3), Some(beacon));
        assert_eq!(plan.colours(5, 3), None);
    }
}
