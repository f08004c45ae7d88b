//! The foot-bot's wheels: the speeds motion moves each robot by, as its last command set them
//! (checked: `protocol::devices::wheels::Setting::checked`). Every robot has them; no table
//! declares them.

use std::collections::BTreeMap;

use serde::Deserializer;

use protocol::devices::wheels::{Config, Reading, Setting};

use super::{Device, GoldenPart, Problem};
use crate::sim::scenario::Scenario;

/// No table: the wheels' geometry is the robot's (`robots.wheel_base`).
pub type Spec = ();

pub struct Model {
    /// Per robot, left and right, cm/s.
    speeds: Vec<(f64, f64)>,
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
        Some(())
    }

    fn check(_: &Spec, _s: &Scenario) -> Result<(), Problem> {
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(_: &Spec, _s: &Scenario, robots: usize) -> Model {
        Model {
            speeds: vec![(0.0, 0.0); robots],
        }
    }

    fn apply(&mut self, i: usize, s: &Setting) {
        if let Some(w) = self.speeds.get_mut(i) {
            *w = (s.left_cm_s, s.right_cm_s);
        }
    }

    fn stop(&mut self, i: usize) {
        if let Some(w) = self.speeds.get_mut(i) {
            *w = (0.0, 0.0);
        }
    }

    fn drive(&self) -> Option<&[(f64, f64)]> {
        Some(&self.speeds)
    }

    fn golden_scripted(plan: &Plan, number: u8, tick: u64) -> Option<Setting> {
        plan.speeds(number, tick).map(|(l, r)| Setting::new(l, r))
    }
}

/// What a golden case's scripts do with the wheels (`robot.wheels.set_velocity`), robot by
/// robot: from which tick on each speed acts. A speed set in ARGoS's `init()` acts from tick 1,
/// one set in step t from tick t + 1, and it stays until the next call, as ARGoS's actuator
/// keeps it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    /// By robot number: (first tick it acts, left, right cm/s), in the order set.
    pub by_robot: BTreeMap<u8, Vec<(u64, f64, f64)>>,
}

impl Plan {
    /// The speeds robot `number`'s script last set for the step that produces `tick`, if it
    /// set any.
    pub fn speeds(&self, number: u8, tick: u64) -> Option<(f64, f64)> {
        self.by_robot
            .get(&number)?
            .iter()
            .rev()
            .find(|(from, _, _)| *from <= tick)
            .map(|&(_, l, r)| (l, r))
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

    /// `wheels_schedule`: set in init(), then in steps 5 and 10.
    #[test]
    fn a_plan_s_speed_acts_from_the_next_tick_and_stays() {
        let mut plan = Plan::default();
        plan.by_robot
            .insert(1, vec![(1, 10.0, 10.0), (6, -10.0, 10.0), (11, 0.0, 0.0)]);
        assert_eq!(plan.speeds(1, 1), Some((10.0, 10.0)));
        assert_eq!(plan.speeds(1, 5), Some((10.0, 10.0)));
        assert_eq!(plan.speeds(1, 6), Some((-10.0, 10.0)));
        assert_eq!(plan.speeds(1, 30), Some((0.0, 0.0)));
        assert_eq!(plan.speeds(2, 3), None);
        plan.by_robot.insert(2, vec![(4, 1.0, 2.0)]);
        assert_eq!(plan.speeds(2, 3), None);
    }
}
