//! The foot-bot's wheels: the speeds motion moves each robot by, as its last command set them
//! (checked: `protocol::devices::wheels::Setting::checked`). Every robot has them; no table
//! declares them.

use protocol::devices::wheels::{Config, Reading, Setting};

use super::{Device, Problem};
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
    type GoldenCase = ();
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
}
