//! The test device `compass` (cargo feature `test-devices`, never shipped): the robot's
//! heading, from the world's ground truth. Its table `[compass]` has no keys.

use serde::{Deserialize, Deserializer, Serialize};

use protocol::devices::compass::{Config, Reading, Setting};

use super::{Compare, Device, GoldenPart, Problem, View};
use crate::sim::scenario::Scenario;

/// `[compass]`: nothing to set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {}

pub struct Model;

impl Device for Model {
    type Spec = Spec;
    type Reading = Reading;
    type Setting = Setting;
    type Config = Config;
    type Scratch = ();
    type Slot = ();
    type GoldenCase = ();
    type GoldenFrame = Golden;

    fn check(_: &Spec, _s: &Scenario) -> Result<(), Problem> {
        Ok(())
    }

    fn config(_: &Spec, _s: &Scenario) -> Config {}

    fn new(_: &Spec, _s: &Scenario, _robots: usize) -> Model {
        Model
    }

    /// The heading in [-pi, pi] (a placed robot's yaw is in [0, 2 pi) until it first turns).
    fn sense(&self, v: &View<'_>, _: &mut (), _: &mut (), out: &mut Reading) {
        out.value = protocol::angle::signed_normalize(v.me.yaw);
    }

    fn compare(_: &Spec, g: &Golden, got: &Reading, c: &mut Compare<'_>) {
        let Some(want) = g.compass else { return };
        c.count("compass", 1);
        let tol = c.tol.angle;
        let problem = c.check("compass", "value", want.value, got.value, tol);
        c.outside_if("compass", None, problem.into_iter().collect());
    }
}

/// A golden frame's `compass`, when it has one.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoldenHeading {
    pub value: f64,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Golden {
    pub compass: Option<GoldenHeading>,
}

impl GoldenPart for Golden {
    const KEYS: &'static [&'static str] = &["compass"];
    const SENSORS: &'static [&'static str] = &["compass"];

    fn read<'de, D: Deserializer<'de>>(&mut self, _k: usize, d: D) -> Result<(), D::Error> {
        self.compass = Some(GoldenHeading::deserialize(d)?);
        Ok(())
    }
}
